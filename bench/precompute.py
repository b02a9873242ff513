"""Precompute benchmarks: envpaint.precompute.pipeline.precompute (D with visibility, the
blocked-direction bits and the glossy tables) against scene size and against the visibility
samples per vertex, with rays/s, peak memory and where the time goes."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from unittest import mock

import numpy as np

from bench.common import PeakMemory, Results, fmt_s, log, med, times
from bench.scenes import sized_scene, split
from envpaint.materials.brdf import GGX
from envpaint.materials.tables import clamped_cosine
from envpaint.maths.blas import single_threaded
from envpaint.maths.sphere import fibonacci_sphere
from envpaint.maths.srbf import SRBFBasis
from envpaint.precompute import diffuse, pipeline
from envpaint.precompute.diffuse import RAY_OFFSET
from envpaint.precompute.kernels import ray_arrays
from envpaint.precompute.pipeline import precompute
from envpaint.precompute.raycast import RayCaster
from envpaint.scene import Scene

CHUNK = 4096  # vertices per chunk, as in visibility_and_transfer
METAL = GGX(alpha=0.3, kind="metal")  # the bunny's material: the precompute builds its table
TARGET_PER_100K = 5.0  # seconds per 100k vertices (issue 13's target, with bounces)


def count_rays(scene: Scene, samples: int) -> int:
    """The rays visibility_and_transfer casts: (vertex, direction) pairs with n . w > 0."""
    dirs = fibonacci_sphere(2 * samples)
    return sum(int(np.count_nonzero(scene.normals[s : s + CHUNK] @ dirs.T > 0))
               for s in range(0, scene.n_vertices, CHUNK))


def cast_only(scene: Scene, samples: int, caster: RayCaster, *, nearest: bool = False
              ) -> tuple[float, float]:
    """Seconds of RayCaster.occluded (``nearest``: first_hit, what the precompute casts
    with bounces) alone over exactly the precompute's rays, chunk by chunk, built as the
    precompute builds them (kernels.ray_arrays: float32 rows of four, strided views;
    building is not timed).
    Returns wall and CPU seconds (the process's, all threads) of the queries."""
    dirs = fibonacci_sphere(2 * samples).astype(np.float32)
    offset = np.float32(RAY_OFFSET * scene.extent)
    points, normals = scene.vertices.astype(np.float32), scene.normals.astype(np.float32)
    total = cpu = 0.0
    for s in range(0, scene.n_vertices, CHUNK):
        p, n = points[s : s + CHUNK], normals[s : s + CHUNK]
        _, origins, directions = ray_arrays(n @ dirs.T, p + offset * n, dirs)
        o, d = origins[:, :3], directions[:, :3]
        t, c = time.perf_counter(), time.process_time()
        caster.first_hit(o, d) if nearest else caster.occluded(o, d)
        total += time.perf_counter() - t
        cpu += time.process_time() - c
    return total, cpu


class _Split:
    """Seconds spent in each part of one single-threaded precompute."""

    def __init__(self) -> None:
        self.build = self.cast = self.tables = self.bounce = 0.0


@contextmanager
def instrumented(split_: _Split) -> Iterator[None]:
    """Time the BVH build and every ray query of visibility_and_transfer, and the glossy
    tables of the pipeline, by wrapping the names those modules call."""

    class TimedCaster(RayCaster):
        def __init__(self, *args: object, **kw: object) -> None:
            t = time.perf_counter()
            super().__init__(*args, **kw)  # type: ignore[arg-type]
            split_.build += time.perf_counter() - t

        def occluded(self, origins: np.ndarray, directions: np.ndarray) -> np.ndarray:
            t = time.perf_counter()
            out = super().occluded(origins, directions)
            split_.cast += time.perf_counter() - t
            return out

        def first_hit(self, origins: np.ndarray, directions: np.ndarray) -> dict:
            t = time.perf_counter()
            out = super().first_hit(origins, directions)
            split_.cast += time.perf_counter() - t
            return out

    real_table = pipeline.build_glossy_table
    real_bounce = pipeline.interreflect

    def timed_bounce(*args: object, **kw: object) -> object:
        t = time.perf_counter()
        out = real_bounce(*args, **kw)  # type: ignore[arg-type]
        split_.bounce += time.perf_counter() - t
        return out


    def timed_table(*args: object, **kw: object) -> object:
        t = time.perf_counter()
        out = real_table(*args, **kw)  # type: ignore[arg-type]
        split_.tables += time.perf_counter() - t
        return out

    with mock.patch.object(diffuse, "RayCaster", TimedCaster), \
            mock.patch.object(pipeline, "build_glossy_table", timed_table), \
            mock.patch.object(pipeline, "interreflect", timed_bounce):
        yield


def breakdown(results: Results, scene: Scene, basis: SRBFBasis, samples: int) -> None:
    """Where one core's time goes: one run with threads=1 and one BLAS thread."""
    parts = _Split()
    with instrumented(parts), single_threaded():
        t = time.perf_counter()
        precompute(scene, basis, samples=samples, cache=None, threads=1)
        wall = time.perf_counter() - t
    projection = wall - parts.build - parts.cast - parts.tables - parts.bounce
    shares = {"ray casting (Embree nearest hit)": parts.cast, "chunk bookkeeping (compiled "
              "loops and numpy per chunk: cosines, ray arrays, blocked @ lobes, exact C, bits, "
              "hits, bounce rows)": projection,
              f"bounce products ({pipeline.DEFAULT_BOUNCES} sparse S @ D)": parts.bounce,
              "glossy tables (GGX metal, 162 lights)": parts.tables,
              "BVH build": parts.build}
    for what, s in shares.items():
        results.add("precompute", f"  threads=1, N={scene.n_vertices:,}: {what}", [s],
                    value=f"{100 * s / wall:.0f}% ({fmt_s(s)})",
                    notes=f"of {fmt_s(wall)}, the precompute run single-threaded "
                          "(one Embree thread, one BLAS thread)",
                    data={"share": s / wall, "seconds": s, "part": what})


def one_scene(results: Results, scene: Scene, basis: SRBFBasis, samples: int, repeats: int,
              *, sweep: str, bound: bool, bounces: int = 0) -> np.ndarray:
    """Rows for one (scene, K, bounces); returns D of the last run. With ``bound``, each
    precompute is followed by the ray bound: the same rays through the same Embree scene
    (its BVH built once, outside the timing) on the same threads, nearest hits as the
    precompute casts them (with or without bounces: it keeps the hits, cached for a later
    run with bounces; occlusion rays alone are cheaper); the ratio is of the
    medians of these interleaved runs."""
    n = scene.n_vertices
    rays = count_rays(scene, samples)
    clamped_cosine(basis.sharpness, np.zeros(1))  # warm the lru_cache'd 1D table
    peaks: list[float] = []
    out: list[np.ndarray] = []
    caster = RayCaster(scene.vertices, scene.faces) if bound else None
    tc: list[float] = []
    cpu: list[float] = []
    cpu_bound: list[float] = []

    def run() -> None:
        out.clear()
        c = time.process_time()
        with PeakMemory() as mem:
            out.append(precompute(scene, basis, samples=samples, cache=None,
                                  bounces=bounces).diffuse)
        cpu.append(time.process_time() - c)
        peaks.append(mem.peak_bytes)

    log(f"precompute N={n:,} K={samples} bounces={bounces}: {rays:,} rays, {repeats} repeats")
    if caster is not None and n <= 50_000:
        cast_only(scene, samples, caster, nearest=True)  # warm-up
    t = []
    for _ in range(repeats):
        t += times(run, 1)
        if caster is not None:
            wall, c = cast_only(scene, samples, caster, nearest=True)
            tc.append(wall)
            cpu_bound.append(c)
    target = TARGET_PER_100K * n / 100_000 if sweep == "size" else None
    results.add("precompute", f"N={n:,} ({split(scene)}), K={samples}, 162 lights, "
                              f"{bounces} bounces", t,
                target_s=target,
                notes=f"{rays / med(t) / 1e6:.2f} Mrays/s end to end, {rays:,} rays "
                      f"({rays / n:.0f}/vertex); peak memory +{med(peaks) / 2**20:,.0f} MiB; "
                      f"{med(t) * 1e5 / n:.2f} s per 100k vertices",
                data={"sweep": sweep, "vertices": n, "samples": samples, "rays": rays,
                      "peak_bytes": med(peaks), "bounces": bounces})
    if caster is not None:
        query = "nearest hit"
        results.add("precompute", f"  ray bound: the same {rays:,} rays, {query} "
                                  f"({caster.threads} threads), side by side", tc,
                    notes=f"{rays / med(tc) / 1e6:.2f} Mrays/s",
                    data={"sweep": "bound", "vertices": n, "samples": samples, "rays": rays,
                          "ratio": med(t) / med(tc), "bounces": bounces, "query": query})
        results.add("precompute", f"  precompute / ray bound, N={n:,}, {bounces} bounces", [],
                    value=f"{med(t) / med(tc):.2f}x",
                    target_s=None,
                    notes=f"goal 1.3x (issue 13); {fmt_s(med(t))} against {fmt_s(med(tc))}, "
                          f"the medians of {repeats} interleaved runs; in CPU seconds (all "
                          f"threads, steadier under load) {med(cpu):.2f} against "
                          f"{med(cpu_bound):.2f}, {med(cpu) / med(cpu_bound):.2f}x",
                    data={"ratio": med(t) / med(tc), "vertices": n, "bounces": bounces,
                          "cpu_ratio": med(cpu) / med(cpu_bound)})
    return out[0]


_FIRST_CALL = """
import time
import trimesh
from envpaint.materials.brdf import Lambert
from envpaint.maths.srbf import SRBFBasis
from envpaint.precompute.pipeline import precompute
from envpaint.scene import Scene, SceneObject, ground_plane
box = trimesh.creation.box((0.6, 0.6, 0.6))
box.apply_translation([0, 0.3, 0])
obj = SceneObject.from_mesh("box", box, Lambert())
scene = Scene((obj, ground_plane([obj], size=2.0, resolution=9, material=Lambert())))
basis = SRBFBasis.icosahedral(42)
t = time.perf_counter()
precompute(scene, basis, samples=64)
first = time.perf_counter() - t
t = time.perf_counter()
precompute(scene, basis, samples=64)
print(first, time.perf_counter() - t)
"""


def compile_time(results: Results) -> None:
    """The compiled loops' cost on a small scene in a fresh process: the first precompute
    with an empty numba cache (compiling every kernel) and with it filled (loading them)."""
    seconds = {}
    with tempfile.TemporaryDirectory(prefix="envpaint-numba-") as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for case in ("empty cache", "filled cache"):
            out = subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env, check=True,
                                 capture_output=True, text=True).stdout.split()
            seconds[case] = float(out[0]) - float(out[1])
    for case, s in seconds.items():
        results.add("precompute", f"  compiled loops (numba): first call, {case}", [s],
                    notes="the first precompute of a process less its second, on a small "
                          "scene: compiling the kernels of precompute/kernels.py (empty "
                          "cache) or loading them from numba's on-disk cache (filled)",
                    data={"numba": case, "seconds": s})


