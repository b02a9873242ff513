"""Where a light goes when the artist clicks the model: HDR Light Studio's three methods.

All from the clicked surface point ``p``, its unit normal ``n`` and the eye (a position, or
``view``, the unit direction from ``p`` towards the eye, ω_o); world frame, +Y up. With
``v`` the view direction and ``ψ`` the angle between ``n`` and ``v``:

- **Reflection**: ``c = 2 (n.v) n − v``, the mirror of ``v`` about ``n``, so a mirror shows
  the light's centre at ``p`` (its highlight lands on the click).
- **Illumination**: ``c = n``; the light faces ``p`` head-on.
- **Rim**: the direction that lights ``p`` at a grazing elevation ``g`` above its tangent
  plane and lies as far behind ``p`` (away from the eye) as that allows:

      c = sin(g) n − cos(g) t,   t = normalise(v − (v.n) n)

  (``t`` is the tangent pointing towards the eye). In the plane of ``n`` and ``v`` this is
  ``ψ + 90° − g`` from ``v``, so ``c.n = sin g`` and ``c.v = −sin(ψ − g)``: behind the
  point (``c.v < 0``) wherever the normal turns more than ``g`` from the view, which is where
  a rim shows. Where ``v`` is along ``n`` the far side is undefined and ``t`` is taken
  towards −Y (the light sits above the point).

The inverses for the map canvas: where the cursor's surface point reflects
(:func:`reflected_direction`, the Reflection centre) and faces (:func:`facing_direction`),
and :func:`map_position`, where a method's direction lands on the lat-long canvas.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from envpaint.errors import InputError
from envpaint.io.envmap import directions_to_preset_uv

F64 = NDArray[np.float64]
METHODS = ("reflection", "illumination", "rim")
DEFAULT_GRAZING = math.radians(15.0)


def _unit(value: ArrayLike, name: str) -> F64:
    v = np.asarray(value, dtype=np.float64)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise InputError(f"{name}: expected 3 finite numbers (got {np.asarray(value).tolist()})")
    norm = float(np.linalg.norm(v))
    if norm < 1e-12:
        raise InputError(f"{name}: must be a non-zero direction")
    return v / norm


def view_direction(point: ArrayLike, *, eye: ArrayLike | None = None,
                   view: ArrayLike | None = None) -> F64:
    """The unit direction from ``point`` towards the eye: from ``eye`` (a position) or
    ``view`` (already a direction); exactly one of them."""
    if (eye is None) == (view is None):
        raise InputError("placement: give exactly one of eye (a position) or view (a direction)")
    if view is not None:
        return _unit(view, "view")
    p = np.asarray(point, dtype=np.float64)
    if p.shape != (3,) or not np.isfinite(p).all():
        raise InputError(f"point: expected 3 finite numbers (got {p.tolist()})")
    return _unit(np.asarray(eye, dtype=np.float64) - p, "eye - point")


def reflected_direction(normal: ArrayLike, view: ArrayLike) -> F64:
    """The mirror of ``view`` about ``normal`` (both unit, world): 2 (n.v) n − v."""
    n, v = _unit(normal, "normal"), _unit(view, "view")
    return _unit(2.0 * float(n @ v) * n - v, "reflected direction")


def facing_direction(normal: ArrayLike) -> F64:
    """The direction a surface point faces: its unit normal."""
    return _unit(normal, "normal")


def rim_direction(normal: ArrayLike, view: ArrayLike, grazing: float = DEFAULT_GRAZING) -> F64:
    """sin(g) n − cos(g) t with t the unit tangent towards the eye (module docstring)."""
    if not 0.0 <= grazing < math.pi / 2:
        raise InputError(f"rim grazing angle must be in [0, π/2) radians (got {grazing:g})")
    n, v = _unit(normal, "normal"), _unit(view, "view")
    t = v - float(v @ n) * n
    if float(np.linalg.norm(t)) < 1e-9:
        down = np.array([0.0, -1.0, 0.0])
        t = down - float(down @ n) * n
        if float(np.linalg.norm(t)) < 1e-9:
            t = np.array([0.0, 0.0, 1.0]) - n[2] * n
    t /= np.linalg.norm(t)
    return _unit(math.sin(grazing) * n - math.cos(grazing) * t, "rim direction")


def place(method: str, point: ArrayLike, normal: ArrayLike, *, eye: ArrayLike | None = None,
          view: ArrayLike | None = None, grazing: float = DEFAULT_GRAZING) -> F64:
    """The light's centre direction (3,) for ``method`` at a clicked point."""
    if method not in METHODS:
        raise InputError(f"placement method must be one of {', '.join(METHODS)} "
                         f"(got {method!r})")
    v = view_direction(point, eye=eye, view=view)
    if method == "reflection":
        return reflected_direction(normal, v)
    if method == "illumination":
        return facing_direction(normal)
    return rim_direction(normal, v, grazing)


def map_position(method: str, point: ArrayLike, normal: ArrayLike, *, preset: str,
                 eye: ArrayLike | None = None, view: ArrayLike | None = None,
                 grazing: float = DEFAULT_GRAZING) -> tuple[float, float]:
    """(u, t) on a lat-long map in ``preset``'s layout (u from the left in [0, 1), t from
    the top in [0, 1]) of :func:`place`'s direction: the canvas's cursor marker."""
    u, t = directions_to_preset_uv(preset, place(method, point, normal, eye=eye, view=view,
                                                 grazing=grazing))
    return float(u), float(t)
