"""Versioned JSON project files: everything a design needs, in one file.

A project holds the scene (meshes, materials, ground), the camera, the lighting
settings and the painted strokes in world space. :func:`parse_project` is pure
(text in, :class:`Project` out); :func:`load_project` and :func:`save_project`
are thin file wrappers, and saving is atomic. The format is documented in
``docs/project-format.md``; its JSON Schema ships as
``envpaint/schema/project.schema.json``.

Validation has two layers. The schema checks structure, types and ranges (each
material type against its own rule); the hand checks in :func:`_check_project`
cover what a schema cannot say (unique ids, known builtin meshes, an invertible
transform, a non-degenerate camera, path syntax, ``albedo + specular <= 1`` for
the analytic glossy materials, ``"gltf"`` materials only on glTF/GLB meshes).
Every failure raises :class:`~envpaint.errors.ProjectError` naming the field,
e.g. ``project.json: strokes[2].radius: must be > 0 (got -1)``.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import json
import math
import numbers
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from pathlib import Path, PurePosixPath, PureWindowsPath
from typing import Any

import jsonschema
import numpy as np

from envpaint.composite.spec import CompositeSpec, composite_from_json, composite_to_json
from envpaint.errors import ProjectError
from envpaint.io import history
from envpaint.io.atomic import write_atomic

FORMAT = "envpaint-project"
VERSION = 1
MAX_BYTES = 64 * 1024 * 1024
BUILTIN_PREFIX = "builtin:"
BUILTIN_MESHES = frozenset({"bunny"})

__all__ = [
    "BUILTIN_MESHES", "FORMAT", "MATERIAL_PRESETS", "MATERIAL_TYPES", "MAX_BYTES", "VERSION",
    "CameraSpec", "GroundSpec",
    "LightingSpec", "MaterialSpec", "ObjectSpec", "PriorSpec", "Project", "SceneSpec",
    "SolverSpec", "StrokeSpec", "dump_project", "load_project", "parse_project",
    "project_schema", "resolve_path", "save_project",
]

Vec3 = tuple[float, float, float]
RGB = tuple[float, float, float]
_GREY: RGB = (0.8, 0.8, 0.8)
_HALF: RGB = (0.5, 0.5, 0.5)
MATERIAL_TYPES = (
    "lambert", "ggx", "phong", "blinn-phong", "ward", "merl", "preset", "roughplastic",
    "principled", "gltf",
)
"""Every ``MaterialSpec.type``, in the order of the schema's enum."""
MATERIAL_PRESETS = ("plastic", "rough-metal", "gold-paint", "aluminium-bronze")
"""The names a ``"preset"`` material may have (``envpaint.materials.presets``)."""
_GLTF_SUFFIXES = (".glb", ".gltf")  # mesh endings (any case) that a "gltf" material needs
_ENERGY_SLACK = 1e-9  # round-off allowed in albedo + specular <= 1, as in materials.analytic
_INT_FIELDS = frozenset({"width", "height", "resolution", "basis", "samples"})
_STRICT = json.JSONEncoder(ensure_ascii=False, allow_nan=False)  # no NaN/Infinity in JSON

# ----------------------------------------------------------------------------- value objects


