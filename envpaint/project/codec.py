"""JSON values <-> the project's value objects, and the file's pretty layout.

``from_json`` builds a :class:`~envpaint.project.model.Project` from a schema-valid
document, filling in defaults; ``to_json`` is its inverse (fields a material, prior or
solver does not use, and unset composite fields, are left out); ``format_json`` writes
two-space indents with lists of scalars on one line. No checks here: see
:mod:`envpaint.project.schema` and :mod:`envpaint.project.checks`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import numbers
from collections.abc import Callable
from pathlib import Path
from typing import Any

from envpaint.lights.shapes import DEFAULT_ASPECT
from envpaint.project.model import (
    FORMAT,
    VERSION,
    CameraSpec,
    CompositeSpec,
    GroundSpec,
    LightingSpec,
    LightSpec,
    MaterialSpec,
    ObjectSpec,
    PriorSpec,
    Project,
    SceneSpec,
    SolverSpec,
    StrokeSpec,
    ViewSpec,
)
from envpaint.project.schema import STRICT_JSON

_INT_FIELDS = frozenset({"width", "height", "resolution", "basis", "samples", "bounces",
                         "antialias"})


def _convert(value: Any, integer: bool = False) -> Any:
    """JSON value -> dataclass value: lists become tuples, numbers float (or int)."""
    if isinstance(value, list):
        if all(type(v) is float for v in value):
            return tuple(value)  # fast path for points
        return tuple(_convert(v) for v in value)
    if value is None or isinstance(value, (bool, str)):
        return value
    return int(value) if integer else float(value)


def _build(cls: type, doc: dict[str, Any], **nested: Any) -> Any:
    kwargs = {
        k: nested[k](v) if k in nested else _convert(v, k in _INT_FIELDS) for k, v in doc.items()
    }
    return cls(**kwargs)


def _material(doc: dict[str, Any]) -> MaterialSpec:
    args = {k: _convert(v) for k, v in doc.items() if k != "type"}
    kind = doc["type"]  # one of MATERIAL_TYPES: the schema has checked it
    if kind == "ggx":
        metal = args.pop("kind", "dielectric") == "metal"
        return (MaterialSpec.ggx_metal if metal else MaterialSpec.ggx_dielectric)(**args)
    return _MATERIAL_CONSTRUCTORS[kind](**args)


_MATERIAL_CONSTRUCTORS: dict[str, Callable[..., MaterialSpec]] = {
    "lambert": MaterialSpec.lambert, "phong": MaterialSpec.phong,
    "blinn-phong": MaterialSpec.blinn_phong, "ward": MaterialSpec.ward,
    "merl": MaterialSpec.merl, "preset": MaterialSpec.preset,
    "roughplastic": MaterialSpec.roughplastic, "principled": MaterialSpec.principled,
    "gltf": MaterialSpec.gltf,
}  # ggx has two constructors, chosen by kind in _material


def _prior(doc: dict[str, Any]) -> PriorSpec:
    args = {k: _convert(v) for k, v in doc.items() if k != "type"}
    return (PriorSpec.hdri if doc["type"] == "hdri" else PriorSpec.constant)(**args)


def _light(doc: dict[str, Any]) -> LightSpec:
    """A placed light; a missing aspect is its shape's (a strip's is long and thin)."""
    spec = _build(LightSpec, doc)
    if "aspect" not in doc:
        spec = dataclasses.replace(spec, aspect=DEFAULT_ASPECT.get(spec.shape, 1.0))
    return spec


def from_json(doc: dict[str, Any], path: Path | None) -> Project:
    """Build a Project from a schema-valid document, filling in defaults."""

    def scene(d: dict[str, Any]) -> SceneSpec:
        objects = tuple(_build(ObjectSpec, o, material=_material) for o in d["objects"])
        ground = d.get("ground")
        return SceneSpec(objects, None if ground is None else _build(GroundSpec, ground))

    def lighting(d: dict[str, Any]) -> LightingSpec:
        return _build(LightingSpec, d, prior=_prior, solver=lambda s: _build(SolverSpec, s),
                      lights=lambda ls: tuple(_light(x) for x in ls))

    return Project(
        scene=scene(doc["scene"]) if "scene" in doc else SceneSpec.default(),
        camera=_build(CameraSpec, doc.get("camera", {})),
        lighting=lighting(doc.get("lighting", {})),
        strokes=tuple(_build(StrokeSpec, s) for s in doc.get("strokes", [])),
        composite=None if doc.get("composite") is None else build_composite(doc["composite"]),
        view=None if doc.get("view") is None else build_view(doc["view"]),
        path=path,
    )


_SPARSE = (MaterialSpec, PriorSpec, SolverSpec, CompositeSpec, StrokeSpec, LightSpec)  # None: "not
# used", "default" or "not given": left out


def jsonable(value: Any, integer: bool = False) -> Any:
    """Dataclass value -> JSON value: tuples become lists, numbers float unless ``integer``."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {
            f.name: jsonable(getattr(value, f.name), f.name in _INT_FIELDS)
            for f in dataclasses.fields(value)
            if not (isinstance(value, _SPARSE) and getattr(value, f.name) is None)
        }
    if isinstance(value, (tuple, list)):
        if all(type(v) is float for v in value):
            return list(value)  # fast path for points
        return [jsonable(v) for v in value]
    if value is None or isinstance(value, (bool, str, dict)):
        return value
    if isinstance(value, numbers.Integral) and integer:
        return int(value)
    if isinstance(value, numbers.Real):
        try:
            return float(value)
        except OverflowError:
            return math.inf  # reported by schema.check_values
    return value  # anything else is left for the schema to reject


def build_composite(doc: dict[str, Any]) -> CompositeSpec:
    """The settings of a schema-valid ``"composite"`` object."""
    return _build(CompositeSpec, doc)


def build_view(doc: dict[str, Any]) -> ViewSpec:
    """The view settings of a schema-valid ``"view"`` object."""
    return _build(ViewSpec, doc)


def composite_to_json(spec: CompositeSpec) -> dict[str, Any]:
    """The JSON object of composite settings (fields that are None are left out)."""
    return jsonable(spec)


def to_json(project: Project) -> dict[str, Any]:
    """The JSON document of a project (a new dict; values are not checked)."""
    body = jsonable(project)
    del body["path"]
    for optional in ("composite", "view"):
        if body[optional] is None:
            del body[optional]
    if not body["lighting"]["lights"]:
        del body["lighting"]["lights"]  # a project without lights is written as before
    return {"format": FORMAT, "version": VERSION, **body}


def format_json(value: Any, depth: int = 0) -> str:
    """Pretty JSON with two-space indents; lists of scalars stay on one line."""
    pad, end = "  " * (depth + 1), "  " * depth
    if isinstance(value, dict) and value:
        items = [f"{pad}{json.dumps(k, ensure_ascii=False)}: {format_json(v, depth + 1)}"
                 for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + end + "}"
    if isinstance(value, list) and any(isinstance(v, (dict, list)) for v in value):
        items = [pad + format_json(v, depth + 1) for v in value]
        return "[\n" + ",\n".join(items) + "\n" + end + "]"
    if isinstance(value, list) and all(type(v) is float for v in value):
        return "[" + ", ".join(map(repr, value)) + "]"  # fast path for points; json uses repr
    return STRICT_JSON.encode(value)  # scalars, and lists of scalars on one line
