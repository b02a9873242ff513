"""Fine lobes: where a specular stroke on a sharp material asks for lights narrower than the
basis, and how narrow.

The fine lobes sit on the vertices of a finer icosahedral level (2562, 10242 or 40962
lights) with the same bandwidth rule as the basis, lam = ln 2 / (1 - cos theta_nn)
(maths/srbf.py). A stroke asks for the fine lobes within a cap of ``CAP_WIDTHS`` widths
around the mirror directions of its painted vertices, the width being the material's lobe
and the fine lobe's together. This is local, hierarchical SRBF refinement: the SRBF light
basis of Tsai & Shih 2006 ("All-frequency precomputed radiance transfer using spherical
radial basis functions and clustered tensor approximation", Eurographics 2006), refined
locally on the icosahedral hierarchy, as Schroeder & Sweldens's spherical wavelets
("Spherical wavelets", SIGGRAPH 1995) add detail only where a function needs it.

Frames: the fine lights, like the coarse coefficients, live in the unrotated frame. A
stroke painted under the environment rotation R sees fine lobe xi at R xi, exactly (a lobe
rotates without projection: G(R^T w; xi) = G(w; R xi)).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
import trimesh
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from envpaint.materials.brdf import Material
from envpaint.scene import Scene

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

#: icosphere subdivisions of the fine levels: 2562, 10242 and 40962 lights
FINE_LEVELS = (4, 5, 6)
#: a stroke asks for the fine lobes within this many (material + lobe) widths of a mirror
#: direction; 2 widths hold 86 % of a 2-D Gaussian of that width (the rest is smooth tail,
#: which the coarse lights carry)
CAP_WIDTHS = 1.0


@dataclass(frozen=True, eq=False)
class FineLevel:
    """All the lobes of one fine level: centres (n_f, 3) unit, unrotated frame; sharpness."""

    level: int
    centres: F64
    sharpness: float

    @property
    def width(self) -> float:
        """The lobe's angular standard deviation, 1 / sqrt(lam) radians."""
        return float(1.0 / np.sqrt(self.sharpness))

    @cached_property
    def tree(self) -> cKDTree:
        return cKDTree(self.centres)

    def near(self, directions: F64, angle: float) -> I64:
        """Sorted indices of the centres within ``angle`` (radians) of any of directions (m, 3)."""
        if len(directions) == 0:
            return np.zeros(0, dtype=np.int64)
        chord = 2.0 * np.sin(min(angle, np.pi) / 2.0)
        found = self.tree.query_ball_point(np.asarray(directions, np.float64), chord)
        flat = [i for ids in np.atleast_1d(found) for i in ids]
        return np.unique(np.asarray(flat, dtype=np.int64))


def neighbour_sharpness_tree(centres: F64) -> float:
    """maths/srbf.py ``neighbour_sharpness`` (the 5 nearest neighbours' mean angle) by a
    k-d tree, so that it also runs at 40962 centres."""
    dist, _ = cKDTree(centres).query(centres, k=6)
    theta = 2.0 * np.arcsin(np.clip(dist[:, 1:] / 2.0, 0.0, 1.0))  # chord -> angle
    return float(np.log(2.0) / (1.0 - np.cos(float(np.mean(theta)))))


@lru_cache(maxsize=len(FINE_LEVELS))
def fine_level(level: int) -> FineLevel:
    """The fine level with icosphere subdivision ``level`` (one of FINE_LEVELS)."""
    if level not in FINE_LEVELS:
        raise ValueError(f"fine level must be one of {FINE_LEVELS}, got {level}")
    v = np.asarray(trimesh.creation.icosphere(subdivisions=level).vertices, dtype=np.float64)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    v.setflags(write=False)
    return FineLevel(level, v, neighbour_sharpness_tree(v))


def material_width(material: Material) -> float | None:
    """The material's glossy angular width (radians), None for a Lambertian or unknown one."""
    if not material.glossy:
        return None
    return material.angular_width()


