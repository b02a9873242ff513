"""The exact shading of the fixed layer F_R (base/layer.py) at every vertex.

Diffuse, view-independent. F_R = B(R^T w) - q . G, and the lobes' part goes through the
transfer's own D (bounces included), so that unpainted, lobes plus fixed layer shade B
itself and D's quadrature error cancels (it did not when F_R was integrated alone: the
negative ring F_R has around a sun cancels the lobes' blurred sun, 10 % mean error):

    I_x = bounce(I_x(B)) - D_x q
    I_x(B) = sum_peak max(0, n . d_t) P_t open(x, d_t)
           + sum_cells max(0, n . c_q) P_q - sum_k blocked_xk max(0, n . w_k) P_k

on a 512-wide area-reduced B: the peak texels (brighter than 5 times the map's mean: a
sun, a softbox, a placed light; base/peaks.py) are gathered into at most 256 samples
stratified over the sphere and cast as occlusion rays (not from vertices the precompute
found wholly open), so a sun casts a sharp shadow; the rest is integrated unoccluded on
1024 Fibonacci cells at their power centroids, and its blocked part on the precompute's
own 2K directions and blocked bits (P_k the power of the texels nearest w_k).
``unoccluded`` is E(n_x) of F_R (the lobes' part exactly, materials/tables.clamped_cosine).
A Lambertian vertex's radiance is albedo / pi * I.

Glossy. The lobes' glossy part cancels through the transfer's own glossy rows, as the
diffuse part cancels through D: the layer's glossy part is B's, minus the transfer's
glossy part for q (its bounce included, transfer.radiance_parts), plus what B's diffuse
light sends a glossy receiver from the surfaces around it,

    glossy(x, w_o) = sum_p s_p(B) - T_glossy(q)(x, w_o)
                   + (4 pi / 2K) sum_(k blocked) sum_p f_p(w_k, w_o) cos_k colour_p
                                                   (rho_h / pi) Ibar_h

so lobes plus layer give T_glossy(L - q) + s(B) + that bounce: unpainted (L = q) the
glossy view is B's own, with no quadrature error of the lobes left (the sunset GGX bunny
was 12-14 % off Mitsuba, and negative where the sun does not reach, while F_R's own
split-sum cancelled the lobes). Ibar_h = bounce(I_h(B)) = I_h + D_h q is B's irradiance at
the blocked direction's hit, interpolated by its barycentrics (precompute/bounce.py
hit_corners, record_pairs); Sloan et al. 2002's interreflected transfer, as
transfer._bounced_glossy does for the lobes, with B's diffuse light instead of D's. It is
carried only where the transfer keeps the hits (bounces > 0). Per component p of the
vertex's material (prefilter.py), ``peaks`` the samples above with their occlusion bits
(the same rays):

    sampled:                    s_p = colour_p (a_p(n . w_o) Btilde'_p(r) v(x, r)
                                      + sum_s (1 - blocked_xs) f_p(d_s, w_o) cos P_s)
    narrow (sigma_p <= BROAD):  s_p = colour_p a_p(n . w_o) Btilde_p(r) v(x, r)
    broad:                      s_p = colour_p a_p(n . w_o) I_x(B) / pi

With FILTERED, a narrow component of a GGX material replaces a_p(n . w_o) Btilde_p(r) (and
Btilde'_p) by filtered importance sampling (base/fis.py; Colbert and Krivanek 2007): the
mean of f_p cos / pdf B_l(w_s) over fis.SAMPLES visible-normal samples w_s, B_l the map
blurred to the sample's footprint; v_p and the peaks as below. Other BRDFs keep the
split-sum (no sampler).
r is w_o mirrored about n; Btilde_p B blurred by the lobe (the split-sum), by a mixture of
Gaussians with the lobe's angular profile (prefilter.lobe_mixture: GGX's heavy tails);
Btilde'_p the same of the rest, the complement of the peak texels; I_x(B) B's irradiance
without bounces (the bounce is the sum above); v the visible fraction, per channel,

    v_p(x) = sum_(k open, above) f_p(w_k, w_o) cos_k P_k / sum_(k above) f_p(w_k, w_o) cos_k P_k

over the precompute directions and their blocked bits, P_k B's power nearest w_k (the
rest's for a sampled component): the transfer's visible fraction with B for the lobe,
which keeps what a lobe's tails see where its mirror direction points into an occluder
(a Gaussian about r, the old weight, left the sunset bunny 21 % off). A broad component
sees B like a diffuse surface (exact for a Lambertian one). The rule: a
component light-samples the peaks when its lobe is at least as wide as the samples'
spacing (sigma_p >= SPACING x spacing; below it the 256 point lights would show as dots,
and the split-sum of a lobe that narrow is the better estimate) and at most SAMPLED_BROAD
wide (not a dielectric's diffuse base, a lobe about n). Measured on a GGX metal sphere
against the exact integral (docs/base.md, "Glossy"): the split-sum is 22-390 % off, the
sampled peaks 0.3-7 %. Cost: T_glossy(q) is a second glossy transfer evaluation, so
``glossy`` costs about one ``transfer.radiance`` more (``base_radiance`` leaves it out
for a caller that shades the lobes with L - q). Limits: glossy light of B reaching
another surface is not carried (glossy to diffuse, glossy to glossy); a material with
roughness levels uses its levels' mean tables and widths for s_p (the bounce uses its
levels, as the transfer does).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from envpaint.base import fis
from envpaint.base.image import BaseMap
from envpaint.base.layer import GLOSSY_WIDTH, FixedLayer
from envpaint.base.peaks import SampledPeaks, glossy_sum, peak_mask, peak_samples
from envpaint.base.prefilter import (
    albedo_at,
    blur,
    blur_lobe,
    directional_albedo,
    lobe_mixture,
    lobe_width,
)
from envpaint.cores import default_threads
from envpaint.io.envmap import preset_directions, sample_preset
from envpaint.materials.brdf import GGX, Material, colours_at
from envpaint.materials.tables import clamped_cosine
from envpaint.maths.sphere import fibonacci_sphere, tangent_frames
from envpaint.precompute.bounce import hit_corners, interreflect, record_pairs, vertex_albedo
from envpaint.precompute.diffuse import RAY_OFFSET
from envpaint.precompute.raycast import RayCaster
from envpaint.transfer import SceneTransfer

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
#: a glossy component wider than this (radians) is shaded as a diffuse one
BROAD = 0.4
#: the sharpest visibility weight the 2K precompute directions resolve (the Gaussian
#: visibility, VISIBLE_BY_BRDF off)
VIS_SHARPNESS = 56.0
CHUNK = 4096
#: a narrow component light-samples the peaks when its lobe is this many sample spacings
#: wide or more
SPACING = 1.0
#: light-sample the peaks at all (tests turn it off to show what the peaks are for)
SAMPLED = True
#: the lobes' glossy part cancels through the transfer's own glossy rows: the layer's
#: glossy part is that of B minus T_glossy(q) (tests turn it off: F_R's own split-sum and
#: peaks, which left the sunset GGX bunny 12-14 % off Mitsuba)
THROUGH_TRANSFER = True
#: a glossy receiver's blocked directions bring the hit point's diffuse light of B (tests
#: turn it off: a GGX bunny then mirrors a black ground, 24.8 % off under a placed light)
GLOSSY_BOUNCE = True
#: a narrow component's map is seen through the transfer's kind of visible fraction, the
#: open share of f_p cos B over the precompute directions (off: a Gaussian about r)
VISIBLE_BY_BRDF = True
#: a narrow component's map is B blurred by a mixture of Gaussians with the lobe's profile
#: (prefilter.lobe_mixture: GGX's heavy tails; off: one Gaussian of the median width)
MIXTURE = True
#: a narrow component of a GGX material integrates its map by filtered importance sampling
#: (base/fis.py: fis.SAMPLES samples of the visible normals per vertex and eye, each reading
#: B blurred to its footprint) instead of the split-sum a_p Btilde_p(r); other BRDFs keep
#: the split-sum (off until the view follows)
FILTERED = True
#: a component wider than this (radians) is not light-sampled (a dielectric's diffuse
#: base, 48 degrees: its lobe is around n, not the mirror direction the maps are read at)
SAMPLED_BROAD = 0.6
#: width of the area-reduced base the diffuse integrals read (texels of 0.7 degrees)
DIFFUSE_WIDTH = 512
#: cells of the unoccluded quadrature of the rest
UNOCCLUDED_CELLS = 1024
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


class FixedShading:
    """The fixed layer's shading on a transfer's scene.

    irradiance (N, 3) float32: I_x, bounces included; diffuse (N, 3): albedo / pi I_x;
    unoccluded (N, 3): E(n_x), the irradiance were nothing in the way (``unoccluded_at``
    for any normal); base_irradiance (N, 3) float32: I_x(B) without bounces (what a broad
    component reads). The lobes' part q is ``layer.lobes`` (n, 3), in the frame of the
    design's displayed lights.
    Per scene object (None where it has no glossy part): ``glossy_maps`` the blurred B
    per narrow component, (C, h, w, 3) float32 in the Mitsuba layout (zeros for broad
    components; without the peak texels for sampled ones), ``albedo_tables`` (C, 64) a_p,
    ``narrow`` (C,) bool (True for every sampled one), ``sampled`` (C,) bool and
    ``vis_sharpness`` (C,) min(1 / sigma^2, VIS_SHARPNESS) (the Gaussian visibility's,
    unused by default). ``direction_power`` {sampled: (2K, 3)}: P_k of the visible
    fraction. ``peaks`` (base/peaks.SampledPeaks): the samples, their world directions,
    powers and per-vertex blocked bits; None when no component samples.
    ``through_transfer`` False (THROUGH_TRANSFER off when built): the old definition, maps
    and broad part of F_R, no T_glossy(q) and no bounce.
    """

    def __init__(self, transfer: SceneTransfer, layer: FixedLayer, caster: RayCaster, *,
                 bounces: int = 0, bounce_matrix: sp.csr_matrix | None = None) -> None:
        self.transfer, self.layer = transfer, layer
        scene = transfer.scene
        base = self._base_irradiance(caster)  # float64: it cancels against D q
        self.through_transfer = THROUGH_TRANSFER
        self.base_irradiance = base.astype(np.float32)
        albedo = vertex_albedo(scene)
        if bounces and bounce_matrix is not None:
            direct = base.astype(np.float32)
            total = interreflect(direct, bounce_matrix, albedo, bounces)
            total = total if total.ndim == 2 else np.einsum("ncc->nc", total)
            base = base + (total - direct)  # the bounced light alone, in float32
        self.irradiance = np.ascontiguousarray(base - self._lobe_irradiance(), np.float32)
        self.diffuse = (albedo / np.pi * self.irradiance).astype(np.float32)
        # what a blocked direction of a glossy receiver brings: rho_h / pi Ibar_h
        bounced = transfer.hits is not None and GLOSSY_BOUNCE and self.through_transfer
        self._hit_radiance = (albedo / np.pi * base).astype(np.float32) if bounced else None
        self.glossy_maps: list[F32 | None] = []
        self.albedo_tables: list[F32 | None] = []
        self.narrow: list[NDArray[np.bool_] | None] = []
        self.sampled: list[NDArray[np.bool_] | None] = []
        self.vis_sharpness: list[F64 | None] = []
        #: per object: the GGX alpha its narrow components are importance-sampled with
        #: (None: the split-sum), and per kind (sampled or not) B's blur levels
        self.fis_alpha: list[float | None] = []
        self.fis_levels: dict[bool, F32] = {}
        samples = self._samples
        rasters: dict[bool, F32] = {}
        for obj in scene.objects:
            material = _mean_level(obj.material)
            if not material.glossy:
                for part in (self.glossy_maps, self.albedo_tables, self.narrow, self.sampled,
                             self.vis_sharpness, self.fis_alpha):
                    part.append(None)
                continue
            sigma = lobe_width(material)
            sampled = light_sampled(sigma, samples)
            narrow = (sigma <= BROAD) | sampled
            maps = []
            mixture = lobe_mixture(material)
            for c, (s, k, ls) in enumerate(zip(sigma, narrow, sampled, strict=True)):
                if not k:
                    maps.append(np.zeros((GLOSSY_WIDTH // 2, GLOSSY_WIDTH, 3), np.float32))
                    continue
                if bool(ls) not in rasters:
                    rasters[bool(ls)] = self._glossy_raster(without_peaks=bool(ls))
                if self.through_transfer and MIXTURE:
                    maps.append(blur_lobe(rasters[bool(ls)], mixture[0][c], mixture[1][c]))
                else:
                    maps.append(blur(rasters[bool(ls)], s))
            self.glossy_maps.append(np.stack(maps))
            self.albedo_tables.append(directional_albedo(material))
            self.narrow.append(narrow)
            self.sampled.append(sampled)
            self.vis_sharpness.append(np.minimum(1.0 / sigma**2, VIS_SHARPNESS))
            alpha = filtered_alpha(material) if self.through_transfer else None
            self.fis_alpha.append(alpha)
            if alpha is not None:
                for ls in sorted({bool(x) for x in sampled[narrow]}):
                    if ls not in self.fis_levels:
                        if ls not in rasters:
                            rasters[ls] = self._glossy_raster(without_peaks=ls)
                        self.fis_levels[ls] = fis.levels(rasters[ls])
        any_sampled = any(x is not None and bool(x.any()) for x in self.sampled)
        self.peaks: SampledPeaks | None = samples if any_sampled else None

    def _glossy_raster(self, *, without_peaks: bool) -> F32:
        """B (F_R when not ``through_transfer``) as the glossy maps' 512 x 256 Mitsuba
        lat-long, with or without the peak texels (the sampled part)."""
        w, h = GLOSSY_WIDTH, GLOSSY_WIDTH // 2
        dirs = preset_directions("mitsuba", w, h)
        if self.through_transfer and without_peaks:
            # the rest as the complement of the peak texels on the same reduction: no
            # ring where a sharper copy's sun and the peaks' differ
            return self._rest_image.evaluate(dirs, self.layer.rotation)
        if self.through_transfer:
            raster = self.layer.base.reduced(2 * GLOSSY_WIDTH).evaluate(dirs, self.layer.rotation)
        else:
            raster = self.layer.raster(w, h, "mitsuba", reduced=2 * GLOSSY_WIDTH)
        if without_peaks:
            raster = raster - self._peak_image.evaluate(dirs, self.layer.rotation)
        return raster

    # -- diffuse ----------------------------------------------------------------------
    def _base_irradiance(self, caster: RayCaster) -> F64:
        """I_x(B) (N, 3) without bounces, and ``unoccluded`` E(n_x) of F_R."""
        t, layer = self.transfer, self.layer
        scene = t.scene
        dirs, omega, values = layer.base.reduced(DIFFUSE_WIDTH).samples()
        world = dirs @ layer.rotation.T
        power = omega[:, None] * values.astype(np.float64)
        size = power @ LUMINANCE
        peak = peak_mask(size, omega)
        rest = ~peak
        p_dirs, p_power, spacing = peak_samples(world[peak], size[peak], power[peak],
                                                omega[peak])
        self._peak_image = _only(layer.base.reduced(DIFFUSE_WIDTH), peak)
        self._rest_image = _only(layer.base.reduced(DIFFUSE_WIDTH), rest)
        blocked_bits = np.zeros((scene.n_vertices, len(p_dirs)), bool)
        p_dirs32, p_power32 = p_dirs.astype(np.float32), p_power.astype(np.float32)
        q_dirs, q_power = _cells(world[rest], size[rest], power[rest],
                                 fibonacci_sphere(UNOCCLUDED_CELLS))
        _, k_power = _cells(world[rest], size[rest], power[rest], t.directions)
        # B's power nearest each precompute direction, without and with the peaks: the
        # weights of a glossy component's visible fraction
        self.direction_power = {True: k_power,
                                 False: _cells(world, size, power, t.directions)[1]}
        # the unoccluded quadrature: the rest's cells and the peak texels, one set
        self._open = (np.vstack([q_dirs, p_dirs]), np.vstack([q_power, p_power]))
        k_dirs32, k_power32 = t.directions.astype(np.float32), k_power.astype(np.float32)
        offset = np.float32(RAY_OFFSET * scene.extent)
        points = scene.vertices.astype(np.float32)
        normals = scene.normals.astype(np.float32)
        out = np.empty((scene.n_vertices, 3))
        self.unoccluded = np.empty((scene.n_vertices, 3), np.float32)
        for s in range(0, scene.n_vertices, CHUNK):
            n = normals[s : s + CHUNK]
            unoccluded = self._unoccluded_base(scene.normals[s : s + CHUNK])
            self.unoccluded[s : s + CHUNK] = unoccluded - self._unoccluded_lobes(
                scene.normals[s : s + CHUNK])
            bits = np.unpackbits(t.blocked[s : s + CHUNK], axis=1,
                                 count=len(t.directions)).astype(np.float32)
            blocked = (bits * np.maximum(n @ k_dirs32.T, 0.0)) @ k_power32
            cos = n @ p_dirs32.T  # (m, M)
            # a vertex none of whose precompute directions is blocked casts no peak ray
            seen_blocked = np.any(t.blocked[s : s + CHUNK] != 0, axis=1)
            vi, ki = np.nonzero((cos > 0) & seen_blocked[:, None])
            hit = caster.occluded((points[s : s + CHUNK] + offset * n)[vi], p_dirs32[ki])
            shadow = np.zeros(cos.shape, np.float32)
            shadow[vi[hit], ki[hit]] = cos[vi[hit], ki[hit]]
            blocked_bits[s + vi[hit], ki[hit]] = True
            out[s : s + CHUNK] = unoccluded - blocked - shadow @ p_power32
        self._samples = SampledPeaks(p_dirs, p_power, np.packbits(blocked_bits, axis=1),
                                     spacing)
        return out

    def unoccluded_at(self, normals: F64) -> F32:
        """E(n) (m, 3) of F_R for any normals (m, 3), as ``unoccluded`` holds it at the
        vertices: what a surface of that normal receives with nothing in the way."""
        n = np.asarray(normals, np.float64).reshape(-1, 3)
        return (self._unoccluded_base(n) - self._unoccluded_lobes(n)).astype(np.float32)

    def _unoccluded_base(self, n: F64) -> F64:
        dirs, power = self._open
        return np.maximum(n @ dirs.T, 0.0) @ power

    def _unoccluded_lobes(self, n: F64) -> F64:
        basis = self.layer.basis
        return clamped_cosine(basis.sharpness, n @ basis.centres.T) @ self.layer.lobes

    def _lobe_irradiance(self) -> F64:
        """D q (N, 3): the lobes' part of F_R through the transfer's own D (bounced)."""
        return self._lobe_irradiance_at(np.arange(self.transfer.scene.n_vertices))

    def _lobe_irradiance_at(self, ids: I64) -> F64:
        t, q = self.transfer, self.layer.lobes
        if t.diffuse_rgb is not None:
            return np.einsum("njc,jc->nc", t.diffuse_rgb[ids], q)
        return t.diffuse[ids].astype(np.float64) @ q

    # -- glossy -----------------------------------------------------------------------
    def radiance(self, ids: I64, eye: F64) -> F64:
        """The fixed layer's radiance (m, 3) towards ``eye`` at vertices ``ids``."""
        ids = np.asarray(ids, np.int64)
        return self.diffuse[ids].astype(np.float64) + self.glossy(ids, eye)

    def base_radiance(self, ids: I64, eye: F64) -> F64:
        """B's own radiance (m, 3): ``radiance`` plus the transfer's for q, without
        computing it (the caller shades the lobes with L - q: the same sum, at about
        half the cost)."""
        ids = np.asarray(ids, np.int64)
        lobes = self._lobe_irradiance_at(ids) * vertex_albedo(self.transfer.scene)[ids] / np.pi
        return self.diffuse[ids] + lobes + self.glossy(ids, eye, lobes=False)

    def glossy(self, ids: I64, eye: F64, *, lobes: bool = True) -> F64:
        """The glossy part (m, 3) of ``radiance``: zero on Lambertian objects. ``lobes``
        False leaves out - T_glossy(q) (``base_radiance``'s glossy part)."""
        ids = np.asarray(ids, np.int64)
        scene, out = self.transfer.scene, np.zeros((len(ids), 3))
        objects = scene.vertex_object[ids]
        for k in np.unique(objects):
            maps = self.glossy_maps[int(k)]
            if maps is None:
                continue
            sel = np.flatnonzero(objects == k)
            pieces = [sel[s : s + CHUNK] for s in range(0, len(sel), CHUNK)]
            with ThreadPoolExecutor(default_threads()) as pool:
                for part, value in zip(pieces, pool.map(
                        lambda p, k=int(k): self._glossy_object(k, ids[p], eye, lobes),
                        pieces),
                        strict=True):
                    out[part] = value
        return out

    def _glossy_object(self, k: int, ids: I64, eye: F64, lobes: bool) -> F64:
        scene, material = self.transfer.scene, self.transfer.scene.objects[k].material
        maps, table = self.glossy_maps[k], self.albedo_tables[k]
        narrow, lam = self.narrow[k], self.vis_sharpness[k]
        assert maps is not None and table is not None and narrow is not None and lam is not None
        p, n = scene.vertices[ids], scene.normals[ids]
        wo = np.asarray(eye, np.float64) - p
        wo /= np.maximum(np.linalg.norm(wo, axis=1, keepdims=True), 1e-12)
        cos_o = np.einsum("mc,mc->m", wo, n)
        r = 2 * cos_o[:, None] * n - wo
        a = albedo_at(table, cos_o)  # (m, C)
        colours = np.asarray(colours_at(material, ids - scene.offsets[k])[1], np.float64)
        broad = self.base_irradiance if self.through_transfer else self.irradiance
        irradiance = broad[ids].astype(np.float64) / np.pi
        out = np.zeros((len(ids), 3))
        sampled = self.sampled[k]
        if self.peaks is not None and sampled is not None and sampled.any():
            peaks = glossy_sum(material, n, wo, self.peaks, self.peaks.open(ids))
            out += np.einsum("mck,mck->mk", peaks[:, sampled], colours[:, sampled])
        by_brdf = self.through_transfer and VISIBLE_BY_BRDF
        if by_brdf:
            visible = self.visible_fraction(material, ids, n, wo, np.zeros(len(narrow), bool)
                                            if sampled is None else sampled)
        alpha = self.fis_alpha[k]
        estimates = {} if alpha is None else fis.filtered(
            material, alpha, {ls: self.fis_levels[ls] for ls in self._kinds(k)}, n, wo)
        for c in range(len(narrow)):
            if narrow[c]:
                fraction = (visible[:, c] if by_brdf else
                            self.open_fraction(ids, n, r, lam[c])[:, None])
                kind = bool(sampled is not None and sampled[c])
                if kind in estimates:
                    out += colours[:, c] * estimates[kind][:, c] * fraction
                    continue
                seen = sample_preset(maps[c], "mitsuba", r) * fraction
            else:
                seen = irradiance
            out += a[:, c : c + 1] * colours[:, c] * seen
        if self.through_transfer:
            out += self._bounced(k, ids, n, wo)
            if lobes:
                out -= self.transfer.radiance_parts(self.layer.lobes, eye, ids)[1]
        return np.where((cos_o > 0)[:, None], out, 0.0)

    def _kinds(self, k: int) -> list[bool]:
        """Which level stacks (sampled or not) object k's narrow components read (a
        component whose kind has none takes the split-sum)."""
        narrow, sampled = self.narrow[k], self.sampled[k]
        assert narrow is not None and sampled is not None
        return sorted({bool(x) for x in sampled[narrow]} & set(self.fis_levels))

    def _bounced(self, k: int, ids: I64, n: F64, wo: F64) -> F64:
        """(m, 3): sum over the blocked pairs (x, k) of (4 pi / 2K) sum_p f_p(w_k, w_o)
        cos_k colour_p (rho_h / pi) Ibar_h, the hit's Ibar interpolated by its barycentrics
        (transfer._bounced_glossy's sum, on B's diffuse light instead of D's)."""
        t, out = self.transfer, np.zeros((len(ids), 3))
        if self._hit_radiance is None or t.hits is None:
            return out
        scene, material = t.scene, t.scene.objects[k].material
        vi, ki, records = record_pairs(t.blocked, len(t.directions), ids, t.hits)
        up = np.einsum("pc,pc->p", t.directions[ki], n[vi]) > 0
        vi, ki, records = vi[up], ki[up], records[up]
        corners, weights = hit_corners(scene, t.hits, records, t.directions[ki])
        light = np.einsum("pk,pkc->pc", weights, self._hit_radiance[corners])
        lit = np.any(light > 0, axis=1)
        vi, ki, light = vi[lit], ki[lit], light[lit].astype(np.float64)
        if not len(vi):
            return out
        tangent, bitangent = tangent_frames(n)
        frame = np.stack([tangent, bitangent, n], axis=1)  # (m, 3, 3): world to local
        wi = np.einsum("pij,pj->pi", frame[vi], t.directions[ki])
        wo_local = np.einsum("mij,mj->mi", frame, wo)[vi]
        local = ids - scene.offsets[k]
        levels = material.levels()
        if levels is None:
            f = material.glossy_parts(wi, wo_local)  # (pairs, C)
        else:
            f = sum(weights_l[local[vi], None] * m.glossy_parts(wi, wo_local)
                    for m, weights_l in zip(levels[0], levels[1].T, strict=True))
        colours = np.asarray(colours_at(material, local)[1], np.float64)  # (m, C, 3)
        value = np.einsum("pc,pcr->pr", f, colours[vi]) * light
        value *= 4 * np.pi / len(t.directions)
        for c in range(3):
            out[:, c] = np.bincount(vi, value[:, c], minlength=len(ids))
        return out

    def visible_fraction(self, material: Material, ids: I64, n: F64, wo: F64,
                         sampled: NDArray[np.bool_]) -> F64:
        """(m, C, 3): the open share of sum_k f_p(w_k, w_o) cos_k P_k over the precompute
        directions above the horizon, P_k B's power nearest w_k (without the peaks for a
        sampled component), per RGB channel; 1 where no weight is left. The transfer's
        visible fraction (transfer._visible_glossy) with B for the lobe: a reflection that
        points into an occluder keeps what its tails see."""
        t = self.transfer
        dirs = t.directions
        bits = np.unpackbits(t.blocked[ids], axis=1, count=len(dirs)).astype(bool)
        vi, ki = np.nonzero(n @ dirs.T > 0)
        tangent, bitangent = tangent_frames(n)
        frame = np.stack([tangent, bitangent, n], axis=1)
        wi = np.einsum("pij,pj->pi", frame[vi], dirs[ki])
        f = material.glossy_parts(wi, np.einsum("mij,mj->mi", frame, wo)[vi])  # (pairs, C)
        hidden = bits[vi, ki]
        out = np.ones((len(ids), f.shape[1], 3))
        for c in range(f.shape[1]):
            power = self.direction_power[bool(sampled[c])][ki]
            for ch in range(3):
                w = f[:, c] * power[:, ch]
                total = np.bincount(vi, w, minlength=len(ids))
                seen = total - np.bincount(vi[hidden], w[hidden], minlength=len(ids))
                np.divide(seen, total, out=out[:, c, ch], where=total > 1e-30)
        return np.clip(out, 0.0, 1.0)

    def open_fraction(self, ids: I64, n: F64, r: F64, sharpness: float) -> F64:
        """v(x, r) (m,): the open share of the precompute directions above the horizon,
        weighted by exp(sharpness (w . r - 1)); 1 where no weight is left."""
        t = self.transfer
        dirs = t.directions
        bits = np.unpackbits(t.blocked[ids], axis=1, count=len(dirs)).astype(bool)
        weight = np.exp(sharpness * (r @ dirs.T - 1.0)) * (n @ dirs.T > 0)
        total = weight.sum(axis=1)
        seen = np.where(bits, 0.0, weight).sum(axis=1)
        return np.divide(seen, total, out=np.ones_like(total), where=total > 1e-12)


