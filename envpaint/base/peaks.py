"""The fixed layer's peaks, light-sampled: its brightest texels as a few point lights.

A peak texel is brighter than PEAK_CONTRAST times the map's mean radiance (a sun, a
softbox, a placed light; not a sky). ``peak_samples`` gathers them into at most PEAK_RAYS
samples, stratified over the sphere: the peak texels are binned to the nearest of a
Fibonacci set of K points, K the largest (found by bisection) for which at most PEAK_RAYS
bins are occupied, and each bin becomes one sample of its power at its power's centroid.
Where there are few peak texels each is its own sample. Every sample's power is the
texels' exact sum, so nothing is lost, and the same set of directions serves the diffuse
shadows and the glossy sum (one set of occlusion rays, base/shading.py).

The glossy sum over the samples (``glossy_sum``) is the light-sampling estimator of
int F f_p cos dw for the peaks' part of F: sum_s (1 - blocked_xs) f_p(d_s, w_o) cos P_s
(Veach 1997, ch. 9, with one deterministic stratified sample per bin instead of random
ones). It is exact for a sun smaller than the lobe, and it follows GGX's shifted,
stretched lobe and its tails, which the split-sum blur (prefilter.py) does not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from envpaint.materials.brdf import Material
from envpaint.maths.sphere import fibonacci_sphere, tangent_frames

F64 = NDArray[np.float64]
U8 = NDArray[np.uint8]
#: a texel this many times brighter than the map's mean radiance is a peak: a sun, the
#: studio's softboxes, not a sky. 25 (the diffuse part's old share of a direction) left
#: most of the softboxes' light to the split-sum (20 % off on a GGX 0.25 sphere; 0.3 %)
PEAK_CONTRAST = 5.0
#: at most this many samples (occlusion rays per vertex; the viewport's loop length)
PEAK_RAYS = 256


@dataclass(frozen=True)
class SampledPeaks:
    """The peaks as point lights, the contract with the viewport (envpaint/viewport/fixed.py).

    directions (P, 3) unit, world frame (the layer's rotation applied); power (P, 3)
    radiance times solid angle, RGB; blocked (N, ceil(P / 8)) uint8, np.packbits over axis
    1 (big bit order) of "the ray from vertex x, origin p + RAY_OFFSET extent n, towards
    d_s is blocked", 0 where no ray was cast (a wholly open vertex, cos <= 0); spacing
    (radians) the samples' typical distance apart on the peaks (0 when each texel is one).
    """

    directions: F64
    power: F64
    blocked: U8
    spacing: float

    def open(self, ids: NDArray[np.int64]) -> F64:
        """1 - blocked (m, P) at vertices ``ids``."""
        bits = np.unpackbits(self.blocked[ids], axis=1, count=len(self.directions))
        return 1.0 - bits.astype(np.float64)


def peak_mask(size: F64, omega: F64) -> NDArray[np.bool_]:
    """The peak texels (a mask) of a quadrature of luminance times solid angle ``size``
    over texels of solid angles ``omega``."""
    mean = float(size.sum()) / float(omega.sum())
    return size > PEAK_CONTRAST * mean * omega


def peak_samples(dirs: F64, size: F64, power: F64, omega: F64) -> tuple[F64, F64, float]:
    """The peak texels (dirs (m, 3), luminance power (m,), RGB power (m, 3), solid angles
    (m,)) as at most PEAK_RAYS samples: directions (P, 3), power (P, 3) and spacing."""
    if len(dirs) <= PEAK_RAYS:
        return dirs, power, 0.0
    lo, hi = PEAK_RAYS, 64 * len(dirs)
    best = _bins(dirs, lo)
    while hi - lo > max(8, lo // 64):  # the most bins that keep P <= PEAK_RAYS
        mid = (lo + hi) // 2
        cell = _bins(dirs, mid)
        if len(np.unique(cell)) <= PEAK_RAYS:
            lo, best = mid, cell
        else:
            hi = mid
    _, cell = np.unique(best, return_inverse=True)
    k = int(cell.max()) + 1
    summed: F64 = np.stack([np.bincount(cell, power[:, c], minlength=k)
                            for c in range(3)], 1).astype(np.float64)
    moment = np.stack([np.bincount(cell, size * dirs[:, c], minlength=k) for c in range(3)], 1)
    centroid = moment / np.maximum(np.linalg.norm(moment, axis=1, keepdims=True), 1e-300)
    return centroid, summed, float(np.sqrt(omega.sum() / k))


def _bins(dirs: F64, count: int) -> NDArray[np.int64]:
    return np.asarray(cKDTree(fibonacci_sphere(count)).query(dirs)[1], np.int64)


def glossy_sum(material: Material, n: F64, wo: F64, peaks: SampledPeaks,
               open_: F64) -> F64:
    """sum_s open_xs f_p(d_s, w_o) cos P_s (m, C, 3) per glossy component p, at vertices
    of normals ``n`` (m, 3) seen from ``wo`` (m, 3) (world frame), ``open_`` (m, P)."""
    t, b = tangent_frames(n)
    frame = np.stack([t, b, n], axis=1).astype(np.float32)  # (m, 3, 3): world to local
    dirs = peaks.directions.astype(np.float32)
    wo_local = np.einsum("mij,mj->mi", frame, wo.astype(np.float32))
    lit = (dirs @ n.T.astype(np.float32)).T > 0  # (m, P): the rest is zero
    lit &= (wo_local[:, 2:] > 0) & (open_ > 0)
    vi, si = np.nonzero(lit)
    wi = np.einsum("kij,kj->ki", frame[vi], dirs[si])
    parts = material.glossy_parts(wi, wo_local[vi])  # (k, C), only where light arrives
    weight = (parts * open_[vi, si][:, None]).astype(np.float64)
    out = np.zeros((len(n), parts.shape[1], 3))
    if len(vi):
        rows, starts = np.unique(vi, return_index=True)  # vi ascends: one run per vertex
        out[rows] = np.add.reduceat(weight[:, :, None] * peaks.power[si][:, None, :],
                                    starts, axis=0)
    return out
