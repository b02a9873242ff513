"""Unoccluded lobe integrals that turn a BRDF into view-dependent transfer.

For a lobe G(w; xi, lam) and a shading frame with normal z:

- C(mu)     = int G max(0, w . n) dw,            with mu = n . xi (1D table);
- B_p(wo)   = int G f_p(w, wo) cos(theta_i) dw,  for each glossy component p of the
              material (a 3D table over theta_o, theta_xi and the azimuth between wo and
              xi; isotropic BRDFs depend on nothing else).

Both are computed by Gauss-Legendre quadrature on a cap around the lobe axis, where the
lobe lives, so the cost depends on the table size and not on the lobe's sharpness.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from envpaint.cores import default_threads
from envpaint.materials.brdf import Material

F64 = NDArray[np.float64]
F32 = NDArray[np.float32]

#: lobe values below exp(-CAP) are ignored by the cap quadrature
CAP = 30.0


def _cap_quadrature(sharpness: float, n_u: int, n_phi: int) -> tuple[F64, F64]:
    """Points (K, 3) in the lobe frame (axis +z) and weights G * dw (K,)."""
    u_max = min(2.0, CAP / sharpness)  # u = 1 - cos(angle to the axis)
    x, w = np.polynomial.legendre.leggauss(n_u)
    u = 0.5 * u_max * (x + 1.0)
    wu = 0.5 * u_max * w * np.exp(-sharpness * u)
    phi = (np.arange(n_phi) + 0.5) * (2.0 * np.pi / n_phi)
    cos_t = 1.0 - u
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t * cos_t))
    pts = np.stack(
        [
            sin_t[:, None] * np.cos(phi)[None, :],
            sin_t[:, None] * np.sin(phi)[None, :],
            np.broadcast_to(cos_t[:, None], (n_u, n_phi)),
        ],
        axis=-1,
    ).reshape(-1, 3)
    weights = np.repeat(wu, n_phi) * (2.0 * np.pi / n_phi)
    return pts, weights


def _frame_to(axis: F64) -> F64:
    """Rotation matrices (m, 3, 3) taking +z to each unit axis (m, 3); columns are t, b, axis."""
    helper = np.where(np.abs(axis[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    t = np.cross(helper, axis)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = np.cross(axis, t)
    return np.stack([t, b, axis], axis=-1)


@lru_cache(maxsize=8)
def clamped_cosine_table(sharpness: float, size: int = 2049) -> F64:
    """C(mu) sampled at mu = linspace(-1, 1, size): (size,) float64."""
    pts, w = _cap_quadrature(sharpness, 48, 96)
    mu = np.linspace(-1.0, 1.0, size)
    normals = np.stack([np.sqrt(1.0 - mu * mu), np.zeros_like(mu), mu], axis=1)
    return np.maximum(normals @ pts.T, 0.0) @ w


@lru_cache(maxsize=8)
def cosine_segments(sharpness: float) -> tuple[F64, F64, F64, float]:
    """The table, its grid, the slope of each segment and grid steps per unit of mu."""
    values = clamped_cosine_table(sharpness)
    grid = np.linspace(-1.0, 1.0, len(values))
    return values, grid, np.diff(values) / np.diff(grid), (len(values) - 1) / 2


def clamped_cosine(sharpness: float, mu: ArrayLike) -> F64:
    """C(mu) for any array of mu = n . xi (float64 out, NaN where mu is NaN): the linear
    interpolation of the table, bit for bit np.interp's (its segment and formula), with
    the segment found by arithmetic and one step of correction instead of a binary search
    (4x faster)."""
    values, grid, slope, scale = cosine_segments(float(sharpness))
    last = len(values) - 2
    shape = np.shape(mu)
    x = np.clip(np.asarray(mu, dtype=np.float64).reshape(-1), -1.0, 1.0)
    # grid[j] <= x < grid[j + 1], as np.interp's search. The grid points and their sums with
    # 1 are exact, so rounding x + 1 can only lift j by one (x just below a grid point); x = 1
    # takes the last segment (and then the last value), NaN segment 0 (and stays NaN)
    j = np.fmin(np.fmax((x + 1.0) * scale, 0.0), last).astype(np.intp)
    j -= grid.take(j) > x
    out = slope.take(j) * (x - grid.take(j)) + values.take(j)
    return np.where(x >= 1.0, values[-1], out).reshape(shape)[()]


@dataclass(frozen=True, eq=False)
class GlossyTable:
    """B_p on a grid: theta_o in [0, pi/2], theta_xi in [0, theta_max], dphi in [0, pi].

    values : (C, n_o, n_xi, n_phi) float32, one grid per glossy component. Trilinear.
    """

    theta_max: float
    values: F32

    @property
    def shape(self) -> tuple[int, int, int]:
        _, n_o, n_xi, n_phi = self.values.shape
        return n_o, n_xi, n_phi

    def lookup(self, cos_o: F64, cos_xi: F64, cos_dphi: F64) -> F64:
        """B (..., C) for broadcastable arrays of the three cosines (trilinear, clamped)."""
        n_o, n_xi, n_phi = self.shape
        cos_o, cos_xi, cos_dphi = np.broadcast_arrays(cos_o, cos_xi, cos_dphi)
        axes = (
            (np.arccos(np.clip(cos_o, 0.0, 1.0)) * ((n_o - 1) / (np.pi / 2)), n_o),
            (np.arccos(np.clip(cos_xi, -1.0, 1.0)) * ((n_xi - 1) / self.theta_max), n_xi),
            (np.arccos(np.clip(cos_dphi, -1.0, 1.0)) * ((n_phi - 1) / np.pi), n_phi),
        )
        index = np.zeros(cos_o.size, dtype=np.int64)
        pairs = []  # per axis: (index step to the upper corner, weights of lower and upper)
        for (x, n), stride in zip(axes, (n_xi * n_phi, n_phi, 1), strict=True):
            x = np.clip(x.ravel(), 0.0, n - 1)
            i = np.minimum(x.astype(np.int64), max(n - 2, 0))
            f = x - i
            index += i * stride
            pairs.append((stride, (1.0 - f, f)))
        (so, wo), (sx, wx), (sp, wp) = pairs
        corners = [(index + (a * so + b * sx + c * sp), wo[a] * wx[b] * wp[c])
                   for a, b, c in np.ndindex(2, 2, 2)]
        flat = self.values.reshape(len(self.values), -1).T  # (cells, C)
        values = np.take(flat, np.stack([i for i, _ in corners]), axis=0)  # (8, m, C)
        weights = np.stack([w for _, w in corners]).astype(np.float32)
        out = (values * weights[..., None]).sum(axis=0, dtype=np.float64)
        return out.reshape(*cos_o.shape, len(self.values))

    @property
    def nbytes(self) -> int:
        return int(self.values.nbytes)


def table_shape(sharpness: float, brdf_width: float | None = None
                ) -> tuple[int, int, int, float]:
    """Grid size (n_o, n_xi, n_phi) and theta_max for a lobe sharpness.

    The step is half the narrower of the light lobe's and the BRDF lobe's angular widths
    (``Material.angular_width``), but no finer than a quarter of the light's: B is the
    lobe's product with the BRDF, and linear interpolation overshoots at a peak it samples
    too coarsely (+2% in the white furnace for Phong n = 50 at half the light width).
    """
    width = 1.0 / np.sqrt(sharpness)  # the lobe's angular standard deviation
    theta_max = min(np.pi, np.pi / 2 + 4.5 * width)
    step = max(min(width, brdf_width or width), width / 2) / 2.0
    n_xi = int(np.ceil(theta_max / step)) + 1
    n_phi = int(np.ceil(np.pi / step)) + 1
    return 24, n_xi, n_phi, theta_max


def build_glossy_table(material: Material, sharpness: float, *, chunk: int = 8,
                       threads: int | None = None) -> GlossyTable:
    """Tabulate every glossy component of a material for lobes of the given sharpness, on
    ``threads`` threads (all cores by default)."""
    n_o, n_xi, n_phi, theta_max = table_shape(sharpness, material.angular_width())
    pts, w = _cap_quadrature(sharpness, 24, 48)
    t_o = np.linspace(0.0, np.pi / 2, n_o)
    wo = np.stack([np.sin(t_o), np.zeros(n_o), np.cos(t_o)], axis=1)  # (n_o, 3)
    t_x, d_p = np.meshgrid(np.linspace(0, theta_max, n_xi), np.linspace(0, np.pi, n_phi),
                           indexing="ij")
    axes = np.stack([np.sin(t_x) * np.cos(d_p), np.sin(t_x) * np.sin(d_p), np.cos(t_x)], -1)
    axes = axes.reshape(-1, 3)
    c = len(material.lobe_colours)
    out = np.empty((len(axes), n_o, c))
    wo_by_coordinate = np.moveaxis(np.ascontiguousarray(wo.T)[:, :, None], 0, -1)

    def fill(s: int) -> None:
        wi = np.einsum("mij,kj->mki", _frame_to(axes[s : s + chunk]), pts)  # (m, K, 3)
        # only cap points above the horizon contribute: evaluate the BRDF on those alone
        mi, ki = np.nonzero(wi[..., 2] > 0)
        # (1, P, 3) and (n_o, 1, 3) views of arrays stored by coordinate, so that the BRDF's
        # sums over the last axis add whole planes (twice as fast, the same bits)
        by_coordinate = np.ascontiguousarray(wi[mi, ki].T)[:, None, :]
        f = material.glossy_parts(np.moveaxis(by_coordinate, 0, -1), wo_by_coordinate)
        weighted = f * w[ki][None, :, None]
        # (P, n_o, C) summed by entry, in order (as np.add.at, faster); mi is ascending
        counts = np.bincount(mi, minlength=len(wi))
        some = counts > 0
        starts = np.cumsum(counts) - counts
        sums = np.zeros((len(wi), n_o, c))
        sums[some] = np.add.reduceat(np.moveaxis(weighted, 1, 0), starts[some], axis=0)
        out[s : s + len(wi)] = sums

    # numpy releases the GIL in its array loops, so chunks on threads fill idle cores (on
    # busy ones, beside the precompute's rays, the threads' GIL handovers doubled its CPU)
    if (threads or default_threads()) == 1:
        for s in range(0, len(axes), chunk):
            fill(s)
    else:
        with ThreadPoolExecutor(threads or default_threads()) as pool:
            list(pool.map(fill, range(0, len(axes), chunk)))
    grid = out.reshape(n_xi, n_phi, n_o, c).transpose(3, 2, 0, 1)  # (C, n_o, n_xi, n_phi)
    return GlossyTable(float(theta_max), np.ascontiguousarray(grid, dtype=np.float32))
