"""Solve, stroke and rotation benchmarks.

- ``solve``: constraints -> lights from scratch, against the basis size (162, 642, 2562) and
  the number of constrained vertices (100, 1k, 10k), for the paper's eq. 11 and our default.
- ``stroke``: one more stroke on a design that already has 5,000 constraints (the painting loop).
- ``rotation``: one step of the section 4.3 drag, and a whole drag to convergence.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from bench.common import EYE, Results, log, med, times
from bench.sky import sky_image
from envpaint.design import Design, constant_prior, project_samples
from envpaint.io.envmap import environment_samples
from envpaint.maths.blas import single_threaded
from envpaint.maths.solver import Contribution, LightingSolver, SolverSettings, brush_weights
from envpaint.scene import Scene
from envpaint.strokes import Stroke

MODES = {"paper": "paper eq. 11 (unweighted, kappa 1e-4, min-norm lstsq)",
         "prior": "default (L >= 0, prior, weighted mean)"}


def facing(scene: Scene, obj: int | None = None) -> np.ndarray:
    p, n = scene.vertices, scene.normals
    ok = np.sum((EYE - p) * n, axis=1) > 0
    if obj is not None:
        ok &= scene.vertex_object == obj
    return np.flatnonzero(ok)


# -- solve from scratch ---------------------------------------------------------------------
def run_solve(results: Results, designs: dict[int, Design], counts: tuple[int, ...]) -> None:
    """Rows of eye-facing vertices seen from EYE, targets = their colours under the bench sky
    projected on the basis (consistent constraints), falloff 1, diffuse brush."""
    sky = environment_samples(sky_image(256))
    for n, d in designs.items():
        cand = np.random.default_rng(5).permutation(facing(d.scene))
        truth = project_samples(d.basis, *sky)
        prior = constant_prior(d.basis, (0.5, 0.5, 0.5))
        for m in counts:
            log(f"solve: {n} lights, {m:,} constraints")
            one_count(results, d, np.sort(cand[:m]), truth, prior)


def one_count(results: Results, d: Design, ids: np.ndarray, truth: np.ndarray,
              prior: np.ndarray) -> None:
    n, m = d.basis.size, len(ids)
    slow = n * n * m > 642 * 642 * 10_000
    reps, warm = (3, 0) if slow else (7, 1)
    t_rows = times(lambda: d.transfer.rows(ids, EYE), 3 if slow else 5)
    rows = d.transfer.rows(ids, EYE)
    targets = np.einsum("mnc,nc->mc", rows, truth)
    front = d.transfer.front(ids)
    for mode in MODES:
        parts: list[Contribution] = []
        solvers: list[LightingSolver] = []

        def build(mode: str = mode, box: list[Contribution] = parts) -> None:
            w = brush_weights(rows, front, "diffuse")
            box[:] = [Contribution.build(rows, targets, np.ones(m), w, mode)]  # type: ignore[arg-type]

        def fresh(mode: str = mode, part: list[Contribution] = parts,
                  box: list[LightingSolver] = solvers) -> None:  # a cold solver
            s = LightingSolver(n, SolverSettings(mode))  # type: ignore[arg-type]
            s.prior = prior
            s.add("all", part[0])
            box[:] = [s]

        with single_threaded():  # as Design.add_stroke runs its solve
            t_build = times(build, reps, warmup=warm)
            t_solve = times(lambda box=solvers: box[0].solve(), reps, warmup=warm, setup=fresh)
        total = med(t_rows) + med(t_build) + med(t_solve)
        results.add("solve", f"{n} lights, {m:,} constraints, {mode}: rows + normal "
                             "equations + solve",
                    [med(t_rows) + b + c for b, c in zip(t_build, t_solve, strict=True)],
                    notes=f"medians of the parts: rows {med(t_rows) * 1e3:.1f} ms (of "
                          f"{len(t_rows)}), normal "
                          f"equations {med(t_build) * 1e3:.1f} ms, solve "
                          f"{med(t_solve) * 1e3:.1f} ms; {MODES[mode]}",
                    data={"lights": n, "constraints": m, "mode": mode, "rows": med(t_rows),
                          "build": med(t_build), "solve": med(t_solve), "total": total})


# -- one more stroke ------------------------------------------------------------------------
def fill_constraints(d: Design, rng: np.random.Generator, goal: int = 5000) -> int:
    """Diffuse strokes (r = 0.15) on random eye-facing vertices until the strokes' constraints
    sum to >= goal. Returns that sum (recounted from scratch)."""
    cand = facing(d.scene)
    total, k = 0, 0
    while total < goal:
        v = int(rng.choice(cand))
        s = Stroke(f"base{k}", "diffuse", rng.uniform(0.1, 1.0, 3), [d.scene.vertices[v]],
                   0.15, EYE)
        k += 1
        m = len(d.constraints(s)[0])
        if m:
            d.add_stroke(s)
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


def run_stroke(results: Results, d: Design, repeats: int, target_s: float,
               rng: np.random.Generator) -> None:
    n = d.basis.size
    have = fill_constraints(d, rng)
    strokes = new_strokes(d, rng, repeats + 1)
    sizes = [len(d.constraints(s)[0]) for s in strokes]
    add: list[float] = []
    solve: list[float] = []
    for i, s in enumerate(strokes):  # the first one is a warm-up
        t = time.perf_counter()
        d.add_stroke(s)
        t1 = time.perf_counter()
        with single_threaded():
            d.solver.solve()
        t2 = time.perf_counter()
        d.remove_stroke(s.id)
        if i:
            add.append(t1 - t)
            solve.append(t2 - t1)
    results.add("stroke", f"add_stroke, {n} lights, {have:,} constraints present "
                          f"({len(d.strokes)} strokes)", add, target_s=target_s,
                notes=f"new strokes r=0.03 cover {min(sizes)}-{max(sizes)} vertices; of which "
                      f"the solve alone {med(solve) * 1e3:.2f} ms",
                data={"lights": n, "solve": med(solve)})


# -- rotation -------------------------------------------------------------------------------
def sky_design(d: Design) -> Design:
    """A design over d's transfer whose lights are the bench sky (sun and panels): features
    to drag, whatever strokes d holds."""
    out = Design(d.scene, transfer=d.transfer)
    out.coefficients = project_samples(d.basis, *environment_samples(sky_image(256)))
    return out


def drag_points(d: Design, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    cand = facing(d.scene, obj=0)
    v0 = d.scene.vertices[int(rng.choice(cand))]
    dist = np.linalg.norm(d.scene.vertices[cand] - v0, axis=1)
    v1 = d.scene.vertices[cand[int(np.argmin(np.abs(dist - 0.1)))]]
    return v0, v1


def run_rotation(results: Results, d: Design, step_repeats: int, drags: int,
                 target_s: float | None, rng: np.random.Generator,
                 max_steps: int = 2000) -> None:
    """On the bench sky's lights: one step, then ``drags`` whole drags between random bunny
    points 0.1 apart. A drag that does not reach tol stops at ``max_steps``; the figure is
    the median over the drags that converged, and the row says how many did."""
    n = d.basis.size
    d = sky_design(d)
    pairs = [drag_points(d, rng) for _ in range(max(drags, 1))]
    drag = d.drag(*pairs[0], EYE)
    step: Callable[[], object] = drag.step
    t = times(step, step_repeats, warmup=2)
    results.add("rotation", f"one drag.step(), {n} lights", t, target_s=target_s,
                notes="colour under the cursor and its analytic 3x3 Jacobian")
    if not drags:
        return
    done, stuck = [], 0
    for v0, v1 in pairs:
        drag = d.drag(v0, v1, EYE)
        t0 = time.perf_counter()
        k = drag.run(tol=1e-3, max_steps=max_steps)
        if k < max_steps:
            done.append((time.perf_counter() - t0, k))
        else:
            stuck += 1
    what = f"whole drag.run(tol=1e-3) to convergence, {n} lights"
    note = (f"{len(done)} of {len(pairs)} random 0.1 drags converged" +
            (f" (median {int(np.median([k for _, k in done]))} steps)" if done else "") +
            (f"; {stuck} hit max_steps={max_steps} without reaching tol" if stuck else ""))
    if done:
        results.add("rotation", what, [s for s, _ in done], notes=note,
                    data={"steps": int(np.median([k for _, k in done])), "stuck": stuck})
    else:
        results.add("rotation", what, value="none converged", notes=note,
                    data={"stuck": stuck})
