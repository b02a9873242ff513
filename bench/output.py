"""Forward render (numpy) and export benchmarks, and the machine's own limits."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg

from bench.common import EYE, Results, batched, fmt_s, med, times
from envpaint.design import Design
from envpaint.export import environment_image, save_environment


def run_forward(results: Results, d: Design, label: str, repeats: int) -> None:
    """One frame: d.radiance(eye) for every vertex, what the viewport shows after a solve."""
    t = times(lambda: d.radiance(EYE), repeats, warmup=1 if repeats > 2 else 0)
    results.add("forward", f"numpy d.radiance(eye), all {d.scene.n_vertices:,} vertices, {label}, "
                           f"{d.basis.size} lights", t,
                notes=f"{1 / med(t):.1f} frames/s",
                data={"lights": d.basis.size, "label": label})


def run_export(results: Results, d: Design, tmp: Path, widths: tuple[int, ...],
               repeats: int) -> None:
    path = tmp / "env.exr"
    lights = d.lighting
    for w in widths:
        image = environment_image(d.basis, lights, w)
        raster = times(lambda w=w: environment_image(d.basis, lights, w), repeats, warmup=1)
        write = times(lambda image=image: save_environment(path, image), repeats, warmup=1)
        size = path.stat().st_size / 2**20
        results.add("export", f"{w}x{w // 2} EXR, {d.basis.size} lights: raster + write",
                    [a + b for a, b in zip(raster, write, strict=True)],
                    target_s=1.0 if w == 2048 else None,
                    notes=f"environment_image {fmt_s(med(raster))}, save_environment "
                          f"{fmt_s(med(write))}; {size:.1f} MiB float32 ZIP",
                    data={"width": w, "raster": med(raster), "write": med(write)})


def run_composite(results: Results, d: Design, sizes: tuple[tuple[int, int], ...],
                  repeats: int) -> None:
    """envpaint composite / the designer's Export composite: the differential render at the
    plate's size (Embree primary rays, per-vertex PRT, the ground's shadow ratio)."""
    from envpaint.composite.render import render_composite
    from envpaint.render.camera import Camera

    for (w, h), aa in [(s, a) for s in sizes for a in (1, 2)]:
        camera = Camera(EYE, (0.0, 0.45, 0.0), (0.0, 1.0, 0.0), 40.0, w, h)
        plate = np.full((h, w, 3), 0.4, np.float32)
        t = times(lambda camera=camera, plate=plate, aa=aa: render_composite(
            d, camera, plate, antialias=aa), repeats, warmup=1)
        rays = w * h * aa * aa
        results.add("composite", f"{w}x{h} composite, {aa}x{aa} rays per pixel, "
                                 f"{d.basis.size} lights", t,
                    notes=f"{rays / med(t) / 1e6:.2f} Mrays/s with shading",
                    data={"width": w, "height": h, "antialias": aa})


def run_limits(results: Results, repeats: int) -> None:
    """The flop rates this machine reaches on the solve's and the precompute's kernels."""
    n = 162
    a = np.random.default_rng(1).standard_normal((n, n))
    spd = a @ a.T + n * np.eye(n)
    rhs = np.random.default_rng(2).standard_normal((n, 3))
    from envpaint.maths.blas import single_threaded

    with single_threaded():
        t = batched(lambda: scipy.linalg.cho_solve(scipy.linalg.cho_factor(spd), rhs),
                    repeats, 50)
    flops = n**3 / 3 + 2 * 2 * n * n * 3  # factor, then two triangular solves per RHS
    results.add("limits", f"{n}x{n} Cholesky + 3 right-hand sides (1 BLAS thread)", t,
                repeats=f"{repeats} x 50",
                notes=f"{flops / med(t) / 1e9:.2f} GFLOP/s ({flops / 1e6:.2f} MFLOP)",
                data={"flops": flops})
    x = np.random.default_rng(3).standard_normal((4096, 512)).astype(np.float32)
    y = np.random.default_rng(4).standard_normal((512, n)).astype(np.float32)
    t = times(lambda: x @ y, 3 * repeats, warmup=3)
    flops = 2 * 4096 * 512 * n
    results.add("limits", "float32 matmul (4096, 512) @ (512, 162), all BLAS threads", t,
                value=f"{flops / med(t) / 1e9:.1f} GFLOP/s",
                notes=f"{fmt_s(med(t))} per product: the precompute's blocked @ lobes",
                data={"flops": flops, "gflops": flops / med(t) / 1e9})
    big = np.random.default_rng(5).standard_normal((1024, 1024))
    t = times(lambda: big @ big, repeats, warmup=1)
    flops = 2 * 1024**3
    results.add("limits", "float64 matmul 1024^3, all BLAS threads (peak)", t,
                value=f"{flops / med(t) / 1e9:.1f} GFLOP/s", data={"gflops": flops / med(t) / 1e9})


def glossy_split(results: Results, d: Design) -> None:
    """Where one glossy frame goes: the unoccluded table lookups and the blocked part."""
    from unittest import mock

    from envpaint.materials.tables import GlossyTable
    from envpaint.transfer import SceneTransfer

    spent = {"lookup": 0.0, "blocked": 0.0}

    def timed(name: str, real: Callable[..., Any]) -> Callable[..., Any]:
        def wrapper(*args: Any, **kw: Any) -> Any:
            t = time.perf_counter()
            out = real(*args, **kw)
            spent[name] += time.perf_counter() - t
            return out
        return wrapper

    with mock.patch.object(GlossyTable, "lookup", timed("lookup", GlossyTable.lookup)), \
            mock.patch.object(SceneTransfer, "_blocked_glossy",
                              timed("blocked", SceneTransfer._blocked_glossy)):
        t = time.perf_counter()
        d.radiance(EYE)
        wall = time.perf_counter() - t
    parts = {"glossy table lookups (GlossyTable.lookup, scipy.ndimage)": spent["lookup"],
             "blocked part (SceneTransfer._blocked_glossy)": spent["blocked"],
             "the rest (frames, cosines, D @ L, products)": wall - sum(spent.values())}
    for what, s in parts.items():
        results.add("forward", f"  glossy frame split: {what}", [s],
                    value=f"{100 * s / wall:.0f}% ({fmt_s(s)})",
                    notes=f"of one {fmt_s(wall)} frame",
                    data={"glossy_part": what, "share": s / wall})
