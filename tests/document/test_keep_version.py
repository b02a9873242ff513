"""Ctrl+S: the Document keeps its saved design as a version on demand (issue 12, item 7)."""

from __future__ import annotations

import numpy as np

from envpaint.document import Document
from envpaint.precompute.cache import ArrayCache
from envpaint.project import list_versions
from tests.reliability.conftest import ball_project, ball_stroke


def test_keep_version_adds_the_saved_design_once(tmp_path):
    doc = Document.open(ball_project(tmp_path / "p"), cache=ArrayCache(tmp_path / "cache"))
    doc.add_stroke(ball_stroke(np.random.default_rng(5)))
    before = [v.strokes for v in list_versions(doc.path).versions]
    assert doc.keep_version()
    kept = list_versions(doc.path).versions
    assert [v.strokes for v in kept] == [1, *before]  # the design as saved, newest first
    assert kept[0].path.read_bytes() == doc.path.read_bytes()
    assert not doc.keep_version()  # the newest version holds it already
    doc.add_stroke(ball_stroke(np.random.default_rng(6)))  # the next save adds no duplicate
    assert [v.strokes for v in list_versions(doc.path).versions] == [1, *before]
