"""The Design API: consistent targets, stroke editing, rotation, export round trip."""

import numpy as np
import pytest

from envpaint.design import constant_prior, project_samples
from envpaint.errors import StrokeError
from envpaint.export import environment_image, save_environment
from envpaint.io.envmap import load_environment
from envpaint.maths.solver import Contribution, brush_weights
from envpaint.strokes import Stroke
from tests.conftest import EYE
from tests.tolerance import close, exact


def visible_vertices(design, obj=0, count=400, seed=0):
    o = design.scene.objects[obj]
    start = design.scene.offsets[obj]
    to_eye = EYE - o.vertices
    facing = np.flatnonzero(np.sum(to_eye * o.normals, axis=1) > 0.3)
    rng = np.random.default_rng(seed)
    return start + rng.choice(facing, count, replace=False)


@pytest.mark.parametrize("which", ["lambert_design", "glossy_design"])
def test_consistent_targets_are_met(which, request):
    """Colours rendered from known non-negative lights are reproduced to 1% (mean)."""
    d = request.getfixturevalue(which)
    rng = np.random.default_rng(2)
    truth = constant_prior(d.basis, (0.4, 0.3, 0.2)) + rng.uniform(0, 0.3, (d.basis.size, 3))
    ids = visible_vertices(d)
    rows = d.transfer.rows(ids, EYE)
    targets = np.einsum("mnc,nc->mc", rows, truth)
    part = Contribution.build(rows, targets, np.ones(len(ids)),
                              brush_weights(rows, d.transfer.front(ids), "diffuse"), "prior")
    d.solver.add("truth", part)
    fit = np.einsum("mnc,nc->mc", rows, d.solver.solve())
    err = np.abs(fit - targets).mean() / targets.mean()
    assert err < 0.01, f"mean relative residual {err:.4f}"


def test_stroke_edit_and_delete_resolve(lambert_design):
    d = lambert_design
    prior = d.coefficients.copy()
    point = d.scene.vertices[visible_vertices(d, count=1)[0]]
    first = d.add_stroke(Stroke("s", "diffuse", [1.0, 0.2, 0.1], [point], 0.08, EYE)).copy()
    assert not np.allclose(first, prior)
    recoloured = d.update_stroke("s", color=np.array([0.1, 0.2, 1.0])).copy()
    assert recoloured[:, 2].sum() > first[:, 2].sum()
    d.update_stroke("s", brush="specular")
    again = d.update_stroke("s", brush="diffuse", color=np.array([1.0, 0.2, 0.1]))
    close(again, first, rtol=1e-10, atol=1e-12)
    hidden = d.update_stroke("s", hidden=True)
    close(hidden, prior, rtol=1e-12)
    d.update_stroke("s", hidden=False)
    close(d.remove_stroke("s"), prior, rtol=1e-12)
    with pytest.raises(StrokeError):
        d.remove_stroke("s")


def test_rotation_is_always_projected_from_the_unrotated_coefficients(lambert_design):
    d = lambert_design
    d.coefficients = np.random.default_rng(3).uniform(0, 1, (d.basis.size, 3))
    for angles in ([0.3, 0.2, -0.1], [1.0, -2.0, 0.5], [0.3, 0.2, -0.1]):
        d.set_rotation(np.array(angles))
    once = d.rotated(d.coefficients, np.array([0.3, 0.2, -0.1]))
    exact(d.lighting, once)
    d.set_rotation(np.zeros(3))
    exact(d.lighting, d.coefficients)


def test_rotation_turns_the_environment(lambert_design):
    """Rotating by 90 degrees about Y carries light from +X to -Z (R = Ry(90): x -> -z)."""
    d = lambert_design
    d.coefficients = np.zeros((d.basis.size, 3))
    d.coefficients[np.argmax(d.basis.centres @ [1.0, 0, 0])] = 1.0
    d.set_rotation(np.array([0.0, np.pi / 2, 0.0]))
    probe = np.array([[1.0, 0, 0], [0, 0, -1.0]])
    before = d.basis.radiance(d.coefficients, probe)[:, 0]
    after = d.basis.radiance(d.lighting, probe)[:, 0]
    assert before[0] > 0.9 and after[1] > 0.9 * before[0] and after[0] < 0.1


