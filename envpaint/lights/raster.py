"""Placed lights rasterised sharply into a lat-long map in any preset's layout.

Each light is evaluated only inside a cap that bounds it (its farthest corner plus the edge
ramp and a pixel): rows within the cap's polar band, in blocks of rows, and in each block
the columns within the cap's azimuthal half-width at its rows, wrapped across the seam. A
cap over a pole takes whole rows. The pixel directions are those of
:func:`envpaint.io.envmap.preset_directions`, rebuilt per block from its rows and columns
(it is separable), so a map of any size costs memory for its own pixels only.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator

import numpy as np
from numpy.typing import NDArray

from envpaint.errors import InputError
from envpaint.io.envmap import preset_directions
from envpaint.lights.field import coverage, edge_factor, edge_normals, max_width, ramp_width
from envpaint.lights.shapes import Light

F64 = NDArray[np.float64]
F32 = NDArray[np.float32]
BLOCK_ROWS = 64


class Grid:
    """A preset's pixel grid as separable parts: per-row polar angle, per-column azimuth."""

    def __init__(self, preset: str, width: int, height: int) -> None:
        rows = preset_directions(preset, 2, height)[:, 0]  # (H, 3) at column 0
        cols = preset_directions(preset, width, 3)[1]  # (W, 3) on the equator
        self.width, self.height = width, height
        self.cos_theta = rows[:, 1]
        self.sin_theta = np.hypot(rows[:, 0], rows[:, 2])
        self.theta = np.arctan2(self.sin_theta, self.cos_theta)
        self.col_x, self.col_z = cols[:, 0], cols[:, 2]
        self.phi0 = math.atan2(cols[0, 0], -cols[0, 2])  # azimuth of column 0
        self.dtheta = float(np.mean(np.diff(self.theta)))
        self.dphi = 2.0 * math.pi / width

    def dots(self, rows: slice, cols: NDArray[np.int64], m: F64) -> F64:
        """d.m over the block (rows, cols): sin(theta) (x_i m_x + z_i m_z) + cos(theta) m_y."""
        across = self.col_x[cols] * m[0] + self.col_z[cols] * m[2]
        out = np.multiply.outer(self.sin_theta[rows], across)
        out += (self.cos_theta[rows] * m[1])[:, None]
        return out

    def directions_at(self, rows: slice, cols: NDArray[np.int64],
                      where: tuple[NDArray[np.intp], ...]) -> F64:
        """Directions (k, 3) of the block's pixels at index arrays ``where`` (into the block)."""
        j = np.arange(self.height)[rows][where[0]]
        i = cols[where[1]]
        st = self.sin_theta[j]
        return np.stack([self.col_x[i] * st, self.cos_theta[j], self.col_z[i] * st], axis=-1)

    def columns(self, phi: float, half_width: float) -> list[NDArray[np.int64]]:
        """Runs of consecutive column indices (at most two, split at the seam) whose azimuth
        is within ``half_width`` of ``phi``, wrapping."""
        if half_width >= math.pi - self.dphi:
            return [np.arange(self.width)]
        start = math.floor((phi - half_width - self.phi0) / self.dphi) - 1
        count = min(self.width, math.ceil(2.0 * half_width / self.dphi) + 3)
        start %= self.width
        first = np.arange(start, min(start + count, self.width))
        rest = np.arange(0, start + count - self.width)
        return [run for run in (first, rest) if run.size]


def bounding_radius(light: Light, pixel: float) -> float:
    """An angle (radians) from the centre beyond which the light's coverage is 0.

    The farthest corner of the shape grown by the ramp's half-width and ``pixel`` (the
    largest cell extent), with a 1.5 x margin on the growth for the disc's first-order
    distance; capped at π.
    """
    alpha, beta = light.half_angles()
    grow = 0.5 * math.hypot(ramp_width(light), pixel) + pixel
    if light.shape == "disc":
        grow *= 1.5
        reach = max(alpha, beta) + grow
        return min(math.pi, reach)
    alpha, beta = alpha + grow, beta + grow
    if max(alpha, beta) >= math.pi / 2:
        return math.pi
    return min(math.pi, math.atan(math.hypot(math.tan(alpha), math.tan(beta))))


def add_lights(image: NDArray[np.floating], lights: Iterable[Light], preset: str) -> None:
    """Add the lights' radiance into ``image`` (H, W, 3), a map in ``preset``'s layout, in
    place (float32 or float64)."""
    if image.ndim != 3 or image.shape[2] != 3:
        raise InputError(f"expected an (H, W, 3) lat-long map, got shape {image.shape}")
    height, width = image.shape[:2]
    grid = Grid(preset, width, height)
    for light in lights:
        _add_one(image, light, grid)


