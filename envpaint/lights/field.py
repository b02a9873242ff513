"""How much of a light each direction sees: coverage in [0, 1] and radiance.

Coverage is worked out in closed form from a direction's signed angular distance ``s`` to
the light's edge (positive inside), through a smoothstep ramp centred on the edge:

    ramp(s) = lerp(t, smoothstep(t), w_soft² / w²),   t = clip(1/2 + s / w),
    w = sqrt(w_soft² + f²),

where ``w_soft = softness / SMOOTHSTEP_90_10`` makes the 90→10 % fall exactly ``softness``
wide, and ``f`` is the pixel's footprint across the edge (the lat-long cell's extent
projected on the edge's normal, ``|n.e_θ| Δθ + |n.e_φ| sinθ Δφ``). A hard edge is the
linear ramp of a box filter one pixel wide (its samples keep the edge's position, so the
map's integral, at any offset); a soft edge is the smoothstep, blurred by the pixel in
quadrature (at 4k a pixel widens a 0.5° edge by under 1 %). With no footprint and no
softness the ramp is a step.

- Rectangle and strip: the edges are great circles with inward plane normals
  ``m = sin(alpha) c ∓ cos(alpha) e1`` and ``sin(beta) c ∓ cos(beta) e2``, each at the
  angular distance ``asin(d.m)``; the coverage is the product of the four ramps, so an edge
  falls exactly as ``ramp`` away from the corners, and the corners round off.
- Disc: the cone ``q(d) = sqrt((d.e1/a)² + (d.e2/b)²) − d.c = 0``; the distance is
  ``atan(−q / |∇q|)`` with ∇q the gradient on the sphere: exact for a round disc, first
  order for an elliptical one.

Everything is per direction, so the seam and the poles need no special case.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from envpaint.lights.shapes import SMOOTHSTEP_90_10, Light

F64 = NDArray[np.float64]
Footprint = tuple[ArrayLike, ArrayLike]  # (dtheta, dphi) per direction, broadcastable


def ramp_width(light: Light) -> float:
    """The full width (radians) of the smoothstep the softness alone asks for."""
    return float(light.softness) / SMOOTHSTEP_90_10


def coverage(light: Light, dirs: ArrayLike, footprint: Footprint | None = None) -> F64:
    """Coverage in [0, 1] of unit world directions ``dirs`` (..., 3): returns (...).

    ``footprint`` = (dtheta, dphi), the lat-long cell's polar and azimuthal extent (radians)
    at each direction, broadcastable to ``dirs.shape[:-1]``; None for point samples.
    """
    d = np.asarray(dirs, dtype=np.float64)
    if light.shape == "disc":
        return _disc(light, d, footprint)
    return _rectangle(light, d, footprint)


def radiance(light: Light, dirs: ArrayLike, footprint: Footprint | None = None) -> F64:
    """Linear RGB radiance (..., 3) of the light alone along ``dirs`` (..., 3)."""
    return coverage(light, dirs, footprint)[..., None] * light.radiance_inside()


def edge_normals(light: Light) -> F64:
    """(4, 3) inward unit normals of the planes of a rectangle's edges (±e1, then ±e2)."""
    e1, e2, c = light.frame()
    alpha, beta = light.half_angles()
    sa, ca, sb, cb = np.sin(alpha), np.cos(alpha), np.sin(beta), np.cos(beta)
    return np.stack([sa * c - ca * e1, sa * c + ca * e1, sb * c - cb * e2, sb * c + cb * e2])


def _rectangle(light: Light, d: F64, footprint: Footprint | None) -> F64:
    soft = ramp_width(light)
    out = np.ones(d.shape[:-1])
    for m in edge_normals(light):
        out *= edge_factor(d @ m, d, m, soft, footprint)
    return out


def edge_factor(dot: F64, d: F64, m: F64, soft: float, footprint: Footprint | None) -> F64:
    """One rectangle edge's ramp at directions ``d`` (..., 3) with ``dot`` = d.m (...)."""
    distance = np.arcsin(np.clip(dot, -1.0, 1.0))
    if footprint is None:
        return _ramp(distance, soft, soft)
    # the gradient of asin(d.m) on the sphere is m - (d.m) d, of length sqrt(1 - (d.m)²); its
    # part along Y x d is m.(Y x d) = m_x d_z - m_z d_x
    length = np.sqrt(np.maximum(1.0 - dot * dot, 0.0))
    across = np.abs(m[0] * d[..., 2] - m[2] * d[..., 0])
    return _ramp(distance, _cell_width(soft, d, across, length, footprint), soft)


def max_width(light: Light, footprint: tuple[float, float] | None) -> float:
    """An upper bound on the ramp's full width over all directions (radians)."""
    soft = ramp_width(light)
    return soft if footprint is None else float(np.hypot(soft, sum(footprint)))


def _disc(light: Light, d: F64, footprint: Footprint | None) -> F64:
    e1, e2, c = light.frame()
    a, b = light.half_extents()
    x, y = (d @ e1) / a, (d @ e2) / b
    rho = np.hypot(x, y)
    q = rho - d @ c
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(rho > 0, 1.0 / rho, 0.0)
    grad = ((x * inv / a)[..., None] * e1 + (y * inv / b)[..., None] * e2) - c
    grad -= np.sum(grad * d, axis=-1, keepdims=True) * d
    norm = np.linalg.norm(grad, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        distance = np.arctan(np.where(norm > 0, -q / norm, np.where(q < 0, np.inf, -np.inf)))
    soft = ramp_width(light)
    width = soft if footprint is None else _width(soft, d, grad, footprint)
    return _ramp(distance, width, soft)


def _width(soft: float, d: F64, tangent: F64, footprint: Footprint) -> F64:
    """sqrt(soft² + f²) with f the cell's extent across the edge whose normal is ``tangent``."""
    across = np.abs(tangent[..., 0] * d[..., 2] - tangent[..., 2] * d[..., 0])
    return _cell_width(soft, d, across, np.linalg.norm(tangent, axis=-1), footprint)


def _cell_width(soft: float, d: F64, across: F64, length: F64, footprint: Footprint) -> F64:
    """sqrt(soft² + f²), f = |n.e_θ| Δθ + |n.e_φ| sinθ Δφ for the unit edge normal
    n = tangent / length, given across = |tangent . (Y x d)| = |n.e_φ| sinθ x length."""
    dtheta, dphi = (np.asarray(v, dtype=np.float64) for v in footprint)
    sin_theta = np.hypot(d[..., 0], d[..., 2])
    with np.errstate(divide="ignore", invalid="ignore"):
        across = np.where(length > 0, across / length, 0.0)
        along_phi = np.clip(np.where(sin_theta > 0, across / sin_theta, 0.0), 0.0, 1.0)
    cell = np.sqrt(1.0 - along_phi**2) * dtheta + across * dphi
    return np.sqrt(soft * soft + cell * cell)


def _ramp(distance: F64, width: F64 | float, soft: float) -> F64:
    """The edge profile at ``distance`` from the edge over a ramp ``width`` wide: a blend of
    smoothstep (the softness's share ``soft² / width²``) and the linear ramp (the pixel's,
    a box filter, whose samples keep the edge's position at any offset); a step at width 0."""
    width = np.asarray(width, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(width > 0, 0.5 + distance / width, np.where(distance >= 0, 1.0, 0.0))
        share = np.where(width > 0, (soft * soft) / (width * width), 1.0)
    t = np.clip(t, 0.0, 1.0)
    return t + share * (t * t * (3.0 - 2.0 * t) - t)