@dataclass(frozen=True)
class MaterialSpec:
    """A surface BRDF. Fields a type does not use are None (and are left out of the JSON).

    Use the constructors, one per type (two for ggx): :meth:`lambert`,
    :meth:`ggx_dielectric`, :meth:`ggx_metal`, :meth:`phong`, :meth:`blinn_phong`,
    :meth:`ward`, :meth:`merl`, :meth:`preset`, :meth:`roughplastic`, :meth:`principled`,
    :meth:`gltf`.
    A new type adds a constructor, its fields here, its name to :data:`MATERIAL_TYPES`
    and a ``material<Type>`` entry in the schema; validation is per type.

    Attributes
    ----------
    type : one of :data:`MATERIAL_TYPES`
    albedo : (r, g, b) in [0, 1], linear
        Diffuse colour (lambert), the diffuse base under the coat (ggx dielectric), the
        Lambertian part (phong, blinn-phong, ward), Mitsuba's ``diffuse_reflectance``
        (roughplastic) or its ``base_color`` (principled).
    alpha : float in (0, 1]
        Roughness: GGX alpha in Mitsuba's convention (ggx, roughplastic), or Ward's
        alpha, the RMS slope (ward).
    kind : "dielectric" | "metal"
        ggx only.
    ior : float > 1
        Index of refraction of a ggx dielectric or a roughplastic.
    f0 : (r, g, b) in [0, 1]
        Schlick F0 of a ggx metal.
    specular : (r, g, b) in [0, 1], or a number in [0, 1] (principled)
        Weight of the glossy lobe (phong, blinn-phong, ward); ``albedo + specular <= 1``
        per channel. For principled, Mitsuba's scalar ``specular`` (0.5: IOR 1.5).
    metallic, roughness : float in [0, 1]
        Mitsuba's principled ``metallic`` and ``roughness`` (alpha = roughness^2).
    exponent : float > 0
        Phong / Blinn-Phong exponent.
    path : str
        A MERL binary BRDF file, relative to the project folder (merl).
    name : str
        One of :data:`MATERIAL_PRESETS` (preset).
    """

    type: str
    albedo: RGB | None = None
    alpha: float | None = None
    kind: str | None = None
    ior: float | None = None
    f0: RGB | None = None
    specular: RGB | float | None = None
    exponent: float | None = None
    path: str | None = None
    name: str | None = None
    metallic: float | None = None
    roughness: float | None = None

    @classmethod
    def lambert(cls, albedo: RGB = _GREY) -> MaterialSpec:
        """A Lambertian (ideal diffuse) material."""
        return cls("lambert", albedo=albedo)

    @classmethod
    def ggx_dielectric(
        cls, alpha: float, albedo: RGB = _GREY, ior: float = 1.5
    ) -> MaterialSpec:
        """A GGX-coated diffuse base (plastic-like)."""
        return cls("ggx", albedo=albedo, alpha=alpha, kind="dielectric", ior=ior)

    @classmethod
    def ggx_metal(cls, alpha: float, f0: RGB) -> MaterialSpec:
        """A GGX conductor with Schlick Fresnel ``f0``."""
        return cls("ggx", alpha=alpha, kind="metal", f0=f0)

    @classmethod
    def phong(cls, specular: RGB, exponent: float, albedo: RGB = _HALF) -> MaterialSpec:
        """Energy-normalised (modified) Phong: a Lambertian ``albedo`` plus ``specular``
        times a Phong lobe of ``exponent``."""
        return cls("phong", albedo=albedo, specular=specular, exponent=exponent)

    @classmethod
    def blinn_phong(cls, specular: RGB, exponent: float, albedo: RGB = _HALF) -> MaterialSpec:
        """Normalised Blinn-Phong: a Lambertian ``albedo`` plus ``specular`` times a
        Blinn-Phong lobe of ``exponent``."""
        return cls("blinn-phong", albedo=albedo, specular=specular, exponent=exponent)

    @classmethod
    def ward(cls, specular: RGB, alpha: float, albedo: RGB = _HALF) -> MaterialSpec:
        """Isotropic Ward: a Lambertian ``albedo`` plus ``specular`` times a Ward lobe of
        roughness ``alpha``."""
        return cls("ward", albedo=albedo, alpha=alpha, specular=specular)

    @classmethod
    def merl(cls, path: str) -> MaterialSpec:
        """A measured BRDF: the MERL binary file at ``path`` (relative to the project folder)."""
        return cls("merl", path=path)

    @classmethod
    def preset(cls, name: str) -> MaterialSpec:
        """One of envpaint's named materials, :data:`MATERIAL_PRESETS`."""
        return cls("preset", name=name)

    @classmethod
    def roughplastic(cls, alpha: float, albedo: RGB = _HALF, ior: float = 1.49) -> MaterialSpec:
        """Mitsuba 3's ``roughplastic`` (GGX): ``albedo`` is its ``diffuse_reflectance``,
        ``ior`` its ``int_ior`` (1.49, polypropylene, as in Mitsuba)."""
        return cls("roughplastic", albedo=albedo, alpha=alpha, ior=ior)

    @classmethod
    def principled(cls, albedo: RGB = _HALF, metallic: float = 0.0, roughness: float = 0.5,
                   specular: float = 0.5) -> MaterialSpec:
        """Mitsuba 3's ``principled`` BSDF with ``base_color`` = ``albedo``, ``metallic``,
        ``roughness`` and ``specular`` (its other parameters at their defaults); the
        defaults are Mitsuba's."""
        return cls("principled", albedo=albedo, metallic=metallic, roughness=roughness,
                   specular=specular)

    @classmethod
    def gltf(cls) -> MaterialSpec:
        """The materials stored in the object's glTF/GLB file (its mesh must be one)."""
        return cls("gltf")


