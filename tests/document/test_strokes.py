"""Strokes as the artist edits them in a Document: names that never shift, strength, lock
and rename as undo steps, and a mesh change that moves strokes onto the new surface or
orphans them (kept, flagged, out of the solve, removable in one undoable step)."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from envpaint.attainment import attainment
from envpaint.document import Document
from envpaint.errors import InputError, StrokeError
from envpaint.precompute.cache import ArrayCache
from envpaint.project import load_project
from tests.reliability.conftest import CENTRE, EYE, RADIUS, ball_project
from tests.tolerance import exact


@pytest.fixture
def doc(tmp_path) -> Document:
    return Document.open(ball_project(tmp_path / "p"), cache=ArrayCache(tmp_path / "cache"))


def _dab(towards: list[float], color: list[float] | None = None) -> dict:
    d = np.asarray(towards, float) / np.linalg.norm(towards)
    return {"brush": "diffuse", "color": color or [0.6, 0.3, 0.2],
            "points": [[float(v) for v in CENTRE + RADIUS * d]], "radius": 0.15, "eye": EYE}


def _names(doc: Document) -> list[str | None]:
    return [s.name for s in doc.project.strokes]


def test_names_never_shift_and_a_rename_is_an_undo_step_kept_in_the_file(doc):
    ids = [doc.add_stroke(_dab([x, 0.3, 1.0])) for x in (-0.4, 0.0, 0.4)]
    assert _names(doc) == ["Stroke 1", "Stroke 2", "Stroke 3"]
    doc.remove_stroke(ids[1])
    doc.add_stroke(_dab([0.0, 0.6, 1.0]))
    assert _names(doc) == ["Stroke 1", "Stroke 3", "Stroke 4"]
    lights = doc.design.coefficients.copy()
    doc.update_stroke(ids[2], {"name": "rim light"})
    exact(doc.design.coefficients, lights)  # a name alone is not solved again
    saved = load_project(doc.path)
    assert [s.name for s in saved.strokes] == ["Stroke 1", "rim light", "Stroke 4"]
    assert [s.id for s in saved.strokes] == [ids[0], ids[2], "s4"]
    doc.undo()
    assert _names(doc) == ["Stroke 1", "Stroke 3", "Stroke 4"]
    with pytest.raises(StrokeError, match="name"):
        doc.update_stroke(ids[0], {"name": "  "})


def test_strength_and_lock_are_undoable_edits_that_solve_again(doc):
    a = doc.add_stroke(_dab([-0.3, 0.3, 1.0], [1.0, 0.1, 0.1]))
    doc.add_stroke(_dab([-0.2, 0.3, 1.0], [0.1, 0.1, 1.0]))  # pulls against the first
    before = doc.design.coefficients.copy()
    miss = attainment(doc.design)[a].miss
    doc.update_stroke(a, {"strength": 8.0})
    assert attainment(doc.design)[a].miss < miss
    doc.update_stroke(a, {"locked": True})
    assert load_project(doc.path).strokes[0].locked
    doc.undo()
    doc.undo()
    exact(doc.design.coefficients, before)
    assert doc.project.strokes[0].strength == 1.0 and not doc.project.strokes[0].locked


def _shift_ball(doc: Document, dx: float) -> None:
    settings = copy.deepcopy(doc.scene_settings())
    settings["objects"][0]["transform"][3] += dx  # row-major 4x4: x translation
    doc.set_scene(settings, confirmed=True)


def test_a_new_mesh_moves_near_strokes_and_orphans_far_ones(doc):
    # the ball moves 0.1 along x (extent 1.73: 2 % is 0.035): a point at direction d moves
    # by about 0.1 |d_x|, so the dabs facing the eye stay, those on the sides are left
    near = doc.add_stroke(_dab([0.05, 0.3, 1.0]))
    left = doc.add_stroke(_dab([-1.0, 0.2, 0.6]))
    right = doc.add_stroke(_dab([1.0, 0.2, 0.6]))
    painted = np.array(doc.project.strokes[0].points)
    _shift_ball(doc, 0.1)
    assert doc.orphaned() == [left, right]
    assert [s.id for s in doc.project.strokes] == [near, left, right]  # order kept
    placed = np.array(doc.project.strokes[0].points)
    assert 0 < np.abs(placed - painted).max() < 0.035
    assert set(doc.design.solver.keys) == {near}  # orphaned strokes are not solved
    assert [s.status for s in attainment(doc.design).strokes] == ["met", "orphaned",
                                                                   "orphaned"]
    saved = load_project(doc.path)
    assert [s.orphaned for s in saved.strokes] == [False, True, True]
    # the move tool places a stroke again: it is solved again
    doc.update_stroke(right, {"points": [_dab([0.9, 0.2, 0.9])["points"][0]]})
    doc.update_stroke(right, {"points": doc.project.strokes[2].points})
    assert doc.orphaned() == [left] and right in doc.design.solver.keys
    lights = doc.design.coefficients.copy()
    assert doc.remove_orphaned() == 1
    assert [s.id for s in doc.project.strokes] == [near, right]
    doc.undo()  # they come back, orphaned, and the lights are exactly as they were
    assert doc.orphaned() == [left]
    exact(doc.design.coefficients, lights)
    for _ in range(3):  # back before the mesh change: nothing is orphaned
        doc.undo()
    assert doc.orphaned() == [] and set(doc.design.solver.keys) == {near, left, right}
    with pytest.raises(InputError, match="no orphaned"):
        doc.remove_orphaned()


def test_a_new_material_keeps_the_strokes_where_they_are(doc):
    sid = doc.add_stroke(_dab([-1.0, 0.2, 0.6]))
    points = doc.project.strokes[0].points
    settings = copy.deepcopy(doc.scene_settings())
    settings["objects"][0]["material"] = {"type": "lambert", "albedo": [0.3, 0.6, 0.3]}
    doc.set_scene(settings, confirmed=True)
    assert doc.project.strokes[0].points == points and doc.orphaned() == []
    assert sid in doc.design.solver.keys
