"""The fixed layer F_R: what the environment holds beyond the solved lobes.

    E(w) = max(0, P(R)L . G(w) + F_R(w)),   F_R(w) = B(R^T w) - q . G(w),   q = P(R) P_B

B is the base image at full resolution, P_B its lobe projection (the solver's prior) and
P(R) the basis rotation operator the design shows its lights with. Unpainted (L = P_B)
E is B rotated, exactly. F_R is signed: it is the detail the lobes cannot hold (a sun's
core minus its 20-degree blur), which is shaded exactly (base/shading.py).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from envpaint.base.image import BaseMap
from envpaint.io.envmap import preset_directions
from envpaint.maths.srbf import SRBFBasis, lobe_integral

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
#: width of the quadrature map the unoccluded irradiance is integrated on
IRRADIANCE_WIDTH = 64
#: width of the map the visibility rays' directions are drawn from
IMPORTANCE_WIDTH = 1024
#: width of the glossy prefiltered maps
GLOSSY_WIDTH = 512


class FixedLayer:
    """F_R for a base, a basis, the base's projection ``prior`` (n, 3) and a rotation."""

    def __init__(self, base: BaseMap, basis: SRBFBasis, prior: F64, rotation: F64) -> None:
        self.base, self.basis, self.rotation = base, basis, np.asarray(rotation, np.float64)
        self.lobes = basis.rotation_operator(self.rotation) @ np.asarray(prior, np.float64)

    def evaluate(self, dirs: NDArray) -> F32:
        """F_R (..., 3) at world directions (..., 3)."""
        dirs = np.asarray(dirs, np.float64)
        flat = dirs.reshape(-1, 3)
        lobes = self._lobes(flat)
        return (self.base.evaluate(flat, self.rotation) - lobes).reshape(*dirs.shape[:-1], 3)

    def quadrature(self, width: int) -> tuple[F64, F64, F64]:
        """F_R on an area-reduced copy of the base: world dirs (m, 3), solid angles (m,)
        and values (m, 3), the texels' means (a small sun keeps its power)."""
        dirs, omega, values = self.base.reduced_samples(width)
        world = dirs @ self.rotation.T
        return world, omega, (values - self._lobes(world)).astype(np.float64)

    def unoccluded_irradiance(self, normals: F64, width: int) -> F32:
        """E(n) = int F_R max(0, n . w) dw (m, 3) float32: the base by quadrature on its
        ``width``-wide reduction (texels at their power's centroids), minus the lobes'
        part exactly, sum_j q_j C(n . xi_j) (materials/tables.clamped_cosine)."""
        from envpaint.materials.tables import clamped_cosine

        dirs, omega, values = self.base.reduced_samples(width)
        world = (dirs @ self.rotation.T).astype(np.float32)
        power = (omega[:, None] * values).astype(np.float32)
        out = np.empty((len(normals), 3), np.float32)
        for s in range(0, len(normals), 4096):
            n = np.asarray(normals[s : s + 4096], np.float64)
            lobes = clamped_cosine(self.basis.sharpness, n @ self.basis.centres.T) @ self.lobes
            out[s : s + 4096] = np.maximum(n.astype(np.float32) @ world.T, 0.0) @ power - lobes
        return out

    def raster(self, width: int, height: int, preset: str = "mitsuba", *,
               reduced: int | None = None) -> F32:
        """F_R as a (height, width, 3) lat-long; ``reduced`` reads an area-reduced base."""
        base = self.base if reduced is None else self.base.reduced(reduced)
        dirs = preset_directions(preset, width, height)
        lobes = self._lobes(dirs.reshape(-1, 3)).reshape(height, width, 3)
        return base.evaluate(dirs, self.rotation) - lobes

    def _lobes(self, dirs: F64) -> F32:
        """q . G at directions (m, 3), float32, by blocks: exp(lam (d . xi - 1)) as one
        product of (d, 1) with (lam xi, -lam)."""
        lam, n = self.basis.sharpness, self.basis.size
        exponent = np.vstack([lam * self.basis.centres.T, np.full((1, n), -lam)]).astype(np.float32)
        coeffs = self.lobes.astype(np.float32)
        out = np.empty((len(dirs), 3), np.float32)
        for s in range(0, len(dirs), 16384):
            d = np.ones((len(dirs[s : s + 16384]), 4), np.float32)
            d[:, :3] = dirs[s : s + 16384]
            g = d @ exponent
            np.exp(g, out=g)
            out[s : s + 16384] = g @ coeffs
        return out

    @cached_property
    def importance(self) -> tuple[F64, F64]:
        """Directions (M', 3) and weights (M', 3) whose sum of w_s f(d_s) estimates the
        integral of F_R times any smooth f: distinct texels of the importance map, drawn
        stratified by |F| luminance times solid angle (deterministic)."""
        return self.importance_samples(256)

    def importance_samples(self, count: int) -> tuple[F64, F64]:
        dirs, omega, values = self.quadrature(IMPORTANCE_WIDTH)
        size = np.abs(values @ np.array([0.2126, 0.7152, 0.0722])) * omega
        total = float(size.sum())
        if total <= 0:
            return np.zeros((0, 3)), np.zeros((0, 3))
        cdf = np.cumsum(size) / total
        picks = np.searchsorted(cdf, (np.arange(count) + 0.5) / count)
        texels, hits = np.unique(np.minimum(picks, len(cdf) - 1), return_counts=True)
        # a texel drawn h times of `count` stands for h / count of |F|'s integral
        scale = hits * total / (count * size[texels])
        return dirs[texels], values[texels] * (omega[texels] * scale)[:, None]


