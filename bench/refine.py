"""Refinement benchmarks (envpaint/refine, docs/solver.md "Refinement").

- ``refine``: one more specular stroke (r = 0.03) on the GGX alpha 0.1 metal bunny that
  already holds six, with and without the refinement, median over the strokes after the
  first (each is added, timed, then removed); wall clock and process CPU time, since the
  machine is often shared. And the first glossy table at the fine sharpness: built, then
  read back from the precompute cache.
"""

from __future__ import annotations

import time

import numpy as np

from bench.common import EYE, Results, log, med
from envpaint.design import Design
from envpaint.materials.brdf import GGX
from envpaint.precompute.cache import ArrayCache
from envpaint.refine.lobes import fine_level
from envpaint.refine.rows import FineTransfer
from envpaint.scene import default_scene
from envpaint.strokes import Stroke

MATERIAL = GGX(alpha=0.1, kind="metal", specular=(1.0, 1.0, 1.0))


def highlight_strokes(d: Design, rng: np.random.Generator, count: int,
                      prefix: str) -> list[Stroke]:
    """Bright specular dabs on bunny vertices that face the eye."""
    scene = d.scene
    to_eye = EYE - scene.vertices
    facing = np.sum(to_eye * scene.normals, 1) > 0.5 * np.linalg.norm(to_eye, axis=1)
    cand = np.flatnonzero((scene.vertex_object == 0) & facing)
    return [Stroke(f"{prefix}{k}", "specular", np.array([4.0, 4.0, 4.0]),
                   scene.vertices[int(rng.choice(cand))][None], 0.03, EYE)
            for k in range(count)]


def one_more(d: Design, present: list[Stroke], new: list[Stroke]) -> tuple[list[float],
                                                                         list[float]]:
    for s in present:
        d.add_stroke(s)
    wall, cpu = [], []
    for i, s in enumerate(new):
        t, c = time.perf_counter(), time.process_time()
        d.add_stroke(s)
        if i:  # the first one is a warm-up
            wall.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
        d.remove_stroke(s.id)
    return wall, cpu


def run_refine(results: Results, cache: ArrayCache, repeats: int, tmp_cache: ArrayCache,
               rng: np.random.Generator) -> None:
    scene = default_scene(MATERIAL)
    seed = int(rng.integers(1 << 30))
    for refine in (False, True):
        d = Design(scene, cache=cache, bounces=0, refine=refine)
        if d.refinement is not None:
            d.refinement.warm()
        strokes = np.random.default_rng(seed)
        present = highlight_strokes(d, strokes, 6, "s")
        new = highlight_strokes(d, strokes, repeats + 1, "n")
        log(f"refine: one more stroke, refinement {'on' if refine else 'off'}")
        wall, cpu = one_more(d, present, new)
        extra = ""
        if d.refinement is not None:
            extra = (f"; {len(d.refinement.index)} fine lobes asked so far, "
                     f"{0 if d.fine is None else len(d.fine.fine)} active")
        results.add("refine", f"one more specular stroke, GGX 0.1 metal bunny, 6 present, "
                              f"162 lights{' + refinement' if refine else ''}", wall,
                    target_s=0.050,
                    notes=f"process CPU time median {med(cpu) * 1e3:.1f} ms{extra}",
                    data={"refine": refine, "cpu": med(cpu)})
    transfer = FineTransfer(scene, Design(scene, cache=cache, bounces=0,
                                          refine=False).caster, fine_level(4).sharpness,
                             cache=tmp_cache)
    t = time.perf_counter()
    transfer.table(MATERIAL)
    built = time.perf_counter() - t
    again = FineTransfer(scene, transfer.caster, transfer.sharpness, cache=tmp_cache)
    t = time.perf_counter()
    again.table(MATERIAL)
    read = time.perf_counter() - t
    results.add("refine", "first glossy table at the fine sharpness (lam 250), GGX 0.1",
                [built], notes=f"built once, then read from the precompute cache in "
                               f"{read * 1e3:.0f} ms", data={"read": read})
