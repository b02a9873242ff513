"""The paper's figures as behaviour tests (Okabe et al., Figs. 3, 4 and 5)."""

import numpy as np
import pytest

from envpaint.design import Design
from envpaint.materials.brdf import Lambert
from envpaint.maths.solver import SolverSettings
from envpaint.maths.srbf import SRBFBasis, lobe_integral
from envpaint.scene import Scene, SceneObject, ground_plane
from envpaint.strokes import Stroke
from tests.conftest import EYE


def mean_colour(design: Design, stroke: Stroke, eye=EYE) -> np.ndarray:
    ids, w = design.constraints(stroke)
    return (design.radiance(eye, ids) * w[:, None]).sum(0) / w.sum()


@pytest.fixture(scope="module")
def plane_design(tmp_path_factory):
    from envpaint.precompute.cache import ArrayCache

    anchor = SceneObject("anchor", np.zeros((3, 3)), np.zeros((0, 3), np.int64),
                         np.tile([0, 1.0, 0], (3, 1)), Lambert())
    plane = ground_plane([anchor], size=4.0, resolution=41, material=Lambert((0.8, 0.8, 0.8)))
    return Design(Scene((plane,)), cache=ArrayCache(tmp_path_factory.mktemp("plane")))


@pytest.mark.parametrize("mode", ["prior", "paper"])
@pytest.mark.parametrize("brush", ["diffuse", "specular"])
def test_fig4ab_inconsistent_input_gives_the_average(plane_design, mode, brush):
    """White and black on points with the same normal and visibility: both become grey."""
    d = Design(plane_design.scene, transfer=plane_design.transfer,
               solver=SolverSettings(mode=mode))
    eye = np.array([0.0, 3.0, 2.0])
    white = Stroke("w", brush, [1, 1, 1], [[-1.0, 0, 0]], 0.3, eye)
    black = Stroke("b", brush, [0, 0, 0], [[1.0, 0, 0]], 0.3, eye)
    d.add_stroke(white)
    d.add_stroke(black)
    for s in (white, black):
        got = mean_colour(d, s, eye)
        assert np.allclose(got, 0.5, rtol=0.02), f"{s.id}: {got}"


def test_fig4cd_consistent_input_gives_a_shadow(lambert_design):
    """Black painted where the bunny can shadow the ground, white elsewhere: a shadow forms
    and the white is kept. The darkness comes from visibility: the same lights on the
    unoccluded transfer would light the black patch."""
    d = lambert_design
    black = Stroke("shadow", "diffuse", [0, 0, 0], [[0.75, 0, 0]], 0.15, EYE)
    white = Stroke("lit", "diffuse", [1, 1, 1], [[1.8, 0, 0]], 0.3, EYE)
    d.add_stroke(black)
    d.add_stroke(white)
    lit, dark = mean_colour(d, white), mean_colour(d, black)
    assert np.allclose(lit, 1.0, rtol=0.05), lit
    assert (dark < 0.25 * lit).all(), (dark, lit)
    ids, w = d.constraints(black)
    from envpaint.materials.tables import clamped_cosine

    n = d.scene.normals[ids]
    unoccluded = clamped_cosine(d.basis.sharpness, n @ d.basis.centres.T) * 0.8 / np.pi
    open_sky = ((unoccluded @ d.lighting) * w[:, None]).sum(0) / w.sum()
    assert (open_sky > 0.5).all(), open_sky


def effective_solid_angle(basis: SRBFBasis, change: np.ndarray) -> float:
    """Spread of the light a stroke added: the participation ratio (sum w)^2 / sum w^2 of the
    lights' added energy w_j = sum_c max(0, change_jc), times the solid angle per light."""
    w = np.clip(change, 0, None).sum(axis=1)
    return float(w.sum() ** 2 / (w**2).sum() * 4 * np.pi / basis.size)