def base_projection(base: BaseMap, basis: SRBFBasis, width: int = 512) -> F64:
    """P_B (n, 3): the non-negative L2 projection of the base onto the lobes, integrated on
    an area-reduced copy ``width`` wide (texels at their power's centroid). The lobes then
    hold a 20-degree blur of a sun, which the rotate drag grabs; a stroke that darkens
    around a sun can make B + change < 0 there, which an export clips (``projection_under``
    rules that out)."""
    from envpaint.maths.qp import solve_nonnegative

    dirs, omega, values = base.reduced_samples(width)
    moments = basis.evaluate(dirs).T @ (omega[:, None] * values.astype(np.float64))
    return solve_nonnegative(basis.gram, moments)


def projection_under(base: BaseMap, basis: SRBFBasis, width: int = 64) -> F64:
    """P_B (n, 3): the most light the lobes can hold under the base, q . G <= B.

    A linear programme per channel: maximise the lobes' integral subject to q >= 0 and
    q . G at a ``width``-wide grid below B's local minimum there (B filtered by a minimum
    over the grid's cell). Then F_R = B - q . G >= 0, so B + (L - q) . G >= 0 for every
    L >= 0: the painted environment never goes negative and an export never clips what
    the view shows. An L2 fit would put a 20-degree blur of a sun in the lobes, which a
    darkening stroke lowers below zero around the sun (0.35 % of the power clipped in
    tests/reference/test_mitsuba_base.py). A darkening reaches only light the lobes hold,
    and the lobes then carry almost none of a sun, which a rotate drag (lobes only) needs
    to grab its highlight: so it is an option (Design.set_base(under=True)).
    """
    from scipy.ndimage import minimum_filter
    from scipy.optimize import linprog

    small = base.reduced(4 * width)
    size = (2 * (small.height // width) + 1, 2 * (small.width // width) + 1, 1)
    low = BaseMap(minimum_filter(small.image, size=size, mode="nearest"), base.preset)
    dirs = preset_directions(base.preset, width, width // 2).reshape(-1, 3)
    bound, rows = low.evaluate(dirs).astype(np.float64), basis.evaluate(dirs)
    gain = -np.full(basis.size, float(np.asarray(lobe_integral(basis.sharpness))))
    out = []
    for c in range(3):
        found = linprog(gain, A_ub=rows, b_ub=bound[:, c], bounds=(0, None), method="highs")
        out.append(found.x if found.status == 0 else np.zeros(basis.size))
    return np.stack(out, axis=1)