@dataclass(frozen=True)
class ObjectSpec:
    """One mesh in the scene.

    ``mesh`` is ``"builtin:bunny"`` or a path relative to the project folder
    (see :func:`resolve_path`). ``transform`` is the row-major 4x4
    object-to-world matrix as 16 floats, or None for the identity.
    """

    name: str
    mesh: str
    material: MaterialSpec = field(default_factory=MaterialSpec.lambert)
    transform: tuple[float, ...] | None = None


@dataclass(frozen=True)
class GroundSpec:
    """A square ground plane at y = 0 that catches shadows.

    ``size`` is the edge length in world units, ``resolution`` the grid
    vertices per side.
    """

    size: float = 6.0
    resolution: int = 101
    albedo: RGB = _GREY


@dataclass(frozen=True)
class SceneSpec:
    """At least one object, and an optional ground (None: no ground)."""

    objects: tuple[ObjectSpec, ...]
    ground: GroundSpec | None = None

    @classmethod
    def default(cls) -> SceneSpec:
        """The bundled scene: the grey Lambertian bunny on a ground plane."""
        return cls((ObjectSpec("bunny", "builtin:bunny"),), GroundSpec())


@dataclass(frozen=True)
class CameraSpec:
    """A pinhole camera, world space; ``fov_y`` in degrees, size in pixels."""

    eye: Vec3 = (0.0, 1.2, 3.2)
    target: Vec3 = (0.0, 0.45, 0.0)
    up: Vec3 = (0.0, 1.0, 0.0)
    fov_y: float = 40.0
    width: int = 960
    height: int = 720


@dataclass(frozen=True)
class PriorSpec:
    """The starting environment: a constant colour or an HDRI.

    ``color`` (linear RGB >= 0) is used by "constant"; ``path`` (relative to the
    project folder) and ``preset`` ("mitsuba" | "blender" equirect convention)
    by "hdri". Unused fields are None.
    """

    type: str = "constant"
    color: RGB | None = (0.5, 0.5, 0.5)
    path: str | None = None
    preset: str | None = None

    @classmethod
    def constant(cls, color: RGB = (0.5, 0.5, 0.5)) -> PriorSpec:
        """A uniform environment of linear radiance ``color``."""
        return cls("constant", color=color)

    @classmethod
    def hdri(cls, path: str, preset: str = "mitsuba") -> PriorSpec:
        """An equirectangular HDR image at ``path``, in the ``preset`` convention."""
        return cls("hdri", color=None, path=path, preset=preset)


@dataclass(frozen=True)
class SolverSpec:
    """Solver settings: "prior" (ours: L >= 0, prior) or "paper" (eq. 11 as published).

    ``kappa`` is the regularisation weight, ``floor`` the regulariser floor of the
    prior mode (relative to the brush weights' range [0, 1]).
    """

    mode: str = "prior"
    kappa: float | None = None
    floor: float = 0.2


@dataclass(frozen=True)
class LightingSpec:
    """The light basis and solve settings.

    ``basis`` is the number of SRBF lights (162, 642 or 2562), ``samples`` the
    visibility samples per vertex over the hemisphere, ``rotation`` the
    environment rotation (alpha, beta, gamma) in radians, Euler angles about the world
    X, Y, Z axes as in :func:`envpaint.maths.rotation.euler_matrix`.
    """

    basis: int = 162
    samples: int = 256
    rotation: Vec3 = (0.0, 0.0, 0.0)
    prior: PriorSpec = field(default_factory=PriorSpec)
    solver: SolverSpec = field(default_factory=SolverSpec)


