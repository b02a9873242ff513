"""Refinement benchmarks (envpaint/refine, docs/solver.md "Refinement").

- ``refine``: one more specular stroke (r = 0.03) on the GGX alpha 0.1 metal bunny that
  already holds six, with and without the refinement, side by side: each stroke is added
  (timed) and removed on the plain design, then on the refined one, so both see the same
  load; medians over the strokes after the first, wall clock and process CPU time (the
  machine is often shared), and the refined median over the plain one. The first specular
  stroke on a refined design just made, while its fine glossy table is still being built on
  the warm-up thread (what turning the refinement on by default would cost a first stroke),
  and that table alone: built, then read back from the precompute cache.
"""

from __future__ import annotations

import time
from pathlib import Path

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


def one_more(designs: list[Design], present: list[Stroke], new: list[Stroke]
             ) -> list[tuple[list[float], list[float]]]:
    """Per design, (wall, cpu) seconds of adding each new stroke after the first (a warm-up)
    to the present ones; the designs take turns at each stroke."""
    for d in designs:
        for s in present:
            d.add_stroke(s)
    out: list[tuple[list[float], list[float]]] = [([], []) for _ in designs]
    for i, s in enumerate(new):
        for d, (wall, cpu) in zip(designs, out, strict=True):
            t, c = time.perf_counter(), time.process_time()
            d.add_stroke(s)
            if i:
                wall.append(time.perf_counter() - t)
                cpu.append(time.process_time() - c)
            d.remove_stroke(s.id)
    return out


def run_refine(results: Results, cache: ArrayCache, repeats: int, tmp_cache: ArrayCache,
               rng: np.random.Generator) -> None:
    scene = default_scene(MATERIAL)
    seed = int(rng.integers(1 << 30))
    plain = Design(scene, cache=cache, bounces=0, refine=False)
    refined = Design(scene, cache=cache, bounces=0, refine=True)
    assert refined.refinement is not None
    refined.refinement.warm()
    strokes = np.random.default_rng(seed)
    present = highlight_strokes(plain, strokes, 6, "s")
    new = highlight_strokes(plain, strokes, repeats + 1, "n")
    log("refine: one more stroke, plain and refined in turn")
    (wall, cpu), (wall_r, cpu_r) = one_more([plain, refined], present, new)
    what = "one more specular stroke, GGX 0.1 metal bunny, 6 present, 162 lights"
    results.add("refine", what, wall, target_s=0.050,
                notes=f"process CPU time median {med(cpu) * 1e3:.1f} ms",
                data={"refine": False, "cpu": med(cpu)})
    ratio, ratio_cpu = med(wall_r) / med(wall), med(cpu_r) / med(cpu)
    fine = refined.fine
    results.add("refine", what + " + refinement", wall_r, target_s=0.050,
                notes=f"{ratio:.2f}x the plain stroke's median in the same run "
                      f"({ratio_cpu:.2f}x in CPU time, median {med(cpu_r) * 1e3:.1f} ms); "
                      f"{len(refined.refinement.index)} fine lobes asked so far, "
                      f"{0 if fine is None else len(fine.fine)} active",
                data={"refine": True, "cpu": med(cpu_r), "ratio": ratio,
                      "ratio_cpu": ratio_cpu})
    log(f"refine: one more stroke {med(wall_r) * 1e3:.1f} ms refined, {med(wall) * 1e3:.1f} ms "
        f"plain: {ratio:.2f}x")

    # a refined design just made: the warm-up thread is building the fine table
    first_cache = ArrayCache(Path(tmp_cache.root) / "first")
    t = time.perf_counter()
    fresh = Design(scene, transfer=plain.transfer, cache=first_cache, bounces=0, refine=True)
    made = time.perf_counter() - t
    t = time.perf_counter()
    fresh.add_stroke(new[0])
    first = time.perf_counter() - t
    results.add("refine", "first specular stroke on a refined design just made (its fine "
                          "table not built yet)", [first],
                notes=f"the design made in {made * 1e3:.0f} ms (the table is built on a "
                      f"thread); the stroke waits for it",
                data={"made": made})

    # the designer's path (wait_for_tables False): the stroke is solved coarse at once, and
    # the refined solve follows once the table is built
    quick_cache = ArrayCache(Path(tmp_cache.root) / "quick")
    quick = Design(scene, transfer=plain.transfer, cache=quick_cache, bounces=0, refine=True)
    quick.wait_for_tables = False
    t = time.perf_counter()
    quick.add_stroke(new[0])
    answered = time.perf_counter() - t
    assert quick.refinement is not None
    quick.refinement.warm_in_background().join()
    quick.refine_now()
    refined_at = time.perf_counter() - t
    results.add("refine", "first specular stroke on a refined design just made, the "
                          "designer's way (solved coarse while its fine table is built)",
                [answered], notes=f"the refined solve {refined_at:.1f} s after the stroke "
                                  f"({0 if quick.fine is None else len(quick.fine.fine)} "
                                  "fine lights)", data={"refined": refined_at})

    transfer = FineTransfer(scene, plain.caster, fine_level(4).sharpness, cache=tmp_cache)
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
