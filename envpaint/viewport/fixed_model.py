"""A numpy model of the shader's fixed-layer terms (radiance.glsl, PRT_FIXED), from the scene
frame's and the 'fixed' frame's arrays alone (envpaint/viewport/fixed.py).

    fixed(x, w_o) = fixedDiffuse[x] + sum_p colour_p a_p(n.w_o) S_p
    S_p = Btilde_p(r) v_p(x, w_o)  (narrow),  fixedIrradiance[x] / pi  (broad)

a_p linear between its bins' centres (clamped, as np.interp), Btilde_p bilinear in the
Mitsuba layout (envpaint/io/envmap.py sample_preset: wraps in u, clamps at the pole rows),
v_p per channel the open share of sum_k f_p(w_k, w_o) cos_k (4 pi / 2K) P_k over the
directions above the horizon (P_k fixedDirectionPower's row 1 for a sampled component,
row 0 else; 1 where the sum is at most 1e-30; clamped to [0, 1]), f_p at the object's
``level``, as envpaint/base/shading.py's visible_fraction computes it. A
component that light-samples the peaks (fixed meta objects[K].sampled) adds

    colour_p sum_s (1 - bit_xs) f_p(d_s, w_o) cos P_s

(radiance.glsl fixedPeaks: the sums per component, then the colours), f_p from brdf.glsl's
code (brdf_model.brdf_parts) at the object's ``level``, the bits from fixedPeakBlocked.

A filtered component (fixed meta objects[K].filtered, version 4) replaces a_p Btilde_p(r)
by the mean over the frame's Hammersley set of GGX visible normals of f_p cos / pdf times
its level stack at the sample's footprint (``fixed_filtered``).

These are the frame's own terms; the layer's other share, the lobes' direct glossy light
of -q (fixedLobes) and the glossy bounce of fixedDiffuse, is in shader_model.shade, which
shades the lobes' glossy part with L - q as the shader does.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from envpaint.base import fis
from envpaint.viewport.brdf_model import brdf_parts

F64 = NDArray[np.float64]
Arrays = dict[str, np.ndarray]


def fixed_radiance(meta: dict[str, Any], arrays: Arrays, fixed: dict[str, Any], farrays: Arrays,
                   eye: F64, ids: NDArray[np.int64]) -> F64:
    """The fixed layer's radiance (m, 3) towards ``eye`` of vertices ``ids``."""
    out = farrays["fixedDiffuse"][ids].astype(np.float64)
    for obj, fobj in zip(meta["objects"], fixed["objects"], strict=True):
        if fobj is None or not obj["glossy"]:
            continue
        lo = obj["vertexOffset"]
        mine = np.flatnonzero((ids >= lo) & (ids < lo + obj["vertexCount"]))
        for s in range(0, len(mine), 4096):
            part = mine[s : s + 4096]
            out[part] += fixed_glossy(meta, arrays, obj, fobj, farrays, eye, ids[part])
            if fixed.get("peaks") and any(fobj["sampled"]):
                out[part] += fixed_peaks(obj, arrays, fixed, fobj, farrays, eye, ids[part])
    return out


def fixed_peaks(obj: dict[str, Any], arrays: Arrays, fixed: dict[str, Any],
                fobj: dict[str, Any], farrays: Arrays, eye: F64, ids: NDArray[np.int64]) -> F64:
    """The sampled components' light (m, 3) from the peaks not blocked at vertices ``ids``
    of the glossy object ``obj`` (the scene meta's): zero where n.w_o <= 0."""
    peaks = fixed["peaks"]
    count = peaks["count"]
    table = farrays[peaks["directionsArray"]].astype(np.float64)
    dirs, power = table[0, :, :3], table[1, :, :3]
    words = farrays[peaks["blockedArray"]][ids].astype(np.int64)  # (m, W)
    s = np.arange(count)
    blocked = (words[:, s >> 5] >> (s & 31)) & 1  # (m, P)
    p = arrays["positions"][ids].astype(np.float64)
    n = arrays["normals"][ids].astype(np.float64)
    wo = np.asarray(eye, np.float64) - p
    wo /= np.maximum(np.linalg.norm(wo, axis=1, keepdims=True), 1e-12)
    cos_o = np.sum(wo * n, axis=1)
    vi, si = np.nonzero((blocked == 0) & (n @ dirs.T > 0))
    f = brdf_parts(obj["brdf"], fobj["level"], arrays, n[vi], dirs[si], wo[vi])  # (r, 4)
    f *= np.asarray(fobj["sampled"] + [False] * (4 - len(fobj["sampled"])), np.float64)
    q = np.zeros((len(ids), 4, 3))
    np.add.at(q, vi, f[:, :, None] * power[si][:, None, :])
    colours = arrays["lobeColours"][ids].astype(np.float64)  # (m, 4, 3)
    out = np.sum(q * colours, axis=1)
    return np.where((cos_o > 0)[:, None], out, 0.0)


