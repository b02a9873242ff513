"""Directions on the unit sphere: the equirectangular convention and quadrature sets.

World frame: right-handed, +Y up. The lat-long convention is Mitsuba 3's ``envmap``
(see docs/conventions.md):

- row ``j`` of ``H`` is at ``v = j / (H - 1)``: row 0 is +Y, the last row is -Y;
- column ``i`` of ``W`` is at ``u = (i + 0.5) / W`` (texel centres, as Mitsuba 3.9's
  ``envmap`` reads it): u = 0 is -Z, u = 0.25 is +X, u = 0.5 is +Z;
- ``phi = 2 pi u``, ``theta = pi v``, ``d = (sin phi sin theta, cos theta, -cos phi sin theta)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]


def equirect_directions(width: int, height: int) -> F64:
    """Pixel directions of a lat-long image. Returns (height, width, 3) float64, world space."""
    theta = np.pi * np.arange(height) / (height - 1)
    phi = 2.0 * np.pi * (np.arange(width) + 0.5) / width
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    sp, cp = np.sin(phi)[None, :], np.cos(phi)[None, :]
    return np.stack(np.broadcast_arrays(sp * st, ct, -cp * st), axis=-1)


def equirect_solid_angles(width: int, height: int) -> F64:
    """Quadrature weights (steradians) of the pixels of a lat-long image: (height, width).

    Trapezoid rule in theta, so the weights sum to 4 pi up to O(1/height^2).
    """
    theta = np.pi * np.arange(height) / (height - 1)
    w_theta = np.full(height, np.pi / (height - 1))
    w_theta[[0, -1]] *= 0.5
    row = np.sin(theta) * w_theta * (2.0 * np.pi / width)
    return np.repeat(row[:, None], width, axis=1)


def directions_to_equirect(dirs: F64) -> tuple[F64, F64]:
    """(u, v) in [0, 1) x [0, 1] for unit directions (..., 3), Mitsuba's convention."""
    u = np.mod(np.arctan2(dirs[..., 0], -dirs[..., 2]) / (2.0 * np.pi), 1.0)
    v = np.arccos(np.clip(dirs[..., 1], -1.0, 1.0)) / np.pi
    return u, v


def sample_equirect(image: NDArray[np.floating], dirs: F64) -> F64:
    """Bilinear lookup of a lat-long image (H, W, C) in directions (..., 3). Wraps in u."""
    h, w = image.shape[:2]
    u, v = directions_to_equirect(dirs)
    x, y = u * w - 0.5, v * (h - 1)
    x0, y0 = np.floor(x).astype(np.int64), np.minimum(np.floor(y).astype(np.int64), h - 2)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]
    x0 %= w
    x1 = (x0 + 1) % w
    img = np.asarray(image, dtype=np.float64)
    top = img[y0, x0] * (1 - fx) + img[y0, x1] * fx
    bottom = img[y0 + 1, x0] * (1 - fx) + img[y0 + 1, x1] * fx
    return top * (1 - fy) + bottom * fy


def fibonacci_sphere(count: int) -> F64:
    """``count`` nearly uniform unit directions (count, 3), each standing for 4 pi / count sr."""
    i = np.arange(count) + 0.5
    y = 1.0 - 2.0 * i / count
    r = np.sqrt(np.maximum(0.0, 1.0 - y * y))
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    return np.stack([r * np.cos(phi), y, r * np.sin(phi)], axis=1)


def tangent_frames(normals: F64) -> tuple[F64, F64]:
    """Orthonormal tangents (t, b) with (t, b, n) right-handed, for unit normals (m, 3)."""
    helper = np.where(np.abs(normals[:, 1:2]) < 0.9, [[0.0, 1.0, 0.0]], [[1.0, 0.0, 0.0]])
    t = np.cross(helper, normals)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    return t, np.cross(normals, t)
