"""Speed benchmarks of envpaint: ``python bench/run.py [--quick] [--write [PATH]]``.

Every figure is the MEDIAN of repeated ``time.perf_counter`` runs, all measured in one
process, side by side. See bench/README.md for what each row means.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy
import scipy.linalg
import trimesh

# Measure the checkout this file lives in, whatever `pip install -e` currently points at.
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

# ruff: noqa: E402
import envpaint
from envpaint.design import Design
from envpaint.export import environment_image, save_environment
from envpaint.io.mesh import load_mesh
from envpaint.materials.brdf import GGX, Lambert, Material
from envpaint.materials.tables import build_glossy_table, clamped_cosine
from envpaint.maths.solver import Contribution, brush_weights
from envpaint.maths.sphere import fibonacci_sphere
from envpaint.maths.srbf import SRBFBasis
from envpaint.precompute.cache import ArrayCache
from envpaint.precompute.diffuse import RAY_OFFSET, diffuse_transfer
from envpaint.precompute.raycast import RayCaster
from envpaint.scene import Scene, SceneObject, bunny_path, default_scene, ground_plane
from envpaint.strokes import Stroke

EYE = np.array([0.0, 1.2, 3.2])
SAMPLES = 256
CHUNK = 4096  # vertices per chunk, as in diffuse_transfer


def log(msg: str) -> None:
    print(f"[bench {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def times(fn: Callable[[], object], repeats: int, *, warmup: int = 0,
          setup: Callable[[], object] | None = None) -> list[float]:
    """Wall seconds of ``fn()`` for each of ``repeats`` runs (``setup`` is not timed)."""
    for _ in range(warmup):
        if setup:
            setup()
        fn()
    out = []
    for _ in range(repeats):
        if setup:
            setup()
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


def med(xs: list[float]) -> float:
    return statistics.median(xs)


def fmt_s(s: float) -> str:
    if s >= 1:
        return f"{s:.2f} s"
    if s >= 1e-3:
        return f"{s * 1e3:.2f} ms"
    return f"{s * 1e6:.1f} µs"


@dataclass
class Row:
    key: str
    what: str
    value: str
    repeats: str
    target: str = "—"
    status: str = "info"
    notes: str = ""


ROWS: list[Row] = []


def table_materials() -> list[tuple[str, Material]]:
    """One material of every type, for the table-build rows."""
    from envpaint.materials.analytic import BlinnPhong, Phong, Ward
    from envpaint.materials.gltf import GltfLobe
    from envpaint.materials.merl import MeasuredBRDF, tabulate
    from envpaint.materials.plastic import Principled, RoughPlastic

    metal = GGX(alpha=0.3, kind="metal")
    return [
        ("GGX(0.3, metal)", metal),
        ("GGX(0.3, dielectric)", GGX(alpha=0.3, kind="dielectric")),
        ("Phong(n=50)", Phong((0.5,) * 3, (0.3,) * 3, 50.0)),
        ("BlinnPhong(n=100)", BlinnPhong((0.5,) * 3, (0.3,) * 3, 100.0)),
        ("Ward(0.2)", Ward((0.5,) * 3, (0.3,) * 3, 0.2)),
        ("RoughPlastic(0.3)", RoughPlastic(alpha=0.3)),
        ("Principled(m=0.5, r=0.55)", Principled(metallic=0.5, roughness=0.55)),
        ("glTF lobe (r=0.5)", GltfLobe(roughness=0.5)),
        ("MERL (tabulated GGX 0.3)", MeasuredBRDF(tabulate(metal))),
    ]


def add(key: str, what: str, seconds: float | None, repeats: int | str, *,
        value: str | None = None, target_s: float | None = None, target: str | None = None,
        notes: str = "") -> None:
    status = "info"
    if target_s is not None and seconds is not None:
        status = "PASS" if seconds <= target_s else "MISS"
    if target is None:
        target = f"<= {fmt_s(target_s)}" if target_s is not None else "—"
    row = Row(key, what, value if value is not None else fmt_s(seconds or 0.0), str(repeats),
              target, status, notes)
    ROWS.append(row)
    log(f"{key} {what}: {row.value} [{row.status}] {notes}")


# -- row 1: precompute ---------------------------------------------------------------------
def subdivided_bunny_scene(ground_resolution: int = 101) -> Scene:
    """The bundled bunny Loop-subdivided once more, on the default 6 x 6 ground."""
    mesh = load_mesh(bunny_path())
    v, f = trimesh.remesh.subdivide_loop(mesh.vertices, mesh.faces, iterations=1)
    mesh = trimesh.Trimesh(v, f, process=False)
    bunny = SceneObject.from_mesh("bunny", mesh, Lambert((0.8, 0.8, 0.8)))
    ground = ground_plane([bunny], size=6.0, resolution=ground_resolution,
                          material=Lambert((0.8, 0.8, 0.8)))
    return Scene((bunny, ground))


def ray_chunks(scene: Scene, samples: int):
    """The rays diffuse_transfer casts, chunk by chunk: (origins, directions)."""
    dirs = fibonacci_sphere(2 * samples)
    offset = RAY_OFFSET * scene.extent
    p_all, n_all = scene.vertices, scene.normals
    for s in range(0, scene.n_vertices, CHUNK):
        p, n = p_all[s : s + CHUNK], n_all[s : s + CHUNK]
        vi, ki = np.nonzero(n @ dirs.T > 0)
        yield p[vi] + offset * n[vi], dirs[ki]


def count_rays(scene: Scene, samples: int) -> int:
    dirs = fibonacci_sphere(2 * samples)
    return sum(int(np.count_nonzero(scene.normals[s : s + CHUNK] @ dirs.T > 0))
               for s in range(0, scene.n_vertices, CHUNK))


def bench_precompute(label: str, scene: Scene, repeats: int, basis: SRBFBasis,
                     warmup: int) -> None:
    n = scene.n_vertices
    rays = count_rays(scene, SAMPLES)
    clamped_cosine(basis.sharpness, np.zeros(1))  # warm the lru_cache'd 1D table
    log(f"precompute {label}: {n} vertices, {rays} rays, {repeats} repeats")
    t = times(lambda: diffuse_transfer(scene, basis, samples=SAMPLES), repeats)
    target = 10.0 * n / 100_000
    scaled = ("" if n == 100_000 else
              f"; target scaled to N: 10 s x N/100k; = {med(t) * 1e5 / n:.2f} s per 100k vertices")
    add("1", f"precompute D, {label}, N={n:,}, K={SAMPLES}, 162 lights (wall)", med(t), repeats,
        target_s=target,
        notes=f"{rays:,} rays = {rays / n:.1f}/vertex; "
              f"{rays / med(t) / 1e6:.2f} Mrays/s end to end{scaled}; "
              f"runs {', '.join(f'{x:.2f}' for x in t)} s")

    tb = time.perf_counter()
    caster = RayCaster(scene.vertices, scene.faces)
    build = time.perf_counter() - tb
    chunks = list(ray_chunks(scene, SAMPLES))  # ~0.6 GB at 100k; fine here, untimed
    assert sum(len(o) for o, _ in chunks) == rays

    def cast_only() -> float:
        total = 0.0
        for o, d in chunks:
            t0 = time.perf_counter()
            caster.occluded(o, d)
            total += time.perf_counter() - t0
        return total

    for _ in range(warmup):
        cast_only()
    tc = [cast_only() for _ in range(repeats)]
    add("1", f"  ray casting alone (RayCaster.occluded, same {rays:,} rays)", med(tc), repeats,
        notes=f"{rays / med(tc) / 1e6:.2f} Mrays/s ({caster.threads} threads); "
              f"= {100 * med(tc) / med(t):.0f}% of the precompute; BVH build {fmt_s(build)}")
    chunks.clear()


# -- rows 2-4: strokes and drags -------------------------------------------------------------
def facing(scene: Scene, obj: int | None = None) -> np.ndarray:
    p, n = scene.vertices, scene.normals
    ok = np.sum((EYE - p) * n, axis=1) > 0
    if obj is not None:
        ok &= scene.vertex_object == obj
    return np.flatnonzero(ok)


def fill_constraints(d: Design, rng: np.random.Generator, goal: int = 5000) -> int:
    """Add diffuse strokes (r = 0.15) on random eye-facing vertices until the strokes'
    constraints sum to >= goal. Returns that sum (recounted from scratch)."""
    cand = facing(d.scene)
    total, k = 0, 0
    while total < goal:
        v = int(rng.choice(cand))
        s = Stroke(f"base{k}", "diffuse", rng.uniform(0.1, 1.0, 3), [d.scene.vertices[v]],
                   0.15, EYE)
        k += 1
        m = len(d.constraints(s)[0])
        if m:
            t = time.perf_counter()
            d.add_stroke(s)
            t = time.perf_counter() - t
            if t > 1.0:
                log(f"  slow setup stroke {s.id}: {m} vertices, add_stroke took {t:.1f} s")
            total += m
    return sum(len(d.constraints(x)[0]) for x in d.strokes.values())


def new_strokes(d: Design, rng: np.random.Generator, count: int) -> list[Stroke]:
    cand = facing(d.scene, obj=0)
    out: list[Stroke] = []
    while len(out) < count:
        v = int(rng.choice(cand))
        s = Stroke(f"new{len(out)}", "diffuse", rng.uniform(0.1, 1.0, 3),
                   [d.scene.vertices[v]], 0.03, EYE)
        if len(d.constraints(s)[0]) > 0:
            out.append(s)
    return out


def rows_and_contribution(d: Design, s: Stroke, ids, falloff) -> Contribution:
    """Design._contribution after the coverage step (no stroke rotation here)."""
    rows = d.transfer.rows(ids, s.eye)
    w_brush = brush_weights(rows, d.transfer.front(ids), s.brush)
    targets = np.broadcast_to(s.color, (len(ids), 3))
    return Contribution.build(rows, targets, falloff, w_brush, d.solver.settings.mode)


def bench_stroke(key: str, d: Design, repeats: int, target_s: float, rng) -> None:
    n = d.basis.size
    t0 = time.perf_counter()
    have = fill_constraints(d, rng)
    log(f"{n} lights: {len(d.strokes)} strokes, {have} constraints "
        f"(setup {time.perf_counter() - t0:.1f} s)")
    strokes = new_strokes(d, rng, repeats + 1)
    sizes = [len(d.constraints(s)[0]) for s in strokes]

    runs: dict[str, list[float]] = {k: [] for k in ("add", "solve", "remove", "cov", "rows")}

    def timed(name: str, fn: Callable[[], object], keep: bool) -> object:
        t = time.perf_counter()
        out = fn()
        if keep:
            runs[name].append(time.perf_counter() - t)
        return out

    for i, s in enumerate(strokes):  # the first one is a warm-up
        keep = i > 0
        timed("add", lambda s=s: d.add_stroke(s), keep)  # the figure
        timed("solve", d.solver.solve, keep)  # with the new stroke present
        timed("remove", lambda s=s: d.remove_stroke(s.id), keep)
        ids, falloff = timed("cov", lambda s=s: d.constraints(s), keep)
        timed("rows", lambda s=s, i=ids, f=falloff: rows_and_contribution(d, s, i, f), keep)
    total, cov, rows = runs["add"], runs["cov"], runs["rows"]
    solve, remove = runs["solve"], runs["remove"]
    after = sum(len(d.constraints(x)[0]) for x in d.strokes.values())
    assert after == have, (after, have)
    add(key, f"stroke -> coefficients, {n} lights, {have:,} constraints present "
             f"({len(d.strokes)} strokes)", med(total), repeats, target_s=target_s,
        notes=f"d.add_stroke; new strokes r=0.03 cover {min(sizes)}-{max(sizes)} vertices "
              f"(median {int(np.median(sizes))})")
    add(key, "  split: coverage (d.constraints)", med(cov), repeats)
    add(key, "  split: transfer rows + Contribution.build", med(rows), repeats)
    add(key, "  split: d.solver.solve() alone", med(solve), repeats)
    add(key, "  (not in the figure) d.remove_stroke, re-sums all parts + solves", med(remove),
        repeats)


def drag_points(d: Design, rng) -> tuple[np.ndarray, np.ndarray]:
    cand = facing(d.scene, obj=0)
    v0 = d.scene.vertices[int(rng.choice(cand))]
    dist = np.linalg.norm(d.scene.vertices[cand] - v0, axis=1)
    v1 = d.scene.vertices[cand[int(np.argmin(np.abs(dist - 0.1)))]]
    return v0, v1


def bench_drag(key: str, d: Design, repeats_step: int, repeats_run: int | None,
               target_s: float | None, rng) -> None:
    n = d.basis.size
    v0, v1 = drag_points(d, rng)
    drag = d.drag(v0, v1, EYE)
    t = times(drag.step, repeats_step, warmup=2)
    add(key, f"one drag.step(), {n} lights", med(t), repeats_step, target_s=target_s,
        notes="one pass: colour and its analytic 3x3 Jacobian")
    if not repeats_run:
        return
    runs, steps = [], []
    for _ in range(repeats_run):
        drag = d.drag(v0, v1, EYE)
        t0 = time.perf_counter()
        steps.append(drag.run(tol=1e-3))
        runs.append(time.perf_counter() - t0)
    conv = "" if max(steps) < 2000 else " — hit max_steps=2000, NOT converged"
    add(key, f"whole drag.run(tol=1e-3), {n} lights", med(runs), repeats_run,
        notes=f"{int(np.median(steps))} steps (v0->v1 = {np.linalg.norm(v1 - v0):.3f}){conv}")


# -- row 5: export ---------------------------------------------------------------------------
def bench_export(key: str, d: Design, tmp: Path, repeats: int, target_s: float | None,
                 warmup: int) -> None:
    n = d.basis.size
    path = tmp / "env.exr"
    lights = d.lighting
    whole = times(lambda: save_environment(path, environment_image(d.basis, lights, 2048)),
                  repeats, warmup=warmup)
    image = environment_image(d.basis, lights, 2048)
    raster = times(lambda: environment_image(d.basis, lights, 2048), repeats)
    write = times(lambda: save_environment(path, image), repeats)
    add(key, f"export 2048x1024 EXR, {n} lights (raster + write)", med(whole), repeats,
        target_s=target_s, notes=f"file {path.stat().st_size / 2**20:.1f} MiB, float32 ZIP")
    add(key, "  environment_image alone", med(raster), repeats)
    add(key, "  save_environment (.exr) alone", med(write), repeats)


# -- main ------------------------------------------------------------------------------------
def machine() -> str:
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    proc = platform.processor() or "(empty)"
    aff = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else "?"
    return (f"- machine: platform.processor()={proc!s}; cpu model: {model or '?'}; "
            f"os.cpu_count()={os.cpu_count()} (usable {aff})\n"
            f"- python {platform.python_version()}, numpy {np.__version__}, "
            f"scipy {scipy.__version__}, "
            f"trimesh {trimesh.__version__}; envpaint from {Path(envpaint.__file__).parent}\n"
            f"- date: {datetime.datetime.now().astimezone().isoformat(timespec='seconds')}\n"
            f"- load average (1, 5, 15 min): {', '.join(f'{x:.2f}' for x in os.getloadavg())}")


def table(mode: str, elapsed: float, start_info: str) -> str:
    head = ["#", "measurement", "median", "repeats", "target", "PASS/MISS", "notes"]
    end_load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    lines = [f"# envpaint benchmarks ({mode} mode)", "",
             start_info.replace("load average", "load average at start"),
             f"- load average at end: {end_load}",
             f"- total bench wall time: {elapsed:.0f} s; "
             "every figure is the median of `repeats` runs", "",
             "| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    for r in ROWS:
        cells = [r.key, r.what, r.value, r.repeats, r.target, r.status, r.notes]
        lines.append("| " + " | ".join(c.replace("|", "/") for c in cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="CI mode: 40k scene, fewer repeats")
    ap.add_argument("--write", nargs="?", const=str(Path(__file__).with_name("results.md")),
                    metavar="PATH", help="also write the table (default bench/results.md)")
    ap.add_argument("--subdivided", action="store_true",
                    help="row 1 also on the Loop-subdivided bunny (~128k vertices, +2 min)")
    args = ap.parse_args(argv)
    quick = args.quick
    fast = 7 if quick else 15  # repeats of fast things
    slow = 3  # repeats of slow things
    start = time.perf_counter()
    rng = np.random.default_rng(0)
    start_info = machine()
    print(start_info, flush=True)

    with tempfile.TemporaryDirectory(prefix="envpaint-bench-") as tmp_name:
        tmp = Path(tmp_name)
        cache = ArrayCache(tmp / "cache")
        basis162 = SRBFBasis.icosahedral(162)

        # 8. machine limits first, so a busy machine shows up next to the rest
        a = np.random.default_rng(1).standard_normal((162, 162))
        spd = a @ a.T + 162 * np.eye(162)
        rhs = np.random.default_rng(2).standard_normal((162, 3))
        batch = 50
        def cho() -> None:
            for _ in range(batch):
                scipy.linalg.cho_solve(scipy.linalg.cho_factor(spd), rhs)
        t = [x / batch for x in times(cho, fast, warmup=1)]
        add("8", "162x162 Cholesky: cho_factor + cho_solve, 3 RHS", med(t), f"{fast} x {batch}")
        x = np.random.default_rng(3).standard_normal((4096, 512)).astype(np.float32)
        y = np.random.default_rng(4).standard_normal((512, 162)).astype(np.float32)
        t = times(lambda: x @ y, 3 * fast, warmup=3)
        flops = 2 * 4096 * 512 * 162
        add("8", "float32 matmul (4096,512) @ (512,162)", med(t), 3 * fast,
            value=f"{flops / med(t) / 1e9:.1f} GFLOP/s", notes=f"{fmt_s(med(t))} per product")

        # 1. precompute
        if quick:
            bench_precompute("default_scene()", default_scene(), slow, basis162, 0)
        else:
            bench_precompute("default_scene(ground_resolution=266)",
                             default_scene(ground_resolution=266), slow, basis162, 1)
            if args.subdivided:
                log("Loop-subdividing the bunny")
                bench_precompute("bunny Loop-subdivided once + 101x101 ground",
                                 subdivided_bunny_scene(), slow, basis162, 1)

        # 7. glossy tables: every material type at 162 lights (the materials issue's 5 s
        # target), and GGX at 642
        for name, material in table_materials():
            t = times(lambda m=material: build_glossy_table(m, basis162.sharpness), slow)
            tab = build_glossy_table(material, basis162.sharpness)
            own = getattr(material, "nbytes", 0)
            add("7", f"build_glossy_table {name}, 162 lights", med(t), slow, target_s=5.0,
                notes=f"{len(material.lobe_colours)} components, table {tab.nbytes:,} B"
                      + (f", BRDF data {own / 2**20:.1f} MiB" if own else ""))
        metal = GGX(alpha=0.3, kind="metal")
        if not quick:
            b642 = SRBFBasis.icosahedral(642)
            t = times(lambda: build_glossy_table(metal, b642.sharpness), slow)
            tab = build_glossy_table(metal, b642.sharpness)
            add("7", "build_glossy_table GGX(0.3, metal), 642 lights", med(t), slow,
                notes=f"table {tab.shape}, nbytes {tab.nbytes:,}")

        # 2-6. one design per basis size on the 40k default scene (D cached in tmp)
        log("precomputing the 162-light design (default_scene)")
        d162 = Design(default_scene(), basis_size=162, cache=cache)
        bench_stroke("2", d162, fast, 0.010, rng)
        bench_drag("4", d162, 3 * fast, slow, 0.002, rng)
        bench_export("5", d162, tmp, slow if quick else 5, 1.0, 0 if quick else 1)
        add("6", "d.radiance(eye), all 39,595 vertices, Lambert, 162 lights",
            med(t := times(lambda: d162.radiance(EYE), fast, warmup=1)), fast,
            notes=f"{1 / med(t):.0f} frames/s")

        if not quick:  # the 642-light setup alone takes minutes on a loaded machine
            log("precomputing the 642-light design (default_scene)")
            d642 = Design(default_scene(), basis_size=642, cache=cache)
            bench_stroke("3", d642, fast, 0.050, rng)
            bench_drag("4", d642, 7, None, None, rng)  # a whole drag: ~100 steps, minutes
            add("6", "d.radiance(eye), all vertices, Lambert, 642 lights",
                med(t := times(lambda: d642.radiance(EYE), fast, warmup=1)), fast,
                notes=f"{1 / med(t):.0f} frames/s")

        log("glossy design, 162 lights (D from the cache)")
        g = Design(default_scene(metal), basis_size=162, cache=cache)
        g.add_stroke(new_strokes(g, rng, 1)[0])
        reps = slow if quick else 5
        t = times(lambda: g.radiance(EYE), reps, warmup=0 if quick else 1)
        add("6", "d.radiance(eye), all vertices, glossy GGX(0.3, metal) bunny, 162 lights",
            med(t), reps,
            notes=f"{1 / med(t):.1f} frames/s; 29,394 glossy + 10,201 Lambert vertices")

    elapsed = time.perf_counter() - start
    order = {k: i for i, k in enumerate("12345678")}
    ROWS.sort(key=lambda r: order[r.key])  # stable: keeps sub-rows under their row
    text = table("quick" if quick else "full", elapsed, start_info)
    print()
    print(text)
    if args.write:
        Path(args.write).write_text(text)
        log(f"wrote {args.write}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