def rasterise(lights: Iterable[Light], preset: str, width: int, height: int, *,
              dtype: type = np.float32) -> NDArray[np.floating]:
    """A (height, width, 3) map in ``preset``'s layout holding the lights alone."""
    preset_directions(preset, 2, height)  # checks the preset and the height first
    preset_directions(preset, width, 3)
    image: NDArray[np.floating] = np.zeros((height, width, 3), dtype=dtype)
    add_lights(image, lights, preset)
    return image


def cap_windows(grid: Grid, centre: NDArray, radius: float
                ) -> Iterator[tuple[slice, NDArray[np.int64]]]:
    """The grid's windows (a block of rows, a run of columns) covering the cap of angular
    ``radius`` about the unit ``centre``: the traversal of the module docstring."""
    theta_c = math.acos(max(-1.0, min(1.0, float(centre[1]))))
    phi_c = math.atan2(float(centre[0]), -float(centre[2]))
    sin_c = math.sin(theta_c)
    rows = np.flatnonzero(np.abs(grid.theta - theta_c) <= radius + grid.dtheta)
    if rows.size == 0:
        return
    for start in range(int(rows[0]), int(rows[-1]) + 1, BLOCK_ROWS):
        block = slice(start, min(start + BLOCK_ROWS, int(rows[-1]) + 1))
        for cols in grid.columns(phi_c, _half_width(grid, block, theta_c, sin_c, radius)):
            yield block, cols


def _add_one(image: NDArray[np.floating], light: Light, grid: Grid) -> None:
    radius = bounding_radius(light, max(grid.dtheta, grid.dphi))
    value = light.radiance_inside().astype(image.dtype)
    for block, cols in cap_windows(grid, np.asarray(light.centre), radius):
        cover = block_coverage(light, grid, block, cols)
        run = slice(int(cols[0]), int(cols[-1]) + 1)
        image[block, run] += cover[..., None].astype(image.dtype) * value


def block_coverage(light: Light, grid: Grid, block: slice, cols: NDArray[np.int64]) -> F64:
    """Coverage (rows, cols) of a block of the grid, equal to :func:`coverage` at its pixel
    directions: the edge dot products are separable in rows and columns, so only pixels
    within the widest ramp of an edge get the full formula."""
    footprint = (grid.dtheta, grid.dphi)
    half = 0.5 * max_width(light, footprint)
    if light.shape == "disc":
        e1, e2, c = light.frame()
        a, b = light.half_extents()
        rho = np.hypot(grid.dots(block, cols, e1) / a, grid.dots(block, cols, e2) / b)
        q = rho - grid.dots(block, cols, c)
        # |grad q| <= 1 / min(a, b) + 1, so |q| beyond this is more than half a ramp away
        band = math.tan(half) * (1.0 / min(a, b) + 1.0) if half < 1.5 else math.inf
        cover = (q <= -band).astype(np.float64)
        rim = np.nonzero(np.abs(q) < band)
        cover[rim] = coverage(light, grid.directions_at(block, cols, rim), footprint)
        return cover
    soft, limit = ramp_width(light), math.sin(min(half, math.pi / 2))
    normals = edge_normals(light)
    dots = [grid.dots(block, cols, m) for m in normals]
    dead = np.zeros(dots[0].shape, dtype=bool)
    for dot in dots:
        dead |= dot <= -limit
    cover = np.where(dead, 0.0, 1.0)
    for dot, m in zip(dots, normals, strict=True):
        rim = np.nonzero(np.abs(dot) < limit)  # dead pixels stay 0 whatever they get
        if rim[0].size:
            d = grid.directions_at(block, cols, rim)
            cover[rim] *= edge_factor(dot[rim], d, m, soft, footprint)
    return cover


def _half_width(grid: Grid, block: slice, theta_c: float, sin_c: float,
                radius: float) -> float:
    """The largest azimuthal half-width of the cap (centre polar angle theta_c, angular
    radius ``radius``) over the rows of ``block``, plus a column: π where a row's circle
    lies wholly inside the cap or the cap holds a pole."""
    if radius >= theta_c or radius >= math.pi - theta_c:
        return math.pi
    cos_t, sin_t = grid.cos_theta[block], grid.sin_theta[block]
    denom = sin_t * sin_c
    with np.errstate(divide="ignore", invalid="ignore"):
        cos_half = (math.cos(radius) - cos_t * math.cos(theta_c)) / denom
    cos_half = np.where(denom > 0, cos_half, -1.0)
    return float(np.arccos(np.clip(cos_half, -1.0, 1.0)).max()) + grid.dphi
