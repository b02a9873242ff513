"""A numpy model of the viewport shader (web/src/prt/radiance.glsl and brdf.glsl;
the shadow catcher: mesh.frag.glsl), from the packed arrays alone.

It computes what the GLSL does, step by step and in the same order, so comparing it with the
engine's ``SceneTransfer.radiance`` measures the packing and tabulation error, and comparing
it with the browser's read-back measures the GPU's. Texture filtering is modelled as
WebGL's: linear between texel centres, clamp to edge (or repeat along phi_d of the BRDF).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from envpaint.viewport.fixed_model import fixed_radiance

F64 = NDArray[np.float64]
#: the 'fixed' frame's (meta, arrays) (envpaint/viewport/fixed.py)
Fixed = tuple[dict[str, Any] | None, dict[str, np.ndarray]]


def shade(meta: dict[str, Any], arrays: dict[str, np.ndarray], coeffs: F64, eye: F64,
          ids: NDArray[np.int64] | None = None, fixed: Fixed | None = None) -> F64:
    """Radiance (m, 3) towards ``eye`` of vertices ``ids`` (all if None), for rotated
    coefficients (n, 3); ``fixed``: the 'fixed' frame's (meta, arrays), shown."""
    coeffs = np.asarray(coeffs, np.float64).reshape(meta["lights"], 3)
    eye = np.asarray(eye, np.float64)
    ids = np.arange(meta["vertices"]) if ids is None else np.asarray(ids, np.int64)
    out = diffuse_radiance(meta, arrays, coeffs, ids)
    if fixed is not None and fixed[0] is not None:
        out += fixed_radiance(meta, arrays, fixed[0], fixed[1], eye, ids)
    for obj in meta["objects"]:
        if not obj["glossy"]:
            continue
        lo = obj["vertexOffset"]
        mine = np.flatnonzero((ids >= lo) & (ids < lo + obj["vertexCount"]))
        for s in range(0, len(mine), 2048):
            part = mine[s : s + 2048]
            out[part] += _glossy(meta, arrays, obj, ids[part], coeffs, eye)
    return out


def diffuse_radiance(meta: dict[str, Any], arrays: dict[str, np.ndarray], coeffs: F64,
                     ids: NDArray[np.int64]) -> F64:
    """albedo / pi * D l, from the half-float D."""
    texels, n_lights = meta["diffuse"]["texels"], meta["lights"]
    d = arrays["diffuse"].view(np.float16).reshape(-1, texels * 4)[ids, :n_lights]
    return (d.astype(np.float64) @ coeffs) * arrays["albedo"][ids].astype(np.float64) / np.pi


def shadow_catcher(meta: dict[str, Any], arrays: dict[str, np.ndarray], coeffs: F64,
                   fixed: Fixed | None = None) -> tuple[NDArray[np.int64], F64, F64, F64]:
    """The viewport's shadow catcher at the ground's vertices, for rotated coefficients
    (n, 3): (ids, with, without, ratio). ``with`` is the radiance pass's diffuse value,
    ``without`` the same formula on ``groundUnoccluded``; ratio = clamp(with / without,
    0, 1) where ``shadowed``, else exactly 1 (the plate). The page interpolates with,
    without and shadowed over a fragment and divides there. With a shown ``fixed`` layer
    both gain its diffuse share (meta ``groundWithout`` the unblocked value) and
    ``fixedShadowed`` marks the vertices its own shadow darkens."""
    ground = meta["ground"]
    if ground is None:
        raise ValueError("the scene has no ground the viewport can catch shadows on")
    obj = meta["objects"][ground["object"]]
    ids = np.arange(obj["vertexOffset"], obj["vertexOffset"] + obj["vertexCount"])
    coeffs = np.asarray(coeffs, np.float64).reshape(meta["lights"], 3)
    with_object = diffuse_radiance(meta, arrays, coeffs, ids)
    row = arrays["groundUnoccluded"].astype(np.float64)
    without = (row @ coeffs) * arrays["albedo"][ids].astype(np.float64) / np.pi
    if fixed is not None and fixed[0] is not None:  # the base's share: fixedDiffuse, and
        with_object += fixed[1]["fixedDiffuse"][ids]  # its value where nothing is blocked
        without += np.asarray(fixed[0]["groundWithout"] or [0.0, 0.0, 0.0], np.float32)
    ratio = np.ones_like(without)
    lit = without > 0
    np.divide(with_object, without, out=ratio, where=lit)
    ratio = np.clip(ratio, 0.0, 1.0)
    shadowed = arrays["shadowed"][ids] > 0
    if fixed is not None and fixed[0] is not None:
        shadowed |= fixed[1]["fixedShadowed"][ids] > 0
    ratio[~shadowed] = 1.0
    return ids, with_object, without, ratio


