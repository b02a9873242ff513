"""A base HDRI kept at full resolution: the image exactly as loaded, in its own layout.

``evaluate`` and ``raster`` read it through a rotation R (the design's): the rotated map
is B(R^T w). Lookups are bilinear in float32 and run by blocks of directions, so an 8k
base is read without float64 copies of it. ``reduced`` gives area-weighted smaller
versions (cached), on which the lobe projection and the shading's quadratures run.
"""

from __future__ import annotations

import os
from functools import cached_property
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from envpaint.errors import InputError
from envpaint.io.envmap import (
    PRESETS,
    directions_to_preset_uv,
    environment_samples,
    preset_directions,
    preset_solid_angles,
)

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
#: directions per lookup block (bounds the temporaries of an 8k raster)
BLOCK = 1 << 20


class BaseMap:
    """image : (H, W, 3) linear RGB radiance, finite and >= 0, in ``preset``'s layout."""

    def __init__(self, image: NDArray, preset: str = "mitsuba", *,
                 source: str | Path | None = None) -> None:
        if preset not in PRESETS:
            raise InputError(f"unknown environment preset {preset!r}; "
                             f"expected one of {', '.join(PRESETS)}", source)
        img = np.asarray(image)
        if img.ndim != 3 or img.shape[2] != 3 or min(img.shape[:2]) < 3:
            raise InputError(f"expected an (H, W, 3) lat-long map, got shape {img.shape}",
                             source)
        img = np.ascontiguousarray(img, dtype=np.float32)
        if not np.all(np.isfinite(img)) or img.min() < 0:
            raise InputError("an environment map needs finite radiance >= 0", source)
        self.image, self.preset, self.source = img, preset, source
        self._reduced: dict[int, BaseMap] = {}
        self._centroids: dict[int, tuple[F64, F64, F32]] = {}

    @classmethod
    def load(cls, path: str | os.PathLike[str], preset: str = "mitsuba") -> BaseMap:
        from envpaint.io.images import load_image

        return cls(load_image(path), preset, source=Path(path))

    @property
    def height(self) -> int:
        return int(self.image.shape[0])

    @property
    def width(self) -> int:
        return int(self.image.shape[1])

    @cached_property
    def mean(self) -> F64:
        """The mean radiance over the sphere (3,)."""
        omega = preset_solid_angles(self.preset, self.width, self.height)
        return np.einsum("hw,hwc->c", omega, self.image, dtype=np.float64) / omega.sum()

    def evaluate(self, dirs: NDArray, rotation: F64 | None = None) -> F32:
        """Radiance (..., 3) float32 of the map rotated by ``rotation`` (3, 3) at world
        directions (..., 3): bilinear, wrapping in azimuth and clamped at the poles."""
        dirs = np.asarray(dirs)
        flat = dirs.reshape(-1, 3)
        out = np.empty((len(flat), 3), np.float32)
        for s in range(0, len(flat), BLOCK):
            d = flat[s : s + BLOCK].astype(np.float64)
            out[s : s + BLOCK] = self._bilinear(d if rotation is None else d @ rotation)
        return out.reshape(*dirs.shape[:-1], 3)

    def raster(self, width: int, height: int, preset: str = "mitsuba",
               rotation: F64 | None = None) -> F32:
        """The rotated map as a (height, width, 3) float32 image in ``preset``'s layout."""
        out = np.empty((height, width, 3), np.float32)
        step = max(1, BLOCK // width)
        for r0 in range(0, height, step):
            dirs = preset_directions(preset, width, height, rows=(r0, r0 + step))
            out[r0 : r0 + step] = self.evaluate(dirs, rotation)
        return out

    def reduced(self, width: int) -> BaseMap:
        """An area-weighted copy at most ``width`` wide (self when already as small)."""
        if self.width <= width:
            return self
        if width not in self._reduced:
            self._reduced[width] = BaseMap(_area_reduce(self.image, self.preset, width),
                                           self.preset, source=self.source)
        return self._reduced[width]

    def samples(self) -> tuple[F64, F64, F32]:
        """Quadrature (dirs (m, 3), solid angles (m,), values (m, 3)) in the map's frame."""
        return environment_samples(self.image, self.preset, source=self.source)

    def reduced_samples(self, width: int) -> tuple[F64, F64, F32]:
        """``reduced(width).samples()``, each texel placed at the centroid of the power it
        holds rather than at its centre: a sun smaller than a texel stays where it is."""
        key = -width
        if key not in self._centroids:
            dirs, omega, values = self.reduced(width).samples()
            if self.width > width:
                dirs = _power_centroids(self.image, self.preset, width, dirs)
            self._centroids[key] = (dirs, omega, values)
        return self._centroids[key]

    def _bilinear(self, d: F64) -> F32:
        img, (height, width) = self.image, self.image.shape[:2]
        u, t = directions_to_preset_uv(self.preset, d)
        x = np.mod(u * width - 0.5, width)
        centred = self.preset != "mitsuba"
        y = np.clip(t * height - 0.5 if centred else t * (height - 1), 0.0, height - 1)
        x0 = np.floor(x).astype(np.int64) % width
        y0 = np.minimum(np.floor(y).astype(np.int64), height - 2)
        fx = (x - np.floor(x)).astype(np.float32)[:, None]
        fy = (y - y0).astype(np.float32)[:, None]
        x1 = (x0 + 1) % width
        top = img[y0, x0] * (1 - fx) + img[y0, x1] * fx
        bottom = img[y0 + 1, x0] * (1 - fx) + img[y0 + 1, x1] * fx
        return top * (1 - fy) + bottom * fy


def _blocks(preset: str, w: int, h: int, width: int) -> tuple[NDArray, NDArray, F64]:
    """The block edges of ``_area_reduce`` (rows, columns) and the texels' solid angles."""
    height = max(3, round(width * h / w))
    cols = np.linspace(0, w, width + 1).astype(np.int64)[:-1]
    rows = np.linspace(0, h, height + 1).astype(np.int64)[:-1]
    return rows, cols, preset_solid_angles(preset, w, h).astype(np.float64)


def _power_centroids(image: F32, preset: str, width: int, centres: F64) -> F64:
    """Per block of ``_area_reduce``: the unit mean direction weighted by luminance times
    solid angle, (m, 3); the block's centre where it holds no power."""
    h, w = image.shape[:2]
    rows, cols, omega = _blocks(preset, w, h, width)
    weight = (image @ np.array([0.2126, 0.7152, 0.0722], np.float32)) * omega
    out = np.empty((len(rows), len(cols), 3))
    for r0, r1 in zip(rows, [*rows[1:], h], strict=True):  # by bands: no (H, W, 3) float64
        d = preset_directions(preset, w, h, rows=(int(r0), int(r1)))
        band = (d * weight[r0:r1, :, None]).sum(axis=0)  # (W, 3)
        out[np.searchsorted(rows, r0)] = np.add.reduceat(band, cols, axis=0)
    norm = np.linalg.norm(out, axis=2, keepdims=True).reshape(-1, 1)
    flat = out.reshape(-1, 3)
    return np.where(norm > 1e-30, flat / np.maximum(norm, 1e-30), centres)


def _area_reduce(image: F32, preset: str, width: int) -> F32:
    """Solid-angle-weighted means over blocks of texels: a (ceil, width) image whose
    radiance integrates like the input's (the power of a small sun is kept). By bands of
    rows, so an 8k map is never copied whole in float64."""
    h, w = image.shape[:2]
    rows, cols, omega = _blocks(preset, w, h, width)
    out = np.empty((len(rows), len(cols), 3), np.float32)
    for k, (r0, r1) in enumerate(zip(rows, [*rows[1:], h], strict=True)):
        band = image[r0:r1].astype(np.float64) * omega[r0:r1, :, None]
        power = np.add.reduceat(band.sum(axis=0), cols, axis=0)  # (width, 3)
        area = np.add.reduceat(omega[r0:r1].sum(axis=0), cols)
        out[k] = power / np.maximum(area, 1e-30)[:, None]
    return out
