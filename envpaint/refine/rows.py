"""Transfer rows of fine lobes, in the units of SceneTransfer.rows (radiance per unit light).

For a fine lobe on the world axis xi (sharpness lam_f) and vertex x seen along w_o:

    T_f[x, xi] = V(x, xi) (albedo_x / pi C(n_x . xi; lam_f) + sum_p B_p(w_o; n_x, xi) colour_p)

C is the clamped-cosine integral (materials/tables.py), B_p the material's glossy table built
at lam_f (the same tables as the basis's, cached on disk by precompute/pipeline.py) and V
visibility: a fine lobe is a few degrees wide (3.6 at 2562 lights), so it is nearly all or
nothing. Rows are sparse in (vertex, lobe) pairs, which keeps one more stroke cheap:

- the glossy part is looked up only where xi is within ``GLOSSY_REACH`` (material + lobe)
  widths of x's mirror direction. GGX's tail beyond theta_h holds
  alpha^2 / (alpha^2 + theta_h^2) of its lobe: 4.5 % at 6 widths for alpha 0.1 (the coarse
  lights carry that smooth part); elsewhere only the diffuse part counts;
- V is read from the precompute's blocked bits (the nearest of its 2K Fibonacci
  directions, about 9 degrees apart at K = 256) when the coarse transfer is given (a
  design's), so that the viewport reads the same V from the same bits
  (envpaint/viewport/fine.py; no ray per pair: on the refined-highlight tests the figures
  are those of one ray per near pair, to the digits printed); else from one occlusion ray,
  a centre below the horizon, whose lobe still reaches above it, tested along the
  direction lifted to just above the horizon.

Interreflection is left out: the light the fine lobes bring to other surfaces and on to x
(the coarse transfer carries it for the coarse lights, precompute/bounce.py).
"""

from __future__ import annotations

import json
import threading

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from envpaint.materials.brdf import Material, colours_at
from envpaint.materials.tables import GlossyTable, clamped_cosine
from envpaint.precompute.cache import ArrayCache
from envpaint.precompute.diffuse import RAY_OFFSET
from envpaint.precompute.pipeline import object_tables
from envpaint.precompute.raycast import RayCaster
from envpaint.scene import Scene
from envpaint.transfer import SceneTransfer

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

#: a centre this far below the horizon (n . xi) casts no ray: its lobe is below it too
HORIZON = -0.35
#: rays towards centres below this height above the horizon are lifted to it
LIFT = 0.02
#: the glossy part is taken within this many (material + lobe) widths of the mirror direction
GLOSSY_REACH = 6.0


