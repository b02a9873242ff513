"""Lat-long environment maps in the layouts that host applications read.

World frame: envpaint's, right-handed and +Y up. A *preset* names the layout one host
expects in an equirectangular file; docs/conventions.md derives each one from the host's
source code. In every preset, row 0 is the top of the file (+Y) and column ``i`` is at
``u = (i + 0.5) / W``. With ``t`` the vertical position from the top of the file:

=========  ==========================  =================================================
preset     rows                        pixel (u, t) looks along (world, +Y up)
=========  ==========================  =================================================
mitsuba    ``t = j / (H - 1)``         ``(sin 2πu sin πt, cos πt, -cos 2πu sin πt)``
threejs    ``t = (j + 0.5) / H``       ``(-cos 2πu sin πt, cos πt, -sin 2πu sin πt)``
blender    ``t = (j + 0.5) / H``       same as threejs (after the glTF Y-up import)
=========  ==========================  =================================================

So a three.js or Blender map is a Mitsuba map rolled right by a quarter turn (W/4
columns), with its rows at texel centres. ``resample_to_preset`` rasterises the
engine's lighting straight into any of these layouts, and ``load_environment`` (a file)
or ``environment_samples`` (an array) turns a map in any of them into quadrature
samples in the world frame.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from envpaint.errors import InputError
from envpaint.io.images import load_image

PRESETS = ("mitsuba", "threejs", "blender")
MIN_WIDTH, MIN_HEIGHT, MAX_SIDE = 2, 3, 32768  # Mitsuba's envmap refuses < 2 x 3

F64 = NDArray[np.float64]
RadianceFn = Callable[[F64], ArrayLike]
log = logging.getLogger(__name__)


@dataclass(frozen=True)
class _Layout:
    """A lat-long layout as a change of Mitsuba's: an azimuth shift and a row grid."""

    u_shift: float  # pixel u looks where Mitsuba's u + u_shift looks
    centred_rows: bool  # rows at texel centres (j + 0.5) / H, else at j / (H - 1)


_LAYOUTS = {
    "mitsuba": _Layout(u_shift=0.0, centred_rows=False),
    "threejs": _Layout(u_shift=-0.25, centred_rows=True),
    "blender": _Layout(u_shift=-0.25, centred_rows=True),
}


def preset_directions(preset: str, width: int, height: int,
                      rows: tuple[int, int] | None = None) -> F64:
    """World directions (+Y up) of the pixel centres of a map in ``preset``'s layout.

    Returns (height, width, 3) float64 unit vectors; [j, i] is row j (from the top),
    column i (from the left). ``rows`` (r0, r1) gives only those rows of the grid.
    """
    layout = _layout(preset)
    _check_size(width, height)
    u = (np.arange(width) + 0.5) / width
    t = _row_t(layout, height)
    if rows is not None:
        t = t[rows[0] : rows[1]]
    return _directions(layout, u[None, :], t[:, None])


def preset_solid_angles(preset: str, width: int, height: int) -> F64:
    """Solid angle (sr) of each pixel's cell in ``preset``'s layout: (height, width).

    Each cell spans 2π/W in azimuth and, in polar angle, the band halfway to its
    neighbouring rows (clipped at the poles), so the weights sum to 4π exactly.
    """
    layout = _layout(preset)
    _check_size(width, height)
    if layout.centred_rows:
        edges = np.pi * np.arange(height + 1) / height
    else:
        step = np.pi / (height - 1)
        edges = np.clip(step * (np.arange(height + 1) - 0.5), 0.0, np.pi)
    band = np.cos(edges[:-1]) - np.cos(edges[1:])
    return np.repeat((band * 2.0 * np.pi / width)[:, None], width, axis=1)


def directions_to_preset_uv(preset: str, dirs: ArrayLike) -> tuple[F64, F64]:
    """Where unit world directions (..., 3) land in ``preset``'s file.

    Returns (u, t), both (...): u in [0, 1) from the left edge, t in [0, 1] from the top.
    """
    layout = _layout(preset)
    d = np.asarray(dirs, dtype=np.float64)
    u = np.mod(np.arctan2(d[..., 0], -d[..., 2]) / (2.0 * np.pi) - layout.u_shift, 1.0)
    t = np.arccos(np.clip(d[..., 1], -1.0, 1.0)) / np.pi
    return u, t


