"""Attainment: consistent strokes are met whatever their size, strength and lock do what they
say, conflicts name the strokes that pull against each other, the example meets its strokes."""

import json

import numpy as np
import pytest

from envpaint.attainment import MET, attainment, describe_direction, relative_miss
from envpaint.design import Design, constant_prior
from envpaint.materials.brdf import GGX, Lambert
from envpaint.scene import Scene, SceneObject, default_scene, ground_plane
from envpaint.strokes import Stroke
from tests.conftest import EYE
from tests.tolerance import close

PLANE_EYE = np.array([0.0, 3.0, 2.0])


@pytest.fixture(scope="module")
def plastic(cache) -> Design:
    """The example's bunny: GGX dielectric (F0 0.04), alpha 0.3, on the Lambert ground."""
    return Design(default_scene(GGX(alpha=0.3, kind="dielectric", albedo=(0.8, 0.8, 0.8))),
                  cache=cache)


@pytest.fixture(scope="module")
def plane(cache) -> Design:
    anchor = SceneObject("anchor", np.zeros((3, 3)), np.zeros((0, 3), np.int64),
                         np.tile([0, 1.0, 0], (3, 1)), Lambert())
    ground = ground_plane([anchor], size=4.0, resolution=41, material=Lambert((0.8, 0.8, 0.8)))
    return Design(Scene((ground,)), cache=cache)


def fresh(design: Design) -> Design:
    return Design(design.scene, transfer=design.transfer)


def _lobe(d: Design, direction) -> int:
    return int(np.argmax(d.basis.centres @ (np.asarray(direction) / np.linalg.norm(direction))))


def _facing(d: Design, obj: int, normal, near) -> np.ndarray:
    o = d.scene.objects[obj]
    ok = o.normals @ (np.asarray(normal) / np.linalg.norm(normal)) > 0.85
    return o.vertices[ok][np.argmin(np.linalg.norm(o.vertices[ok] - near, axis=1))]


def test_consistent_strokes_of_mixed_sizes_are_each_met(plastic):
    """Stroke colours rendered from one lighting in the basis (a sky, a warm sun, a blue
    fill): a wide stroke on the ground, small dabs on the bunny and a specular dab where the
    sun is mirrored each reach their colour within 3%. On main (one mean over all painted
    vertices, which also asks every stroke to be flat) the dabs missed by up to 5.2%."""
    d = fresh(plastic)
    sun = _lobe(d, [-0.5, 0.8, 0.6])
    truth = d.solver.prior * np.array([0.6, 0.8, 1.2])
    truth[sun] += [25, 22, 17]
    truth[_lobe(d, [0.8, 0.3, -0.3])] += [2, 3, 6]
    bunny = d.scene.objects[0]
    view = EYE - bunny.vertices
    view /= np.linalg.norm(view, axis=1)[:, None]
    cos = np.sum(view * bunny.normals, axis=1)
    mirror = (2 * cos[:, None] * bunny.normals - view) @ d.basis.centres[sun]
    mirror[cos < 0.3] = -1
    strokes = [
        Stroke("ground", "diffuse", [1, 1, 1], [_facing(d, 1, (0, 1, 0), (-1, 0, 1))], 0.35, EYE),
        Stroke("front", "diffuse", [1, 1, 1], [_facing(d, 0, (-.3, .3, .9), (-.2, .5, .35))],
               0.03, EYE),
        Stroke("side", "diffuse", [1, 1, 1], [_facing(d, 0, (.8, .2, .5), (.35, .4, .3))],
               0.03, EYE),
        Stroke("top", "diffuse", [1, 1, 1], [_facing(d, 0, (0, 1, .3), (0, .9, 0))], 0.03, EYE),
        Stroke("glint", "specular", [1, 1, 1], [bunny.vertices[np.argmax(mirror)]], 0.03, EYE),
    ]
    sizes = {}
    for s in strokes:
        ids, w = d.constraints(s)
        sizes[s.id] = len(ids)
        colour = np.einsum("mnc,nc,m->c", d.transfer.rows(ids, EYE), truth, w) / w.sum()
        d.add_stroke(Stroke(s.id, s.brush, colour, s.points, s.radius, EYE))
    assert sizes["ground"] > 2.5 * max(sizes[k] for k in ("front", "side", "top", "glint"))
    report = attainment(d)
    misses = {s.id: s.miss for s in report.strokes}
    assert all(m is not None and m < 0.03 for m in misses.values()), (misses, sizes)


def _pair(d: Design, **white):
    w = Stroke("white", "diffuse", [1, 1, 1], [[-1.0, 0, 0]], 0.3, PLANE_EYE, **white)
    b = Stroke("black", "diffuse", [0, 0, 0], [[1.0, 0, 0]], 0.3, PLANE_EYE)
    d.add_stroke(w)
    d.add_stroke(b)
    return attainment(d)


def test_strokes_that_cannot_both_be_met_name_each_other(plane):
    """White and black on one plane (same normal, nothing in the way) see the same lights:
    no lighting tells them apart. Each is missed, names the other, and the black one is told
    that no lighting makes it darker than the white."""
    report = _pair(fresh(plane))
    white, black = report["white"], report["black"]
    assert white.status == black.status == "missed"
    assert [c.stroke for c in white.conflicts][:1] == ["black"], white.conflicts
    assert [c.stroke for c in black.conflicts][:1] == ["white"], black.conflicts
    ratio = [lim for lim in black.limits if lim.kind == "ratio"]
    assert ratio and ratio[0].other == "white" and "darker" in ratio[0].text, black.limits
    assert white.advice and "strength" in white.advice[0]
    text = json.dumps(report.to_json(), allow_nan=False)
    assert json.loads(text)["strokes"][1]["conflicts"][0]["stroke"] == "white"
    assert "pulled off by black" in report.table()


