"""The JSON Schema layer: the published schema, and checking a document against it.

The schema (``envpaint/schema/project.schema.json``) checks structure, types and ranges,
each material type against its own rule. Before it, :func:`validate_document` checks the
header (format, version) and that every number is finite and every string valid Unicode;
the strokes are checked one at a time after the rest, so the first bad one ends the check
and 100k points do not go through jsonschema (it takes seconds over them).
"""

from __future__ import annotations

import copy
import json
import math
from functools import cache
from importlib import resources
from typing import Any

import jsonschema

from envpaint.errors import ProjectError
from envpaint.project.messages import describe, field_path, show
from envpaint.project.model import FORMAT, VERSION

STRICT_JSON = json.JSONEncoder(ensure_ascii=False, allow_nan=False)  # no NaN/Infinity in JSON
STROKE = {"$ref": "#/$defs/stroke"}
COMPOSITE = {"$ref": "#/$defs/composite"}
VIEW = {"$ref": "#/$defs/view"}


def project_schema() -> dict[str, Any]:
    """The published JSON Schema (draft 2020-12) of the current format version, as a new dict."""
    return copy.deepcopy(_schema())


def validate_document(doc: Any, source: Any) -> None:
    """Header (format, version), then finite numbers, then the schema."""
    if not isinstance(doc, dict):
        raise ProjectError(f"(top level): must be an object (got {show(doc)})", source)
    if doc.get("format") != FORMAT:
        got = f"got {show(doc['format'])}" if "format" in doc else "missing"
        raise ProjectError(f'format: must be "{FORMAT}" ({got}): not an envpaint project', source)
    version = doc.get("version")
    if isinstance(version, float) and version.is_integer():
        version = int(version)
    if "version" not in doc or isinstance(version, bool) or not isinstance(version, int):
        got = f"got {show(version)}" if "version" in doc else "missing"
        raise ProjectError(f"version: must be an integer ({got})", source)
    if version > VERSION:
        raise ProjectError(
            f"version {show(version)} is newer than this envpaint supports ({VERSION})", source
        )
    if version < VERSION:
        raise ProjectError(f"version: unknown version {version} (expected {VERSION})", source)
    check_values(doc, source)
    strokes = doc.get("strokes")
    if not isinstance(strokes, list):
        strokes = []  # none, or not a list: the schema reports it with the rest
    head = {k: v for k, v in doc.items() if k != "strokes"} if strokes else doc
    try:  # the strokes one by one after the rest: the first bad one ends the check
        error = jsonschema.exceptions.best_match(_validator().iter_errors(head))
        if error is not None:
            raise ProjectError(describe(error), source)
        for i, stroke in enumerate(strokes):
            check_stroke(stroke, i, source)
    except RecursionError:
        raise ProjectError("nested too deeply", source) from None


def check_stroke(stroke: Any, index: int, source: Any) -> None:
    """Raise the best schema error of ``strokes[index]``, if it has one."""
    check_part(_thin_stroke(stroke), STROKE, ("strokes", index), source)


def check_part(value: Any, ref: dict[str, str], where: tuple[Any, ...], source: Any) -> None:
    """Raise the best error of ``value`` (found at ``where`` in a document) against the
    schema's definition ``ref``, if it has one."""
    errors = list(_validator().descend(value, ref))
    for error in errors:
        error.path.extendleft(reversed(where))
    if (error := jsonschema.exceptions.best_match(errors)) is not None:
        raise ProjectError(describe(error), source)


def check_values(doc: Any, source: Any, where: tuple[Any, ...] = ()) -> None:
    """Reject NaN/Infinity and strings that are not valid Unicode, naming the field
    (``where`` is the path of ``doc`` in the document)."""
    try:  # fast path, in C: the encoder raises on NaN/Infinity and on lone surrogates
        STRICT_JSON.encode(doc).encode("utf-8")
        return
    except (ValueError, TypeError, UnicodeEncodeError):
        pass  # find the field below; TypeError (not JSON at all) is left for the schema
    stack: list[tuple[Any, tuple[Any, ...]]] = [(doc, where)]
    while stack:
        value, where = stack.pop()
        if isinstance(value, float) and not math.isfinite(value):
            raise ProjectError(f"{field_path(where)}: must be a finite number (got {value})",
                               source)
        if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 2**1024:
            raise ProjectError(f"{field_path(where)}: must be a finite number (too large)",
                               source)
        if isinstance(value, str) and not _is_unicode(value):
            raise ProjectError(f"{field_path(where)}: not valid Unicode text", source)
        if isinstance(value, dict):
            for key, item in value.items():
                if not _is_unicode(key):
                    raise ProjectError(f"{field_path(where)}: a key is not valid Unicode text",
                                       source)
                stack.append((item, (*where, key)))
        elif isinstance(value, list):
            stack.extend((item, (*where, i)) for i, item in enumerate(value))


def _thin_stroke(stroke: Any) -> Any:
    """``stroke`` with its points cut to the first when all are plain number triples, for
    the schema's eyes only: jsonschema takes seconds over 100k points."""
    if isinstance(stroke, dict) and _plain_points(stroke.get("points")):
        return {**stroke, "points": stroke["points"][:1]}
    return stroke


def _plain_points(points: Any) -> bool:
    return isinstance(points, list) and all(
        type(p) is list and len(p) == 3 and all(type(x) in (int, float) for x in p)
        for p in points
    )


def _is_unicode(text: str) -> bool:
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:  # lone surrogates, e.g. from "\ud800"
        return False
    return True


@cache
def _schema() -> dict[str, Any]:
    text = resources.files("envpaint").joinpath("schema/project.schema.json").read_text("utf-8")
    return json.loads(text)


@cache
def _validator() -> jsonschema.Draft202012Validator:
    return jsonschema.Draft202012Validator(_schema())
