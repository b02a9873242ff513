"""The ``"composite"`` settings of a project file, and reading them.

    "composite": {
      "plate": "photos/street.jpg",     # the background photo, relative to the project folder
      "fov_y": 40.0,                    # vertical field of view of the photo, degrees
      "tilt": 12.0,                     # camera pitch, degrees down (or "horizon": 0.35)
      "eye": [0, 1.2, 3.2], "target": [0, 0.45, 0],
      "shadow_catcher": true,           # the ground darkens the photo where the object shadows it
      "antialias": 2                    # 2 x 2 rays per pixel
    }

Only ``plate`` is required; ``fov_y``, ``eye`` and ``target`` default to the project's camera,
and the render resolution is always the plate's. ``tilt`` and ``horizon`` are two ways of
giving the camera pitch (at most one); without either, the pitch is the one of eye -> target.

:func:`composite_from_json` / :func:`composite_to_json` are the parse and dump that
``envpaint.io.project`` uses for its optional ``composite`` field. Until that field exists,
:func:`load_composite_project` reads the key from the raw JSON itself.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from envpaint.errors import ProjectError

if TYPE_CHECKING:
    from envpaint.io.project import Project

Vec3 = tuple[float, float, float]
MAX_ANTIALIAS = 4

COMPOSITE_SCHEMA: dict[str, Any] = {
    "title": "CompositeSpec",
    "description": "Compositing into a photograph (docs/compositing.md). Only plate is "
    "required; tilt and horizon may not both be given (checked by envpaint.composite.spec).",
    "type": "object",
    "additionalProperties": False,
    "required": ["plate"],
    "properties": {
        "plate": {"description": "The background photo (.png, .jpg, .exr, .hdr), relative to "
                  "the project file's folder.", "type": "string", "minLength": 1},
        "fov_y": {"description": "Vertical field of view of the photo, degrees; default: "
                  "camera.fov_y.", "type": "number", "exclusiveMinimum": 0,
                  "exclusiveMaximum": 180},
        "tilt": {"description": "Camera pitch, degrees below the horizontal.", "type": "number",
                 "exclusiveMinimum": -90, "exclusiveMaximum": 90},
        "horizon": {"description": "Row of the horizon as a fraction of the plate height from "
                    "the top (0.5: a level camera); another way to give the pitch.",
                    "type": "number"},
        "eye": {"description": "Camera position; default: camera.eye.", "type": "array",
                "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
        "target": {"description": "Point looked at (its azimuth, and its pitch unless tilt or "
                   "horizon is given); default: camera.target.", "type": "array",
                   "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
        "shadow_catcher": {"description": "The ground darkens the photo by the object's "
                           "shadow; false: the ground is not drawn.", "type": "boolean",
                           "default": True},
        "antialias": {"description": "Rays per pixel along each side.", "type": "integer",
                      "minimum": 1, "maximum": MAX_ANTIALIAS, "default": 2},
    },
}
"""The JSON Schema of the ``composite`` object (``$defs/composite`` of the project schema)."""


@dataclass(frozen=True)
class CompositeSpec:
    """Compositing settings; None means "take it from the project's camera" (fov_y, eye,
    target) or "not given" (tilt, horizon)."""

    plate: str
    fov_y: float | None = None
    tilt: float | None = None
    horizon: float | None = None
    eye: Vec3 | None = None
    target: Vec3 | None = None
    shadow_catcher: bool = True
    antialias: int = 2


_FIELDS = tuple(f.name for f in dataclasses.fields(CompositeSpec))


def composite_from_json(doc: Any, source: Any = None) -> CompositeSpec:
    """A CompositeSpec from the JSON value of ``"composite"``; ProjectError naming the field."""
    if not isinstance(doc, dict):
        raise ProjectError(f"composite: must be an object (got {_show(doc)})", source)
    for key in doc:
        if key not in _FIELDS:
            raise ProjectError(f"composite.{key}: unknown field (known: {', '.join(_FIELDS)})",
                               source)
    if "plate" not in doc:
        raise ProjectError("composite.plate: required field is missing", source)
    values: dict[str, Any] = {"plate": _plate(doc["plate"], source)}
    ranges = {"fov_y": (0.0, 180.0, "degrees"), "tilt": (-90.0, 90.0, "degrees"),
              "horizon": (-math.inf, math.inf, "")}
    for name, (lo, hi, unit) in ranges.items():
        if name in doc:
            values[name] = _number(name, doc[name], lo, hi, unit, source)
    if "tilt" in values and "horizon" in values:
        raise ProjectError("composite: give tilt or horizon, not both (both set the pitch)",
                           source)
    for name in ("eye", "target"):
        if name in doc:
            values[name] = _vec3(name, doc[name], source)
    if values.get("eye") is not None and values.get("eye") == values.get("target"):
        raise ProjectError("composite.target: must differ from composite.eye", source)
    if "shadow_catcher" in doc:
        if not isinstance(doc["shadow_catcher"], bool):
            raise ProjectError(f"composite.shadow_catcher: must be true or false "
                               f"(got {_show(doc['shadow_catcher'])})", source)
        values["shadow_catcher"] = doc["shadow_catcher"]
    if "antialias" in doc:
        values["antialias"] = _antialias(doc["antialias"], source)
    return CompositeSpec(**values)


def composite_to_json(spec: CompositeSpec) -> dict[str, Any]:
    """The JSON object of a CompositeSpec (fields that are None are left out)."""
    out: dict[str, Any] = {}
    for name in _FIELDS:
        value = getattr(spec, name)
        if value is None:
            continue
        if isinstance(value, tuple):
            value = [float(v) for v in value]
        elif isinstance(value, float):
            value = float(value)
        out[name] = value
    return out


def composite_settings(project_path: str | os.PathLike[str]) -> CompositeSpec | None:
    """The ``"composite"`` settings of a project file (None if it has none)."""
    doc = _read_document(Path(project_path))
    raw = doc.get("composite")
    return None if raw is None else composite_from_json(raw, project_path)


def load_composite_project(path: str | os.PathLike[str]) -> tuple[Project, CompositeSpec]:
    """The project (validated by ``envpaint.io.project``) and its composite settings.

    Raises ProjectError if the file is not a valid project or has no ``"composite"``.
    """
    from envpaint.io.project import Project, load_project, parse_project, project_schema

    path = Path(path)
    spec: CompositeSpec | None
    if _project_knows_composite(Project, project_schema()):
        project = load_project(path)
        spec = getattr(project, "composite", None)
    else:  # the project format does not have the key yet: read it here, parse the rest
        doc = _read_document(path)
        raw = doc.pop("composite", None)
        project = parse_project(json.dumps(doc), path, base_dir=path.parent)
        spec = None if raw is None else composite_from_json(raw, path)
    if spec is None:
        raise ProjectError('composite: missing: add a "composite" object with at least '
                           '"plate" (see docs/compositing.md)', path)
    return project, spec


def _project_knows_composite(project_cls: type, schema: dict[str, Any]) -> bool:
    names = {f.name for f in dataclasses.fields(project_cls)}
    return "composite" in names and "composite" in schema.get("properties", {})


def _read_document(path: Path) -> dict[str, Any]:
    """The project file's top-level object; a file that is not JSON gets the project
    loader's own error message."""
    from envpaint.io.project import MAX_BYTES, parse_project

    try:
        with open(path, "rb") as f:
            data = f.read(MAX_BYTES + 1)
    except OSError as e:
        raise ProjectError(f"cannot read: {e.strerror or e}", path) from None
    try:
        doc = json.loads(data.decode("utf-8-sig"), object_pairs_hook=_unique_keys,
                         parse_constant=float)
        if len(data) > MAX_BYTES or not isinstance(doc, dict):
            raise ValueError
    except (ValueError, RecursionError):  # JSONDecodeError and UnicodeDecodeError included
        parse_project(data, path, base_dir=path.parent)  # raises its one-line message
        raise ProjectError("not a valid project file", path) from None
    return doc


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out = dict(pairs)
    if len(out) != len(pairs):
        raise ValueError("duplicate key")
    return out