def _mean_level(material: Material) -> Material:
    """A material with roughness levels is represented by its middle level."""
    levels = material.levels()
    if levels is None:
        return material
    mats, weights = levels
    return mats[int(np.argmax(weights.mean(axis=0)))]


def filtered_alpha(material: Material) -> float | None:
    """The GGX alpha a material's narrow components are importance-sampled with (FILTERED),
    None for a BRDF without a sampler here (the split-sum)."""
    return float(material.alpha) if FILTERED and isinstance(material, GGX) else None


def light_sampled(sigma: F64, peaks: SampledPeaks) -> NDArray[np.bool_]:
    """Which components of lobe widths ``sigma`` (C,) light-sample the peaks."""
    if len(peaks.directions) == 0 or not SAMPLED:
        return np.zeros(len(sigma), bool)
    return (sigma >= SPACING * peaks.spacing) & (sigma <= SAMPLED_BROAD)


def _only(base: BaseMap, mask: NDArray[np.bool_]) -> BaseMap:
    """The base with every texel outside ``mask`` (over its samples) set to 0."""
    image = np.where(mask.reshape(base.height, base.width, 1), base.image, 0.0)
    return BaseMap(image.astype(np.float32), base.preset)


def _cells(dirs: F64, size: F64, power: F64, centres: F64) -> tuple[F64, F64]:
    """Texels gathered to their nearest of ``centres`` (k, 3): each cell's power (k, 3)
    and the centroid of its luminance (k, 3), the centre where it holds none."""
    _, cell = cKDTree(centres).query(dirs)
    k = len(centres)
    summed: F64 = np.stack([np.bincount(cell, power[:, c], minlength=k) for c in range(3)], 1)
    moment = np.stack([np.bincount(cell, size * dirs[:, c], minlength=k) for c in range(3)], 1)
    norm = np.linalg.norm(moment, axis=1, keepdims=True)
    centroid = np.divide(moment, norm, out=centres.copy(), where=norm > 1e-30)
    return centroid, summed
