"""Placed lights in a Document (issue 15): placed from a click, moved and reshaped in the
world frame as they show, kept in the environment's frame, undone exactly like strokes,
saved in lighting.lights, and the presets as one undoable change around the view."""

from __future__ import annotations

import math

import numpy as np
import pytest

from envpaint.document import Document
from envpaint.errors import InputError, StrokeError
from envpaint.lights.placement import reflected_direction
from envpaint.maths.rotation import euler_matrix
from envpaint.precompute.cache import ArrayCache
from envpaint.project import load_project
from tests.reliability.conftest import CENTRE, EYE, RADIUS, ball_project, ball_stroke
from tests.tolerance import close, exact


@pytest.fixture
def doc(tmp_path) -> Document:
    return Document.open(ball_project(tmp_path / "p", subdivisions=3),
                         cache=ArrayCache(tmp_path / "cache"), keep_versions=3)


def _click(towards: list[float]) -> tuple[list[float], list[float]]:
    n = np.asarray(towards, float) / np.linalg.norm(towards)
    return [float(v) for v in CENTRE + RADIUS * n], [float(v) for v in n]


def test_a_placed_light_is_one_exact_undo_step_and_is_saved(doc, tmp_path):
    doc.add_stroke(ball_stroke(np.random.default_rng(3)))
    before = doc.design.coefficients.copy()
    point, normal = _click([0.3, 0.5, 1.0])
    lid = doc.add_light("reflection", point, normal, EYE, size=0.3, intensity=6.0)
    lit = doc.design.coefficients.copy()
    assert not np.array_equal(lit, before)  # the stroke solves around the light
    [state] = doc.light_states()
    view = (np.array(EYE) - point) / np.linalg.norm(np.array(EYE) - point)
    close(state["centre"], reflected_direction(normal, view), rtol=0, atol=1e-12)
    assert state["name"] == "Light 1" and state["intensity"] == 6.0
    assert [s.id for s in load_project(doc.path).lighting.lights] == [lid]
    doc.undo()
    exact(doc.design.coefficients, before)
    assert doc.light_states() == [] and load_project(doc.path).lighting.lights == ()
    doc.redo()
    exact(doc.design.coefficients, lit)
    again = Document.open(doc.path, cache=ArrayCache(tmp_path / "cache"))
    assert again.light_states() == doc.light_states()
    close(again.design.coefficients, lit, rtol=1e-6, atol=1e-9)


def test_moves_are_in_the_world_frame_and_kept_in_the_environments(doc):
    angles = [0.2, 0.9, -0.3]
    doc.set_rotation(angles)
    point, normal = _click([0.0, 0.2, 1.0])
    lid = doc.add_light("illumination", point, normal, EYE, rotation=0.4)
    close(doc.light_states()[0]["centre"], normal, rtol=0, atol=1e-12)
    close(doc.light_states()[0]["rotation"], 0.4, rtol=0, atol=1e-12)
    to = np.array([0.6, 0.6, 0.52]) / np.linalg.norm([0.6, 0.6, 0.52])
    doc.update_light(lid, centre=list(to), rotation=-0.2, softness=0.05)
    state = doc.light_states()[0]
    close(state["centre"], to, rtol=0, atol=1e-12)
    close(state["rotation"], -0.2, rtol=0, atol=1e-12)
    kept = load_project(doc.path).lighting.lights[0]
    close(np.array(kept.centre), euler_matrix(np.array(angles)).T @ to, rtol=0, atol=1e-12)
    assert kept.softness == 0.05
    p2, n2 = _click([-0.4, 0.3, 1.0])  # placed again by a click: the move on the model
    doc.update_light(lid, place={"method": "illumination", "point": p2, "normal": n2,
                                 "eye": EYE})
    close(doc.light_states()[0]["centre"], n2, rtol=0, atol=1e-12)


def test_rename_hide_and_remove(doc):
    point, normal = _click([0.3, 0.5, 1.0])
    lid = doc.add_light("reflection", point, normal, EYE)
    shown = doc.design.coefficients.copy()
    doc.update_light(lid, name="Key", hidden=True)
    assert doc.light_states()[0]["name"] == "Key" and doc.light_states()[0]["hidden"]
    assert load_project(doc.path).lighting.lights[0].hidden
    assert doc.design.fixed is None  # a hidden light is not lit
    doc.update_light(lid, hidden=False)
    exact(doc.design.coefficients, shown)
    doc.remove_light(lid)
    assert doc.light_states() == []
    revision = doc.revision
    with pytest.raises(StrokeError, match="no light with id 'l1'"):
        doc.remove_light(lid)
    with pytest.raises(InputError, match="size"):
        doc.add_light("reflection", point, normal, EYE, size=4.0)
    assert doc.revision == revision and doc.light_states() == []
    assert doc.add_light("rim", point, normal, EYE) == "l2"  # ids are never reused


def _azimuth_elevation(centre: list[float], eye: list[float]) -> tuple[float, float]:
    front = np.array([eye[0], 0.0, eye[2]]) / math.hypot(eye[0], eye[2])
    right = np.cross([0.0, 1.0, 0.0], front)
    c = np.asarray(centre)
    return (math.degrees(math.atan2(c @ right, c @ front)),
            math.degrees(math.asin(float(np.clip(c[1], -1, 1)))))


@pytest.mark.parametrize("name,count", [("three-point", 3), ("product-strip", 3),
                                        ("soft-overhead", 1)])
def test_a_preset_is_one_undoable_change_around_the_view(doc, name, count):
    doc.set_rotation([0.0, 0.6, 0.0])  # placed as they show, whatever the rotation
    point, normal = _click([0.3, 0.5, 1.0])
    doc.add_light("reflection", point, normal, EYE)
    eye = [3.0, 1.0, -1.0]  # not the camera's: the eye given
    ids = doc.apply_preset(name, eye, [0.0, 0.5, 0.0])
    states = doc.light_states()
    assert [s["id"] for s in states] == ["l1", *ids] and len(ids) == count
    if name == "three-point":
        key, fill, rim = (_azimuth_elevation(s["centre"], [3.0, 0.5, -1.0]) for s in states[1:])
        close(np.array(key), [45.0, 45.0], rtol=0, atol=1e-9)
        assert fill[0] < 0 and fill[1] < key[1]  # the other side, lower
        assert abs(rim[0]) > 90  # behind
        assert states[2]["intensity"] < states[1]["intensity"]  # the fill dimmer
    doc.undo()
    assert [s["id"] for s in doc.light_states()] == ["l1"]
    doc.redo()
    replaced = doc.apply_preset(name, eye, replace=True)
    assert [s["id"] for s in doc.light_states()] == replaced
    with pytest.raises(InputError, match="preset"):
        doc.apply_preset("disco", eye)
