"""Reading a project: text in, a checked :class:`~envpaint.project.model.Project` out.

:func:`parse_project` is pure: it reads nothing but its argument and changes nothing.
:func:`load_project` reads a file and parses it. Every failure raises
:class:`~envpaint.errors.ProjectError` naming the field, e.g.
``project.json: strokes[2].radius: must be > 0 (got -1)``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from envpaint.errors import ProjectError
from envpaint.project import checks, codec, schema
from envpaint.project.model import MAX_BYTES, CompositeSpec, Project, ViewSpec


def parse_project(
    text: str | bytes, source: str | os.PathLike[str] | None = None, *, base_dir: Any = None
) -> Project:
    """Parse and validate a project file's contents.

    Parameters
    ----------
    text : str or bytes
        The JSON text; bytes must be UTF-8 (a BOM is allowed). At most 64 MiB.
    source : str or path, optional
        Named in error messages.
    base_dir : path, optional
        Folder that relative paths resolve against. The returned project's
        ``path`` is ``base_dir / name``, the name taken from ``source``
        (``project.json`` if there is none).

    Raises
    ------
    ProjectError
        On any malformed input, naming the field.
    """
    path = None
    if base_dir is not None:
        path = Path(base_dir) / (Path(source).name if source is not None else "project.json")
    return _parse(text, source, path)


def load_project(path: str | os.PathLike[str]) -> Project:
    """Read and validate the project file at ``path``."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            if os.fstat(f.fileno()).st_size > MAX_BYTES:
                raise ProjectError("file is larger than 64 MiB", path)
            data = f.read(MAX_BYTES + 1)
    except OSError as e:
        raise ProjectError(f"cannot read: {e.strerror or e}", path) from e
    return _parse(data, path, path)


def composite_from_json(doc: Any, source: Any = None) -> CompositeSpec:
    """Composite settings from the JSON value of a project's ``"composite"``, checked as
    in a project file (ProjectError naming the field, e.g. ``composite.tilt``)."""
    where = ("composite",)
    schema.check_values(doc, source, where)
    schema.check_part(doc, schema.COMPOSITE, where, source)
    spec = codec.build_composite(doc)
    if problem := checks.composite_problem(spec):
        raise ProjectError(f"{problem[0]}: {problem[1]}", source)
    return spec


def view_from_json(doc: Any, source: Any = None) -> ViewSpec:
    """View settings from the JSON value of a project's ``"view"``, checked as in a project
    file (ProjectError naming the field, e.g. ``view.exposure``)."""
    where = ("view",)
    schema.check_values(doc, source, where)
    schema.check_part(doc, schema.VIEW, where, source)
    return codec.build_view(doc)


def _parse(text: str | bytes, source: Any, path: Path | None) -> Project:
    doc = _load_json(text, source)
    schema.validate_document(doc, source)
    project = codec.from_json(doc, path)
    checks.check_project(project, source)
    return project


class _DuplicateKey(ValueError):
    pass


def _object(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKey(f"duplicate key {json.dumps(key)}")
        out[key] = value
    return out


def _load_json(text: str | bytes, source: Any) -> Any:
    if isinstance(text, (bytes, bytearray, memoryview)):
        if len(text) > MAX_BYTES:
            raise ProjectError("file is larger than 64 MiB", source)
        try:
            text = bytes(text).decode("utf-8-sig")
        except UnicodeDecodeError as e:
            raise ProjectError(f"not UTF-8 text (bad byte at offset {e.start})", source) from None
    elif not isinstance(text, str):
        raise ProjectError(f"expected str or bytes, got {type(text).__name__}", source)
    elif len(text) > MAX_BYTES:
        raise ProjectError("file is larger than 64 MiB", source)
    try:
        # NaN and Infinity are not JSON: let them through here so that check_values can
        # reject them with the field's path. Integers too long for a float become inf,
        # reported by check_values too.
        return json.loads(text, object_pairs_hook=_object, parse_constant=float,
                          parse_int=lambda s: int(s) if len(s) <= 300 else float(s))
    except json.JSONDecodeError as e:
        where = f"line {e.lineno}, column {e.colno}"
        raise ProjectError(f"not JSON: {e.msg} ({where})", source) from None
    except _DuplicateKey as e:
        raise ProjectError(f"not valid JSON: {e}", source) from None
    except RecursionError:
        raise ProjectError("not valid JSON: nested too deeply", source) from None

