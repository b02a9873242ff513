"""The project model: frozen value objects for everything a design file holds.

A :class:`Project` is the scene (objects, materials, ground), the camera, the lighting
settings, the painted strokes in world space, the optional compositing settings and the
designer's view settings. Each
class maps to one object of the JSON Schema (``envpaint/schema/project.schema.json``, its
``title`` names the class); the format is documented in ``docs/project-format.md``. This
module only describes values: reading and writing them is :mod:`envpaint.project.parse` and
:mod:`envpaint.project.dump`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

FORMAT = "envpaint-project"
VERSION = 1
MAX_BYTES = 64 * 1024 * 1024
BUILTIN_PREFIX = "builtin:"
BUILTIN_MESHES = frozenset({"bunny"})
MAX_ANTIALIAS = 4
"""The most rays per pixel side of a composite (the schema's ``composite.antialias`` maximum)."""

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
    visibility samples per vertex over the hemisphere, ``bounces`` the interreflected
    bounces of diffuse light in the transfer (0: direct light only), ``refine`` fine lobes
    for specular strokes on sharp materials (envpaint/refine; exports and ``envpaint render``
    carry them, the designer's view not yet), ``rotation`` the
    environment rotation (alpha, beta, gamma) in radians, Euler angles about the world
    X, Y, Z axes as in :func:`envpaint.maths.rotation.euler_matrix`.
    """

    basis: int = 162
    samples: int = 256
    rotation: Vec3 = (0.0, 0.0, 0.0)
    prior: PriorSpec = field(default_factory=PriorSpec)
    solver: SolverSpec = field(default_factory=SolverSpec)
    bounces: int = 3
    lights: tuple[LightSpec, ...] = ()
    refine: bool = False


@dataclass(frozen=True)
class LightSpec:
    """A placed light (``lighting.lights``; envpaint.lights.Light has the meaning of each
    shape field), in the environment's frame: it turns with ``lighting.rotation``.

    ``name`` None: the page shows one from the id; ``hidden``: kept, not lit or exported;
    ``match`` true: the solve finds its colour x intensity (envpaint/lights/matching.py), which
    the file then holds. Angles (size, rotation, softness) in radians.
    """

    id: str
    name: str | None = None
    hidden: bool = False
    shape: str = "rectangle"
    centre: Vec3 = (0.0, 0.0, 1.0)
    size: float = 0.5235987755982988  # 30 degrees
    aspect: float = 1.0
    rotation: float = 0.0
    softness: float = 0.0
    colour: RGB = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    match: bool | None = None  # None: not given (fixed), left out of the file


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
    strength : float in (0, 100], how hard the stroke pulls towards its colour (default 1)
    locked : bool, met wherever the other strokes allow it (docs/solver.md)
    name : str or None, the artist's name for it (None: the page shows one from the id)
    orphaned : bool, left off the surface by a mesh change (envpaint/relocate.py): kept,
        not solved, until it is placed again
    """

    id: str
    brush: str
    color: RGB
    points: tuple[Vec3, ...]
    radius: float
    eye: Vec3
    rotation: Vec3 = (0.0, 0.0, 0.0)
    hidden: bool = False
    strength: float = 1.0
    locked: bool = False
    name: str | None = None
    orphaned: bool = False


@dataclass(frozen=True)
class CompositeSpec:
    """Compositing into a photograph (docs/compositing.md); None means "take it from the
    project's camera" (fov_y, eye, target) or "not given" (tilt, horizon).

    ``plate`` is the background photo, relative to the project folder; ``fov_y`` its
    vertical field of view in degrees; ``tilt`` (degrees down) or ``horizon`` (the
    horizon's row as a fraction of the plate height from the top) give the camera pitch,
    at most one of them; without either the pitch is the one of eye -> target.
    ``shadow_catcher``: the ground darkens the photo by the object's shadow;
    ``antialias``: rays per pixel along each side, 1 to :data:`MAX_ANTIALIAS`.
    """

    plate: str
    fov_y: float | None = None
    tilt: float | None = None
    horizon: float | None = None
    eye: Vec3 | None = None
    target: Vec3 | None = None
    shadow_catcher: bool = True
    antialias: int = 2


BACKDROPS = ("env", "grey", "photo")
"""The designer's backdrops (``ViewSpec.backdrop``): the environment, a neutral grey, the photo."""


@dataclass(frozen=True)
class ViewSpec:
    """How the designer shows the design, saved so that a reload or another session shows it
    the same way. Display only: no solve, render, export or composite depends on it.

    ``exposure`` in stops (the view shows ``radiance * 2**exposure``); ``backdrop`` one of
    :data:`BACKDROPS`.
    """

    exposure: float = 0.0
    backdrop: str = "env"


@dataclass(frozen=True)
class Project:
    """A whole design. ``path`` is where the file lives (its folder is the base
    for relative paths); equality compares the design, not ``path``. ``view`` None: none
    saved (the designer chooses one, docs/viewport.md)."""

    scene: SceneSpec
    camera: CameraSpec = field(default_factory=CameraSpec)
    lighting: LightingSpec = field(default_factory=LightingSpec)
    strokes: tuple[StrokeSpec, ...] = ()
    composite: CompositeSpec | None = None
    view: ViewSpec | None = None
    path: Path | None = field(default=None, compare=False)

    @classmethod
    def default(cls) -> Project:
        """The bundled bunny scene with default camera and lighting, no strokes."""
        return cls(scene=SceneSpec.default())

