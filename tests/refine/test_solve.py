"""The refinement's incremental pieces against their direct forms: the exported lobes
against the closed form, the running sums against sums rebuilt from scratch, and the
warm-started active-set solve against the dense non-negative solve of the same system."""

from __future__ import annotations

import numpy as np
import pytest

from envpaint.design import Design
from envpaint.export import add_lobes
from envpaint.io.envmap import preset_directions
from envpaint.materials.brdf import GGX
from envpaint.maths.qp import solve_nonnegative
from envpaint.refine.lobes import fine_level
from envpaint.scene import default_scene
from envpaint.strokes import Stroke
from tests.tolerance import close

EYE = np.array([0.0, 1.2, 3.2])


@pytest.mark.parametrize("preset", ["mitsuba", "blender"])
def test_exported_lobes_are_the_closed_form_everywhere(preset):
    level = fine_level(4)
    rng = np.random.default_rng(4)
    axes = level.centres[rng.choice(len(level.centres), 6, replace=False)]
    axes[0] = (0.0, 1.0, 0.0)  # one over the pole
    coeffs = rng.uniform(0.5, 3.0, (6, 3))
    image = np.zeros((256, 512, 3), np.float32)
    add_lobes(image, preset, axes, level.sharpness, coeffs)
    dirs = preset_directions(preset, 512, 256)
    dense = np.exp(level.sharpness * (dirs @ axes.T - 1.0)) @ coeffs
    close(image, dense, rtol=0, atol=1e-5 * float(coeffs.max()))


@pytest.fixture(scope="module")
def design(cache):
    scene = default_scene(GGX(alpha=0.1, kind="metal", specular=(1.0, 1.0, 1.0)))
    d = Design(scene, cache=cache, bounces=0, refine=True)
    rng = np.random.default_rng(7)
    to_eye = EYE - scene.vertices
    facing = np.sum(to_eye * scene.normals, 1) > 0.5 * np.linalg.norm(to_eye, axis=1)
    bunny = np.flatnonzero((scene.vertex_object == 0) & facing)
    ground = np.flatnonzero((scene.vertex_object == 1) & facing)
    for k in range(4):
        d.add_stroke(Stroke(f"s{k}", "specular", np.array([4.0, 3.0, 2.0]),
                            scene.vertices[int(rng.choice(bunny))][None], 0.03, EYE))
    d.add_stroke(Stroke("ground", "diffuse", np.array([0.4, 0.4, 0.4]),
                        scene.vertices[int(rng.choice(ground))][None], 0.1, EYE))
    removed = d.strokes["s1"]
    d.remove_stroke("s1")  # the running sums take a stroke out
    return d, removed


def active_sums(refinement):
    """The running sums over the active fine lobes (the inactive ones wait for a stroke)."""
    t, a = refinement._totals, refinement.active
    return (t.gram[:, a][:, :, a].copy(), t.cross[:, :, a].copy(), t.moment[a].copy(),
            t.weight[a].copy(), t.trace[a].copy())


def same_as_from_scratch(design):
    before = active_sums(design.refinement)
    design.set_settings(design.solver.settings)  # rebuilds every stroke's share afresh
    for b, a in zip(before, active_sums(design.refinement), strict=True):
        close(b, a, rtol=0, atol=1e-12 * max(float(np.abs(a).max()), 1e-300))


@pytest.mark.slow
def test_running_sums_are_the_sums_from_scratch(design):
    design, removed = design
    refinement = design.refinement
    assert refinement is not None and design.fine is not None
    same_as_from_scratch(design)
    # the removed stroke again: its lobes are active again, and the strokes that kept no
    # rows for them (rebuilt while they were inactive) fill them in
    inactive = np.setdiff1d(np.arange(len(refinement.index)), refinement.active)
    kept = [s for s in refinement._strokes.values() if s.known]
    assert len(inactive) and kept and not any(s.have[inactive].any() for s in kept)
    design.add_stroke(removed)
    asked = refinement._strokes["s1"].asks
    assert np.isin(inactive, asked).any() and all(s.have[asked].all() for s in kept)
    same_as_from_scratch(design)


@pytest.mark.slow
def test_active_set_solve_is_the_dense_solve(design):
    design, _ = design
    refinement = design.refinement
    assert refinement is not None
    solution = refinement.solve(design.solver)
    a, b, active = refinement.system(design.solver)
    assert len(active) > 0 and (solution.fine > 0).any()
    dense = np.concatenate([solve_nonnegative(a[min(c, len(a) - 1)], b[:, c : c + 1])
                            for c in range(3)], axis=1)
    ours = np.concatenate([solution.coarse, solution.fine])
    close(ours, dense, rtol=0, atol=1e-6 * float(np.abs(dense).max()))
