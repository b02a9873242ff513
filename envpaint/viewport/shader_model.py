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

from envpaint.viewport.brdf_model import brdf_parts, trilinear
from envpaint.viewport.fixed_model import fixed_radiance

F64 = NDArray[np.float64]
#: the 'fixed' frame's (meta, arrays) (envpaint/viewport/fixed.py)
Fixed = tuple[dict[str, Any] | None, dict[str, np.ndarray]]


def shade(meta: dict[str, Any], arrays: dict[str, np.ndarray], coeffs: F64, eye: F64,
          ids: NDArray[np.int64] | None = None, fixed: Fixed | None = None) -> F64:
    """Radiance (m, 3) towards ``eye`` of vertices ``ids`` (all if None), for rotated
    coefficients (n, 3); ``fixed``: the 'fixed' frame's (meta, arrays), shown (with zero
    coefficients this is the layer's share, the engine's FixedShading.radiance)."""
    coeffs = np.asarray(coeffs, np.float64).reshape(meta["lights"], 3)
    eye = np.asarray(eye, np.float64)
    ids = np.arange(meta["vertices"]) if ids is None else np.asarray(ids, np.int64)
    out = diffuse_radiance(meta, arrays, coeffs, ids)
    # the layer shown: the lobes' direct glossy light of L - q (the maps hold B's), and the
    # glossy bounce reads the diffuse pass with the layer's diffuse radiance in it
    glossy, extra = coeffs, None
    if fixed is not None and fixed[0] is not None:
        out += fixed_radiance(meta, arrays, fixed[0], fixed[1], eye, ids)
        glossy = coeffs - fixed[1]["fixedLobes"].astype(np.float64)
        extra = fixed[1]["fixedDiffuse"]
    for obj in meta["objects"]:
        if not obj["glossy"]:
            continue
        lo = obj["vertexOffset"]
        mine = np.flatnonzero((ids >= lo) & (ids < lo + obj["vertexCount"]))
        for s in range(0, len(mine), 2048):
            part = mine[s : s + 2048]
            out[part] += _glossy(meta, arrays, obj, ids[part], (coeffs, glossy, extra), eye)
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


def _towards(arrays: dict[str, np.ndarray], ids: NDArray[np.int64], eye: F64
             ) -> tuple[F64, F64, F64, F64]:
    """Vertices ``ids``' positions, normals, unit directions to ``eye`` and their cosines."""
    p = arrays["positions"][ids].astype(np.float64)
    n = arrays["normals"][ids].astype(np.float64)
    wo = eye - p
    wo /= np.maximum(np.linalg.norm(wo, axis=1, keepdims=True), 1e-12)
    return p, n, wo, np.sum(wo * n, axis=1)


def _glossy(meta: dict[str, Any], arrays: dict[str, np.ndarray], obj: dict[str, Any],
            ids: NDArray[np.int64], lights: tuple[F64, F64, NDArray | None], eye: F64) -> F64:
    """The glossy part (m, 3): lights = (L, the direct glossy light's coefficients, the
    diffuse radiance (N, 3) the bounce adds to albedo / pi D L, or None)."""
    coeffs, direct, extra = lights
    p, n, wo, cos_o = _towards(arrays, ids, eye)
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
        b = trilinear(glossy_tex, ip, ix, io_b, (info["nPhi"], info["nXi"], info["nO"]),
                       info["z"])  # (m, n, 4)
        # per light j: the lobe's quadrature over the blocked and over the seen directions
        hidden = _lobe_sums(meta, arrays, obj, level, n, wo, owner, k, lobes)
        visible = _lobe_sums(meta, arrays, obj, level, n, wo, seen_v, seen_k, lobes)
        total = hidden + visible
        seen = np.where(total > 0, np.clip(1 - hidden / np.where(total > 0, total, 1), 0, 1), 1)
        acc += w[:, None, None] * np.einsum("mjp,jc->mpc", b * seen, direct)
        f = brdf_parts(obj["brdf"], level, arrays, n[owner], dirs[k], wo[owner])
        lit += w[owner, None] * np.einsum("rp,rpc->rc", f, colours[owner])
    value = np.sum(acc * colours, axis=1)
    if meta["bounce"] and len(owner):
        hit = _hit_radiance(meta, arrays, p[owner] + meta["rayOffset"] * n[owner], dirs[k],
                            face, coeffs, extra)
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
                  dirs: F64, face: NDArray[np.int64], coeffs: F64,
                  extra: NDArray | None = None) -> F64:
    """The diffuse radiance (r, 3) where rays from ``origins`` along ``dirs`` meet triangles
    ``face``: the corners' albedo / pi D l (+ ``extra``, the fixed layer's) by the hit's
    barycentrics (Moller-Trumbore), zero on a triangle's back (as precompute/bounce.py's
    hit_corners)."""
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
    radiance = diffuse_radiance(meta, arrays, coeffs, corners.ravel())
    if extra is not None:
        radiance += extra[corners.ravel()]
    radiance = radiance.reshape(-1, 3, 3)
    weights = np.stack([1 - u - v, u, v], axis=1) * front[:, None]
    return np.einsum("ri,ric->rc", weights, radiance)