class FineTransfer:
    """Fine-lobe transfer of one scene at one sharpness; glossy tables built once per
    material (and cached in ``cache`` when given). ``coarse`` (the design's transfer) lends
    its blocked bits to the diffuse part's visibility."""

    def __init__(self, scene: Scene, caster: RayCaster, sharpness: float, *,
                 cache: ArrayCache | None = None, coarse: SceneTransfer | None = None) -> None:
        self.scene, self.caster, self.sharpness, self.cache = scene, caster, sharpness, cache
        self.coarse = coarse
        self._tables: dict[str, GlossyTable | list[GlossyTable] | None] = {}
        self._building = threading.Lock()  # one build of a table, whichever thread asks
        self._broad: dict[str, NDArray[np.bool_]] = {}  # per material: components not cut
        self._directions = (cKDTree(coarse.directions) if coarse is not None else None)

    @property
    def width(self) -> float:
        return float(1.0 / np.sqrt(self.sharpness))

    def has_table(self, material: Material) -> bool:
        """Whether ``table(material)`` is built (answers at once, without waiting)."""
        return json.dumps(material.key(), sort_keys=True, default=str) in self._tables

    def table(self, material: Material) -> GlossyTable | list[GlossyTable] | None:
        key = json.dumps(material.key(), sort_keys=True, default=str)
        if key not in self._tables:
            with self._building:  # a stroke waits for the warm-up thread's build
                if key not in self._tables:
                    self._tables[key] = object_tables(material, self.sharpness, self.cache)
        return self._tables[key]

    def visibility(self, ids: I64, axes: F64) -> F64:
        """V (m, e) in {0, 1}: one occlusion ray from each vertex towards each axis (e, 3)."""
        cos = self.scene.normals[ids] @ axes.T  # (m, e)
        vi, ei = np.nonzero(cos > HORIZON)
        out = np.zeros(cos.shape)
        out[vi, ei] = self._rays(ids[vi], axes[ei])
        return out

    def _rays(self, vertices: I64, axes: F64) -> F64:
        """V (P,) of pairs (vertex, axis), one ray each, lifted above the horizon."""
        if len(vertices) == 0:
            return np.zeros(0)
        p, n = self.scene.vertices[vertices], self.scene.normals[vertices]
        cos = np.einsum("ij,ij->i", n, axes)
        d = axes + np.maximum(LIFT - cos, 0.0)[:, None] * n
        d /= np.sqrt(np.einsum("ij,ij->i", d, d))[:, None]
        return (~self.caster.occluded(p + (RAY_OFFSET * self.scene.extent) * n, d)).astype(
            np.float64)

    def _bits(self, ids: I64, axes: F64) -> F64:
        """V (m, e) from the coarse precompute's blocked bits of each axis's nearest direction."""
        assert self.coarse is not None and self._directions is not None
        nearest = self._directions.query(axes)[1]
        bits = np.unpackbits(self.coarse.blocked[ids], axis=1,
                             count=len(self.coarse.directions))
        return 1.0 - bits[:, nearest].astype(np.float64)

    def rows(self, ids: I64, eye: F64, axes: F64) -> F64:
        """Rows (m, e, 3) float64 of vertices ``ids`` seen from ``eye`` for lobes on the world
        axes (e, 3): radiance per unit coefficient, as SceneTransfer.rows."""
        ids = np.asarray(ids, dtype=np.int64)
        axes = np.asarray(axes, dtype=np.float64).reshape(-1, 3)
        out = np.zeros((len(ids), len(axes), 3))
        if len(ids) == 0 or len(axes) == 0:
            return out
        obj = self.scene.vertex_object[ids]
        for k in np.unique(obj):
            sel = np.flatnonzero(obj == k)
            out[sel] = self._object_rows(int(k), ids[sel], eye, axes)
        return out

    def _object_rows(self, k: int, ids: I64, eye: F64, axes: F64) -> F64:
        """Rows (m, e, 3) of vertices of object k (transfer.py's _parts, per lobe, sparse)."""
        material = self.scene.objects[k].material
        local = ids - self.scene.offsets[k]
        p, n = self.scene.vertices[ids], self.scene.normals[ids]
        cos_xi = n @ axes.T
        albedo, colours = colours_at(material, local)
        wo = np.asarray(eye, dtype=np.float64) - p
        wo /= np.maximum(np.linalg.norm(wo, axis=1, keepdims=True), 1e-12)
        cos_o = np.sum(wo * n, axis=1)
        out = np.zeros((len(ids), len(axes), 3))
        table = self.table(material) if material.glossy else None
        width = material.angular_width() if table is not None else None
        near = np.zeros(cos_xi.shape, bool)
        reach = np.pi
        if table is not None:
            reach = GLOSSY_REACH * float(np.hypot(width or 1.0, self.width))
            mirror = 2.0 * cos_o[:, None] * n - wo
            near = ((mirror @ axes.T) > np.cos(min(reach, np.pi))) & (cos_xi > HORIZON)
            near &= (cos_o > 0)[:, None]
        diffuse = (cos_xi > HORIZON) & bool(np.any(albedo > 0))
        if self.coarse is not None:  # every pair from the blocked bits, as the view reads
            seen = self._bits(ids, axes) * (cos_xi > HORIZON)
        else:
            seen = np.zeros(cos_xi.shape)
            vi, ei = np.nonzero(near | diffuse)
            seen[vi, ei] = self._rays(ids[vi], axes[ei])
        if diffuse.any():
            out += (clamped_cosine(self.sharpness, cos_xi)[..., None]
                    * (albedo / np.pi)[:, None, :]) * seen[..., None]
        if table is None:
            return out
        tables = [table] if isinstance(table, GlossyTable) else table
        key = json.dumps(material.key(), sort_keys=True, default=str)
        if key not in self._broad:
            self._broad[key] = ~self._sharp(tables, reach)
        broad = self._broad[key]
        if broad.any():  # a component as wide as a coat's base: every pair above the horizon
            far = (cos_xi > 0) & (cos_o > 0)[:, None] & ~near
            if self.coarse is None:
                fi, fe = np.nonzero(far & ~diffuse)
                seen[fi, fe] = self._rays(ids[fi], axes[fe])
            self._glossy(out, np.nonzero(far), broad, tables, material, local, cos_o, cos_xi,
                         wo, axes, colours, seen)
        self._glossy(out, np.nonzero(near), np.ones(len(broad), bool), tables, material, local,
                     cos_o, cos_xi, wo, axes, colours, seen)
        return out

    def _sharp(self, tables: list[GlossyTable], reach: float) -> NDArray[np.bool_]:
        """(C,) whether each glossy component is below 1e-2 of the material's peak (all
        components at the mirror direction, seen along the normal) ``reach`` radians from
        the mirror direction: only those are cut at the reach. Against the material's peak,
        not the component's own: a metal's Fresnel part is nil at its own peak and would
        count as broad (its pairs beyond the reach add 1e-6 of a row, at twice the pairs)."""
        one = np.ones(1)
        peak = float(np.sum(sum(t.lookup(one, one, one)[0] for t in tables)))
        off = sum(t.lookup(one, np.cos(min(reach, np.pi / 2)) * one, one)[0] for t in tables)
        return np.asarray(off <= 1e-2 * max(peak, 1e-300))

    @staticmethod
    def _glossy(out: F64, pairs: tuple[NDArray[np.intp], ...], components: NDArray[np.bool_],
                tables: list[GlossyTable], material: Material, local: I64, cos_o: F64,
                cos_xi: F64, wo: F64, axes: F64, colours: F64, seen: F64) -> None:
        """Adds the glossy part of ``components`` at pairs (vertex, lobe) to out (m, e, 3),
        looked up only where the lobe is seen (most near pairs look into the ground)."""
        vi, ei = pairs
        lit = seen[vi, ei] > 0
        vi, ei = vi[lit], ei[lit]
        if len(vi) == 0:
            return
        c_xi, c_o = cos_xi[vi, ei], cos_o[vi]
        tangential = np.einsum("ij,ij->i", wo[vi], axes[ei]) - c_o * c_xi
        norm = np.sqrt(np.maximum(1 - c_o**2, 0) * np.maximum(1 - c_xi**2, 0))
        cos_dphi = np.divide(tangential, norm, out=np.ones_like(tangential), where=norm > 1e-9)
        levels = material.levels()
        weights = [np.ones(len(local))] if levels is None else list(levels[1][local].T)
        glossy = np.zeros((len(vi), len(components)))
        for t, w in zip(tables, weights, strict=False):
            glossy += w[vi, None] * t.lookup(c_o, c_xi, cos_dphi)
        glossy *= components
        out[vi, ei] += np.einsum("pc,pcr->pr", glossy, colours[vi]) * seen[vi, ei, None]

    def diffuse_radiance(self, axes: F64, coeffs: F64, ids: I64 | None = None, *,
                         chunk: int = 4096) -> F64:
        """The diffuse part of the rows times ``coeffs`` (e, 3): (m, 3) for all vertices (or
        ``ids``), view-independent (what the viewport's fineDiffuse carries)."""
        ids = np.arange(self.scene.n_vertices) if ids is None else np.asarray(ids, np.int64)
        axes = np.asarray(axes, dtype=np.float64).reshape(-1, 3)
        out = np.zeros((len(ids), 3))
        if len(axes) == 0:
            return out
        obj = self.scene.vertex_object[ids]
        for k in np.unique(obj):
            material = self.scene.objects[int(k)].material
            sel = np.flatnonzero(obj == k)
            for s in range(0, len(sel), chunk):
                part = ids[sel[s : s + chunk]]
                albedo = colours_at(material, part - self.scene.offsets[int(k)])[0]
                if not np.any(albedo > 0):
                    continue
                cos_xi = self.scene.normals[part] @ axes.T
                seen = (self._bits(part, axes) if self.coarse is not None
                        else self.visibility(part, axes)) * (cos_xi > HORIZON)
                d = clamped_cosine(self.sharpness, cos_xi) * seen
                out[sel[s : s + chunk]] = (d @ coeffs) * (np.asarray(albedo) / np.pi)
        return out

    def glossy_reach(self, material: Material) -> float:
        """The angle (radians) from the mirror direction within which the glossy part of a
        fine lobe is taken."""
        return GLOSSY_REACH * float(np.hypot(material.angular_width() or 1.0, self.width))

    def broad(self, material: Material) -> NDArray[np.bool_]:
        """(C,) the glossy components taken at every pair above the horizon (not cut at the
        reach)."""
        table = self.table(material)
        tables = [table] if isinstance(table, GlossyTable) else list(table or [])
        key = json.dumps(material.key(), sort_keys=True, default=str)
        if key not in self._broad:
            self._broad[key] = ~self._sharp(tables, self.glossy_reach(material))
        return self._broad[key]

    def diffuse_columns(self, axes: F64, ids: I64 | None = None, *, chunk: int = 4096) -> F32:
        """The view-independent part without albedo, D_f = C(n . xi) V: (N, e) float32 for
        lobes on the world axes (e, 3), all vertices (or ``ids``), as SceneTransfer.diffuse."""
        ids = np.arange(self.scene.n_vertices) if ids is None else np.asarray(ids, np.int64)
        axes = np.asarray(axes, dtype=np.float64).reshape(-1, 3)
        out = np.empty((len(ids), len(axes)), np.float32)
        for s in range(0, len(ids), chunk):
            part = ids[s : s + chunk]
            c = clamped_cosine(self.sharpness, self.scene.normals[part] @ axes.T)
            out[s : s + chunk] = c * self.visibility(part, axes)
        return out
