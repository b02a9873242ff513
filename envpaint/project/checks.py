"""Semantic checks: what a schema cannot say about a schema-valid project.

Unique object names, stroke ids and light ids, known builtin meshes, an affine invertible
transform, a non-degenerate camera, path syntax, ``albedo + specular <= 1`` for the
analytic glossy materials, ``"gltf"`` materials only on glTF/GLB meshes, placed lights as
envpaint.lights accepts them, and in the composite settings at most one of tilt and
horizon and a target apart from the eye.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from envpaint.errors import InputError, ProjectError
from envpaint.filetypes import GLTF
from envpaint.lights.shapes import Light
from envpaint.project.messages import show
from envpaint.project.model import (
    BUILTIN_MESHES,
    BUILTIN_PREFIX,
    CameraSpec,
    CompositeSpec,
    LightSpec,
    MaterialSpec,
    Project,
)
from envpaint.project.paths import path_text_problem

_ENERGY_SLACK = 1e-9  # round-off allowed in albedo + specular <= 1, as in materials.analytic


def check_project(project: Project, source: Any) -> None:
    """Raise ProjectError naming the field of the first problem of a schema-valid project."""
    problem = None if project.composite is None else composite_problem(project.composite)
    problem = problem or _first_problem(project)
    if problem is not None:
        where, message = problem
        raise ProjectError(f"{where}: {message}", source)


def composite_problem(c: CompositeSpec) -> tuple[str, str] | None:
    """The composite settings' checks beyond the schema; returns (field, message)."""
    if not isinstance(c, CompositeSpec):
        return "composite", f"must be a CompositeSpec (got {type(c).__name__})"
    if problem := path_text_problem(c.plate):
        return "composite.plate", problem
    if c.tilt is not None and c.horizon is not None:
        return "composite", "give tilt or horizon, not both (both set the pitch)"
    if c.eye is not None and c.eye == c.target:
        return "composite.target", "must differ from composite.eye"
    return None


def _first_problem(p: Project) -> tuple[str, str] | None:
    names: dict[str, int] = {}
    for i, obj in enumerate(p.scene.objects):
        where = f"scene.objects[{i}]"
        if obj.name in names:
            first = f"scene.objects[{names[obj.name]}]"
            return f"{where}.name", f"duplicate name {show(obj.name)} (also {first})"
        names[obj.name] = i
        if obj.mesh.startswith(BUILTIN_PREFIX):
            if obj.mesh[len(BUILTIN_PREFIX):] not in BUILTIN_MESHES:
                known = ", ".join(BUILTIN_PREFIX + m for m in sorted(BUILTIN_MESHES))
                return f"{where}.mesh", f"unknown builtin mesh {show(obj.mesh)} (known: {known})"
        elif problem := path_text_problem(obj.mesh):
            return f"{where}.mesh", problem
        if obj.transform is not None and (problem := _transform_problem(obj.transform)):
            return f"{where}.transform", problem
        if material_problem := _material_problem(obj.material, obj.mesh):
            key, message = material_problem
            return f"{where}.material.{key}", message
    prior = p.lighting.prior
    if prior.type == "hdri" and (problem := path_text_problem(prior.path or "")):
        return "lighting.prior.path", problem
    if camera_problem := _camera_problem(p.camera):
        return camera_problem
    ids: dict[str, int] = {}
    for i, stroke in enumerate(p.strokes):
        if stroke.id in ids:
            first = f"strokes[{ids[stroke.id]}]"
            return f"strokes[{i}].id", f"duplicate id {show(stroke.id)} (also {first})"
        ids[stroke.id] = i
    return _lights_problem(p.lighting.lights)


def _lights_problem(lights: tuple[LightSpec, ...]) -> tuple[str, str] | None:
    """Unique ids, and each light as envpaint.lights.Light checks it (size, aspect,
    softness against its size, a non-zero centre)."""
    ids: dict[str, int] = {}
    for i, spec in enumerate(lights):
        where = f"lighting.lights[{i}]"
        if spec.id in ids:
            first = f"lighting.lights[{ids[spec.id]}]"
            return f"{where}.id", f"duplicate id {show(spec.id)} (also {first})"
        ids[spec.id] = i
        try:
            light_of(spec, where)
        except InputError as exc:
            field, _, message = str(exc).partition(": ")
            return field, message
    return None


def light_of(spec: LightSpec, where: str = "light") -> Light:
    """The light a project's entry describes (InputError naming ``where`` if bad)."""
    return Light(shape=spec.shape, centre=spec.centre, size=spec.size, aspect=spec.aspect,
                 rotation=spec.rotation, softness=spec.softness, colour=spec.colour,
                 intensity=spec.intensity, where=where)


def _material_problem(m: MaterialSpec, mesh: str) -> tuple[str, str] | None:
    """Per-type checks the schema cannot express; returns (field, message)."""
    glossy = m.type in ("phong", "blinn-phong", "ward")
    if glossy and m.albedo is not None and isinstance(m.specular, tuple):
        for c, (a, s) in enumerate(zip(m.albedo, m.specular, strict=True)):
            if not a + s <= 1 + _ENERGY_SLACK:
                return (f"specular[{c}]", f"albedo[{c}] + specular[{c}] must be <= 1 to conserve "
                        f"energy (got {a:.12g} + {s:.12g} = {a + s:.12g})")
    if m.type == "merl" and (problem := path_text_problem(m.path or "")):
        return "path", problem
    if m.type == "gltf" and not GLTF.accepts(mesh):
        return "type", (f'"gltf" needs a .glb or .gltf mesh, with the materials in it '
                        f"(the mesh is {show(mesh)})")
    return None


def _transform_problem(transform: tuple[float, ...]) -> str | None:
    m = np.asarray(transform, dtype=np.float64).reshape(4, 4)
    if not np.array_equal(m[3], [0.0, 0.0, 0.0, 1.0]):
        return "must be affine: its last row (row-major) must be [0, 0, 0, 1]"
    with np.errstate(all="ignore"):
        try:
            cond = float(np.linalg.cond(m[:3, :3]))
        except np.linalg.LinAlgError:
            cond = math.inf
    if not cond < 1e12:  # also catches NaN from overflow
        return "must be invertible (its 3x3 part is singular)"
    return None


def _unit(v: Iterable[float]) -> tuple[float, ...] | None:
    x, y, z = v
    n = math.hypot(x, y, z)
    return (x / n, y / n, z / n) if 0 < n < math.inf else None


def _camera_problem(c: CameraSpec) -> tuple[str, str] | None:
    forward = _unit(t - e for t, e in zip(c.target, c.eye, strict=True))
    if forward is None:
        return "camera.target", "must differ from camera.eye"
    up = _unit(c.up)
    if up is None:
        return "camera.up", "must not be zero"
    cross = np.cross(forward, up)
    if not float(np.linalg.norm(cross)) > 1e-6:
        return "camera.up", "must not be parallel to the view direction"
    return None

