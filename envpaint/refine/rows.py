"""Transfer rows of fine lobes, in the units of SceneTransfer.rows (radiance per unit light).

For a fine lobe on the world axis xi (sharpness lam_f) and vertex x seen along w_o:

    T_f[x, xi] = V(x, xi) (albedo_x / pi C(n_x . xi; lam_f) + sum_p B_p(w_o; n_x, xi) colour_p)

C is the clamped-cosine integral (materials/tables.py), B_p the material's glossy table built
at lam_f (the same tables as the basis's, cached on disk by precompute/pipeline.py) and V one
occlusion ray from x towards xi: a fine lobe is a few degrees wide, so its visibility is
nearly all or nothing (at 2562 lights, 3.6 degrees). A centre below the horizon, whose lobe
still reaches above it, is tested along the direction lifted to just above the horizon.
Interreflection is left out: the light the fine lobes bring to other surfaces and on to x
(the coarse transfer carries it for the coarse lights, precompute/bounce.py).
"""

from __future__ import annotations

import json

import numpy as np
from numpy.typing import NDArray

from envpaint.materials.brdf import Material, colours_at
from envpaint.materials.tables import GlossyTable, clamped_cosine
from envpaint.precompute.cache import ArrayCache
from envpaint.precompute.diffuse import RAY_OFFSET
from envpaint.precompute.pipeline import object_tables
from envpaint.precompute.raycast import RayCaster
from envpaint.scene import Scene

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

#: a centre this far below the horizon (n . xi) casts no ray: its lobe is below it too
HORIZON = -0.35
#: rays towards centres below this height above the horizon are lifted to it
LIFT = 0.02


class FineTransfer:
    """Fine-lobe transfer of one scene at one sharpness; glossy tables built once per
    material (and cached in ``cache`` when given)."""

    def __init__(self, scene: Scene, caster: RayCaster, sharpness: float, *,
                 cache: ArrayCache | None = None) -> None:
        self.scene, self.caster, self.sharpness, self.cache = scene, caster, sharpness, cache
        self._tables: dict[str, GlossyTable | list[GlossyTable] | None] = {}

    def table(self, material: Material) -> GlossyTable | list[GlossyTable] | None:
        key = json.dumps(material.key(), sort_keys=True, default=str)
        if key not in self._tables:
            self._tables[key] = object_tables(material, self.sharpness, self.cache)
        return self._tables[key]

    def visibility(self, ids: I64, axes: F64) -> F64:
        """V (m, e) in {0, 1}: one occlusion ray from each vertex towards each axis (e, 3)."""
        p, n = self.scene.vertices[ids], self.scene.normals[ids]
        cos = n @ axes.T  # (m, e)
        vi, ei = np.nonzero(cos > HORIZON)
        d = axes[ei] + np.maximum(LIFT - cos[vi, ei], 0.0)[:, None] * n[vi]
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        origins = p[vi] + (RAY_OFFSET * self.scene.extent) * n[vi]
        out = np.zeros(cos.shape)
        if len(vi):
            out[vi, ei] = ~self.caster.occluded(origins, d)
        return out

    def rows(self, ids: I64, eye: F64, axes: F64) -> F64:
        """Rows (m, e, 3) float64 of vertices ``ids`` seen from ``eye`` for lobes on the world
        axes (e, 3): radiance per unit coefficient, as SceneTransfer.rows."""
        ids = np.asarray(ids, dtype=np.int64)
        axes = np.asarray(axes, dtype=np.float64).reshape(-1, 3)
        out = np.zeros((len(ids), len(axes), 3))
        if len(ids) == 0 or len(axes) == 0:
            return out
        seen = self.visibility(ids, axes)
        obj = self.scene.vertex_object[ids]
        for k in np.unique(obj):
            sel = np.flatnonzero(obj == k)
            out[sel] = self._unoccluded(int(k), ids[sel], eye, axes) * seen[sel, :, None]
        return out

    def _unoccluded(self, k: int, ids: I64, eye: F64, axes: F64) -> F64:
        """Unoccluded rows (m, e, 3) of vertices of object k (transfer.py's _parts, per lobe)."""
        material = self.scene.objects[k].material
        local = ids - self.scene.offsets[k]
        n = self.scene.normals[ids]
        cos_xi = n @ axes.T
        albedo, colours = colours_at(material, local)
        out = clamped_cosine(self.sharpness, cos_xi)[..., None] * (albedo / np.pi)[:, None, :]
        table = self.table(material) if material.glossy else None
        if table is None:
            return out
        wo = np.asarray(eye, dtype=np.float64) - self.scene.vertices[ids]
        wo /= np.maximum(np.linalg.norm(wo, axis=1, keepdims=True), 1e-12)
        cos_o = np.sum(wo * n, axis=1)[:, None]
        tangential = wo @ axes.T - cos_o * cos_xi
        norm = np.sqrt(np.maximum(1 - cos_o**2, 0) * np.maximum(1 - cos_xi**2, 0))
        cos_dphi = np.divide(tangential, norm, out=np.ones_like(tangential), where=norm > 1e-9)
        levels = material.levels()
        tables = [table] if isinstance(table, GlossyTable) else table
        weights = [np.ones(len(ids))] if levels is None else list(levels[1][local].T)
        glossy = np.zeros((len(ids), len(axes), len(colours[0])))
        for t, w in zip(tables, weights, strict=False):
            glossy += w[:, None, None] * t.lookup(cos_o, cos_xi, cos_dphi)
        glossy = np.where((cos_o > 0)[..., None], glossy, 0.0)
        return out + np.matmul(glossy, colours)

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