def _glossy(meta: dict[str, Any], arrays: dict[str, np.ndarray], obj: dict[str, Any],
            ids: NDArray[np.int64], coeffs: F64, eye: F64) -> F64:
    p = arrays["positions"][ids].astype(np.float64)
    n = arrays["normals"][ids].astype(np.float64)
    wo = eye - p
    wo /= np.maximum(np.linalg.norm(wo, axis=1, keepdims=True), 1e-12)
    cos_o = np.sum(wo * n, axis=1)
    xi = arrays["centres"].astype(np.float64)
    cos_xi = n @ xi.T  # (m, n)
    tangential = wo @ xi.T - cos_o[:, None] * cos_xi
    norm = np.sqrt(np.maximum(1 - cos_o**2, 0)[:, None] * np.maximum(1 - cos_xi**2, 0))
    cos_dphi = np.where(norm > 1e-9, tangential / np.where(norm > 1e-9, norm, 1), 1.0)
    glossy_tex = arrays[obj["glossyArray"]]
    dirs = arrays["directions"].astype(np.float64)
    q = 4 * np.pi / len(dirs)
    lobes = np.exp(meta["sharpness"] * (dirs @ xi.T - 1.0))  # G_j(w_k), (2K, n)
    weights = arrays["levelWeights"][ids].astype(np.float64)
    # the blocked rays of these vertices: direction k, and the triangle the ray hit
    start, count = arrays["blockRange"][ids].astype(np.int64).T
    flat = arrays["blocked"].ravel()
    owner = np.repeat(np.arange(len(ids)), count)
    pos = np.repeat(start - np.cumsum(count) + count, count) + np.arange(count.sum())
    entry = flat[pos].astype(np.int64)
    k, face = entry & ((1 << meta["blockedBits"]) - 1), entry >> meta["blockedBits"]
    blocked = np.zeros((len(ids), len(dirs)), bool)
    blocked[owner, k] = True
    # the directions above the horizon the rays did not block
    seen_v, seen_k = np.nonzero((n @ dirs.T > 0) & ~blocked)
    colours = arrays["lobeColours"][ids].astype(np.float64)
    acc = np.zeros((len(ids), 4, 3))
    lit = np.zeros((len(owner), 3))  # per blocked ray: sum over levels and parts of w f colour
    for level, info in enumerate(obj["levels"]):
        w = weights[:, level]
        io = np.arccos(np.clip(cos_o, 0, 1)) * ((info["nO"] - 1) / (np.pi / 2))
        ix = np.arccos(np.clip(cos_xi, -1, 1)) * ((info["nXi"] - 1) / info["thetaMax"])
        ip = np.arccos(np.clip(cos_dphi, -1, 1)) * ((info["nPhi"] - 1) / np.pi)
        io_b = np.broadcast_to(io[:, None], ix.shape)
        b = _trilinear(glossy_tex, ip, ix, io_b, (info["nPhi"], info["nXi"], info["nO"]),
                       info["z"])  # (m, n, 4)
        # per light j: the lobe's quadrature over the blocked and over the seen directions
        hidden = _lobe_sums(meta, arrays, obj, level, n, wo, owner, k, lobes)
        visible = _lobe_sums(meta, arrays, obj, level, n, wo, seen_v, seen_k, lobes)
        total = hidden + visible
        seen = np.where(total > 0, np.clip(1 - hidden / np.where(total > 0, total, 1), 0, 1), 1)
        acc += w[:, None, None] * np.einsum("mjp,jc->mpc", b * seen, coeffs)
        f = brdf_parts(obj["brdf"], level, arrays, n[owner], dirs[k], wo[owner])
        lit += w[owner, None] * np.einsum("rp,rpc->rc", f, colours[owner])
    value = np.sum(acc * colours, axis=1)
    if meta["bounce"] and len(owner):
        hit = _hit_radiance(meta, arrays, p[owner] + meta["rayOffset"] * n[owner], dirs[k],
                            face, coeffs)
        for c in range(3):
            value[:, c] += q * np.bincount(owner, lit[:, c] * hit[:, c], minlength=len(ids))
    return np.where((cos_o > 0)[:, None], value, 0.0)


def _lobe_sums(meta: dict[str, Any], arrays: dict[str, np.ndarray], obj: dict[str, Any],
               level: int, n: F64, wo: F64, vi: NDArray[np.int64], ki: NDArray[np.int64],
               lobes: F64) -> F64:
    """sum over the pairs (vi, ki) of vertex vi of f_p cos G_j(w_k) (4 pi / 2K): (m, n, 4)."""
    dirs = arrays["directions"].astype(np.float64)
    f = brdf_parts(obj["brdf"], level, arrays, n[vi], dirs[ki], wo[vi]) * (4 * np.pi / len(dirs))
    dense = np.zeros((len(n), len(dirs), 4))
    dense[vi, ki] = f
    return np.matmul(dense.transpose(0, 2, 1), lobes).transpose(0, 2, 1)


def _hit_radiance(meta: dict[str, Any], arrays: dict[str, np.ndarray], origins: F64,
                  dirs: F64, face: NDArray[np.int64], coeffs: F64) -> F64:
    """The diffuse radiance (r, 3) where rays from ``origins`` along ``dirs`` meet triangles
    ``face``: the corners' albedo / pi D l by the hit's barycentrics (Moller-Trumbore), zero
    on a triangle's back (as precompute/bounce.py's hit_corners)."""
    corners = arrays["indices"][face].astype(np.int64)  # (r, 3)
    p0, p1, p2 = (arrays["positions"][corners[:, i]].astype(np.float64) for i in range(3))
    e1, e2 = p1 - p0, p2 - p0
    pv = np.cross(dirs, e2)
    det = np.sum(e1 * pv, axis=1)
    inv = 1 / np.where(det != 0, det, 1)
    tv = origins - p0
    u = np.sum(tv * pv, axis=1) * inv
    v = np.sum(dirs * np.cross(tv, e1), axis=1) * inv
    front = (np.sum(np.cross(e1, e2) * dirs, axis=1) < 0) & (det != 0)
    radiance = diffuse_radiance(meta, arrays, coeffs, corners.ravel()).reshape(-1, 3, 3)
    weights = np.stack([1 - u - v, u, v], axis=1) * front[:, None]
    return np.einsum("ri,ric->rc", weights, radiance)


def _trilinear(tex: np.ndarray, x: F64, y: F64, z: F64, size: tuple[int, int, int],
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
    return _trilinear(tex, np.clip(fp, -0.5, n_p - 0.5), fd, fh, (n_p, n_d, n_h),
                      level * n_h, wrap_x=True)
