"""Matched placed lights ("match this colour", lights/matching.py): the solve finds a
light's radiance, the strokes the rest, and what a stroke finally shows (the light drawn at
its new radiance and shaded exactly) is within the attainment bound of what was painted."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from envpaint.attainment import MET, relative_miss
from envpaint.design import Design
from envpaint.lights import Light, make_light, matching
from envpaint.materials import Lambert
from envpaint.maths.srbf import SRBFBasis
from envpaint.scene import Scene, SceneObject
from envpaint.strokes import Stroke
from tests.tolerance import close

CENTRE = np.array([0.3, 0.5, 0.81]) / np.linalg.norm([0.3, 0.5, 0.81])
BRIGHTER = 1.8  # the stroke asks this much more than the light alone gives
RADIUS = 0.15  # on the unit sphere; the light's shading varies little across it


@pytest.fixture(scope="module")
def sphere() -> Design:
    ball = trimesh.creation.icosphere(subdivisions=3)
    d = Design(Scene((SceneObject.from_mesh("ball", ball, Lambert((0.8, 0.8, 0.8))),)),
               samples=64, bounces=0)
    d.set_prior(np.zeros((d.basis.size, 3)))  # only the light lights the ball
    return d


def key_light(intensity: float = 4.0) -> Light:
    return make_light("rectangle", centre=tuple(CENTRE), size=0.6, aspect=0.8,
                      softness=0.02, colour=(1.0, 0.9, 0.8), intensity=intensity)


def shown(d: Design, stroke: Stroke) -> np.ndarray:
    """What the stroke shows: the falloff-weighted mean rendered colour (fixed layer
    re-integrated at the light's radiance now) over its vertices at its eye."""
    ids, falloff = d.constraints(stroke)
    return falloff @ d.radiance(np.asarray(stroke.eye), ids) / falloff.sum()


def lobe_share(d: Design, stroke: Stroke) -> float:
    """The share of the stroke's solved colour the lobes give (the rest is the lights')."""
    part = d.solver.part(stroke.id)
    lobes = np.einsum("nc,nc->c", part.mean_row[: d.basis.size], d.coefficients)
    return float(lobes.sum() / np.sum(stroke.color))


def painted(d: Design) -> Stroke:
    """A stroke facing the light, painted BRIGHTER x (and bluer than) the light alone."""
    point = d.scene.vertices[d.nearest_vertex(CENTRE)]
    probe = Stroke("probe", "diffuse", (0.0, 0.0, 0.0), (tuple(point),), RADIUS,
                   tuple(5 * CENTRE))
    alone = shown(d, probe)
    colour = BRIGHTER * alone * np.array([0.9, 1.0, 1.2])
    return Stroke("s", "diffuse", tuple(colour), (tuple(point),), RADIUS, tuple(5 * CENTRE))


@pytest.fixture
def lit(sphere: Design):
    sphere.add_light("key", key_light())
    stroke = painted(sphere)
    sphere.add_stroke(stroke)
    yield sphere, stroke
    sphere.remove_stroke("s")
    sphere.lights.clear()
    sphere.add_stroke(stroke)  # re-solve without the light, then drop the stroke
    sphere.remove_stroke("s")


def test_a_fixed_light_keeps_its_radiance_and_the_lobes_make_up_the_rest(lit) -> None:
    d, stroke = lit
    close(d.lights["key"].light.radiance_inside(), key_light().radiance_inside(), rtol=0,
          atol=0)
    assert lobe_share(d, stroke) > 0.3  # black prior: the lobes give the rest (0.8 / 1.8)
    assert relative_miss(shown(d, stroke), np.asarray(stroke.color)) <= MET


def test_a_matched_light_rises_to_the_stroke_and_the_lobes_stay_dark(lit) -> None:
    d, stroke = lit
    d.update_light("key", match=True)
    k = d.lights["key"].light.radiance_inside()
    old = key_light().radiance_inside()
    assert d.matched == ("key",)
    assert (k > 1.3 * old).all()  # the light rises ...
    assert k[2] / k[0] > 1.2 * old[2] / old[0]  # ... and turns bluer, as painted
    assert lobe_share(d, stroke) < 0.05  # the lobes need not make it up
    miss = relative_miss(shown(d, stroke), np.asarray(stroke.color))
    assert miss <= MET, f"after re-integration the stroke misses by {100 * miss:.1f} %"
    close(d.solution[-1], k, rtol=1e-12, atol=0)
    d.update_light("key", match=False)  # fixed again: it keeps the radiance it was given
    close(d.lights["key"].light.radiance_inside(), k, rtol=0, atol=0)


def test_without_its_columns_a_matched_light_does_not_move(lit, monkeypatch) -> None:
    """The gate's cause: with the matched columns zeroed the light only feels its
    regulariser, so it keeps its radiance and the lobes make up the rest again."""
    d, stroke = lit

    real = matching.with_columns

    def no_columns(rows, w_brush, projections, seen):
        return real(rows, w_brush, 0 * projections, seen)

    monkeypatch.setattr(matching, "with_columns", no_columns)
    d.update_light("key", match=True)
    close(d.lights["key"].light.radiance_inside(), key_light().radiance_inside(),
          rtol=1e-9, atol=0)
    assert lobe_share(d, stroke) > 0.3


def test_a_light_no_stroke_sees_keeps_its_radiance(sphere: Design) -> None:
    d = sphere
    d.add_light("back", make_light("disc", centre=(0.0, 0.0, -1.0), size=0.4, intensity=3.0),
                match=True)
    try:
        stroke = painted(d)
        d.add_stroke(stroke)
        close(d.lights["back"].light.radiance_inside(), np.full(3, 3.0), rtol=1e-9, atol=0)
    finally:
        d.remove_stroke("s")
        d.lights.clear()


def test_with_radiance_keeps_colour_times_intensity() -> None:
    light = key_light()
    k = np.array([2.0, 5.0, 7.5])
    got = matching.with_radiance(light, k)
    close(got.radiance_inside(), k, rtol=1e-12, atol=0)
    assert max(got.colour) == max(light.colour)
    assert matching.with_radiance(light, light.radiance_inside()) is light
    assert matching.with_radiance(light, np.zeros(3)).intensity == 0.0


def test_the_projection_holds_the_light_s_power() -> None:
    """p . G integrates to the light's solid angle (the projection keeps the power)."""
    from envpaint.maths.srbf import lobe_integral

    basis = SRBFBasis.icosahedral(162)
    light = key_light()
    p = matching.projection(light, basis)
    close(p.sum() * float(lobe_integral(basis.sharpness)), light.solid_angle(), rtol=2e-3,
          atol=0)


def test_a_replay_lands_near_the_saved_radiance_and_keep_matched_restores_it(lit) -> None:
    """Each solve starts from the radiance before it, so solving the same strokes again
    moves a matched light a little; a load or an undo puts the saved one back exactly."""
    import dataclasses

    from envpaint.project import Project
    from envpaint.workflow import keep_matched, light_to_spec

    d, _ = lit
    d.update_light("key", match=True)
    saved = d.lights["key"]
    project = Project.default()
    project = dataclasses.replace(project, lighting=dataclasses.replace(
        project.lighting, lights=(light_to_spec("key", saved),)))
    d.set_settings(d.solver.settings)  # the same strokes solved again
    again = d.lights["key"].light.radiance_inside()
    drift = np.abs(again / saved.light.radiance_inside() - 1).max()
    assert 0 < drift < 1e-2, drift
    keep_matched(d, project)
    assert d.lights["key"] == saved
