"""Issue 14, "sharp where the material is sharp": target matching on a GGX alpha 0.1 bunny.

The target: four small bright lights (Gaussian lobes of sharpness 900, 2 degrees, narrower
than any basis lobe) over a grey ambient, rendered at visible bunny vertices by an
independent path (tests/refine/exact.py: cap quadrature, the BRDF itself, a ray per point)
plus the ambient through the coarse transfer (the prior of both solves). N = 1000 vertices
are painted (one specular stroke each), 2000 others are held out.
"""

from __future__ import annotations

import numpy as np
import pytest

from envpaint.design import Design, constant_prior
from envpaint.materials.brdf import GGX
from envpaint.maths.solver import Contribution, brush_weights
from envpaint.refine import Refinement
from envpaint.refine.lobes import mirror_directions
from envpaint.scene import default_scene
from tests.refine.exact import light_radiance, rel_rmse
from tests.tolerance import close, exact

EYE = np.array([0.0, 1.2, 3.2])
LIGHT_SHARPNESS = 900.0
COLOURS = np.array([[30, 28, 25], [10, 20, 30], [25, 10, 8], [15, 30, 12]], float)


@pytest.fixture(scope="module")
def setup(cache):
    scene = default_scene(GGX(alpha=0.1, kind="metal", specular=(1.0, 1.0, 1.0)))
    design = Design(scene, cache=cache, bounces=0)
    bunny = np.arange(scene.offsets[1])
    p, n = scene.vertices[bunny], scene.normals[bunny]
    to_eye = EYE - p
    d = np.linalg.norm(to_eye, axis=1)
    hit = design.caster.first_hit(p + 1e-4 * scene.extent * n, to_eye / d[:, None])
    seen = (np.sum(to_eye * n, 1) > 0.2 * d) & ((hit["primID"] < 0) | (hit["tfar"] >= d * 0.9999))
    visible = bunny[seen]
    rng = np.random.default_rng(3)
    r = mirror_directions(scene, visible, EYE)
    axes = mirror_directions(scene, rng.choice(visible[r[:, 1] > 0.2], 4, replace=False), EYE)
    order = rng.permutation(visible)
    painted, held = np.sort(order[:1000]), np.sort(order[1000:3000])
    prior = constant_prior(design.basis, (0.3, 0.3, 0.3))
    every = np.concatenate([painted, held])
    target = design.transfer.radiance(prior, EYE, every) + light_radiance(
        scene, design.caster, every, EYE, axes, LIGHT_SHARPNESS, COLOURS)
    design.set_prior(prior)
    return design, painted, held, target[:1000], target[1000:], cache


def paint(design, refinement, painted, targets):
    rows = design.transfer.rows(painted, EYE)
    front = design.transfer.front(painted)
    for i, v in enumerate(painted):
        row, colour = rows[i : i + 1], targets[i : i + 1]
        w = brush_weights(row, front[i : i + 1], "specular")
        design.solver.add(i, Contribution.build(row, colour, np.ones(1), w, "prior"))
        refinement.add(i, ids=np.array([v]), falloff=np.ones(1), eye=EYE, brush="specular",
                       coarse_rows=row, targets=colour)


@pytest.mark.slow
def test_refinement_halves_the_held_out_error(setup):
    design, painted, held, target_painted, target_held, cache = setup
    refinement = Refinement(design.scene, design.caster, design.basis.sharpness, cache=cache)
    assert refinement.level is not None and refinement.level.level == 4  # 2562, lam 250
    paint(design, refinement, painted, target_painted)
    plain = design.solver.solve()
    solution = refinement.solve(design.solver)
    assert len(solution.fine) > 0 and solution.fine.min() >= 0 and solution.coarse.min() >= 0
    assert refinement.transfer is not None
    fine_rows = refinement.transfer.rows(held, EYE, solution.centres)
    refined = (design.transfer.radiance(solution.coarse, EYE, held)
               + np.einsum("mec,ec->mc", fine_rows, solution.fine))
    e_plain = rel_rmse(design.transfer.radiance(plain, EYE, held), target_held)
    e_refined = rel_rmse(refined, target_held)
    print(f"held-out relative RMSE: 162 {e_plain:.4f}, 162 + refinement {e_refined:.4f}")
    assert e_refined <= 0.5 * e_plain, (e_plain, e_refined)

    # without the strokes that asked, no fine light takes part: the coarse solve again
    for key in refinement.keys:
        refinement.remove(key)
    again = refinement.solve(design.solver)
    assert len(again.fine) == 0
    exact(again.coarse, design.solver.solve())


@pytest.mark.slow
def test_fine_rows_against_the_exact_path(setup):
    """One fine lobe as the light: its rows against the independent quadrature."""
    design, painted, _, _, _, cache = setup
    refinement = Refinement(design.scene, design.caster, design.basis.sharpness, cache=cache)
    level = refinement.level
    assert level is not None and refinement.transfer is not None
    r = mirror_directions(design.scene, painted[:200], EYE)
    axis = level.centres[int(np.argmax(level.centres @ r[0]))]
    ours = refinement.transfer.rows(painted[:200], EYE, axis[None])[:, 0]
    ref = light_radiance(design.scene, design.caster, painted[:200], EYE, axis[None],
                         level.sharpness, np.ones((1, 3)))
    lit = ref[:, 0] > 0.05 * ref[:, 0].max()
    assert lit.sum() >= 5
    # tolerance: the table's 24 view angles (linear in theta_o) and one visibility ray per lobe
    close(ours[lit].sum(0), ref[lit].sum(0), rtol=0.1)