def fixed_glossy(meta: dict[str, Any], arrays: Arrays, obj: dict[str, Any],
                 fobj: dict[str, Any], farrays: Arrays, eye: F64, ids: NDArray[np.int64]) -> F64:
    """One glossy object's fixed glossy radiance (m, 3) at its vertices ``ids`` (``obj``
    the scene meta's, ``fobj`` the fixed meta's)."""
    p = arrays["positions"][ids].astype(np.float64)
    n = arrays["normals"][ids].astype(np.float64)
    wo = np.asarray(eye, np.float64) - p
    wo /= np.maximum(np.linalg.norm(wo, axis=1, keepdims=True), 1e-12)
    cos_o = np.sum(wo * n, axis=1)
    r = 2 * cos_o[:, None] * n - wo
    image = farrays[fobj["glossyArray"]].view(np.float16)
    a = albedo_lookup(farrays[fobj["albedoArray"]].astype(np.float64), cos_o)  # (m, 4)
    colours = arrays["lobeColours"][ids].astype(np.float64)  # (m, 4, 3)
    broad = farrays["fixedIrradiance"][ids].astype(np.float64) / np.pi
    visible = visible_fraction(meta, arrays, obj, fobj, farrays, n, wo, ids)  # (m, 4, 3)
    filtered = fobj.get("filtered")
    flags = [False] * 4 if filtered is None else filtered["components"] + [False] * 4
    sums = (fixed_filtered(obj, fobj, arrays, image, n, wo, ids) if any(flags) else None)
    out = np.zeros((len(ids), 3))
    for c, comp in enumerate(fobj["components"]):
        if flags[c] and sums is not None:
            out += colours[:, c] * sums[comp["map"]][:, c] * visible[:, c]
            continue
        if comp["map"] < 0:
            s = broad
        else:
            s = map_lookup(image, fobj, comp["map"], r) * visible[:, c]
        out += a[:, c, None] * colours[:, c] * s
    return np.where((cos_o > 0)[:, None], out, 0.0)


def fixed_filtered(obj: dict[str, Any], fobj: dict[str, Any], arrays: Arrays,
                   image: NDArray[np.float16], n: F64, wo: F64, ids: NDArray[np.int64]
                   ) -> dict[int, F64]:
    """Per level stack (its first map index) of the filtered components, (m, 4, 3): the
    mean of f_p cos / pdf times the stack at the sample's level over the Hammersley set of
    GGX visible normals (radiance.glsl fixedFiltered)."""
    spec = fobj["filtered"]
    count, levels, alpha = spec["samples"], spec["levels"], spec["alpha"]
    frame = fis.sample_frames(n, wo)
    wo_local = np.einsum("mij,mj->mi", frame, wo)
    wi, pdf = fis.vndf_samples(alpha, wo_local, fis.hammersley(count))  # (m, S, 3), (m, S)
    world = np.einsum("msi,mij->msj", wi, frame)
    m, s = pdf.shape
    vi = np.repeat(np.arange(m), s)
    f = brdf_parts(obj["brdf"], fobj["level"], arrays, n[vi], world.reshape(-1, 3),
                   wo[vi]).reshape(m, s, 4)
    f = np.where((np.einsum("msc,mc->ms", world, n) > 0)[..., None], f, 0.0)
    weight = f / np.maximum(pdf, 1e-30)[..., None]
    texel = 2 * np.pi / fobj["width"]
    x = spec["footprint"] * np.sqrt(1.0 / (count * np.maximum(pdf, 1e-30)) / (2 * np.pi)) / texel
    lod = np.clip(np.where(x < 1.0, x, 1.0 + np.log2(np.maximum(x, 1.0))), 0.0, levels - 1.0)
    lo = np.minimum(np.floor(lod).astype(np.int64), levels - 2).reshape(-1)
    t = (lod.reshape(-1) - lo)[:, None]
    dirs = world.reshape(-1, 3)
    out = {}
    flags = spec["components"]
    for first in {c["map"] for c, on in zip(fobj["components"], flags, strict=False) if on}:
        light = np.zeros((m * s, 3))
        for lv in np.unique(lo):
            sel = np.flatnonzero(lo == lv)
            a = map_lookup(image, fobj, first + lv, dirs[sel])
            b = map_lookup(image, fobj, first + lv + 1, dirs[sel])
            light[sel] = a * (1 - t[sel]) + b * t[sel]
        out[first] = np.einsum("msc,msk->mck", weight, light.reshape(m, s, 3)) / count
    return out