@dataclass(frozen=True)
class StrokeSpec:
    """One brush stroke, world space.

    Attributes
    ----------
    id : str, unique in the project
    brush : "diffuse" | "specular"
    color : (r, g, b) linear target radiance, finite, >= 0 (may exceed 1)
    points : ((x, y, z), ...) surface points, at least one
    radius : float > 0, world units
    eye : (x, y, z) eye position at paint time (the specular view direction)
    rotation : (alpha, beta, gamma) radians, the environment rotation when painted
    hidden : bool, kept in the file but ignored by the solve
    """

    id: str
    brush: str
    color: RGB
    points: tuple[Vec3, ...]
    radius: float
    eye: Vec3
    rotation: Vec3 = (0.0, 0.0, 0.0)
    hidden: bool = False


@dataclass(frozen=True)
class Project:
    """A whole design. ``path`` is where the file lives (its folder is the base
    for relative paths); equality compares the design, not ``path``."""

    scene: SceneSpec
    camera: CameraSpec = field(default_factory=CameraSpec)
    lighting: LightingSpec = field(default_factory=LightingSpec)
    strokes: tuple[StrokeSpec, ...] = ()
    composite: CompositeSpec | None = None
    path: Path | None = field(default=None, compare=False)

    @classmethod
    def default(cls) -> Project:
        """The bundled bunny scene with default camera and lighting, no strokes."""
        return cls(scene=SceneSpec.default())


# ----------------------------------------------------------------------------- public API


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


def dump_project(project: Project) -> str:
    """Validate ``project`` and return it as stable, pretty JSON (ends with a newline).

    Strokes are validated and formatted one at a time, and the text of each valid stroke
    is remembered (see :func:`_stroke_text`), so that an autosave after one change costs
    one stroke's work, not the whole project's.
    """
    if not isinstance(project, Project):
        raise ProjectError(f"expected a Project, got {type(project).__name__}")
    strokes = project.strokes
    if type(strokes) is not tuple or not all(type(s) is StrokeSpec for s in strokes):
        return _dump_whole(project)  # odd values: leave every check to the schema
    head = _to_json(dataclasses.replace(project, strokes=()))
    _validate_document(head, project.path)
    texts = [_stroke_text(s, i, project.path) for i, s in enumerate(strokes)]
    _check_project(project, project.path)
    text = _format(head) + "\n"
    if not texts:
        return text
    # the one top-level line of the strokes: deeper keys are indented further, and
    # strings hold no raw newline
    empty = '\n  "strokes": []'
    if text.count(empty) != 1:  # cannot happen; never drop the strokes if it does
        return _dump_whole(project)
    return text.replace(empty, '\n  "strokes": [\n    ' + ",\n    ".join(texts) + "\n  ]")


def save_project(path: str | os.PathLike[str], project: Project, *,
                 keep_versions: int | None = None) -> None:
    """Write ``project`` to ``path`` atomically.

    The text goes to a temporary file in the same folder, is fsynced and then
    renamed over ``path`` (``os.replace``); the folder is fsynced afterwards.
    On any failure the old file is untouched and the temporary file removed.

    With ``keep_versions=N`` the file's previous content is first kept in its history
    folder, which is pruned to the newest N versions (see :mod:`envpaint.io.history`).
    """
    data = dump_project(project).encode("utf-8")
    if keep_versions is None:
        write_atomic(path, data, error=ProjectError, verb="save")
    else:
        history.save_with_history(path, data, keep=keep_versions, error=ProjectError,
                                  verb="save")


def resolve_path(
    project: Project,
    relative: str | os.PathLike[str],
    *,
    allowed_roots: Iterable[str | os.PathLike[str]] = (),
) -> Path:
    """Resolve a mesh or HDRI path from a project file to a real path.

    Relative paths resolve against the project's folder and must stay inside
    it after ``..`` and symlinks are resolved. Absolute paths, and paths that
    leave the folder, are refused unless they land inside one of
    ``allowed_roots``.

    Returns
    -------
    Path
        The resolved path (symlinks followed); it need not exist.

    Raises
    ------
    ProjectError
    """
    text = os.fspath(relative)
    source = project.path
    if not isinstance(text, str):
        raise ProjectError(f"path must be text (got {text!r})", source)
    if text.startswith(BUILTIN_PREFIX):
        raise ProjectError(f"{text}: a builtin mesh, not a file", source)
    problem = _path_text_problem(text)
    if problem:
        raise ProjectError(f"{text!r}: {problem}", source)
    absolute = PurePosixPath(text).is_absolute() or bool(PureWindowsPath(text).drive)
    base = None if project.path is None else Path(project.path).parent
    if base is None and not absolute:
        raise ProjectError(f"{text}: the project has no folder to resolve against", source)
    try:
        real = Path(os.path.realpath(text if absolute or base is None else base / text))
        roots = [Path(os.path.realpath(r)) for r in allowed_roots]
        base_real = None if base is None else Path(os.path.realpath(base))
    except (OSError, ValueError) as e:
        raise ProjectError(f"{text}: cannot resolve ({e})", source) from e
    if any(real.is_relative_to(r) for r in roots):
        return real
    if absolute:
        raise ProjectError(
            f"{text}: absolute paths are refused; give a path relative to the project folder",
            source,
        )
    if base_real is None or not real.is_relative_to(base_real):
        raise ProjectError(f"{text}: leaves the project folder (via '..' or a symlink)", source)
    return real