def test_a_stroke_painted_under_a_rotation_constrains_the_rotated_result(lambert_design):
    d = lambert_design
    d.set_rotation(np.array([0.0, 0.8, 0.0]))
    point = d.scene.vertices[visible_vertices(d, count=1, seed=4)[0]]
    s = Stroke("r", "diffuse", [1.2, 0.4, 0.2], [point], 0.08, EYE, rotation=d.rotation.copy())
    d.add_stroke(s)
    ids, w = d.constraints(s)
    shown = (d.radiance(EYE, ids) * w[:, None]).sum(0) / w.sum()
    close(shown, [1.2, 0.4, 0.2], rtol=0.05)


@pytest.mark.parametrize("preset", ["mitsuba", "blender", "threejs"])
@pytest.mark.parametrize("suffix", [".exr", ".hdr"])
def test_export_then_load_as_prior_round_trips(lambert_design, tmp_path, preset, suffix):
    d = lambert_design
    lights = constant_prior(d.basis, (0.2, 0.2, 0.2)) + np.random.default_rng(5).uniform(
        0, 1, (d.basis.size, 3))
    path = save_environment(tmp_path / f"env{suffix}",
                            environment_image(d.basis, lights, 1024, preset=preset))
    back = project_samples(d.basis, *load_environment(path, preset))
    # RGBE keeps ~8 bits of mantissa: its round trip is looser than float32 EXR's
    tol = 0.01 if suffix == ".exr" else 0.02
    err = np.abs(back - lights).mean() / np.abs(lights).mean()
    assert err < tol, f"{preset}{suffix}: mean relative coefficient error {err:.4f}"


def test_drag_jacobian_matches_finite_differences(glossy_design):
    d = glossy_design
    d.coefficients = np.random.default_rng(6).uniform(0, 1, (d.basis.size, 3))
    ids = visible_vertices(d, count=2, seed=7)
    p0, p1 = d.scene.vertices[ids]
    drag = d.drag(p0, p1, EYE)
    j = np.array([0.2, -0.4, 0.1])
    colour, jac = drag.evaluate(j)
    close(colour, d.colour_at(d.nearest_vertex(p1), EYE, j), rtol=1e-9)
    h = 1e-5
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        fd = (drag.evaluate(j + e)[0] - drag.evaluate(j - e)[0]) / (2 * h)
        close(jac[:, k], fd, rtol=1e-5, atol=1e-9)


def _psnr(d, mode, m, rng):
    from envpaint.maths.solver import LightingSolver, SolverSettings

    truth = constant_prior(d.basis, (0.4, 0.3, 0.2)) + rng.uniform(0, 0.3, (d.basis.size, 3))
    ids = visible_vertices(d, count=m, seed=m)
    rows = d.transfer.rows(ids, EYE)
    targets = np.einsum("mnc,nc->mc", rows, truth)
    solver = LightingSolver(d.basis.size, SolverSettings(mode=mode))
    solver.prior = d.solver.prior
    solver.add("s", Contribution.build(rows, targets, np.ones(m),
                                       brush_weights(rows, d.transfer.front(ids), "diffuse"), mode))
    fit = np.einsum("mnc,nc->mc", rows, solver.solve())
    return 10 * np.log10(targets.max() ** 2 / np.mean((fit - targets) ** 2))


def test_paper_mode_fit_collapses_as_more_is_painted(lambert_design):
    """docs/solver.md: eq. 11's regulariser (a sum over painted vertices, squared) outgrows its
    data term, so consistent targets are fitted worse the more is painted: about 20 dB at
    1,000 vertices (measured 19.8), while the prior mode stays above 60 dB."""
    d = lambert_design
    rng = np.random.default_rng(2)
    paper = {m: _psnr(d, "paper", m, rng) for m in (30, 1000)}
    assert paper[30] > 35 and 17 < paper[1000] < 23, paper
    assert _psnr(d, "prior", 1000, rng) > 55
