"""The viewport's BRDF code (web/src/prt/brdf.glsl) as numpy, step by step: f_p(w_i, w_o)
cos(theta_i) of the engine's materials from world-space unit vectors, and WebGL's linear
texture filtering of a volume (shader_model.py, fixed_model.py)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]


def trilinear(tex: np.ndarray, x: F64, y: F64, z: F64, size: tuple[int, int, int],
               z0: int, *, wrap_x: bool = False) -> F64:
    """Linear filtering of a (D, H, W, 4) volume at index coordinates (texel centres at
    integers) inside the box of ``size`` (x, y, z) starting at depth z0; clamped to it."""
    nx, ny, nz = size
    coords = []
    for c, m, wrap in ((x, nx, wrap_x), (y, ny, False), (z, nz, False)):
        c = np.asarray(c, np.float64) if wrap else np.clip(c, 0, m - 1)
        lo = np.floor(c)
        t = c - lo
        lo = lo.astype(np.int64)
        hi = lo + 1
        if wrap:
            lo, hi = lo % m, hi % m
        else:
            hi = np.minimum(hi, m - 1)
        coords.append((lo, hi, t))
    (x0, x1, tx), (y0, y1, ty), (z0_, z1, tz) = coords
    out: F64 = np.zeros((*np.shape(x), tex.shape[-1]))
    for zi, wz in ((z0_, 1 - tz), (z1, tz)):
        for yi, wy in ((y0, 1 - ty), (y1, ty)):
            for xi, wx in ((x0, 1 - tx), (x1, tx)):
                out = out + tex[zi + z0, yi, xi].astype(np.float64) * (wz * wy * wx)[..., None]
    return out


def brdf_parts(brdf: dict[str, Any], level: int, arrays: dict[str, np.ndarray], n: F64,
               wi: F64, wo: F64) -> F64:
    """f_p(w_i, w_o) cos(theta_i) (pairs, 4) from world-space unit vectors, as
    brdf.glsl computes them (dot products only: every BRDF here is isotropic)."""
    kind, prm = brdf["type"], brdf["params"][level]
    ci, co = np.sum(n * wi, axis=1), np.sum(n * wo, axis=1)
    hv = wi + wo
    out = np.zeros((len(wi), 4))
    above = (ci > 0) & (co > 0)
    if kind in ("table", "tableNearest"):
        out[:] = _table(arrays[brdf["array"]], brdf["bins"], level, n, wi, wo,
                        nearest=kind == "tableNearest")
        return np.where(above[:, None], out * ci[:, None], 0.0)
    length = np.linalg.norm(hv, axis=1)
    h = hv / np.maximum(length, 1e-30 if kind in ("roughPlastic", "principled") else 1e-12)[:, None]
    ch, cd = np.sum(n * h, axis=1), np.sum(wi * h, axis=1)
    if kind in ("ggx", "gltf"):
        a2 = prm[0] ** 2
        d = a2 / (np.pi * (ch * ch * (a2 - 1) + 1) ** 2)
        g1 = lambda c: 2 * np.maximum(c, 1e-9) / (np.maximum(c, 1e-9) + np.sqrt(  # noqa: E731
            a2 + (1 - a2) * np.maximum(c, 1e-9) ** 2))
        common = np.where(above & (ch > 0), d * g1(ci) * g1(co) / (4 * np.maximum(co, 1e-9)), 0)
        s = (1 - np.clip(cd, 0, 1)) ** 5
        out[:, 0], out[:, 1] = common * (1 - s), common * s
        if kind == "gltf":
            out[:, 2] = np.where(above, (1 - s) / np.pi * ci, 0)
        elif prm[1] > 0:
            through = lambda c: (1 - prm[2]) * (1 - (1 - np.clip(c, 0, 1)) ** 5)  # noqa: E731
            out[:, 2] = np.where(above, through(ci) * through(co) * ci / np.pi, 0)
    elif kind == "phong":
        r_dot_o = 2 * ci * co - np.sum(wi * wo, axis=1)
        out[:, 0] = (prm[0] + 2) / (2 * np.pi) * _power(r_dot_o, prm[0]) * ci
    elif kind == "blinnPhong":
        out[:, 0] = prm[1] * _power(ch, prm[0]) * ci
    elif kind == "ward":
        a2 = prm[0] ** 2
        hz = np.maximum(np.sum(n * hv, axis=1), 1e-12)
        hh = np.sum(hv * hv, axis=1)
        tan2 = np.maximum(hh - hz * hz, 0) / (hz * hz)
        out[:, 0] = np.where(np.sum(n * hv, axis=1) > 0,
                             hh / (np.pi * a2 * hz**4) * np.exp(-tan2 / a2) * ci, 0)
    elif kind == "roughPlastic":
        alpha, eta = prm[0], prm[1]
        table = np.asarray(brdf["transmittance"])
        grid = np.linspace(0, 1, len(table))
        t_i = np.interp(np.clip(ci, 0, 1), grid, table)
        t_o = np.interp(np.clip(co, 0, 1), grid, table)
        out[:, 0] = ci * t_i * t_o / (np.pi * eta * eta)
        spec = _fresnel(cd, eta) * _ggx_d(ch, alpha) * _ggx_g1(ci, cd, alpha) * _ggx_g1(
            co, np.sum(wo * h, axis=1), alpha)
        out[:, 1] = spec / (4 * np.where(co > 0, co, 1.0))
    elif kind == "principled":
        alpha, rough, metallic, eta = prm
        f_i, f_o = _schlick(np.abs(ci)), _schlick(np.abs(co))
        rr = 2 * rough * cd * cd
        lobe = (1 - 0.5 * f_i) * (1 - 0.5 * f_o) + rr * (f_i + f_o + f_i * f_o * (rr - 1))
        out[:, 0] = ci / np.pi * lobe * (metallic < 1)
        f_d = _fresnel(cd, eta)
        w = _schlick(np.abs(cd))
        dg = _ggx_d(ch, alpha) * _ggx_g1(ci, cd, alpha) * _ggx_g1(
            co, np.sum(wo * h, axis=1), alpha) / (4 * np.where(co != 0, np.abs(co), 1.0))
        dg = np.where(f_d > 0, dg, 0)
        out[:, 1] = (1 - w) * dg
        out[:, 2] = ((1 - metallic) * f_d + metallic * w) * dg
    else:
        raise ValueError(f"unknown BRDF type {kind!r}")
    return np.where(above[:, None], out, 0.0)


def _power(x: F64, n: float) -> F64:
    return np.where(x > 0, np.maximum(x, 0) ** n, 0)


def _schlick(c: F64) -> F64:
    m = np.clip(1 - c, 0, 1)
    return m * m * m * m * m


def _ggx_d(cos_m: F64, alpha: float) -> F64:
    a2 = alpha * alpha
    x2 = (1 - cos_m * cos_m) / a2
    d = 1 / (np.pi * a2 * (x2 + cos_m * cos_m) ** 2)
    return np.where(d * cos_m > 1e-20, d, 0)


def _ggx_g1(cos_v: F64, v_dot_m: F64, alpha: float) -> F64:
    xy = alpha * alpha * np.maximum(1 - cos_v * cos_v, 0)
    safe = np.where(cos_v != 0, cos_v, 1.0)
    g = np.where(xy == 0, 1.0, 2 / (1 + np.sqrt(1 + xy / (safe * safe))))
    return np.where(v_dot_m * cos_v <= 0, 0, g)


def _fresnel(cos_i: F64, eta: float) -> F64:
    """Unpolarised dielectric reflectance for cos_i >= 0 (light outside)."""
    if eta == 1.0:
        return np.zeros_like(cos_i)
    ct = np.sqrt(np.maximum(1 - (1 - cos_i * cos_i) / (eta * eta), 0))
    a_s = (cos_i - eta * ct) / np.maximum(cos_i + eta * ct, 1e-30)
    a_p = (ct - eta * cos_i) / np.maximum(ct + eta * cos_i, 1e-30)
    return np.where(cos_i == 0, 1.0, 0.5 * (a_s * a_s + a_p * a_p))


def _table(tex: np.ndarray, bins: list[int], level: int, n: F64, wi: F64, wo: F64, *,
           nearest: bool) -> F64:
    """A volume on the MERL half/difference grid, at merl.py's continuous bin coordinates."""
    n_h, n_d, n_p = bins
    hv = wi + wo
    hz = np.sum(n * hv, axis=1)
    rho = np.linalg.norm(np.cross(n, hv), axis=1)
    norm = np.sqrt(rho * rho + hz * hz)
    z = np.sum(n * wi, axis=1)
    fh = np.sqrt(np.arctan2(rho, hz)) * (n_h * np.sqrt(2 / np.pi)) - 0.5
    cos_d = np.sum(wi * hv, axis=1) / np.maximum(norm, 1e-30)
    fd = np.arccos(np.clip(cos_d, -1, 1)) * (2 * n_d / np.pi) - 0.5
    dy = np.sum(n * np.cross(hv, wi), axis=1) * norm
    dx = (np.sum(hv * wi, axis=1) - hz * z) * hz - z * rho * rho
    dx = dx * (np.sign(dy) + (dy == 0))
    fp = np.arctan2(np.abs(dy), dx) * (n_p / np.pi) - 0.5
    if nearest:
        ih = np.clip(np.floor(fh + 0.5), 0, n_h - 1).astype(np.int64)
        jd = np.clip(np.floor(fd + 0.5), 0, n_d - 1).astype(np.int64)
        kp = (np.clip(np.floor(fp + 0.5), 0, n_p).astype(np.int64)) % n_p
        return tex[ih + level * n_h, jd, kp].astype(np.float64)
    return trilinear(tex, np.clip(fp, -0.5, n_p - 0.5), fd, fh, (n_p, n_d, n_h),
                      level * n_h, wrap_x=True)
