"""The Document without a server: exact undo and redo, autosave with kept versions,
previews that never touch the committed design, the rotate drag as one undo step, and a
change whose save fails rolled back."""

from __future__ import annotations

import numpy as np
import pytest

from envpaint.document import Document
from envpaint.precompute.cache import ArrayCache
from envpaint.project import list_versions, load_project
from tests.reliability.conftest import CENTRE, EYE, RADIUS, ball_project, ball_stroke
from tests.tolerance import exact


@pytest.fixture
def doc(tmp_path) -> Document:
    return Document.open(ball_project(tmp_path / "p"), cache=ArrayCache(tmp_path / "cache"),
                         keep_versions=3)


def _on_ball(towards: list[float]) -> list[float]:
    d = np.asarray(towards, float) / np.linalg.norm(towards)
    return [float(v) for v in CENTRE + RADIUS * d]


def test_undo_and_redo_are_exact_and_every_change_is_saved(doc):
    rng = np.random.default_rng(1)
    seen = [doc.design.coefficients.copy()]
    ids = []
    for _ in range(4):
        ids.append(doc.add_stroke(ball_stroke(rng)))
        seen.append(doc.design.coefficients.copy())
        assert [s.id for s in load_project(doc.path).strokes] == ids  # saved on return
    doc.remove_stroke(ids[0])  # an undo adds it back last: a solve in another order
    doc.update_stroke(ids[1], {"color": [0.9, 0.1, 0.1]})
    doc.undo()
    doc.undo()
    exact(doc.design.coefficients, seen[4])
    for k in (3, 2, 1):
        doc.undo()
        exact(doc.design.coefficients, seen[k])
        assert [s.id for s in load_project(doc.path).strokes] == ids[:k]
    doc.redo()
    exact(doc.design.coefficients, seen[2])
    assert doc.can_undo and doc.can_redo and doc.revision == 12
    # 12 saves after the first: the newest 3 earlier contents are kept
    assert [v.strokes for v in list_versions(doc.path).versions] == [1, 2, 3]


def test_a_preview_leaves_the_committed_design_and_its_file_alone(doc):
    rng = np.random.default_rng(2)
    sid = doc.add_stroke(ball_stroke(rng))
    committed, saved, revision = doc.design.coefficients.copy(), doc.path.read_bytes(), \
        doc.revision
    doc.preview(ball_stroke(rng))
    assert not np.allclose(doc.design.coefficients, committed)
    doc.preview(ball_stroke(rng), replaces=sid)  # another stroke: the first overlay goes
    assert doc.previewing and doc.path.read_bytes() == saved and doc.revision == revision
    assert [s.id for s in doc.project.strokes] == [sid]
    doc.clear_preview()
    exact(doc.design.coefficients, committed)
    assert list(doc.design.strokes) == [sid]
    doc.preview(ball_stroke(rng))
    doc.set_prior([0.2, 0.2, 0.2])  # an edit settles the preview first
    assert list(doc.design.strokes) == [sid] and not doc.previewing
    assert [s.id for s in load_project(doc.path).strokes] == [sid]


def test_a_rotate_drag_is_one_undo_step(doc):
    doc.add_stroke({"brush": "diffuse", "color": [1.0, 0.3, 0.1],
                    "points": [_on_ball([0.3, 0.4, 1.0])], "radius": 0.2, "eye": EYE})
    start, revision = doc.design.rotation.copy(), doc.revision
    doc.drag_start(_on_ball([0.3, 0.4, 1.0]), EYE)
    doc.drag_target(_on_ball([-0.3, 0.2, 1.0]))
    frames = 0
    while doc.drag_steps(0.01) is not None:
        frames += 1
        assert doc.revision == revision  # iterating commits nothing
    assert frames >= 1
    assert doc.drag_end()
    assert doc.revision == revision + 1 and np.abs(doc.design.rotation - start).max() > 1e-3
    assert load_project(doc.path).lighting.rotation == tuple(doc.design.rotation)
    doc.undo()
    exact(doc.design.rotation, start)


def test_a_change_whose_save_fails_is_rolled_back(doc, monkeypatch):
    rng = np.random.default_rng(3)
    doc.add_stroke(ball_stroke(rng))
    before = doc.design.coefficients.copy(), doc.path.read_bytes(), doc.revision, \
        doc.project, doc.can_redo

    def fail(*_args, **_kwargs):
        raise OSError("disk full")

    monkeypatch.setattr("envpaint.document.core.save_project", fail)
    with pytest.raises(OSError):
        doc.add_stroke(ball_stroke(rng))
    with pytest.raises(OSError):
        doc.undo()
    coefficients, *rest = before
    exact(doc.design.coefficients, coefficients)
    assert [doc.path.read_bytes(), doc.revision, doc.project, doc.can_redo] == rest