def visible_fraction(meta: dict[str, Any], arrays: Arrays, obj: dict[str, Any],
                     fobj: dict[str, Any], farrays: Arrays, n: F64, wo: F64,
                     ids: NDArray[np.int64]) -> F64:
    """(m, 4, 3): per component and channel the open share of f_p cos (4 pi / 2K) P_k over
    the directions above the horizon (the seen ones over the seen plus the blocked)."""
    dirs = arrays["directions"].astype(np.float64)
    vi, ki = np.nonzero(n @ dirs.T > 0)
    hidden = blocked_mask(meta, arrays, ids)[vi, ki]
    f = brdf_parts(obj["brdf"], fobj["level"], arrays, n[vi], dirs[ki], wo[vi])
    f *= 4 * np.pi / len(dirs)
    power = farrays["fixedDirectionPower"].astype(np.float64)[:, :, :3]  # (2, 2K, 3)
    sampled = fobj["sampled"] + [False] * (4 - len(fobj["sampled"]))
    out = np.ones((len(ids), 4, 3))
    for c in range(4):
        w = f[:, c, None] * power[int(sampled[c])][ki]  # (pairs, 3)
        for ch in range(3):
            seen = np.bincount(vi[~hidden], w[~hidden, ch], minlength=len(ids))
            total = seen + np.bincount(vi[hidden], w[hidden, ch], minlength=len(ids))
            np.divide(seen, total, out=out[:, c, ch], where=total > 1e-30)
    return np.clip(out, 0.0, 1.0)


def blocked_mask(meta: dict[str, Any], arrays: Arrays, ids: NDArray[np.int64]) -> NDArray:
    """(m, 2K) the directions each vertex's blocked run names."""
    start, count = arrays["blockRange"][ids].astype(np.int64).T
    owner = np.repeat(np.arange(len(ids)), count)
    pos = np.repeat(start - np.cumsum(count) + count, count) + np.arange(count.sum())
    k = arrays["blocked"].ravel()[pos].astype(np.int64) & ((1 << meta["blockedBits"]) - 1)
    mask = np.zeros((len(ids), meta["directions"]), bool)
    mask[owner, k] = True
    return mask


def albedo_lookup(table: F64, cos_o: F64) -> F64:
    """(bins, 4) at cos theta_o: linear between bin centres (i + 0.5) / bins, clamped."""
    bins = len(table)
    x = np.clip(cos_o * bins - 0.5, 0.0, bins - 1)
    i0 = np.floor(x).astype(np.int64)
    i1 = np.minimum(i0 + 1, bins - 1)
    t = (x - i0)[:, None]
    return table[i0] * (1 - t) + table[i1] * t


def map_lookup(image: NDArray[np.float16], fobj: dict[str, Any], index: int, r: F64) -> F64:
    """Map ``index`` (its rows of ``image``) at directions r, as sample_preset("mitsuba")."""
    width, height = fobj["width"], fobj["height"]
    y0 = index * height
    u = np.mod(np.arctan2(r[:, 0], -r[:, 2]) / (2 * np.pi), 1.0)
    t = np.arctan2(np.hypot(r[:, 0], r[:, 2]), r[:, 1]) / np.pi
    x = np.mod(u * width - 0.5, width)
    y = np.clip(t * (height - 1), 0.0, height - 1)
    x0 = np.floor(x).astype(np.int64) % width
    yi = np.minimum(np.floor(y).astype(np.int64), height - 2)
    fx, fy = (x - np.floor(x))[:, None], (y - yi)[:, None]
    x1 = (x0 + 1) % width
    img = image[y0 : y0 + height, :width, :3]

    def at(yy: NDArray, xx: NDArray) -> F64:
        return img[yy, xx].astype(np.float64)

    top = at(yi, x0) * (1 - fx) + at(yi, x1) * fx
    bottom = at(yi + 1, x0) * (1 - fx) + at(yi + 1, x1) * fx
    return top * (1 - fy) + bottom * fy
