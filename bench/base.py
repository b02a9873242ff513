"""The base HDRI at full resolution (issue 14): its load, its export and its re-integration.

On the default scene's 162-light design (the transfer the other sections share), with the
sunset of tests/base/maps.py (a 5e4 sun over clouds) as the base, at the export's size:

- load: ``Design.set_base`` (the base's projection, the fixed-layer shading at every
  vertex, the strokes re-solved on top of it), with 3 strokes;
- export: ``design.environment`` + ``save_environment`` (float32 ZIP EXR) at 4096 x 2048
  and 8192 x 4096 with the base and the strokes, beside the lobes-only export of the same
  lights (no base) at the same size;
- release: the fixed shading re-integrated at a new rotation (``design.fixed_at``), what a
  rotation drag costs when it is released (during the drag the view shows the lobes).

Memory is the peak resident set above the block's start (Linux VmHWM reset through
/proc/self/clear_refs: bench.common.PeakMemory), native and numpy allocations alike.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from bench.common import PeakMemory, Results, fmt_s, log, med, times
from bench.solve import new_strokes
from envpaint.base.image import BaseMap
from envpaint.design import Design
from envpaint.export import environment_image, save_environment
from tests.base import maps

FULL_SIZES = ((4096, 2048), (8192, 4096))
QUICK_SIZES = ((1024, 512),)
STROKES = 3


def _gib(b: float) -> str:
    return f"{b / 2**30:.2f} GiB" if b >= 2**30 else f"{b / 2**20:.0f} MiB"


def run_base(results: Results, shared: Design, tmp: Path, *, quick: bool,
             rng: np.random.Generator, sizes: tuple[tuple[int, int], ...] | None = None
             ) -> None:
    sizes = sizes or (QUICK_SIZES if quick else FULL_SIZES)
    repeats = 2 if quick else 3
    path = tmp / "base-export.exr"
    d = Design(shared.scene, transfer=shared.transfer)
    strokes = new_strokes(d, rng, STROKES)
    for width, height in sizes:
        log(f"base: the {width}x{height} sunset")
        image = maps.image("sunset", width, height)
        loads, load_peak = [], []
        for _ in range(repeats):
            fresh = Design(shared.scene, transfer=shared.transfer)
            base = BaseMap(image, "mitsuba")  # a new one: its reduced copies are not cached
            with PeakMemory() as mem:
                t = time.perf_counter()
                fresh.set_base(base)
                for s in strokes:
                    fresh.add_stroke(s)
                loads.append(time.perf_counter() - t)
            load_peak.append(mem.peak_bytes)
        d = fresh
        results.add("base", f"{width}x{height} base: set_base + {STROKES} strokes", loads,
                    notes=f"peak memory {_gib(med(load_peak))} above the start; the base "
                          f"itself {_gib(image.nbytes)} float32",
                    data={"width": width, "part": "load", "peak_bytes": med(load_peak)})
        _export(results, d, path, width, height, repeats)
    _release(results, d, 2 if quick else 5)


def _export(results: Results, d: Design, path: Path, width: int, height: int,
            repeats: int) -> None:
    peaks: list[float] = []

    def raster() -> None:
        with PeakMemory() as mem:
            d.environment(width, height)
        peaks.append(mem.peak_bytes)

    t_raster = times(raster, repeats, warmup=1)
    image = d.environment(width, height)
    t_write = times(lambda: save_environment(path, image), repeats)
    mib = path.stat().st_size / 2**20
    results.add("base", f"{width}x{height} export with the base and {len(d.strokes)} strokes: "
                        "raster + write",
                [a + b for a, b in zip(t_raster, t_write, strict=True)],
                notes=f"design.environment {fmt_s(med(t_raster))} (peak memory "
                      f"{_gib(med(peaks[1:]))} above the start), save_environment "
                      f"{fmt_s(med(t_write))}; {mib:.0f} MiB float32 ZIP",
                data={"width": width, "part": "export", "raster": med(t_raster),
                      "write": med(t_write), "peak_bytes": med(peaks[1:])})
    lobes_peak: list[float] = []

    def lobes_only() -> None:
        with PeakMemory() as mem:
            environment_image(d.basis, d.lighting, width, height)
        lobes_peak.append(mem.peak_bytes)

    t_lobes = times(lobes_only, repeats, warmup=1)
    results.add("base", f"{width}x{height} export raster, the same lights as lobes only "
                        "(no base)", t_lobes,
                notes=f"peak memory {_gib(med(lobes_peak[1:]))}; the base costs "
                      f"{med(t_raster) / med(t_lobes):.2f}x",
                data={"width": width, "part": "lobes", "peak_bytes": med(lobes_peak[1:])})


def _release(results: Results, d: Design, repeats: int) -> None:
    """A new rotation each time (the design keeps the last few shadings by angles)."""
    angles = iter(np.linspace(0.05, 1.5, 2 * repeats + 2))
    peaks: list[float] = []

    def release() -> None:
        with PeakMemory() as mem:
            d.fixed_at(np.array([0.0, next(angles), 0.0]))
        peaks.append(mem.peak_bytes)

    t = times(release, repeats, warmup=1)
    n = len(d.scene.vertices)
    results.add("base", f"rotation release: the fixed shading re-integrated ({n:,} vertices, "
                        f"base {d.base.width if d.base else 0} wide)", t,
                notes=f"peak memory {_gib(med(peaks[1:]))}; during the drag the view shows "
                      "the lobes (P(R)L rotates exactly)",
                data={"part": "release", "vertices": n, "peak_bytes": med(peaks[1:])})
