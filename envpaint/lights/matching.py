"""Placed lights whose radiance the solve finds ("match this colour", issue 15).

A matched light's radiance inside, k (3,), joins the lobes as unknowns of the one
non-negative solve, channel by channel like them. Its column in a stroke's rows is its basis
projection through the rows the solver already has:

    colour_i = T'_i . L + T'_i . p k,    p = Gram^-1 (int G_j(w) coverage(w) dw)_j

p (n,) is the L2 projection of the light at unit radiance (its coverage alone). T'_i . p is
exact for a vertex whose transfer kernel lies in the lobes' span (a diffuse receiver nearly
does: its kernel is the clamped cosine times a smooth visibility; 0.2 % off on a Lambert
sphere, where the non-negative projection is 37 % off) and misses what the lobes cannot
hold: a glossy receiver's view of the light's edge, and a shadow edge sharper than the
lobes. p rings (signed lobes far from the light), so the column is 0 at a vertex that has
the whole light below its horizon (``facing``): a stroke that cannot see a light does not
pull on it. The strokes' targets leave the matched lights out of the fixed layer; once solved,
they are drawn at k into it and shaded exactly like any placed light (base/shading.py), so
what a stroke finally shows differs from what the solve aimed at by k (F_i - T'_i . p),
F_i the light's exact shading: tests/lights/test_matching.py measures it.

A matched light is regularised towards the radiance it had before the solve, at 1e-3 of
the weakest weight a lobe can have (maths/solver.EXTRA times the floor's): the strokes that
see it decide it, and one no stroke sees keeps its radiance.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from envpaint.io.envmap import preset_directions, preset_solid_angles
from envpaint.lights.placed import PlacedLight, rotated
from envpaint.lights.raster import bounding_radius, rasterise
from envpaint.lights.shapes import MAX_INTENSITY, Light

F64 = NDArray[np.float64]


class Basis(Protocol):
    """What a projection needs of a lobe basis (maths/srbf.SRBFBasis; envpaint.lights sits
    below maths, tests/test_architecture.py)."""

    @property
    def size(self) -> int: ...

    def project(self, dirs: F64, solid_angles: F64, values: F64) -> F64: ...

#: width of the lat-long the projection integrates the light's coverage on
PROJECTION_WIDTH = 1024
#: a solved radiance within this relative change of the light's keeps the light as it is
#: (no re-integration of the fixed layer for round-off)
UNCHANGED = 1e-9


def unit(light: Light) -> Light:
    """The light at unit radiance: white, intensity 1 (what its column is per unit of k)."""
    return dataclasses.replace(light, colour=(1.0, 1.0, 1.0), intensity=1.0)


def projection(light: Light, basis: Basis, width: int = PROJECTION_WIDTH) -> F64:
    """p (n,): the L2 lobe projection of the light's coverage (its radiance per unit k), in
    the light's own frame (the environment's, for a design's light)."""
    height = width // 2
    cover = rasterise([unit(light)], "mitsuba", width, height, dtype=np.float64)[..., 0]
    inside = cover > 0
    dirs = preset_directions("mitsuba", width, height)[inside]
    omega = preset_solid_angles("mitsuba", width, height)[inside]
    return basis.project(dirs, omega, cover[inside][:, None].astype(np.float64))[:, 0]


def facing(normals: F64, lights: list[Light], rotation: F64) -> NDArray[np.bool_]:
    """(m, e) True where some of light f (environment frame, shown turned by ``rotation``)
    is above the horizon of the world normal i (m, 3)."""
    out = np.zeros((len(normals), len(lights)), bool)
    for f, light in enumerate(lights):
        centre = np.asarray(rotated(light, rotation).centre)
        out[:, f] = normals @ centre > -np.sin(bounding_radius(light, 0.0))
    return out


def with_columns(rows: F64, w_brush: F64, projections: F64, seen: NDArray[np.bool_]
                 ) -> tuple[F64, F64]:
    """A stroke's rows (m, n, 3) and brush weights (m, n) with one column per matched light
    appended: T'_i . p_f per channel where the vertex sees the light (``seen`` (m, e),
    ``facing``), else 0, and brush weight 0 (the regulariser's floor alone)."""
    if len(projections) == 0:
        return rows, w_brush
    columns = np.einsum("mnc,fn->mfc", rows, projections) * seen[:, :, None]
    return (np.concatenate([rows, columns], axis=1),
            np.pad(w_brush, ((0, 0), (0, len(projections)))))


def with_radiance(light: Light, radiance: F64) -> Light:
    """The light with radiance inside ``radiance`` (3,) = colour x intensity: the colour keeps
    its largest channel (a white light stays at 1), the intensity takes the rest."""
    k = np.clip(np.asarray(radiance, np.float64), 0.0, None)
    old = light.radiance_inside()
    if np.abs(k - old).max() <= UNCHANGED * max(float(np.abs(old).max()), 1e-30):
        return light
    peak = float(k.max())
    if peak <= 0:
        return dataclasses.replace(light, intensity=0.0)
    scale = max(light.colour) if max(light.colour) > 0 else 1.0
    r, g, b = (float(v) for v in k / peak * scale)
    return dataclasses.replace(light, colour=(r, g, b),
                               intensity=min(peak / scale, MAX_INTENSITY))


class Projections:
    """The lobe projections of lights, kept per shape (their radiance aside): (e, n)."""

    def __init__(self, basis: Basis, keep: int = 16, width: int = PROJECTION_WIDTH) -> None:
        self.basis, self.keep, self.width = basis, keep, width
        self._kept: dict[Light, F64] = {}

    def of(self, lights: list[Light]) -> F64:
        out = np.zeros((len(lights), self.basis.size))
        for row, light in zip(out, lights, strict=True):
            key = unit(light)
            if key not in self._kept:
                if len(self._kept) >= self.keep:
                    self._kept.pop(next(iter(self._kept)))
                self._kept[key] = projection(key, self.basis, self.width)
            row[:] = self._kept[key]
        return out


def radiances(lights: Mapping[str, PlacedLight], ids: tuple[str, ...]) -> F64:
    """(e, 3) the radiance inside of the lights ``ids``."""
    return np.array([lights[i].light.radiance_inside() for i in ids]).reshape(len(ids), 3)


def apply(lights: dict[str, PlacedLight], ids: tuple[str, ...], solved: F64) -> None:
    """Give the lights ``ids`` their solved radiance (e, 3), in place."""
    for i, k in zip(ids, solved, strict=True):
        placed = lights[i]
        light = with_radiance(placed.light, k)
        if light is not placed.light:
            lights[i] = dataclasses.replace(placed, light=light)
