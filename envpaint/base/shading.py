"""The exact shading of the fixed layer F_R (base/layer.py) at every vertex.

Diffuse, view-independent: the irradiance I_x of F_R with visibility, then interreflected
with the precompute's bounce matrix like the lobes' D (Sloan et al. 2002):

    I_x = E(n_x) - sum_s blocked(x, d_s) max(0, n_x . d_s) w_s

E is the unoccluded irradiance, integrated on a 128-wide area-reduced copy of F; the
blocked part is estimated with occlusion rays along the layer's importance directions
d_s (weights w_s, drawn by |F|, so a sun casts a sharp shadow). A vertex's Lambertian
radiance is albedo / pi * I.

Glossy, per component p of the vertex's material (prefilter.py):

    narrow (sigma_p <= BROAD):  s_p = colour_p a_p(n . w_o) Ftilde_p(r) v(x, r)
    broad:                      s_p = colour_p a_p(n . w_o) I_x / pi

r is w_o mirrored about n, Ftilde_p F_R blurred by sigma_p and v the open fraction of the
vertex's precompute directions around r, weighted by exp(lam_v (w . r - 1)) with
lam_v = min(1 / sigma_p^2, VIS_SHARPNESS). A broad component sees F_R like a diffuse
surface (exact for a Lambertian one). Limits: glossy light of F_R does not bounce; a
material with roughness levels uses its levels' mean tables and widths.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from envpaint.base.layer import GLOSSY_WIDTH, IRRADIANCE_WIDTH, FixedLayer
from envpaint.base.prefilter import albedo_at, blur, directional_albedo, lobe_width
from envpaint.cores import default_threads
from envpaint.io.envmap import sample_preset
from envpaint.materials.brdf import Material
from envpaint.precompute.bounce import interreflect, vertex_albedo
from envpaint.precompute.diffuse import RAY_OFFSET
from envpaint.precompute.raycast import RayCaster
from envpaint.transfer import SceneTransfer

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
#: a glossy component wider than this (radians) is shaded as a diffuse one
BROAD = 0.4
#: the sharpest visibility weight the 2K precompute directions resolve
VIS_SHARPNESS = 56.0
CHUNK = 4096


class FixedShading:
    """The fixed layer's shading on a transfer's scene.

    irradiance (N, 3) float32: I_x, bounces included; diffuse (N, 3): albedo / pi I_x;
    unoccluded (N, 3): E(n_x), the irradiance were nothing in the way.
    Per scene object (None where it has no glossy part): ``glossy_maps`` the blurred F_R
    per narrow component, (C, h, w, 3) float32 in the Mitsuba layout (zeros for broad
    components), ``albedo_tables`` (C, 64) a_p, ``narrow`` (C,) bool and ``vis_sharpness``
    (C,) lam_v.
    """

    def __init__(self, transfer: SceneTransfer, layer: FixedLayer, caster: RayCaster, *,
                 bounces: int = 0, bounce_matrix: sp.csr_matrix | None = None) -> None:
        self.transfer, self.layer = transfer, layer
        scene = transfer.scene
        direct = self._direct_irradiance(caster)
        albedo = vertex_albedo(scene)
        if bounces and bounce_matrix is not None:
            total = interreflect(direct, bounce_matrix, albedo, bounces)
            direct = total if total.ndim == 2 else np.einsum("ncc->nc", total)
        self.irradiance = np.ascontiguousarray(direct, np.float32)
        self.diffuse = (albedo / np.pi * self.irradiance).astype(np.float32)
        self.glossy_maps: list[F32 | None] = []
        self.albedo_tables: list[F32 | None] = []
        self.narrow: list[NDArray[np.bool_] | None] = []
        self.vis_sharpness: list[F64 | None] = []
        raster = None
        for obj in scene.objects:
            material = _mean_level(obj.material)
            if not material.glossy:
                for part in (self.glossy_maps, self.albedo_tables, self.narrow,
                             self.vis_sharpness):
                    part.append(None)
                continue
            if raster is None:
                raster = layer.raster(GLOSSY_WIDTH, GLOSSY_WIDTH // 2, "mitsuba",
                                      reduced=2 * GLOSSY_WIDTH)
            sigma = lobe_width(material)
            narrow = sigma <= BROAD
            self.glossy_maps.append(np.stack([blur(raster, s) if k else np.zeros_like(raster)
                                              for s, k in zip(sigma, narrow, strict=True)]))
            self.albedo_tables.append(directional_albedo(material))
            self.narrow.append(narrow)
            self.vis_sharpness.append(np.minimum(1.0 / sigma**2, VIS_SHARPNESS))

    # -- diffuse ----------------------------------------------------------------------
    def _direct_irradiance(self, caster: RayCaster) -> F32:
        scene = self.transfer.scene
        qdirs, omega, values = self.layer.quadrature(IRRADIANCE_WIDTH)
        q_dirs32 = qdirs.astype(np.float32)
        q_power = (omega[:, None] * values).astype(np.float32)
        sdirs, weights = self.layer.importance
        s_dirs32, s_w32 = sdirs.astype(np.float32), weights.astype(np.float32)
        offset = np.float32(RAY_OFFSET * scene.extent)
        points = scene.vertices.astype(np.float32)
        normals = scene.normals.astype(np.float32)
        out = np.empty((scene.n_vertices, 3), np.float32)
        self.unoccluded = np.empty_like(out)  # E(n_x): the irradiance with nothing in the way
        for s in range(0, scene.n_vertices, CHUNK):
            n = normals[s : s + CHUNK]
            out[s : s + CHUNK] = self.unoccluded[s : s + CHUNK] = (
                np.maximum(n @ q_dirs32.T, 0.0) @ q_power)
            if len(sdirs) == 0:
                continue
            cos = n @ s_dirs32.T  # (m, M)
            vi, ki = np.nonzero(cos > 0)
            origins = (points[s : s + CHUNK] + offset * n)[vi]
            hit = caster.occluded(origins, s_dirs32[ki])
            blocked = np.zeros(cos.shape, np.float32)
            blocked[vi[hit], ki[hit]] = cos[vi[hit], ki[hit]]
            out[s : s + CHUNK] -= blocked @ s_w32
        return out

    # -- glossy -----------------------------------------------------------------------
    def radiance(self, ids: I64, eye: F64) -> F64:
        """The fixed layer's radiance (m, 3) towards ``eye`` at vertices ``ids``."""
        ids = np.asarray(ids, np.int64)
        return self.diffuse[ids].astype(np.float64) + self.glossy(ids, eye)

    def glossy(self, ids: I64, eye: F64) -> F64:
        """The glossy part (m, 3) of ``radiance``: zero on Lambertian objects."""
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
                        lambda p, k=int(k): self._glossy_object(k, ids[p], eye), pieces),
                        strict=True):
                    out[part] = value
        return out

    def _glossy_object(self, k: int, ids: I64, eye: F64) -> F64:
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
        colours = _lobe_colours(material, ids - scene.offsets[k])  # (m, C, 3)
        irradiance = self.irradiance[ids].astype(np.float64) / np.pi
        out = np.zeros((len(ids), 3))
        for c in range(len(narrow)):
            if narrow[c]:
                seen = sample_preset(maps[c], "mitsuba", r) * self.open_fraction(ids, n, r,
                                                                                 lam[c])[:, None]
            else:
                seen = irradiance
            out += a[:, c : c + 1] * colours[:, c] * seen
        return np.where((cos_o > 0)[:, None], out, 0.0)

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


def _lobe_colours(material: Material, local: I64) -> F64:
    per_vertex = material.vertex_colours()
    if per_vertex is not None:
        return np.asarray(per_vertex[1][local], np.float64)
    lobes = np.asarray(material.lobe_colours, np.float64)
    return np.broadcast_to(lobes, (len(local), *lobes.shape))
