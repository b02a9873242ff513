"""What the glossy shading of the fixed layer needs of a material and of a map.

A glossy component's response to a detailed environment is approximated as its
directional albedo times the environment blurred by the lobe, read at the mirror
direction (the split-sum form of Karis 2013, "Real Shading in Unreal Engine 4"):

    int F(w) f_p(w, w_o) cos dw  ~  a_p(w_o) Ftilde_sigma(r)

``directional_albedo`` tabulates a_p over cos(theta_o) by quadrature around the mirror
direction, ``lobe_width`` measures sigma from the BRDF itself (the lobe's median angle
from the mirror direction, as for a Gaussian lobe of standard deviation sigma per axis,
so measured and analytic BRDFs are treated alike and heavy tails do not over-blur), and
``blur`` is the spherical Gaussian blur of a lat-long (separable, wider rows near the
poles).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d

from envpaint.materials.brdf import Material

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
#: bins of the albedo tables over cos(theta_o): bin i is at (i + 0.5) / ALBEDO_BINS
ALBEDO_BINS = 64
#: the median angle of a 2-D Gaussian of standard deviation sigma is sigma sqrt(2 ln 2)
_MEDIAN = float(np.sqrt(2.0 * np.log(2.0)))


def _mirror_quadrature(n_t: int = 192, n_phi: int = 96) -> tuple[F64, F64, F64]:
    """Points around +z (P, 3), their weights dw (P,) and angles from +z (P,): theta =
    pi t^2 with Gauss-Legendre t, so nodes crowd towards the axis where sharp lobes live."""
    x, w = np.polynomial.legendre.leggauss(n_t)
    t, wt = 0.5 * (x + 1.0), 0.5 * w
    theta = np.pi * t * t
    phi = (np.arange(n_phi) + 0.5) * (2 * np.pi / n_phi)
    st = np.sin(theta)
    pts = np.stack([st[:, None] * np.cos(phi), st[:, None] * np.sin(phi),
                    np.broadcast_to(np.cos(theta)[:, None], (n_t, n_phi))], axis=-1)
    weights = np.repeat(st * 2 * np.pi * t * wt * (2 * np.pi / n_phi), n_phi)
    return pts.reshape(-1, 3), weights, np.repeat(theta, n_phi)


def _around_mirror(cos_o: float) -> tuple[F64, F64, F64, F64]:
    """Incident directions (P, 3) in the shading frame around the mirror direction of
    w_o = (sin, 0, cos), their weights and angles to it, and w_o."""
    s = np.sqrt(max(0.0, 1.0 - cos_o * cos_o))
    wo = np.array([s, 0.0, cos_o])
    r = np.array([-s, 0.0, cos_o])
    t = np.array([cos_o, 0.0, s])  # r, t, y: a right-handed frame around r
    pts, weights, theta = _mirror_quadrature()
    wi = pts[:, :1] * t + pts[:, 1:2] * np.array([0.0, 1.0, 0.0]) + pts[:, 2:] * r
    return wi, weights, theta, wo


_CACHE: dict[tuple[str, str], object] = {}


def _cached(kind: str, material: Material, build: Callable[[], Any]) -> Any:
    key = (kind, json.dumps(material.key(), sort_keys=True, default=str))
    if key not in _CACHE:
        _CACHE[key] = build()
    return _CACHE[key]


def directional_albedo(material: Material) -> F32:
    """a_p(cos theta_o) (C, ALBEDO_BINS): int f_p(w, w_o) cos dw for each glossy component."""
    return _cached("albedo", material, lambda: _albedo(material))


def _albedo(material: Material) -> F32:
    out = np.zeros((len(material.lobe_colours), ALBEDO_BINS), np.float32)
    for i in range(ALBEDO_BINS):
        wi, weights, _, wo = _around_mirror((i + 0.5) / ALBEDO_BINS)
        out[:, i] = weights @ material.glossy_parts(wi, wo[None, :])
    return out


def lobe_width(material: Material) -> F64:
    """sigma (C,) radians of each glossy component's lobe at 45 degrees: its median angle
    to the mirror direction over sqrt(2 ln 2)."""
    return _cached("width", material, lambda: _width(material))


def _width(material: Material) -> F64:
    wi, weights, theta, wo = _around_mirror(float(np.cos(np.pi / 4)))
    mass = np.maximum(material.glossy_parts(wi, wo[None, :]), 0.0) * weights[:, None]
    order = np.argsort(theta)
    cdf = np.cumsum(mass[order], axis=0)  # (P, C)
    out = np.full(mass.shape[1], np.pi / 4)
    for p in range(mass.shape[1]):
        if cdf[-1, p] > 0:
            median = theta[order][np.searchsorted(cdf[:, p], 0.5 * cdf[-1, p])]
            out[p] = max(float(median) / _MEDIAN, 1e-3)
    return out


#: the widths of a lobe's mixture of Gaussians, in units of its median width sigma
MIXTURE_SCALES = (0.5, 1.0, 2.0, 4.0, 8.0)


def lobe_mixture(material: Material) -> tuple[F64, F64]:
    """Weights (C, M) summing to 1 and widths (C, M) radians of a mixture of spherical
    Gaussians per glossy component whose angular profile about the mirror direction (at
    45 degrees) is the lobe's: a GGX lobe's heavy tails, which one Gaussian of the median
    width misses (a reflection into a dark ground beside a bright sky was 3x too dark).
    Fitted by non-negative least squares on the cumulative mass over angle."""
    return _cached("mixture", material, lambda: _mixture(material))


def _mixture(material: Material) -> tuple[F64, F64]:
    from scipy.optimize import nnls

    wi, weights, theta, wo = _around_mirror(float(np.cos(np.pi / 4)))
    mass = np.maximum(material.glossy_parts(wi, wo[None, :]), 0.0) * weights[:, None]
    order = np.argsort(theta)
    grid = np.linspace(0.0, np.pi / 2, 256)
    sigma = lobe_width(material)
    out_w, out_s = [], []
    for p in range(mass.shape[1]):
        widths = sigma[p] * np.asarray(MIXTURE_SCALES)
        cdf = np.cumsum(mass[order, p])
        total = cdf[-1]
        if total <= 0:
            out_w.append(np.eye(len(widths))[1])
            out_s.append(widths)
            continue
        target = np.interp(grid, theta[order], cdf / total)
        # a 2-D Gaussian of standard deviation s holds 1 - exp(-t^2 / (2 s^2)) within t
        basis = 1.0 - np.exp(-grid[:, None] ** 2 / (2.0 * widths[None, :] ** 2))
        w, _ = nnls(basis, target)
        out_w.append(w / w.sum() if w.sum() > 0 else np.eye(len(widths))[1])
        out_s.append(widths)
    return np.array(out_w), np.array(out_s)


def blur_lobe(image: F32, weights: F64, widths: F64) -> F32:
    """``image`` blurred by a mixture of spherical Gaussians (weights (M,), widths (M,))."""
    out = np.zeros_like(image)
    for w, s in zip(weights, widths, strict=True):
        if w > 1e-4:
            out += np.float32(w) * blur(image, float(s))
    return out


def albedo_at(table: F32, cos_o: F64) -> F64:
    """a_p at cos(theta_o) (m,) by linear interpolation in the table (C, bins): (m, C)."""
    bins = table.shape[1]
    x = np.clip(np.asarray(cos_o) * bins - 0.5, 0.0, bins - 1.0)
    i0 = np.minimum(np.floor(x).astype(np.int64), bins - 2)
    f = (x - i0)[:, None]
    return table[:, i0].T * (1 - f) + table[:, i0 + 1].T * f


def blur(image: F32, sigma: float) -> F32:
    """A lat-long in the Mitsuba layout (rows at theta = pi j / (H - 1)) blurred by a
    spherical Gaussian of standard deviation ``sigma`` radians: along each row by
    sigma / sin(theta) (the row's mean where that spans the whole circle), then along
    the columns."""
    h, w = image.shape[:2]
    out = np.empty_like(image)
    theta = np.pi * np.arange(h) / (h - 1)
    for j in range(h):
        px = sigma / max(np.sin(theta[j]), 1e-6) / (2 * np.pi / w)
        if px > w / 4:
            out[j] = image[j].mean(axis=0)
        else:
            out[j] = gaussian_filter1d(image[j], px, axis=0, mode="wrap")
    return gaussian_filter1d(out, sigma / (np.pi / (h - 1)), axis=0, mode="nearest")