def refinable(material: Material, brush: str, coarse_sharpness: float) -> bool:
    """Whether a stroke of this brush on this material asks for fine lobes: a specular stroke
    on a material whose lobe is narrower than the basis's lobes (1 / sqrt(lam))."""
    width = material_width(material)
    return brush == "specular" and width is not None and width < 1.0 / np.sqrt(coarse_sharpness)


def level_for(width: float) -> FineLevel:
    """The coarsest fine level whose lobes are no wider than ``width`` (the finest if none):
    the glossy tables' cap quadrature (materials/tables.py) then resolves the BRDF."""
    for level in FINE_LEVELS:
        candidate = fine_level(level)
        if candidate.width <= width:
            return candidate
    return fine_level(FINE_LEVELS[-1])


def scene_level(scene: Scene, coarse_sharpness: float) -> FineLevel | None:
    """One fine level for the scene: the one its sharpest refinable material needs (None: no
    material is sharper than the basis, so no stroke will ask)."""
    widths = [w for o in scene.objects
              if refinable(o.material, "specular", coarse_sharpness)
              and (w := material_width(o.material)) is not None]
    return level_for(min(widths)) if widths else None


def mirror_directions(scene: Scene, ids: I64, eye: F64) -> F64:
    """Mirror directions r = 2 (n . w_o) n - w_o (m, 3), world space, of vertices ``ids``
    seen from ``eye`` (w_o the unit direction from the vertex to the eye)."""
    p, n = scene.vertices[ids], scene.normals[ids]
    wo = np.asarray(eye, dtype=np.float64) - p
    wo /= np.maximum(np.linalg.norm(wo, axis=1, keepdims=True), 1e-12)
    r = 2.0 * np.sum(wo * n, axis=1, keepdims=True) * n - wo
    return r / np.maximum(np.linalg.norm(r, axis=1, keepdims=True), 1e-12)


def asked_lobes(level: FineLevel, scene: Scene, ids: I64, eye: F64, width: float,
                rotation: F64 | None = None) -> I64:
    """Indices into ``level.centres`` that vertices ``ids`` painted from ``eye`` ask for:
    those within CAP_WIDTHS (width + lobe width, in quadrature) of their mirror directions,
    taken back to the unrotated frame by ``rotation`` (3, 3), the stroke's paint-time R."""
    r = mirror_directions(scene, np.asarray(ids, np.int64), eye)
    if rotation is not None:
        r = r @ np.asarray(rotation)  # R^T r, row by row
    return level.near(r, CAP_WIDTHS * float(np.hypot(width, level.width)))


def fine_radiance(dirs: F64, axes: F64, sharpness: float, coeffs: F64, *,
                  chunk: int = 1 << 16) -> F64:
    """sum_f l_f G(dirs; axis_f, lam_f): (..., 3) for unit dirs (..., 3), world axes (e, 3)
    (R xi for the design rotation R) and coefficients (e, 3). Lobe values below exp(-30)
    are dropped, so only the directions near some lobe cost a product."""
    dirs = np.asarray(dirs, dtype=np.float64)
    flat = dirs.reshape(-1, 3)
    out = np.zeros((len(flat), 3))
    if len(axes) == 0:
        return out.reshape(*dirs.shape[:-1], 3)
    tree = cKDTree(np.asarray(axes, np.float64))
    reach = 2.0 * np.sin(min(np.arccos(max(1.0 - 30.0 / sharpness, -1.0)), np.pi) / 2.0)
    for s in range(0, len(flat), chunk):
        part = flat[s : s + chunk]
        near = tree.query_ball_point(part, reach)
        counts = np.fromiter((len(x) for x in near), np.int64, len(near))
        if not counts.any():
            continue
        di = np.repeat(np.arange(len(part)), counts)
        li = np.fromiter((j for x in near for j in x), np.int64, int(counts.sum()))
        g = np.exp(sharpness * (np.einsum("ij,ij->i", part[di], axes[li]) - 1.0))
        np.add.at(out, s + di, g[:, None] * coeffs[li])
    return out.reshape(*dirs.shape[:-1], 3)