def project_schema() -> dict[str, Any]:
    """The published JSON Schema (draft 2020-12) of the current format version, as a new dict."""
    return copy.deepcopy(_schema())


# ----------------------------------------------------------------------------- parsing


class _DuplicateKey(ValueError):
    pass


def _object(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKey(f"duplicate key {json.dumps(key)}")
        out[key] = value
    return out


def _parse(text: str | bytes, source: Any, path: Path | None) -> Project:
    doc = _load_json(text, source)
    _validate_document(doc, source)
    project = _from_json(doc, path, source)
    _check_project(project, source)
    _remember_valid(project.strokes)
    return project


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
        # NaN and Infinity are not JSON: let them through here so that
        # _check_values can reject them with the field's path.
        # Integers too long for a float become inf, reported by _check_values.
        return json.loads(text, object_pairs_hook=_object, parse_constant=float,
                          parse_int=lambda s: int(s) if len(s) <= 300 else float(s))
    except json.JSONDecodeError as e:
        where = f"line {e.lineno}, column {e.colno}"
        raise ProjectError(f"not JSON: {e.msg} ({where})", source) from None
    except _DuplicateKey as e:
        raise ProjectError(f"not valid JSON: {e}", source) from None
    except RecursionError:
        raise ProjectError("not valid JSON: nested too deeply", source) from None


def _validate_document(doc: Any, source: Any) -> None:
    """Header (format, version), then finite numbers, then the schema."""
    if not isinstance(doc, dict):
        raise ProjectError(f"(top level): must be an object (got {_show(doc)})", source)
    if doc.get("format") != FORMAT:
        got = f"got {_show(doc['format'])}" if "format" in doc else "missing"
        raise ProjectError(f'format: must be "{FORMAT}" ({got}): not an envpaint project', source)
    version = doc.get("version")
    if isinstance(version, float) and version.is_integer():
        version = int(version)
    if "version" not in doc or isinstance(version, bool) or not isinstance(version, int):
        got = f"got {_show(version)}" if "version" in doc else "missing"
        raise ProjectError(f"version: must be an integer ({got})", source)
    if version > VERSION:
        raise ProjectError(
            f"version {_show(version)} is newer than this envpaint supports ({VERSION})", source
        )
    if version < VERSION:
        raise ProjectError(f"version: unknown version {version} (expected {VERSION})", source)
    _check_values(doc, source)
    strokes = doc.get("strokes")
    if not isinstance(strokes, list):
        strokes = []  # none, or not a list: the schema reports it with the rest
    head = {k: v for k, v in doc.items() if k != "strokes"} if strokes else doc
    try:  # the strokes one by one after the rest: the first bad one ends the check
        error = jsonschema.exceptions.best_match(_validator().iter_errors(head))
        if error is not None:
            raise ProjectError(_describe(error), source)
        for i, stroke in enumerate(strokes):
            _check_stroke(stroke, i, source)
    except RecursionError:
        raise ProjectError("nested too deeply", source) from None


def _check_stroke(stroke: Any, index: int, source: Any) -> None:
    """Raise the best schema error of ``strokes[index]``, if it has one."""
    errors = list(_validator().descend(_thin_stroke(stroke), _STROKE_SCHEMA))
    for error in errors:
        error.path.extendleft(reversed(("strokes", index)))
    if (error := jsonschema.exceptions.best_match(errors)) is not None:
        raise ProjectError(_describe(error), source)


def _dump_whole(project: Project) -> str:
    """``dump_project`` in one piece: the whole document through the schema at once."""
    doc = _to_json(project)
    _validate_document(doc, project.path)
    _check_project(project, project.path)
    return _format(doc) + "\n"


_STROKE_SCHEMA = {"$ref": "#/$defs/stroke"}
_STROKE_TEXTS: dict[StrokeSpec, str | None] = {}  # None: known valid, not formatted yet
_STROKE_TEXTS_MAX = 20_000  # about 1 KiB each; the cache starts over when it is full
_UNKNOWN = ""  # the cache has no entry (no stroke's text is empty)


def _remember_valid(strokes: Iterable[StrokeSpec]) -> None:
    """Strokes of a project just parsed are valid: its first save need not check them."""
    for stroke in strokes:
        if _plain_stroke(stroke) and stroke not in _STROKE_TEXTS:
            if len(_STROKE_TEXTS) >= _STROKE_TEXTS_MAX:
                _STROKE_TEXTS.clear()
            _STROKE_TEXTS[stroke] = None


def _stroke_text(stroke: StrokeSpec, index: int, source: Any) -> str:
    """The JSON text of ``strokes[index]`` (formatted at its depth), once it is valid.

    Valid texts are remembered by stroke value, but only for strokes whose every number
    is a plain float: equal values of those types always write the same text (but for
    the sign of a zero), while ``True == 1 == 1.0`` write differently.
    """
    cacheable = _plain_stroke(stroke)
    known = _STROKE_TEXTS.get(stroke, _UNKNOWN) if cacheable else _UNKNOWN
    if known is not None and known is not _UNKNOWN:
        return known
    doc = _jsonable(stroke)
    if known is _UNKNOWN:  # None: valid (it was loaded), only not formatted yet
        _check_values(doc, source, ("strokes", index))
        _check_stroke(doc, index, source)
    text = _format(doc, 2)
    if cacheable:
        if len(_STROKE_TEXTS) >= _STROKE_TEXTS_MAX:
            _STROKE_TEXTS.clear()
        _STROKE_TEXTS[stroke] = text
    return text


def _plain_stroke(s: StrokeSpec) -> bool:
    vectors = (s.color, s.eye, s.rotation, s.points)
    return (type(s.id) is str and type(s.brush) is str and type(s.hidden) is bool
            and type(s.radius) is float and {*map(type, vectors)} == _TUPLE
            and {*map(type, s.points)} <= _TUPLE
            and {*map(type, itertools.chain(s.color, s.eye, s.rotation, *s.points))} <= _FLOAT)


_TUPLE, _FLOAT = {tuple}, {float}


def _check_values(doc: Any, source: Any, where: tuple[Any, ...] = ()) -> None:
    """Reject NaN/Infinity and strings that are not valid Unicode, naming the field
    (``where`` is the path of ``doc`` in the document)."""
    try:  # fast path, in C: the encoder raises on NaN/Infinity and on lone surrogates
        _STRICT.encode(doc).encode("utf-8")
        return
    except (ValueError, TypeError, UnicodeEncodeError):
        pass  # find the field below; TypeError (not JSON at all) is left for the schema
    stack: list[tuple[Any, tuple[Any, ...]]] = [(doc, where)]
    while stack:
        value, where = stack.pop()
        if isinstance(value, float) and not math.isfinite(value):
            raise ProjectError(f"{_field(where)}: must be a finite number (got {value})", source)
        if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 2**1024:
            raise ProjectError(f"{_field(where)}: must be a finite number (too large)", source)
        if isinstance(value, str) and not _is_unicode(value):
            raise ProjectError(f"{_field(where)}: not valid Unicode text", source)
        if isinstance(value, dict):
            for key, item in value.items():
                if not _is_unicode(key):
                    raise ProjectError(f"{_field(where)}: a key is not valid Unicode text", source)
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


# ----------------------------------------------------------------------------- error text

_TYPE_NAMES = {
    "object": "an object", "array": "a list", "number": "a number", "integer": "an integer",
    "string": "a string", "boolean": "true or false", "null": "null",
}
_COMPARISONS = {
    "minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=", "exclusiveMaximum": "<",
}


def _describe(error: jsonschema.ValidationError) -> str:
    """One readable line for a jsonschema error: ``field.path: what is wrong``."""
    where = tuple(error.absolute_path)
    kind, expected, got = error.validator, error.validator_value, error.instance
    if kind == "required":
        missing = next(k for k in expected if k not in got)
        return f"{_field((*where, missing))}: required field is missing"
    if kind == "additionalProperties":
        known = list(error.schema.get("properties", {}))
        extra = next(k for k in got if k not in known)
        return f"{_field((*where, extra))}: unknown field (known: {', '.join(known)})"
    if kind == "type":
        names = [expected] if isinstance(expected, str) else expected
        wanted = " or ".join(_TYPE_NAMES.get(n, n) for n in names)
        return f"{_field(where)}: must be {wanted} (got {_show(got)})"
    if kind == "enum":
        options = ", ".join(_show(v) for v in expected)
        return f"{_field(where)}: must be one of {options} (got {_show(got)})"
    if kind == "const":
        return f"{_field(where)}: must be {_show(expected)} (got {_show(got)})"
    if kind in _COMPARISONS:
        return f"{_field(where)}: must be {_COMPARISONS[kind]} {expected} (got {_show(got)})"
    if kind in ("minItems", "maxItems"):
        lo, hi = error.schema.get("minItems"), error.schema.get("maxItems")
        if lo == hi:
            bound = f"exactly {lo}"
        else:
            bound = f"at least {lo}" if kind == "minItems" else f"at most {hi}"
        n = int(lo if kind == "minItems" else hi)
        return (f"{_field(where)}: must have {bound} item{'s' * (n != 1)} "
                f"(got {len(got)})")
    if kind == "minLength":
        return f"{_field(where)}: must not be empty"
    return f"{_field(where)}: {error.message}"


def _field(where: Iterable[Any]) -> str:
    """``("strokes", 2, "radius")`` -> ``strokes[2].radius``."""
    out = ""
    for part in where:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part.isidentifier():
            out += f".{part}" if out else part
        else:
            out += f"[{json.dumps(part)}]"
    return out or "(top level)"


def _show(value: Any) -> str:
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, list):
        return "a list"
    try:
        text = json.dumps(value, ensure_ascii=False)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= 40 else text[:39] + "…"


