"""Filtered importance sampling of a base map by a GGX lobe (Colbert and Krivanek, "GPU-based
importance sampling", GPU Gems 3 ch. 20, 2007), the fixed layer's glossy part.

Per vertex and eye, M deterministic samples (a Hammersley set, the same everywhere) are
drawn from the lobe's visible normals (Heitz, "Sampling the GGX distribution of visible
normals", JCGT 7(4), 2018) and each reads the map blurred to the sample's footprint:

    int B(w) f_p(w, w_o) cos dw  ~  (1 / M) sum_s B_(sigma_s)(w_s) f_p(w_s, w_o) cos_s / pdf_s
    sigma_s = FOOTPRINT sqrt(Omega_s / 2 pi),   Omega_s = 1 / (M pdf_s)

(a Gaussian of standard deviation sigma covers 2 pi sigma^2 of the sphere). ``levels`` is
B blurred by Gaussians of widths LEVEL_WIDTHS (level 0: B itself); a sample reads the two
levels about sigma_s, blended by its level ``lod`` (linear in sigma below the first width,
in log2 sigma above). The samples' frame: z = n, x along w_o's tangent part (the tangent
of maths/sphere.tangent_frames where w_o is n), so the set turns with the view.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from envpaint.base.prefilter import blur
from envpaint.io.envmap import sample_preset
from envpaint.materials.brdf import Material
from envpaint.maths.sphere import tangent_frames

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
#: samples per vertex and eye
SAMPLES = 64
#: the blur of level l >= 1 (radians): one 512-wide texel (2 pi / 512) times 2^(l - 1)
TEXEL = 2 * np.pi / 512
LEVELS = 9
LEVEL_WIDTHS = tuple(TEXEL * 2.0 ** (lv - 1) for lv in range(1, LEVELS))
#: a sample's blur over the width of its solid angle
FOOTPRINT = 1.0


def hammersley(count: int) -> F64:
    """(count, 2): (i + 0.5) / count and the base-2 radical inverse of i (its 32 bits
    reversed, over 2^32)."""
    i = np.arange(count, dtype=np.int64)
    reversed_ = sum(((i >> b) & 1) << (31 - b) for b in range(32))
    return np.stack([(i + 0.5) / count, np.asarray(reversed_, np.float64) / 2.0**32], axis=1)


def sample_frames(n: F64, wo: F64) -> F64:
    """(m, 3, 3) world-to-local rows (x, y, n): x along w_o's tangent part."""
    t = wo - np.einsum("mc,mc->m", wo, n)[:, None] * n
    length = np.linalg.norm(t, axis=1, keepdims=True)
    fallback, _ = tangent_frames(n)
    x = np.where(length > 1e-6, t / np.maximum(length, 1e-30), fallback)
    return np.stack([x, np.cross(n, x), n], axis=1)


def smith_g1(alpha: float, cos: F64) -> F64:
    c = np.maximum(cos, 1e-9)
    a2 = alpha * alpha
    return 2.0 * c / (c + np.sqrt(a2 + (1.0 - a2) * c * c))


