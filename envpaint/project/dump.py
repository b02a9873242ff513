"""Writing a project: checked, stable, pretty JSON, saved atomically.

:func:`dump_project` validates a project as :func:`~envpaint.project.parse.parse_project`
would and returns its text; :func:`save_project` writes that text atomically, optionally
keeping the previous content as a version (:mod:`envpaint.io.history`).

Autosave writes the same strokes again and again, so strokes are validated and formatted
one at a time and the text of each valid one is memoised in a :class:`StrokeTexts`: an
autosave after one change costs one stroke's work, not the whole project's. The memo is
explicit: pass ``texts=`` to use your own, else the shared :data:`STROKE_TEXTS` is used.
"""

from __future__ import annotations

import dataclasses
import itertools
import os
from collections.abc import Iterable
from typing import Any

from envpaint.errors import ProjectError
from envpaint.io import history
from envpaint.io.atomic import write_atomic
from envpaint.project import checks, codec, schema
from envpaint.project.model import Project, StrokeSpec

_UNKNOWN = ""  # the memo has no entry (no stroke's text is empty)
_TUPLE, _FLOAT = {tuple}, {float}


class StrokeTexts:
    """The JSON text of strokes known to be valid, by stroke value (at most ``limit``;
    about 1 KiB each; the memo starts over when it is full).

    Only strokes whose every number is a plain float are kept: equal values of those
    types always write the same text (but for the sign of a zero), while
    ``True == 1 == 1.0`` write differently.
    """

    def __init__(self, limit: int = 20_000) -> None:
        self.limit = limit
        self._texts: dict[StrokeSpec, str | None] = {}  # None: known valid, not formatted yet

    def __len__(self) -> int:
        return len(self._texts)

    def __contains__(self, stroke: object) -> bool:
        return stroke in self._texts

    def remember_valid(self, strokes: Iterable[StrokeSpec]) -> None:
        """Strokes of a project just parsed are valid: its first save need not check them."""
        for stroke in strokes:
            if _plain_stroke(stroke) and stroke not in self._texts:
                self._put(stroke, None)

    def text(self, stroke: StrokeSpec, index: int, source: Any) -> str:
        """The JSON text of ``strokes[index]`` (formatted at its depth), once it is valid."""
        cacheable = _plain_stroke(stroke)
        known = self._texts.get(stroke, _UNKNOWN) if cacheable else _UNKNOWN
        if known is not None and known is not _UNKNOWN:
            return known
        doc = codec.jsonable(stroke)
        if known is _UNKNOWN:  # None: valid (it was loaded), only not formatted yet
            schema.check_values(doc, source, ("strokes", index))
            schema.check_stroke(doc, index, source)
        text = codec.format_json(doc, 2)
        if cacheable:
            self._put(stroke, text)
        return text

    def clear(self) -> None:
        self._texts.clear()

    def _put(self, stroke: StrokeSpec, text: str | None) -> None:
        if len(self._texts) >= self.limit and stroke not in self._texts:
            self._texts.clear()
        self._texts[stroke] = text


STROKE_TEXTS = StrokeTexts()
"""The memo :func:`dump_project` and :func:`save_project` use when given none."""


def dump_project(project: Project, *, texts: StrokeTexts | None = None) -> str:
    """Validate ``project`` and return it as stable, pretty JSON (ends with a newline).

    Each stroke's text comes from ``texts`` (default :data:`STROKE_TEXTS`) when it is
    known, else it is checked, formatted and remembered there.
    """
    if not isinstance(project, Project):
        raise ProjectError(f"expected a Project, got {type(project).__name__}")
    memo = STROKE_TEXTS if texts is None else texts
    strokes = project.strokes
    if type(strokes) is not tuple or not all(type(s) is StrokeSpec for s in strokes):
        return _dump_whole(project)  # odd values: leave every check to the schema
    head = codec.to_json(dataclasses.replace(project, strokes=()))
    schema.validate_document(head, project.path)
    stroke_texts = [memo.text(s, i, project.path) for i, s in enumerate(strokes)]
    checks.check_project(project, project.path)
    text = codec.format_json(head) + "\n"
    if not stroke_texts:
        return text
    # the one top-level line of the strokes: deeper keys are indented further, and
    # strings hold no raw newline
    empty = '\n  "strokes": []'
    if text.count(empty) != 1:  # cannot happen; never drop the strokes if it does
        return _dump_whole(project)
    return text.replace(empty, '\n  "strokes": [\n    ' + ",\n    ".join(stroke_texts) + "\n  ]")


def save_project(path: str | os.PathLike[str], project: Project, *,
                 keep_versions: int | None = None, texts: StrokeTexts | None = None) -> None:
    """Write ``project`` to ``path`` atomically.

    The text goes to a temporary file in the same folder, is fsynced and then
    renamed over ``path`` (``os.replace``); the folder is fsynced afterwards.
    On any failure the old file is untouched and the temporary file removed.

    With ``keep_versions=N`` the file's previous content is first kept in its history
    folder, which is pruned to the newest N versions (see :mod:`envpaint.io.history`).
    ``texts`` is the stroke memo (:func:`dump_project`).
    """
    data = dump_project(project, texts=texts).encode("utf-8")
    if keep_versions is None:
        write_atomic(path, data, error=ProjectError, verb="save")
    else:
        history.save_with_history(path, data, keep=keep_versions, error=ProjectError,
                                  verb="save")


def _dump_whole(project: Project) -> str:
    """``dump_project`` in one piece: the whole document through the schema at once."""
    doc = codec.to_json(project)
    schema.validate_document(doc, project.path)
    checks.check_project(project, project.path)
    return codec.format_json(doc) + "\n"


def _plain_stroke(s: StrokeSpec) -> bool:
    vectors = (s.color, s.eye, s.rotation, s.points)
    return (type(s.id) is str and type(s.brush) is str and type(s.hidden) is bool
            and type(s.strength) is float and type(s.locked) is bool
            and (s.name is None or type(s.name) is str) and type(s.orphaned) is bool
            and type(s.radius) is float and {*map(type, vectors)} == _TUPLE
            and {*map(type, s.points)} <= _TUPLE
            and {*map(type, itertools.chain(s.color, s.eye, s.rotation, *s.points))} <= _FLOAT)
