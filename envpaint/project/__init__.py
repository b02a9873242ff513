"""Versioned JSON project files: everything a design needs, in one file.

A project holds the scene (meshes, materials, ground), the camera, the lighting settings,
the painted strokes in world space and the optional compositing settings. The format is
documented in ``docs/project-format.md``; its JSON Schema ships as
``envpaint/schema/project.schema.json``. One module per job:

- ``model``: the frozen value objects (:class:`Project`, :class:`MaterialSpec`, ...);
- ``parse``: text in, a checked Project out (:func:`parse_project` is pure);
- ``dump``: a Project to stable pretty JSON, saved atomically, with its stroke memo;
- ``schema``: the published schema and the checks against it;
- ``checks``: what a schema cannot say (unique ids, invertible transforms, ...);
- ``paths``: path security (:func:`resolve_path`, :func:`check_paths`);
- ``codec``: JSON values <-> the value objects, and the file's layout;
- ``messages``: one readable line per problem, naming the field;
- ``versions``: the kept versions of a saved project.

Validation has two layers: the schema checks structure, types and ranges; the hand checks
cover the rest. Every failure raises :class:`~envpaint.errors.ProjectError` naming the
field, e.g. ``project.json: strokes[2].radius: must be > 0 (got -1)``.
"""

from envpaint.project.codec import composite_to_json
from envpaint.project.dump import STROKE_TEXTS, StrokeTexts, dump_project, save_project
from envpaint.project.model import (
    BACKDROPS,
    BUILTIN_MESHES,
    FORMAT,
    MATERIAL_PRESETS,
    MATERIAL_TYPES,
    MAX_ANTIALIAS,
    MAX_BYTES,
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
from envpaint.project.parse import (
    composite_from_json,
    load_project,
    parse_project,
    view_from_json,
)
from envpaint.project.paths import check_paths, resolve_path
from envpaint.project.schema import project_schema
from envpaint.project.versions import History, Version, list_versions, restore_version

__all__ = [
    "BACKDROPS", "BUILTIN_MESHES", "FORMAT", "MATERIAL_PRESETS", "MATERIAL_TYPES",
    "MAX_ANTIALIAS", "MAX_BYTES", "STROKE_TEXTS", "VERSION",
    "CameraSpec", "CompositeSpec", "GroundSpec", "History", "LightSpec", "LightingSpec",
    "MaterialSpec", "ObjectSpec", "PriorSpec", "Project", "SceneSpec", "SolverSpec", "StrokeSpec",
    "StrokeTexts", "Version", "ViewSpec",
    "check_paths", "composite_from_json", "composite_to_json", "dump_project",
    "list_versions", "load_project", "parse_project", "project_schema", "resolve_path",
    "restore_version", "save_project", "view_from_json",
]
