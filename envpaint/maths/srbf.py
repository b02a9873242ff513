"""Gaussian spherical radial basis functions (SRBFs) and the light basis built from them.

G(w; xi, lam) = exp(lam (w . xi - 1)): peak 1 at the axis xi, sharpness lam > 0.
The environment is L(w) = sum_j l_j G(w; xi_j, lam), one RGB coefficient per light.
All closed forms are in docs/solver.md ("Lights"); the frame is docs/conventions.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg
import trimesh
from numpy.typing import NDArray

F64 = NDArray[np.float64]

#: Supported basis sizes and the icosahedron subdivision level that gives each.
BASIS_SIZES = {42: 1, 162: 2, 642: 3, 2562: 4}


def lobe(dirs: F64, axis: F64, sharpness: float) -> F64:
    """G(dirs; axis, sharpness) for unit dirs (..., 3) and one unit axis (3,)."""
    return np.exp(sharpness * (dirs @ axis - 1.0))


def lobe_integral(sharpness: float | F64) -> float | F64:
    """Integral of G over the sphere: 2 pi (1 - exp(-2 lam)) / lam."""
    lam = np.asarray(sharpness, dtype=np.float64)
    return -2.0 * np.pi * np.expm1(-2.0 * lam) / lam


def product_integral(cos_angle: F64 | float, lam1: float, lam2: float) -> F64:
    """Integral over the sphere of G(.; xi1, lam1) G(.; xi2, lam2), given cos_angle = xi1 . xi2.

    Equals 4 pi exp(-lam1 - lam2) sinh(r) / r with r = |lam1 xi1 + lam2 xi2|, written so
    that it neither overflows nor loses precision for large sharpness.
    """
    c = np.clip(np.asarray(cos_angle, dtype=np.float64), -1.0, 1.0)
    r = np.sqrt(np.maximum(lam1 * lam1 + lam2 * lam2 + 2.0 * lam1 * lam2 * c, 0.0))
    r_safe = np.maximum(r, 1e-12)
    value = 2.0 * np.pi * np.exp(r - lam1 - lam2) * -np.expm1(-2.0 * r_safe) / r_safe
    # r -> 0 (antipodal lobes of equal sharpness): sinh(r)/r -> 1.
    return np.where(r < 1e-12, 4.0 * np.pi * np.exp(-lam1 - lam2), value)


def product_integral_slope(cos_angle: F64 | float, lam: float) -> tuple[F64, F64]:
    """The product integral of two lobes of sharpness ``lam`` and its derivative in cos_angle.

    f(c) = 4 pi e^{-2 lam} sinh(r) / r with r = lam sqrt(2 + 2c), so
    df/dc = (lam^2 / r) 4 pi e^{-2 lam} (r cosh r - sinh r) / r^2, tending to
    4 pi lam^2 e^{-2 lam} / 3 as r -> 0.
    """
    c = np.clip(np.asarray(cos_angle, dtype=np.float64), -1.0, 1.0)
    r = lam * np.sqrt(np.maximum(2.0 + 2.0 * c, 0.0))
    small = r < 1e-4
    rs = np.where(small, 1.0, r)
    up, down = np.exp(rs - 2 * lam), np.exp(-rs - 2 * lam)  # e^{-2 lam} e^{+-r}
    value = np.where(small, 4 * np.pi * np.exp(-2 * lam), 2 * np.pi * (up - down) / rs)
    d_dr = 2 * np.pi * ((up + down) * rs - (up - down)) / rs**2
    slope = np.where(small, 4 * np.pi * lam * lam * np.exp(-2 * lam) / 3, lam * lam / rs * d_dr)
    return value, slope


def product_lobe(
    axis1: F64, lam1: float, axis2: F64, lam2: float
) -> tuple[F64, float, float]:
    """The product of two lobes is a lobe: returns (axis, sharpness, amplitude)."""
    v = lam1 * np.asarray(axis1) + lam2 * np.asarray(axis2)
    r = float(np.linalg.norm(v))
    return v / r, r, float(np.exp(r - lam1 - lam2))


def icosahedral_centres(n_lights: int) -> F64:
    """Unit vertices of a subdivided icosahedron: (n_lights, 3) float64."""
    if n_lights not in BASIS_SIZES:
        raise ValueError(f"basis size must be one of {sorted(BASIS_SIZES)}, got {n_lights}")
    sphere = trimesh.creation.icosphere(subdivisions=BASIS_SIZES[n_lights])
    v = np.asarray(sphere.vertices, dtype=np.float64)
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def neighbour_sharpness(centres: F64) -> float:
    """lam = ln 2 / (1 - cos theta_nn): a lobe falls to half at the mean neighbour angle."""
    cos = centres @ centres.T
    np.fill_diagonal(cos, -2.0)
    nearest = np.sort(cos, axis=1)[:, -5:]  # 5 or 6 neighbours on an icosphere
    theta_nn = float(np.mean(np.arccos(np.clip(nearest, -1.0, 1.0))))
    return float(np.log(2.0) / (1.0 - np.cos(theta_nn)))


@dataclass(frozen=True, eq=False)
class SRBFBasis:
    """n Gaussian lobes of one sharpness on fixed unit centres.

    centres : (n, 3) float64, world space, unit length
    sharpness : lam of every lobe
    """

    centres: F64
    sharpness: float

    @classmethod
    def icosahedral(cls, n_lights: int = 162) -> SRBFBasis:
        centres = icosahedral_centres(n_lights)
        return cls(centres, neighbour_sharpness(centres))

    @property
    def size(self) -> int:
        return len(self.centres)

    def evaluate(self, dirs: F64) -> F64:
        """Lobe values G_j(dirs): (..., n) for unit dirs (..., 3)."""
        return np.exp(self.sharpness * (np.asarray(dirs) @ self.centres.T - 1.0))

    def radiance(self, coeffs: F64, dirs: F64) -> F64:
        """Environment radiance L(dirs) = sum_j l_j G_j: (..., C) for coeffs (n, C)."""
        return self.evaluate(dirs) @ coeffs

    @cached_property
    def gram(self) -> F64:
        """Gram matrix of the lobes, (n, n): <G_i, G_j> in L2 over the sphere."""
        return self.cross_gram(self.centres)

    @cached_property
    def _gram_factor(self) -> tuple[F64, bool]:
        return scipy.linalg.cho_factor(self.gram)

    def cross_gram(self, other_centres: F64) -> F64:
        """<G(.; xi_i), G(.; other_j)>: (n, m) for other centres (m, 3) of the same sharpness."""
        cos = self.centres @ np.asarray(other_centres).T
        return product_integral(cos, self.sharpness, self.sharpness)

    def solve_gram(self, rhs: F64) -> F64:
        """Gram^-1 rhs, with the cached Cholesky factor."""
        return scipy.linalg.cho_solve(self._gram_factor, rhs)

    def project(self, dirs: F64, solid_angles: F64, values: F64) -> F64:
        """Least-squares (L2 over the sphere) coefficients of a sampled function.

        dirs : (m, 3) unit quadrature directions, solid_angles : (m,) steradians,
        values : (m, C). Returns (n, C). No sign constraint: see ``nonnegative_project``.
        """
        moments = self.evaluate(dirs).T @ (np.asarray(solid_angles)[:, None] * values)
        return self.solve_gram(moments)

    def rotation_operator(self, rotation: F64) -> F64:
        """P(R) = Gram^-1 B(R): maps coefficients to those of the rotated environment.

        The rotated environment L(R^T w) has lobes on R xi_j; P projects it back onto the
        fixed centres, exactly in L2. rotation : (3, 3) proper rotation matrix.
        """
        return self.solve_gram(self.cross_gram(self.centres @ np.asarray(rotation).T))

    def rasterise(self, coeffs: F64, width: int, height: int | None = None) -> F64:
        """Equirectangular image (height, width, C) float64 of the environment (Mitsuba layout)."""
        from envpaint.maths.sphere import equirect_directions

        height = height or width // 2
        dirs = equirect_directions(width, height)
        out = np.empty((height, width, coeffs.shape[1]))
        rows = max(1, (1 << 22) // (width * self.size))  # bound the (rows*W, n) lobe matrix
        for r0 in range(0, height, rows):
            out[r0 : r0 + rows] = self.radiance(coeffs, dirs[r0 : r0 + rows])
        return out
