"""A placed light: a rectangle, strip or disc on the sphere of directions.

World frame: right-handed, +Y up. A light is a flat emitter seen from the sphere's centre,
like a studio softbox: its shape is drawn in the *gnomonic* plane tangent to the sphere at
its centre direction ``c`` (a point ``d`` maps to ``(d.e1, d.e2) / d.c``), where straight
lines are great circles. So a rectangle's four edges are great circles and a disc is a
circular (or elliptical) cone.

- ``size`` is the full angular width (radians) along ``e1``; the half-width is
  ``alpha = size / 2``, so the gnomonic half-width is ``tan(alpha)``.
- ``aspect`` is height / width in that plane: the half-height is ``aspect * tan(alpha)``.
- Frame at ``rotation = 0``: ``e1 = normalise(c x Y)`` runs along the horizon (increasing
  azimuth, to the right on the map canvas) and ``e2 = e1 x c`` points towards +Y. At the
  poles (``|c.Y| = 1``) ``e1 = -X`` for +Y and ``+X`` for -Y. A positive rotation turns the
  light counter-clockwise as seen from the centre (on the map canvas).
- ``softness`` is the angular width (radians) over which the edge falls from 90 % to 10 %
  of the light's radiance; 0 is a hard edge (antialiased by the pixel footprint).
- ``colour`` (linear RGB) times ``intensity`` is the radiance inside the light, in the
  environment map's units.
- ``strip`` is a rectangle with a long thin default aspect; the maths is the rectangle's.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import quad

from envpaint.errors import InputError

F64 = NDArray[np.float64]
SHAPES = ("rectangle", "strip", "disc")
DEFAULT_ASPECT = {"rectangle": 1.0, "strip": 0.15, "disc": 1.0}
MAX_HALF_EXTENT = math.radians(80.0)  # the gnomonic plane stretches without bound at 90°
MAX_SIZE = 2.0 * MAX_HALF_EXTENT
MIN_SIZE = 1e-4
ASPECT_RANGE = (1e-3, 1e3)
MAX_INTENSITY = 1e9
# smoothstep(t) = 3t² − 2t³ passes 10 % and 90 % at t = 1/2 ∓ sin(asin(0.8) / 3): the 90→10 %
# fall covers this share of the ramp's full width
SMOOTHSTEP_90_10 = 2.0 * math.sin(math.asin(0.8) / 3.0)
FIELDS = ("shape", "centre", "size", "aspect", "rotation", "softness", "colour", "intensity")


def _vec3(value: Any, name: str) -> tuple[float, float, float]:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected 3 numbers (got {value!r})") from None
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise InputError(f"{name}: expected 3 finite numbers (got {value!r})")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def _number(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{name}: expected a number (got {value!r})")
    if not math.isfinite(float(value)):
        raise InputError(f"{name}: must be finite (got {value!r})")
    return float(value)


@dataclass(frozen=True)
class Light:
    """A placed light; see the module docstring for each field's meaning and frame.

    ``centre`` is normalised on construction (a unit vector is kept bit for bit).
    Invalid values raise :class:`~envpaint.errors.InputError` with a one-line message.
    """

    shape: str = "rectangle"
    centre: tuple[float, float, float] = (0.0, 0.0, 1.0)
    size: float = math.radians(30.0)
    aspect: float = 1.0
    rotation: float = 0.0
    softness: float = 0.0
    colour: tuple[float, float, float] = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    where: str = field(default="light", compare=False, repr=False)

    def __post_init__(self) -> None:
        w = self.where
        if self.shape not in SHAPES:
            raise InputError(f"{w}.shape: expected one of {', '.join(SHAPES)} "
                             f"(got {self.shape!r})")
        centre = np.asarray(_vec3(self.centre, f"{w}.centre"))
        if np.abs(centre).max() > 1e150:  # |c|² would overflow to inf and c / |c| to 0
            centre = centre / np.abs(centre).max()
        norm = float(np.linalg.norm(centre))
        if norm < 1e-12:
            raise InputError(f"{w}.centre: must be a non-zero direction (got {self.centre!r})")
        if abs(norm - 1.0) > 1e-12:
            centre = centre / norm
        object.__setattr__(self, "centre", _vec3(centre, f"{w}.centre"))
        size = _number(self.size, f"{w}.size")
        if not MIN_SIZE <= size <= MAX_SIZE:
            raise InputError(f"{w}.size: must be in [{MIN_SIZE:g}, {MAX_SIZE:.4f}] radians "
                             f"(got {size:g})")
        aspect = _number(self.aspect, f"{w}.aspect")
        if not ASPECT_RANGE[0] <= aspect <= ASPECT_RANGE[1]:
            raise InputError(f"{w}.aspect: must be in [{ASPECT_RANGE[0]:g}, "
                             f"{ASPECT_RANGE[1]:g}] (got {aspect:g})")
        if aspect * math.tan(size / 2) > math.tan(MAX_HALF_EXTENT) * (1 + 1e-12):
            raise InputError(f"{w}.aspect: the height {aspect:g} x the width reaches past "
                             f"{math.degrees(MAX_SIZE):.0f}° across; make the light smaller")
        rotation = _number(self.rotation, f"{w}.rotation")
        softness = _number(self.softness, f"{w}.softness")
        if softness < 0:
            raise InputError(f"{w}.softness: must be >= 0 radians (got {softness:g})")
        if max(self.half_angles()) + softness / SMOOTHSTEP_90_10 / 2 >= math.pi / 2:
            raise InputError(f"{w}.softness: an edge of {softness:g} rad on a light "
                             f"{size:g} rad wide reaches 90° from its centre; make either smaller")
        colour = _vec3(self.colour, f"{w}.colour")
        if min(colour) < 0:
            raise InputError(f"{w}.colour: must be >= 0 in every channel (got {list(colour)})")
        intensity = _number(self.intensity, f"{w}.intensity")
        if not 0 <= intensity <= MAX_INTENSITY:
            raise InputError(f"{w}.intensity: must be in [0, {MAX_INTENSITY:g}] "
                             f"(got {intensity:g})")
        for name, value in (("size", size), ("aspect", aspect), ("rotation", rotation),
                            ("softness", softness), ("intensity", intensity)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "colour", colour)

    # --- geometry -------------------------------------------------------------------
    def half_angles(self) -> tuple[float, float]:
        """(alpha, beta): the angles from the centre to the middle of the width and height
        edges (radians)."""
        alpha = float(self.size) / 2
        return alpha, math.atan(float(self.aspect) * math.tan(alpha))

    def half_extents(self) -> tuple[float, float]:
        """(a, b): the half-width and half-height in the gnomonic plane (tan of half_angles)."""
        a = math.tan(float(self.size) / 2)
        return a, float(self.aspect) * a

    def frame(self) -> F64:
        """(3, 3) rows (e1, e2, c): the light's width axis, height axis and centre, world."""
        c = np.asarray(self.centre)
        up = np.array([0.0, 1.0, 0.0])
        e1 = np.cross(c, up)
        norm = float(np.linalg.norm(e1))
        e1 = e1 / norm if norm > 1e-12 else np.array([-math.copysign(1.0, c[1]), 0.0, 0.0])
        e2 = np.cross(e1, c)
        cos, sin = math.cos(self.rotation), math.sin(self.rotation)
        return np.stack([cos * e1 + sin * e2, -sin * e1 + cos * e2, c])

    def solid_angle(self) -> float:
        """Solid angle (sr) of the hard-edged shape.

        Rectangle and strip: ``4 asin(sin alpha sin beta)`` (a rectangular pyramid). Disc:
        ``2π(1 − cos alpha)`` when round; an elliptical cone by quadrature of
        ``∫ (1 − 1/sqrt(1 + r(φ)²)) dφ`` over the gnomonic boundary radius r(φ). A soft edge is
        a ramp centred on the boundary, so it keeps this value to first order in softness.
        """
        alpha, beta = self.half_angles()
        if self.shape != "disc":
            return 4.0 * math.asin(math.sin(alpha) * math.sin(beta))
        if self.aspect == 1.0:
            return 2.0 * math.pi * (1.0 - math.cos(alpha))
        a, b = self.half_extents()

        def cap(phi: float) -> float:
            r2 = (a * b) ** 2 / ((b * math.cos(phi)) ** 2 + (a * math.sin(phi)) ** 2)
            return 1.0 - 1.0 / math.sqrt(1.0 + r2)

        value, _ = quad(cap, 0.0, math.pi / 2, epsabs=1e-14, epsrel=1e-12, limit=200)
        return 4.0 * value

    def radiance_inside(self) -> F64:
        """(3,) linear RGB radiance where the light is at full strength."""
        return np.asarray(self.colour) * self.intensity

    def power(self) -> F64:
        """(3,) ∫ L dω over the sphere (radiance times solid angle) of the light alone."""
        return self.radiance_inside() * self.solid_angle()

    def moved_to(self, centre: Any) -> Light:
        """The same light with a new centre direction (rotation kept relative to the frame)."""
        return replace(self, centre=_vec3(centre, f"{self.where}.centre"))

    # --- JSON -----------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The light as JSON-ready values: every field, lists for vectors."""
        doc = asdict(self)
        doc.pop("where")
        doc["centre"], doc["colour"] = list(self.centre), list(self.colour)
        return doc

    @classmethod
    def from_dict(cls, doc: Any, *, where: str = "light", source: Any = None) -> Light:
        """Inverse of :meth:`to_dict`. Missing fields take their defaults (``aspect`` the
        shape's); unknown fields and bad values raise InputError naming ``where``."""
        try:
            if not isinstance(doc, dict):
                raise InputError(f"{where}: expected an object (got {type(doc).__name__})")
            unknown = sorted(set(doc) - set(FIELDS))
            if unknown:
                raise InputError(f"{where}: unknown field(s) {', '.join(unknown)}")
            kwargs = dict(doc)
            shape = kwargs.get("shape", "rectangle")
            if "aspect" not in kwargs and isinstance(shape, str):
                kwargs["aspect"] = DEFAULT_ASPECT.get(shape, 1.0)
            return cls(**kwargs, where=where)
        except InputError as exc:
            if source is None:
                raise
            raise InputError(str(exc), source) from None


def make_light(shape: str = "rectangle", **fields: Any) -> Light:
    """A light of ``shape`` with that shape's default aspect unless ``aspect`` is given."""
    fields.setdefault("aspect", DEFAULT_ASPECT.get(shape, 1.0))
    return Light(shape=shape, **fields)


def lights_to_json(lights: list[Light]) -> list[dict[str, Any]]:
    """A project file's ``lights`` list."""
    return [light.to_dict() for light in lights]


def lights_from_json(docs: Any, *, source: Any = None) -> list[Light]:
    """Inverse of :func:`lights_to_json`; errors name ``lights[i].field`` and ``source``."""
    if not isinstance(docs, list):
        raise InputError(f"lights: expected a list (got {type(docs).__name__})", source)
    return [Light.from_dict(doc, where=f"lights[{i}]", source=source)
            for i, doc in enumerate(docs)]