def sample_preset(image: ArrayLike, preset: str, dirs: ArrayLike) -> F64:
    """Bilinear lookup of a map (H, W, C) in ``preset``'s layout, as the host reads it.

    ``dirs`` are (..., 3) unit world directions; returns (..., C) float64. Wraps in u,
    clamps at the first and last rows.
    """
    img = np.asarray(image, dtype=np.float64)
    layout = _layout(preset)
    height, width = img.shape[:2]
    u, t = directions_to_preset_uv(preset, dirs)
    x = np.mod(u * width - 0.5, width)
    y = t * height - 0.5 if layout.centred_rows else t * (height - 1)
    y = np.clip(y, 0.0, height - 1)
    x0 = np.floor(x).astype(np.int64) % width
    y0 = np.minimum(np.floor(y).astype(np.int64), height - 2)
    fx, fy = (x - np.floor(x))[..., None], (y - y0)[..., None]
    x1 = (x0 + 1) % width
    top = img[y0, x0] * (1 - fx) + img[y0, x1] * fx
    bottom = img[y0 + 1, x0] * (1 - fx) + img[y0 + 1, x1] * fx
    return top * (1 - fy) + bottom * fy


def resample_to_preset(radiance_fn: RadianceFn, preset: str, width: int,
                       height: int) -> NDArray[np.float32]:
    """Rasterise radiance into a (height, width, 3) float32 map in ``preset``'s layout.

    ``radiance_fn`` maps world directions (..., 3) to linear RGB radiance (..., 3); it is
    called once with the (height, width, 3) pixel directions.
    """
    dirs = preset_directions(preset, width, height)
    values = np.asarray(radiance_fn(dirs))
    if values.shape != (height, width, 3):
        raise InputError(f"radiance_fn returned shape {values.shape} for directions of "
                         f"shape {dirs.shape}; expected {(height, width, 3)}")
    return values.astype(np.float32)


def load_environment(path: str | os.PathLike[str],
                     preset: str = "mitsuba") -> tuple[F64, F64, NDArray[np.float32]]:
    """Quadrature samples of a lat-long ``.exr``/``.hdr`` file stored in ``preset``'s layout.

    Reads the file with :func:`~envpaint.io.images.load_image` and returns
    :func:`environment_samples` of it.
    """
    _layout(preset)
    return environment_samples(load_image(path), preset, source=Path(path))


def environment_samples(image: ArrayLike, preset: str = "mitsuba", *,
                        source: str | Path | None = None,
                        ) -> tuple[F64, F64, NDArray[np.float32]]:
    """Quadrature samples of a lat-long map (H, W, 3) in ``preset``'s layout.

    Returns ``(dirs, solid_angles, values)``: dirs (m, 3) float64 unit vectors in the
    world frame (+Y up), solid_angles (m,) float64 steradians summing to 4π (see
    :func:`preset_solid_angles`), values (m, 3) float32 linear RGB radiance, with
    m = H·W in row-major pixel order. ``source`` names the file in errors and warnings.
    """
    _layout(preset)
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] != 3:
        raise InputError(f"expected an (H, W, 3) lat-long map, got shape {img.shape}", source)
    height, width = img.shape[:2]
    if not (MIN_WIDTH <= width <= MAX_SIDE and MIN_HEIGHT <= height <= MAX_SIDE):
        raise InputError(f"a {width} x {height} image is not a usable lat-long map "
                         f"(at least {MIN_WIDTH} x {MIN_HEIGHT})", source)
    if width != 2 * height:
        log.warning("%s: %d x %d is not 2:1; reading it as lat-long anyway",
                    source or "environment", width, height)
    dirs = preset_directions(preset, width, height).reshape(-1, 3)
    omega = preset_solid_angles(preset, width, height).reshape(-1)
    return dirs, omega, img.reshape(-1, 3).astype(np.float32)


def _layout(preset: str) -> _Layout:
    try:
        return _LAYOUTS[preset]
    except (KeyError, TypeError):
        raise InputError(f"unknown environment preset {preset!r}; "
                         f"expected one of {', '.join(PRESETS)}") from None


def _check_size(width: int, height: int) -> None:
    if not (MIN_WIDTH <= width <= MAX_SIDE and MIN_HEIGHT <= height <= MAX_SIDE):
        raise InputError(f"lat-long size {width} x {height} out of range "
                         f"({MIN_WIDTH} x {MIN_HEIGHT} to {MAX_SIDE} per side)")


def _row_t(layout: _Layout, height: int) -> F64:
    rows = np.arange(height, dtype=np.float64)
    return (rows + 0.5) / height if layout.centred_rows else rows / (height - 1)


def _directions(layout: _Layout, u: F64, t: F64) -> F64:
    phi = 2.0 * np.pi * (u + layout.u_shift)
    theta = np.pi * t
    st = np.sin(theta)
    return np.stack(np.broadcast_arrays(np.sin(phi) * st, np.cos(theta), -np.cos(phi) * st),
                    axis=-1)