# ----------------------------------------------------------------------------- hand checks


def _check_project(project: Project, source: Any) -> None:
    """Semantic checks on a schema-valid project; raise on the first problem."""
    if project.composite is not None:  # its checks name the field, e.g. composite.tilt
        composite_from_json(composite_to_json(project.composite), source)
    problem = _first_problem(project)
    if problem is not None:
        where, message = problem
        raise ProjectError(f"{where}: {message}", source)


def _first_problem(p: Project) -> tuple[str, str] | None:
    names: dict[str, int] = {}
    for i, obj in enumerate(p.scene.objects):
        where = f"scene.objects[{i}]"
        if obj.name in names:
            first = f"scene.objects[{names[obj.name]}]"
            return f"{where}.name", f"duplicate name {_show(obj.name)} (also {first})"
        names[obj.name] = i
        if obj.mesh.startswith(BUILTIN_PREFIX):
            if obj.mesh[len(BUILTIN_PREFIX):] not in BUILTIN_MESHES:
                known = ", ".join(BUILTIN_PREFIX + m for m in sorted(BUILTIN_MESHES))
                return f"{where}.mesh", f"unknown builtin mesh {_show(obj.mesh)} (known: {known})"
        elif problem := _path_text_problem(obj.mesh):
            return f"{where}.mesh", problem
        if obj.transform is not None and (problem := _transform_problem(obj.transform)):
            return f"{where}.transform", problem
        if material_problem := _material_problem(obj.material, obj.mesh):
            key, message = material_problem
            return f"{where}.material.{key}", message
    prior = p.lighting.prior
    if prior.type == "hdri" and (problem := _path_text_problem(prior.path or "")):
        return "lighting.prior.path", problem
    if camera_problem := _camera_problem(p.camera):
        return camera_problem
    ids: dict[str, int] = {}
    for i, stroke in enumerate(p.strokes):
        if stroke.id in ids:
            first = f"strokes[{ids[stroke.id]}]"
            return f"strokes[{i}].id", f"duplicate id {_show(stroke.id)} (also {first})"
        ids[stroke.id] = i
    return None