@pytest.fixture(scope="module")
def plastic_transfer(cache):
    from envpaint.materials.brdf import GGX
    from envpaint.scene import default_scene

    return Design(default_scene(GGX(alpha=0.3, kind="dielectric")), cache=cache).transfer


def test_fig3_diffuse_brush_gives_a_wider_environment_than_specular(plastic_transfer):
    """The same stroke on a glossy (GGX plastic) bunny with each brush. The paper's bunny is
    aluminium-bronze, which has a diffuse part too; on a pure metal the diffuse brush has no
    diffuse reflection to work with."""
    bunny = plastic_transfer.scene.objects[0]
    point = bunny.vertices[np.argmin(np.linalg.norm(bunny.vertices - [-0.25, 0.48, 0.28], axis=1))]
    spread, peak = {}, {}
    for brush in ("diffuse", "specular"):
        d = Design(plastic_transfer.scene, transfer=plastic_transfer)
        prior = d.coefficients.copy()
        stroke = Stroke("s", brush, [1.5, 1.5, 1.5], [point], 0.05, EYE)
        d.add_stroke(stroke)
        assert np.allclose(mean_colour(d, stroke), 1.5, rtol=0.03)
        spread[brush] = effective_solid_angle(d.basis, d.coefficients - prior)
        peak[brush] = float(d.coefficients.max())
    assert spread["diffuse"] > 1.5 * spread["specular"], spread
    assert peak["specular"] > peak["diffuse"], peak


@pytest.mark.parametrize("offset", [[0.04, 0, 0], [0, 0.04, 0], [-0.04, 0, 0], [0, -0.04, 0],
                                    [0.03, 0.03, 0]])
def test_fig5_drag_keeps_the_colour_under_the_cursor(glossy_design, offset):
    """A highlight painted with the specular brush, dragged 0.04 (4% of the bunny's height)
    in five directions: the colour under the cursor becomes the start's, to the drag's
    tolerance where a rotation can give it, and to within 2% where none can.

    Not every cursor point can show the start colour: at (0, -0.04, 0) the brightest that
    any rotation makes it is 98.8% of the start (found by maximising over rotations), so
    1.2% is the floor there. The drag then circles that floor without settling (1.2% to
    2.1% over 8000 steps) and keeps its best step: 1.2%. 2% is that floor with margin."""
    d = glossy_design
    v0 = d.scene.vertices[d.nearest_vertex([-0.25, 0.48, 0.28])]
    d.add_stroke(Stroke("hi", "specular", [3, 2.5, 1.5], [v0], 0.05, EYE))
    start = d.colour_at(d.nearest_vertex(v0), EYE)
    assert start[0] > 2.0, start  # the highlight is there to be dragged
    v1 = d.scene.vertices[d.nearest_vertex(v0 + np.array(offset))]
    before = d.colour_at(d.nearest_vertex(v1), EYE)
    drag = d.drag(v0, v1, EYE)
    tol, max_steps = 1e-3, 2000
    converged = drag.run(tol=tol, max_steps=max_steps) < max_steps
    d.set_rotation(drag.angles)
    after = d.colour_at(d.nearest_vertex(v1), EYE)
    assert np.any(np.abs(drag.angles) > 1e-3), "the environment did not rotate"
    # run stops at |dI| < tol |I_v0| (2-norms); colour_at is the colour the drag models
    bound = tol * np.linalg.norm(start) if converged else 0.02 * np.abs(start).max()
    assert np.abs(after - start).max() <= bound, (converged, start, before, after)
    assert np.abs(after - start).max() < np.abs(before - start).max()


def test_constant_prior_is_grey_everywhere():
    basis = SRBFBasis.icosahedral(162)
    from envpaint.design import constant_prior

    c = constant_prior(basis, (0.5, 0.5, 0.5))
    assert np.allclose(c.sum(0) * lobe_integral(basis.sharpness), 0.5 * 4 * np.pi, rtol=1e-3)
