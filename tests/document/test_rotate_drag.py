"""The Document's rotate drag (issue 12, item 4): it carries the grabbed light to the cursor
by the smallest rotation, previews every cursor point, and commits one undo step."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from envpaint.document import Document
from envpaint.maths.rotation import euler_matrix
from envpaint.precompute.cache import ArrayCache
from tests.reliability.conftest import CENTRE, EYE, RADIUS, ball_project
from tests.tolerance import close, exact


@pytest.fixture
def doc(tmp_path) -> Document:
    d = Document.open(ball_project(tmp_path / "p"), cache=ArrayCache(tmp_path / "cache"))
    for colour, towards in (([2.0, 0.8, 0.3], [0.3, 0.4, 1.0]),
                           ([0.1, 0.15, 0.4], [-0.35, 0.1, 1.0])):
        d.add_stroke({"brush": "diffuse", "color": colour, "points": [_on_ball(towards)],
                      "radius": 0.15, "eye": EYE})
    return d


def _on_ball(towards: list[float]) -> list[float]:
    d = np.asarray(towards, float) / np.linalg.norm(towards)
    return [float(v) for v in CENTRE + RADIUS * d]


def _normal(doc: Document, point: list[float]) -> np.ndarray:
    return doc.design.scene.normals[doc.design.nearest_vertex(np.array(point))]


def _turn(doc: Document, start: np.ndarray) -> np.ndarray:
    return euler_matrix(doc.design.rotation) @ euler_matrix(start).T


def test_the_grabbed_colour_lands_under_the_cursor_in_one_undo_step(doc):
    grab, cursor = _on_ball([0.3, 0.4, 1.0]), _on_ball([-0.35, 0.1, 1.0])
    d, eye = doc.design, np.array(EYE)
    grabbed = d.colour_at(d.nearest_vertex(np.array(grab)), eye)
    under = d.colour_at(d.nearest_vertex(np.array(cursor)), eye)
    assert np.linalg.norm(under - grabbed) > 0.3 * np.linalg.norm(grabbed)  # a gap to close
    start, revision = d.rotation.copy(), doc.revision
    doc.drag_start(grab, EYE)
    for t in (0.3, 0.7, 1.0):  # every cursor point is previewed once, nothing is committed
        doc.drag_target([float(v) for v in np.add(grab, t * np.subtract(cursor, grab))])
        assert doc.dragging and doc.drag_steps() is not None
        assert not doc.dragging and doc.drag_steps() is None
        assert doc.revision == revision
    shown = d.rotation.copy()
    assert doc.drag_end()
    exact(d.rotation, shown)  # the release commits what was shown
    assert doc.revision == revision + 1
    landed = d.colour_at(d.nearest_vertex(np.array(cursor)), eye)
    # a Lambert ball's shading turns with its lights (up to the basis' rotation error)
    assert np.linalg.norm(landed - grabbed) < 0.05 * np.linalg.norm(grabbed), (landed, grabbed)
    doc.undo()
    exact(d.rotation, start)


@pytest.mark.parametrize("towards", [[0.28, 0.42, 1.0], [-0.35, 0.1, 1.0], [0.5, -0.3, 1.0]],
                         ids=["small", "across", "diagonal"])
def test_the_drag_turns_by_the_smallest_rotation_with_no_roll(doc, towards):
    grab = _on_ball([0.3, 0.4, 1.0])
    start = doc.design.rotation.copy()
    n0, n1 = _normal(doc, grab), _normal(doc, _on_ball(towards))
    doc.drag_start(grab, EYE)
    doc.drag_target(_on_ball([-0.6, 0.6, 1.0]))  # a detour: the path does not matter
    doc.drag_steps()
    doc.drag_end(_on_ball(towards))
    turn = _turn(doc, start)
    close(turn @ n0, n1, rtol=0, atol=1e-9)  # the grabbed light is carried there
    angle = np.degrees(np.linalg.norm(Rotation.from_matrix(turn).as_rotvec()))
    # a diffuse colour's grab direction is the normal: the turn is exactly n0 -> n1
    assert angle == pytest.approx(np.degrees(np.arccos(np.clip(n0 @ n1, -1, 1))), abs=1e-6)
    axis = np.cross(n0, n1)
    close(turn @ axis, axis, rtol=0, atol=1e-9)  # about n0 x n1: no roll