def run_precompute(results: Results, quick: bool) -> None:
    compile_time(results)
    basis = SRBFBasis.icosahedral(162)
    sizes = (10_000,) if quick else (10_000, 50_000, 100_000, 200_000)
    ks = (64, 256) if quick else (64, 128, 256, 512)
    k_size = sizes[min(1, len(sizes) - 1)]  # the K sweep's scene: 50k (10k in quick mode)
    k_scene = sized_scene(k_size, METAL)
    by_k: dict[int, np.ndarray] = {}
    for n in sizes:
        repeats = 2 if quick or n > 100_000 else 3
        scene = k_scene if n == k_size else sized_scene(n, METAL)
        d = one_scene(results, scene, basis, 256, repeats, sweep="size", bound=True)
        one_scene(results, scene, basis, 256, repeats, sweep="size", bound=True,
                  bounces=pipeline.DEFAULT_BOUNCES)
        if n == k_size:
            by_k[256] = d
            breakdown(results, scene, basis, 256)
    for k in ks:
        if k not in by_k:
            by_k[k] = one_scene(results, k_scene, basis, k, 2 if quick or k > 256 else 3,
                                sweep="samples", bound=False)
    ref_k = max(by_k)
    ref = by_k[ref_k].astype(np.float64)
    for k in sorted(by_k):
        if k == ref_k:
            continue
        err = float(np.abs(by_k[k] - ref).mean() / ref.mean())
        results.add("precompute", f"  D at K={k} against K={ref_k}, N={k_scene.n_vertices:,}",
                    [], value=f"{100 * err:.2f}% mean abs. difference",
                    notes="what fewer visibility samples cost in accuracy",
                    data={"samples": k, "reference": ref_k, "error": err})