def _material_problem(m: MaterialSpec, mesh: str) -> tuple[str, str] | None:
    """Per-type checks the schema cannot express; returns (field, message)."""
    glossy = m.type in ("phong", "blinn-phong", "ward")
    if glossy and m.albedo is not None and isinstance(m.specular, tuple):
        for c, (a, s) in enumerate(zip(m.albedo, m.specular, strict=True)):
            if not a + s <= 1 + _ENERGY_SLACK:
                return (f"specular[{c}]", f"albedo[{c}] + specular[{c}] must be <= 1 to conserve "
                        f"energy (got {a:.12g} + {s:.12g} = {a + s:.12g})")
    if m.type == "merl" and (problem := _path_text_problem(m.path or "")):
        return "path", problem
    if m.type == "gltf" and not mesh.lower().endswith(_GLTF_SUFFIXES):
        return "type", (f'"gltf" needs a .glb or .gltf mesh, with the materials in it '
                        f"(the mesh is {_show(mesh)})")
    return None


def _path_text_problem(text: str) -> str | None:
    if "\0" in text:
        return "must not contain a NUL character"
    if "\\" in text:
        return "must use '/' as the separator, not '\\'"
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


# ----------------------------------------------------------------------------- JSON <-> dataclasses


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


def _from_json(doc: dict[str, Any], path: Path | None, source: Any = None) -> Project:
    """Build a Project from a schema-valid document, filling in defaults."""

    def scene(d: dict[str, Any]) -> SceneSpec:
        objects = tuple(_build(ObjectSpec, o, material=_material) for o in d["objects"])
        ground = d.get("ground")
        return SceneSpec(objects, None if ground is None else _build(GroundSpec, ground))

    def lighting(d: dict[str, Any]) -> LightingSpec:
        return _build(LightingSpec, d, prior=_prior, solver=lambda s: _build(SolverSpec, s))

    return Project(
        scene=scene(doc["scene"]) if "scene" in doc else SceneSpec.default(),
        camera=_build(CameraSpec, doc.get("camera", {})),
        lighting=lighting(doc.get("lighting", {})),
        strokes=tuple(_build(StrokeSpec, s) for s in doc.get("strokes", [])),
        composite=None if doc.get("composite") is None
        else composite_from_json(doc["composite"], source),
        path=path,
    )