def _plate(value: Any, source: Any) -> str:
    if not isinstance(value, str) or not value:
        raise ProjectError(f"composite.plate: must be a non-empty path (got {_show(value)})",
                           source)
    if "\0" in value or "\\" in value:
        raise ProjectError("composite.plate: must use '/' as the separator and no NUL "
                           "character", source)
    return value


def _number(name: str, value: Any, lo: float, hi: float, unit: str, source: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ProjectError(f"composite.{name}: must be a number (got {_show(value)})", source)
    x = float(value)
    if not math.isfinite(x):
        raise ProjectError(f"composite.{name}: must be a finite number (got {value})", source)
    if not lo < x < hi:
        raise ProjectError(f"composite.{name}: must be between {lo:g} and {hi:g} {unit}, "
                           f"exclusive (got {x:g})", source)
    return x


def _vec3(name: str, value: Any, source: Any) -> Vec3:
    ok = isinstance(value, list) and len(value) == 3 and all(
        isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
        for v in value)
    if not ok:
        raise ProjectError(f"composite.{name}: must be three finite numbers "
                           f"(got {_show(value)})", source)
    return (float(value[0]), float(value[1]), float(value[2]))


def _antialias(value: Any, source: Any) -> int:
    whole = isinstance(value, int | float) and not isinstance(value, bool) and \
        math.isfinite(value) and float(value).is_integer()
    if not whole or not 1 <= value <= MAX_ANTIALIAS:
        raise ProjectError(f"composite.antialias: must be an integer from 1 to "
                           f"{MAX_ANTIALIAS} (got {_show(value)})", source)
    return int(value)


def _show(value: Any) -> str:
    try:
        text = json.dumps(value)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."
