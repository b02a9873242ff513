"""The ground-truth environment of the target-matching benchmark: a procedural sky with a sun
and three coloured panels, as a lat-long raster in envpaint's (Mitsuba's) layout.

Everything is a closed-form function of the direction, so any resolution is the same sky.
Azimuth is measured from +Z (towards the bench camera) and grows towards +X.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from envpaint.io.envmap import preset_directions

F64 = NDArray[np.float64]

ZENITH = np.array([0.20, 0.35, 0.75])
HORIZON = np.array([0.85, 0.85, 0.80])
BELOW = np.array([0.12, 0.10, 0.08])
SUN_DIRECTION = np.array([-0.45, 0.80, 0.40]) / np.linalg.norm([-0.45, 0.80, 0.40])
SUN_RADIUS_DEG = 3.0
SUN_RADIANCE = np.array([60.0, 54.0, 45.0])
#: (radiance, azimuth range, elevation range) in degrees
PANELS = (
    (np.array([4.0, 1.6, 0.4]), (60.0, 100.0), (5.0, 35.0)),  # orange, on the right (+X)
    (np.array([0.4, 1.8, 3.0]), (-110.0, -70.0), (10.0, 40.0)),  # cyan, on the left (-X)
    (np.array([0.5, 2.5, 0.6]), (160.0, 200.0), (20.0, 45.0)),  # green, behind (-Z)
)
EDGE_DEG = 1.5  # soft edges, so a resampled sky stays close to the closed form


def _step(x: F64, edge: float) -> F64:
    """0 below -edge/2, 1 above +edge/2, smooth between."""
    t = np.clip(x / edge + 0.5, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def sky_radiance(dirs: F64) -> F64:
    """Linear RGB radiance (..., 3) arriving from unit directions (..., 3)."""
    d = np.asarray(dirs, dtype=np.float64)
    elev = np.degrees(np.arcsin(np.clip(d[..., 1], -1.0, 1.0)))
    azim = np.degrees(np.arctan2(d[..., 0], d[..., 2])) % 360.0
    s = np.clip(d[..., 1], 0.0, 1.0)[..., None]
    sky = ZENITH + (HORIZON - ZENITH) * (1.0 - s) ** 3
    above = _step(elev, 2.0)[..., None]
    out = above * sky + (1.0 - above) * BELOW
    for colour, (a0, a1), (e0, e1) in PANELS:
        da = (azim - a0) % 360.0  # degrees past the panel's left edge
        width = (a1 - a0) % 360.0
        inside_a = _step(da, EDGE_DEG) * _step(width - da, EDGE_DEG)
        inside_e = _step(elev - e0, EDGE_DEG) * _step(e1 - elev, EDGE_DEG)
        out = out + (inside_a * inside_e)[..., None] * colour
    angle = np.degrees(np.arccos(np.clip(d @ SUN_DIRECTION, -1.0, 1.0)))
    out = out + _step(SUN_RADIUS_DEG - angle, 1.0)[..., None] * SUN_RADIANCE
    return out


def sky_image(width: int) -> NDArray[np.float32]:
    """The sky as a (width / 2, width, 3) float32 lat-long raster in the Mitsuba layout."""
    dirs = preset_directions("mitsuba", width, width // 2)
    return sky_radiance(dirs).astype(np.float32)


def box_filtered_sky(width: int, sub: int = 8) -> NDArray[np.float32]:
    """The sky averaged (solid-angle weighted) over each pixel's cell of a width x width / 2
    Mitsuba-layout map: column i spans u in [i, i + 1] / W, row j spans v within half a row of
    j / (H - 1), the pole rows reaching the poles. ``sub`` x ``sub`` samples per pixel."""
    height = width // 2
    offsets = (np.arange(sub) + 0.5) / sub  # within a cell
    u = ((np.arange(width)[:, None] + offsets[None, :]) / width).ravel()  # (W sub,)
    v = ((np.arange(height)[:, None] - 0.5 + offsets[None, :]) / (height - 1)).ravel()
    v = np.clip(v, 0.0, 1.0)
    theta, phi = np.pi * v[:, None], 2 * np.pi * u[None, :]
    dirs = np.stack([np.sin(phi) * np.sin(theta), np.cos(theta) + 0 * phi,
                     -np.cos(phi) * np.sin(theta)], axis=-1)
    weight = np.sin(theta) + 0 * phi + 1e-12
    value = sky_radiance(dirs) * weight[..., None]
    value = value.reshape(height, sub, width, sub, 3).sum(axis=(1, 3))
    norm = weight.reshape(height, sub, width, sub).sum(axis=(1, 3))
    return (value / norm[..., None]).astype(np.float32)