def vndf_samples(alpha: float, wo: F64, u: F64) -> tuple[F64, F64]:
    """Incident directions (m, S, 3) and their pdf (m, S) per steradian for local w_o
    (m, 3) and the set u (S, 2): GGX's visible normals reflected (Heitz 2018)."""
    vh = np.stack([alpha * wo[:, 0], alpha * wo[:, 1], wo[:, 2]], axis=1)
    vh /= np.linalg.norm(vh, axis=1, keepdims=True)
    lensq = vh[:, 0] ** 2 + vh[:, 1] ** 2
    inv = 1.0 / np.sqrt(np.maximum(lensq, 1e-30))
    t1 = np.where((lensq > 1e-12)[:, None],
                  np.stack([-vh[:, 1] * inv, vh[:, 0] * inv, np.zeros(len(vh))], 1),
                  np.array([[1.0, 0.0, 0.0]]))
    t2 = np.cross(vh, t1)
    r = np.sqrt(u[:, 0])[None, :]
    phi = 2 * np.pi * u[:, 1][None, :]
    p1, p2 = r * np.cos(phi), r * np.sin(phi)
    s = 0.5 * (1.0 + vh[:, 2:3])
    p2 = (1.0 - s) * np.sqrt(np.maximum(1.0 - p1 * p1, 0.0)) + s * p2
    p3 = np.sqrt(np.maximum(1.0 - p1 * p1 - p2 * p2, 0.0))
    nh = p1[..., None] * t1[:, None] + p2[..., None] * t2[:, None] + p3[..., None] * vh[:, None]
    h = np.stack([alpha * nh[..., 0], alpha * nh[..., 1], np.maximum(nh[..., 2], 0.0)], -1)
    h /= np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), 1e-30)
    cos_oh = np.einsum("msc,mc->ms", h, wo)
    wi = 2.0 * cos_oh[..., None] * h - wo[:, None]
    a2 = alpha * alpha
    cos_h = h[..., 2]
    d = a2 / (np.pi * (cos_h * cos_h * (a2 - 1.0) + 1.0) ** 2)
    pdf = smith_g1(alpha, wo[:, 2])[:, None] * d / (4.0 * np.maximum(wo[:, 2:3], 1e-9))
    return wi, pdf


def levels(image: F32) -> F32:
    """(LEVELS, h, w, 3): ``image`` (a Mitsuba-layout lat-long) and its blurs."""
    return np.stack([image] + [blur(image, s) for s in LEVEL_WIDTHS]).astype(np.float32)


def lod(sigma: F64) -> F64:
    """The fractional level of blur ``sigma`` (radians), in [0, LEVELS - 1]."""
    x = np.asarray(sigma, np.float64) / LEVEL_WIDTHS[0]
    out = np.where(x < 1.0, x, 1.0 + np.log2(np.maximum(x, 1.0)))
    return np.clip(out, 0.0, LEVELS - 1.0)


def read_levels(stack: F32, dirs: F64, level: F64) -> F64:
    """(k, 3): the stack at world directions ``dirs`` (k, 3), blended between the levels
    about the fractional ``level`` (k,)."""
    lo = np.minimum(np.floor(level).astype(np.int64), LEVELS - 2)
    f = (level - lo)[:, None]
    out = np.zeros((len(dirs), 3))
    for lv in np.unique(lo):
        sel = np.flatnonzero(lo == lv)
        a = sample_preset(stack[lv], "mitsuba", dirs[sel])
        b = sample_preset(stack[lv + 1], "mitsuba", dirs[sel])
        out[sel] = a * (1 - f[sel]) + b * f[sel]
    return out


def filtered(material: Material, alpha: float, stacks: dict[bool, F32], n: F64, wo: F64,
             count: int | None = None) -> dict[bool, F64]:
    """Per stack (m, C, 3): each glossy component's filtered importance-sampled integral of
    the stack's B against f_p cos, for world normals n (m, 3) and view directions wo (m, 3);
    one sample set for all stacks and components."""
    count = SAMPLES if count is None else count
    frame = sample_frames(n, wo)
    wo_local = np.einsum("mij,mj->mi", frame, wo)
    wi, pdf = vndf_samples(alpha, wo_local, hammersley(count))  # (m, S, 3), (m, S)
    f = material.glossy_parts(wi, np.broadcast_to(wo_local[:, None], wi.shape))  # (m, S, C)
    weight = np.divide(f, pdf[..., None], out=np.zeros_like(f), where=pdf[..., None] > 0)
    level = lod(FOOTPRINT * np.sqrt(1.0 / (count * np.maximum(pdf, 1e-30)) / (2 * np.pi)))
    world = np.einsum("msi,mij->msj", wi, frame)  # local to world: rows of the frame
    above = wi[..., 2] > 0
    out = {}
    for kind, stack in stacks.items():
        light = np.zeros((*pdf.shape, 3))
        light[above] = read_levels(stack, world[above], level[above])
        out[kind] = np.einsum("msc,msk->mck", weight, light) / count
    return out
