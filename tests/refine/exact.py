"""An independent path for the radiance of a few small bright lights: quadrature over each
light's cap, the BRDF evaluated at every point (Material.brdf_cos) and one occlusion ray per
point, no tables, no basis. Lights are Gaussian lobes a_k G(w; d_k, lam_t)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from envpaint.maths.sphere import tangent_frames
from envpaint.precompute.diffuse import RAY_OFFSET
from envpaint.precompute.raycast import RayCaster
from envpaint.scene import Scene

F64 = NDArray[np.float64]


def cap_points(axis: F64, sharpness: float, n_u: int = 20, n_phi: int = 40) -> tuple[F64, F64]:
    """Gauss-Legendre in u = 1 - cos over the cap where the lobe exceeds exp(-30), uniform in
    azimuth: world points (K, 3) and weights G dw (K,)."""
    u_max = min(2.0, 30.0 / sharpness)
    x, w = np.polynomial.legendre.leggauss(n_u)
    u = 0.5 * u_max * (x + 1.0)
    wu = 0.5 * u_max * w * np.exp(-sharpness * u)
    phi = (np.arange(n_phi) + 0.5) * (2 * np.pi / n_phi)
    cos_t, sin_t = 1.0 - u, np.sqrt(np.maximum(0.0, u * (2.0 - u)))
    t, b = tangent_frames(axis[None])
    ring = sin_t[:, None]
    local = np.stack([(ring * np.cos(phi)).ravel(), (ring * np.sin(phi)).ravel(),
                      np.repeat(cos_t, n_phi)], axis=1)
    pts = local @ np.stack([t[0], b[0], axis])
    return pts, np.repeat(wu, n_phi) * (2 * np.pi / n_phi)


def light_radiance(scene: Scene, caster: RayCaster, ids: NDArray[np.int64], eye: F64,
                   axes: F64, sharpness: float, colours: F64) -> F64:
    """Outgoing radiance (m, 3) towards ``eye`` at vertices ``ids`` (one object) lit by the
    lights a_k G(.; axes_k, sharpness), a_k = colours (k, 3)."""
    material = scene.objects[int(scene.vertex_object[ids[0]])].material
    p, n = scene.vertices[ids], scene.normals[ids]
    t, b = tangent_frames(n)
    frame = np.stack([t, b, n], axis=1)  # (m, 3, 3), rows the local axes
    wo = eye - p
    wo /= np.linalg.norm(wo, axis=1, keepdims=True)
    wo_local = np.einsum("mij,mj->mi", frame, wo)
    origins = p + RAY_OFFSET * scene.extent * n
    out = np.zeros((len(ids), 3))
    for axis, colour in zip(axes, colours, strict=True):
        pts, w = cap_points(axis, sharpness)
        wi_local = np.einsum("mij,kj->mki", frame, pts)  # (m, K, 3)
        f = material.brdf_cos(wi_local, wo_local[:, None, :])  # (m, K, 3)
        mi, ki = np.nonzero(wi_local[..., 2] > 0)
        seen = np.zeros(wi_local.shape[:2])
        seen[mi, ki] = ~caster.occluded(origins[mi], pts[ki])
        out += np.einsum("mkc,mk,k->mc", f, seen, w) * colour
    return out


def rel_rmse(ours: NDArray, ref: NDArray) -> float:
    """Relative RMSE of ``ours`` against ``ref`` (any shapes that broadcast)."""
    return float(np.sqrt(np.mean((ours - ref) ** 2) / np.mean(ref**2)))