def fine_radiance(meta: dict[str, Any], arrays: dict[str, np.ndarray],
                  fine_meta: dict[str, Any] | None, fine: dict[str, np.ndarray], eye: F64,
                  ids: NDArray[np.int64] | None = None) -> F64:
    """The refined lights' radiance (m, 3) towards ``eye`` (envpaint/viewport/fine.py's
    formula): fineDiffuse, and on glossy objects each fine lobe's glossy part, from the
    lighting frame's fine arrays and the scene frame's blocked runs."""
    ids = np.arange(meta["vertices"]) if ids is None else np.asarray(ids, np.int64)
    if fine_meta is None:
        return np.zeros((len(ids), 3))
    out = fine["fineDiffuse"][ids].astype(np.float64)
    for k, obj in enumerate(meta["objects"]):
        entry = fine_meta["objects"][k]
        if not obj["glossy"] or entry is None:
            continue
        lo = obj["vertexOffset"]
        mine = np.flatnonzero((ids >= lo) & (ids < lo + obj["vertexCount"]))
        for s in range(0, len(mine), 2048):
            part = mine[s : s + 2048]
            out[part] += _fine_glossy(meta, arrays, fine_meta, entry, fine,
                                      ids[part], np.asarray(eye, np.float64))
    return out


def _fine_glossy(meta: dict[str, Any], arrays: dict[str, np.ndarray],
                 fine_meta: dict[str, Any], entry: dict[str, Any],
                 fine: dict[str, np.ndarray], ids: NDArray[np.int64], eye: F64) -> F64:
    """sum_f V_f [n.a_f > horizon] sum_p colour_p sum_t w_t B^f_tp m_fp l_f: (m, 3)."""
    _, n, wo, cos_o = _towards(arrays, ids, eye)
    axes = fine["fineAxes"].astype(np.float64)
    cos_xi = n @ axes.T  # (m, e)
    mirror = 2.0 * cos_o[:, None] * n - wo
    front = (cos_o > 0)[:, None]
    near = ((mirror @ axes.T) > entry["reachCos"]) & front
    far = ~near & (cos_xi > 0) & front
    # V: the blocked bit of each lobe's nearest precompute direction, from the vertex's run
    start, count = arrays["blockRange"][ids].astype(np.int64).T
    flat = arrays["blocked"].ravel()
    owner = np.repeat(np.arange(len(ids)), count)
    pos = np.repeat(start - np.cumsum(count) + count, count) + np.arange(count.sum())
    k = flat[pos].astype(np.int64) & ((1 << meta["blockedBits"]) - 1)
    blocked = np.zeros((len(ids), meta["directions"]), bool)
    blocked[owner, k] = True
    seen = ~blocked[:, fine["fineNearest"].astype(np.int64)] & (cos_xi > fine_meta["horizon"])
    tangential = wo @ axes.T - cos_o[:, None] * cos_xi
    norm = np.sqrt(np.maximum(1 - cos_o**2, 0)[:, None] * np.maximum(1 - cos_xi**2, 0))
    cos_dphi = np.where(norm > 1e-9, tangential / np.where(norm > 1e-9, norm, 1), 1.0)
    tex = fine[entry["glossyArray"]]
    weights = arrays["levelWeights"][ids].astype(np.float64)
    b = np.zeros((*cos_xi.shape, 4))
    for level, info in enumerate(entry["levels"]):
        io = np.arccos(np.clip(cos_o, 0, 1)) * ((info["nO"] - 1) / (np.pi / 2))
        ix = np.arccos(np.clip(cos_xi, -1, 1)) * ((info["nXi"] - 1) / info["thetaMax"])
        ip = np.arccos(np.clip(cos_dphi, -1, 1)) * ((info["nPhi"] - 1) / np.pi)
        b += weights[:, level, None, None] * trilinear(
            tex, ip, ix, np.broadcast_to(io[:, None], ix.shape),
            (info["nPhi"], info["nXi"], info["nO"]), info["z"])
    broad = np.asarray(entry["broad"], np.float64)
    mask = np.where(near[..., None], 1.0, far[..., None] * broad) * seen[..., None]
    colours = arrays["lobeColours"][ids].astype(np.float64)  # (m, 4, 3)
    lit = np.einsum("mep,mpc->mec", b * mask, colours)
    return np.einsum("mec,ec->mc", lit, fine["fineCoeffs"].astype(np.float64))
