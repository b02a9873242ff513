"""The view settings a user sets are the project's (saved, kept by undo and restore), a new
design starts empty, and the bundled example opens as a fresh copy."""

from __future__ import annotations

import json

import pytest

from envpaint.document import Document, document_path
from envpaint.errors import InputError, ProjectError
from envpaint.precompute.cache import ArrayCache
from envpaint.project import ViewSpec, load_project
from envpaint.workflow import example_project_path
from tests.reliability.conftest import ball_project, ball_stroke


@pytest.fixture
def doc(tmp_path) -> Document:
    return Document.open(ball_project(tmp_path / "p"), cache=ArrayCache(tmp_path / "cache"),
                         keep_versions=3)


def test_the_view_is_saved_and_undo_keeps_it(doc):
    import numpy as np

    assert doc.project.view is None  # none saved: the page chooses one
    doc.add_stroke(ball_stroke(np.random.default_rng(3)))
    doc.set_view({"exposure": -1.5})
    assert load_project(doc.path).view == ViewSpec(exposure=-1.5, backdrop="env")
    doc.set_view({"backdrop": "grey"})  # the fields given; the others stay
    assert load_project(doc.path).view == ViewSpec(exposure=-1.5, backdrop="grey")
    doc.undo()  # undoes the stroke, not the view
    assert not doc.project.strokes and doc.project.view == ViewSpec(-1.5, "grey")
    revision, saved = doc.revision, doc.path.read_bytes()
    for bad, field in (({"exposure": 11}, "view.exposure"), ({"backdrop": "pink"},
                                                               "view.backdrop")):
        with pytest.raises(ProjectError, match=field):
            doc.set_view(bad)
    assert doc.revision == revision and doc.path.read_bytes() == saved


def test_a_new_design_is_empty_and_the_example_opens_fresh(tmp_path):
    untitled = document_path(None, str(tmp_path / "home"))
    example = load_project(example_project_path())
    new = load_project(untitled)
    assert new.strokes == () and example.strokes
    assert (new.scene, new.lighting) == (example.scene, example.lighting)

    path = document_path(None, str(tmp_path / "home"), example=True)
    assert path.name == "example.json" and load_project(path) == example
    doc = json.loads(path.read_text())
    doc["strokes"] = []
    path.write_text(json.dumps(doc))  # the user's edits to it ...
    again = document_path(None, str(tmp_path / "home"), example=True)
    assert load_project(again) == example  # ... a fresh copy, the edit kept as a version
    from envpaint.project import list_versions

    assert [v.strokes for v in list_versions(again).versions][:1] == [0]
    with pytest.raises(InputError, match="--example"):
        document_path(str(untitled), None, example=True)


def test_open_example_continues_in_a_fresh_copy(doc):
    doc.set_view({"exposure": 2.0})
    doc.open_example()
    assert doc.path.name == "example.json" and doc.path.parent == doc.folder
    assert doc.project == load_project(example_project_path())
    assert not doc.can_undo