def test_a_far_stroke_is_not_named(plane):
    """A third stroke that agrees with the lighting is not blamed for the pair's conflict."""
    d = fresh(plane)
    _pair(d)
    d.add_stroke(Stroke("grey", "diffuse", [0.5, 0.5, 0.5], [[0, 0, 1.5]], 0.3, PLANE_EYE))
    report = attainment(d)
    assert report["grey"].status == "met", report["grey"]
    for s in ("white", "black"):
        assert "grey" not in [c.stroke for c in report[s].conflicts], report[s].conflicts


def test_strength_weighs_a_stroke_whatever_its_size(plane):
    """Inconsistent pair, white three times as strong: the compromise is (3 x 1 + 0) / 4.
    The white stroke is the smaller one (radius 0.2 vs 0.4): size does not matter."""
    d = fresh(plane)
    d.add_stroke(Stroke("white", "diffuse", [1, 1, 1], [[-1.0, 0, 0]], 0.2, PLANE_EYE,
                        strength=3.0))
    d.add_stroke(Stroke("black", "diffuse", [0, 0, 0], [[1.0, 0, 0]], 0.4, PLANE_EYE))
    assert len(d.constraints(d.strokes["black"])[0]) > 3 * len(d.constraints(d.strokes["white"])[0])
    report = attainment(d)
    for s in report.strokes:
        close(s.achieved, np.full(3, 0.75), rtol=0.02, err_msg=s.id)


def test_a_locked_stroke_is_met_and_the_rest_solved_around_it(plane):
    d = fresh(plane)
    report = _pair(d, locked=True)
    assert report["white"].miss < 0.005, report["white"]
    assert report["black"].status == "missed"
    assert "white" in [c.stroke for c in report["black"].conflicts]
    assert "(locked)" in report.table()


def test_a_shadow_next_to_a_lit_floor_needs_light_from_behind_the_bunny(lambert_design):
    """Black in the bunny's shadow region next to a white floor (Fig. 4c): the darkest the
    shadow can be relative to the floor comes from a light that the bunny hides from it."""
    d = lambert_design
    d.add_stroke(Stroke("shadow", "diffuse", [0, 0, 0], [[0.75, 0, 0]], 0.15, EYE))
    d.add_stroke(Stroke("lit", "diffuse", [1, 1, 1], [[1.8, 0, 0]], 0.3, EYE))
    shadow = attainment(d)["shadow"]
    assert shadow.status == "missed"
    assert "lit" in [c.stroke for c in shadow.conflicts]
    ratio = next(lim for lim in shadow.limits if lim.kind == "ratio")
    assert ratio.other == "lit" and "behind bunny" in ratio.text, ratio.text


def test_a_highlight_on_a_dielectric_is_explained(plastic):
    d = fresh(plastic)
    bunny = d.scene.objects[0]
    point = bunny.vertices[np.argmin(np.linalg.norm(bunny.vertices - [0.0, 0.85, 0.2], axis=1))]
    d.add_stroke(Stroke("matte", "diffuse", [0.3, 0.3, 0.3], [point], 0.1, EYE))
    d.add_stroke(Stroke("hi", "specular", [6, 6, 6], [point], 0.05, EYE))
    hi = attainment(d)["hi"]
    assert hi.status == "missed"
    assert any(lim.kind == "highlight" and "F0 0.04" in lim.text for lim in hi.limits), hi.limits


def test_hidden_and_empty_strokes_are_reported(lambert_design):
    d = lambert_design
    d.add_stroke(Stroke("off", "diffuse", [1, 1, 1], [[0.0, 0.5, 0.3]], 0.1, [0.0, 0.5, -3.0]))
    d.add_stroke(Stroke("h", "diffuse", [1, 1, 1], [[1.8, 0, 0]], 0.3, EYE, hidden=True))
    report = attainment(d)
    assert report["off"].status == "empty" and report["off"].achieved is None
    assert report["h"].status == "hidden"
    json.dumps(report.to_json(), allow_nan=False)


def test_relative_miss_and_directions():
    assert relative_miss(np.array([1.1, 1.0, 1.0]), np.ones(3)) == pytest.approx(0.1 / 3**0.5)
    assert relative_miss(np.full(3, 0.01), np.zeros(3)) == pytest.approx(0.5)  # dark floor
    assert MET < 0.1
    eye, at = np.array([0.0, 1.0, 3.0]), np.zeros(3)
    assert describe_direction(np.array([0, 0.2, -1.0]), eye, at).startswith("from behind")
    assert "on the left" in describe_direction(np.array([-1.0, 0.2, 0]), eye, at)
    assert "above" in describe_direction(np.array([0, 1.0, 0]), eye, at)


def test_the_example_meets_its_strokes():
    """The shipped example is a showcase: each stroke within 15% of its colour, a visible
    shadow (under half the floor's brightness) and a visible highlight (brighter than the
    key light's diffuse colour)."""
    from envpaint.project import load_project
    from envpaint.workflow import design_from_project, example_project_path

    d = design_from_project(load_project(example_project_path()))
    report = attainment(d)
    misses = {s.id: s.miss for s in report.strokes}
    assert all(m is not None and m <= 0.15 for m in misses.values()), report.table()
    lum = {s.id: float(np.dot(s.achieved, [0.2126, 0.7152, 0.0722])) for s in report.strokes}
    assert lum["shadow"] < 0.5 * lum["floor"], lum
    assert lum["highlight"] > 1.2 * lum["warm-key"], lum
    assert d.coefficients.max() < 1e3 * constant_prior(d.basis, (0.5, 0.5, 0.5)).max()