_SPARSE = (MaterialSpec, PriorSpec, SolverSpec)  # None means "not used" or "default": omit it


def _jsonable(value: Any, integer: bool = False) -> Any:
    """Dataclass value -> JSON value: tuples become lists, numbers float unless ``integer``."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {
            f.name: _jsonable(getattr(value, f.name), f.name in _INT_FIELDS)
            for f in dataclasses.fields(value)
            if not (isinstance(value, _SPARSE) and getattr(value, f.name) is None)
        }
    if isinstance(value, (tuple, list)):
        if all(type(v) is float for v in value):
            return list(value)  # fast path for points
        return [_jsonable(v) for v in value]
    if value is None or isinstance(value, (bool, str, dict)):
        return value
    if isinstance(value, numbers.Integral) and integer:
        return int(value)
    if isinstance(value, numbers.Real):
        try:
            return float(value)
        except OverflowError:
            return math.inf  # reported by _check_values
    return value  # anything else is left for the schema to reject


def _to_json(project: Project) -> dict[str, Any]:
    body = _jsonable(project)
    del body["path"]
    del body["composite"]  # written by its own module, without its unset (None) fields
    if project.composite is not None:
        body["composite"] = composite_to_json(project.composite)
    return {"format": FORMAT, "version": VERSION, **body}


def _format(value: Any, depth: int = 0) -> str:
    """Pretty JSON with two-space indents; lists of scalars stay on one line."""
    pad, end = "  " * (depth + 1), "  " * depth
    if isinstance(value, dict) and value:
        items = [f"{pad}{json.dumps(k, ensure_ascii=False)}: {_format(v, depth + 1)}"
                 for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + end + "}"
    if isinstance(value, list) and any(isinstance(v, (dict, list)) for v in value):
        items = [pad + _format(v, depth + 1) for v in value]
        return "[\n" + ",\n".join(items) + "\n" + end + "]"
    if isinstance(value, list) and all(type(v) is float for v in value):
        return "[" + ", ".join(map(repr, value)) + "]"  # fast path for points; json uses repr
    return _STRICT.encode(value)  # scalars, and lists of scalars on one line
