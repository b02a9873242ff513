"""Light transfer of a scene: T'_xj(w_o), the radiance at vertex x per unit of light j.

    T'_c[x, j] = kd_c / pi * D[x, j]  +  sum_p A_p[x, j](w_o) colour_pc

D is the precomputed diffuse transfer with visibility; p runs over the material's glossy
components and colour = material.lobe_colours (materials/brdf.py). Each glossy part is the
unoccluded integral times the visible fraction of the lobe f_p G_j:

    A_p[x, j] = B_p(w_o; n_x, xi_j) (1 - Q_p[x, j](blocked) / Q_p[x, j](all))
    Q_p[x, j](set) = sum_{k in set, above the horizon} G_j(w_k) f_p(w_k, w_o) cos_k

B comes from the material's table (materials/tables.py) and the sums run over the same
Fibonacci directions the precompute cast rays along, whose blocked bits it kept. This is
view-dependent visibility, weighted by the BRDF lobe: the cheaper baseline (docs/solver.md)
(D / C) B weights visibility by the cosine only and is 11% too bright on the bunny's sides,
whose mirror directions look into the ground (measured against Mitsuba 3). The ratio is
exact for a lobe wholly seen or wholly blocked whatever K; the difference B - Q(blocked),
clamped at zero per light, was +4 % biased where the reflection points into an occluder
(a narrow f G_j is sampled by a few directions, and the clamp keeps only the overshoots),
and more samples barely helped (tests/reference/test_mitsuba_tails.py).

With interreflection (precompute/bounce.py, Sloan et al. 2002) D already holds the bounced
light, and a glossy receiver's blocked directions bring the hit point's diffuse radiance
instead of nothing:

    A_pc[x, j] += (4 pi / 2K) sum_k blocked_xk f_p(w_k, w_o) cos_k (rho_c / pi) D_c[hit_k, j]

with D_c at the hit interpolated by its barycentrics. Glossy light reaching another surface
(glossy to diffuse, glossy to glossy) is not carried.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from envpaint.materials.brdf import Material, colours_at
from envpaint.materials.tables import GlossyTable
from envpaint.maths.sphere import fibonacci_sphere, tangent_frames
from envpaint.maths.srbf import SRBFBasis
from envpaint.precompute.bounce import hit_corners, record_pairs, vertex_albedo
from envpaint.precompute.diffuse import Hits
from envpaint.scene import Scene

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


class SceneTransfer:
    """diffuse : (N, n) float32 D, or (N, n, 3) when coloured interreflection made it
    differ by channel; tables : per scene object, None (Lambertian), a GlossyTable, or one
    per roughness level for a material whose ``levels()`` is not None; hits : what the
    blocked rays hit, for the glossy receivers' bounce (None: blocked light is zero).

    ``diffuse`` is then always (N, n), the channels' mean (what the viewport and the shadow
    catcher use), and ``diffuse_rgb`` the (N, n, 3) array or None."""

    def __init__(self, scene: Scene, basis: SRBFBasis, diffuse: NDArray[np.float32],
                 tables: list[GlossyTable | list[GlossyTable] | None], *,
                 blocked: NDArray[np.uint8],
                 samples: int, hits: Hits | None = None) -> None:
        self.diffuse_rgb = diffuse if diffuse.ndim == 3 else None
        self.diffuse = diffuse.mean(axis=2, dtype=np.float32) if diffuse.ndim == 3 else diffuse
        self.scene, self.basis, self.tables, self.hits = scene, basis, tables, hits
        self.blocked = blocked  # (N, 2K / 8) packed bits over fibonacci_sphere(2K)
        self.directions = fibonacci_sphere(2 * samples)
        lobes = basis.evaluate(self.directions) * (4 * np.pi / len(self.directions))
        self._lobes_t = np.ascontiguousarray(lobes.T, dtype=np.float32)  # (n, 2K)
        self._albedo = vertex_albedo(scene) if hits is not None else None

    def _parts(self, ids: I64, eye: F64) -> tuple[F64, F64, F64, F64]:
        """For vertices of one object: the Lambertian rows albedo / pi D (m, n, 3), the glossy
        components A (m, n, C) with the lobe colours (m, C, 3) that mix them into RGB, and
        the glossy receivers' bounced light (m, n, 3), already in RGB."""
        k = int(self.scene.vertex_object[ids[0]])
        table, material = self.tables[k], self.scene.objects[k].material
        local = ids - self.scene.offsets[k]
        albedo, colours = colours_at(material, local)
        lambert = self._diffuse_rows(ids) * (albedo / np.pi)[:, None, :]
        bounce = np.zeros_like(lambert)
        if table is None:
            return lambert, np.zeros((*lambert.shape[:2], 0)), colours, bounce
        p, n = self.scene.vertices[ids], self.scene.normals[ids]
        wo = np.asarray(eye, dtype=np.float64) - p
        wo /= np.maximum(np.linalg.norm(wo, axis=1, keepdims=True), 1e-12)
        cos_o = np.sum(wo * n, axis=1)[:, None]
        cos_xi = n @ self.basis.centres.T
        tangential = wo @ self.basis.centres.T - cos_o * cos_xi
        norm = np.sqrt(np.maximum(1 - cos_o**2, 0) * np.maximum(1 - cos_xi**2, 0))
        cos_dphi = np.divide(tangential, norm, out=np.ones_like(tangential), where=norm > 1e-9)
        levels = material.levels()
        if levels is None:
            tables = [table] if isinstance(table, GlossyTable) else table
            parts = [(material, tables[0], np.ones(len(ids)))]
        else:
            tables = table if isinstance(table, list) else [table]
            parts = [(m, t, levels[1][local, i])
                     for i, (m, t) in enumerate(zip(levels[0], tables, strict=True))]
        glossy = np.zeros((len(ids), self.basis.size, len(colours[0])))
        bits = np.unpackbits(self.blocked[ids], axis=1, count=len(self.directions))
        vi, ki = np.nonzero(bits)
        lit = np.zeros((len(vi), 3))  # per blocked pair: sum_p weight f_p colour_p, RGB
        for m, t, weight in parts:  # one level unless the roughness varies per vertex
            unoccluded = t.lookup(cos_o, cos_xi, cos_dphi)  # (m, n, C)
            seen, f = self._visible_glossy(bits, n, wo, m)
            glossy += weight[:, None, None] * unoccluded * seen
            lit += weight[vi, None] * np.einsum("pc,pcr->pr", f, colours[vi])
        if self.hits is not None:
            bounce = self._bounced_glossy(ids, vi, ki, lit)
        front = (cos_o > 0)[..., None]
        return lambert, np.where(front, glossy, 0.0), colours, np.where(front, bounce, 0.0)

    def _diffuse_rows(self, ids: I64) -> F64:
        """D of vertices ``ids`` per channel, (m, n, 3) float64 (a view when D is grey)."""
        if self.diffuse_rgb is not None:
            return self.diffuse_rgb[ids].astype(np.float64)
        d = self.diffuse[ids].astype(np.float64)
        return np.broadcast_to(d[..., None], (*d.shape, 3))

    def _visible_glossy(self, bits: NDArray[np.uint8], n: F64, wo: F64, material: Material
                        ) -> tuple[F64, F64]:
        """The visible fraction (m, n, C) of each glossy integral: one minus the ratio of
        the lobe's quadrature over the blocked directions to that over all directions
        above the horizon; and f_p cos at the blocked pairs (np.nonzero(bits) order)."""
        ai, ak = np.nonzero((n @ self.directions.T > 0) | (bits > 0))
        total, _ = self._blocked_glossy(ai, ak, n, wo, material)
        vi, ki = np.nonzero(bits)
        hidden, f = self._blocked_glossy(vi, ki, n, wo, material)
        seen = 1.0 - np.divide(hidden, total, out=np.zeros_like(total), where=total > 0)
        return np.clip(seen, 0.0, 1.0), f

    def _blocked_glossy(self, vi: I64, ki: I64, n: F64, wo: F64, material: Material
                        ) -> tuple[F64, F64]:
        """The blocked part of the glossy integrals, (m, n, C), by quadrature over the
        blocked pairs (vi, ki); and f_p cos at each pair (pairs, C)."""
        k, m = len(self.directions), len(n)
        t, b = tangent_frames(n)
        frame = np.stack([t, b, n], axis=1)  # (m, 3, 3): rows are the local axes
        local = (frame.reshape(-1, 3) @ self.directions.T).reshape(m, 3, k)
        wi = local[vi, :, ki]  # the blocked pairs' directions, in the local frames
        wo_local = np.einsum("pij,pj->pi", frame, wo)[vi]
        f = material.glossy_parts(wi, wo_local)  # (pairs, C): f cos_i, 0 below the horizon
        c = f.shape[-1]
        dense = np.zeros((k, m, c), dtype=np.float32)
        dense[ki, vi] = f
        # sum_k dense[k, x, p] lobes[k, j] as one float32 product: (n, k) @ (k, m C)
        out = (self._lobes_t @ dense.reshape(k, m * c)).astype(np.float64)
        return out.reshape(-1, m, c).transpose(1, 0, 2), f  # (m, n, C)

    def _bounced_glossy(self, ids: I64, vi: I64, ki: I64, lit: F64) -> F64:
        """(m, n, 3): sum over the blocked pairs of (4 pi / 2K) lit (rho / pi) D at the hit."""
        assert self.hits is not None and self._albedo is not None
        m, n_vertices = len(ids), self.scene.n_vertices
        _, _, records = record_pairs(self.blocked, len(self.directions), ids, self.hits)
        corners, weights = hit_corners(self.scene, self.hits, records, self.directions[ki])
        out = np.zeros((m, self.basis.size, 3))
        rows = np.repeat(vi, 3)
        for c in range(3):
            rho = self._albedo[corners, c] / np.pi  # (pairs, 3)
            value = weights * rho * (lit[:, c] * (4 * np.pi / len(self.directions)))[:, None]
            if not value.any():
                continue
            w = sp.csr_matrix((value.ravel(), (rows, corners.ravel())), shape=(m, n_vertices))
            d = self.diffuse if self.diffuse_rgb is None else self.diffuse_rgb[..., c]
            out[:, :, c] = w @ d
        return out

    def _by_object(self, ids: I64) -> list[tuple[int, I64]]:
        obj = self.scene.vertex_object[ids]
        return [(int(k), np.flatnonzero(obj == k)) for k in np.unique(obj)]

    def rows(self, ids: I64, eye: F64) -> F64:
        """Transfer rows of vertices ``ids`` seen from ``eye``: (m, n, 3) float64, per channel."""
        ids = np.asarray(ids, dtype=np.int64)
        out = np.zeros((len(ids), self.basis.size, 3))
        for _, sel in self._by_object(ids):
            lambert, glossy, colours, bounce = self._parts(ids[sel], eye)
            out[sel] = lambert + np.matmul(glossy, colours) + bounce
        return out

    def radiance(self, coeffs: F64, eye: F64, ids: I64 | None = None) -> F64:
        """Outgoing radiance (m, 3) towards ``eye`` at vertices ``ids`` (all if None)."""
        ids = np.arange(self.scene.n_vertices) if ids is None else np.asarray(ids, np.int64)
        out = np.zeros((len(ids), 3))
        coeffs = np.asarray(coeffs, dtype=np.float64)
        for _, sel in self._by_object(ids):
            for s in range(0, len(sel), 2048):
                part = sel[s : s + 2048]
                diffuse, glossy = self._radiance_parts(ids[part], eye, coeffs)
                out[part] = diffuse + glossy
        return out

    def radiance_parts(self, coeffs: F64, eye: F64, ids: I64) -> tuple[F64, F64]:
        """The diffuse and the glossy part (m, 3) each of ``radiance`` at a few vertices
        (a glossy receiver's bounced light is in its glossy part)."""
        ids = np.asarray(ids, np.int64)
        diffuse, glossy = np.zeros((len(ids), 3)), np.zeros((len(ids), 3))
        coeffs = np.asarray(coeffs, dtype=np.float64)
        for _, sel in self._by_object(ids):
            diffuse[sel], glossy[sel] = self._radiance_parts(ids[sel], eye, coeffs)
        return diffuse, glossy

    def _radiance_parts(self, ids: I64, eye: F64, coeffs: F64) -> tuple[F64, F64]:
        lambert, parts, colours, bounce = self._parts(ids, eye)
        diffuse = np.einsum("mjc,jc->mc", lambert, coeffs)
        # sum_p (A_p @ L) * colour_p, per channel
        per_component = np.matmul(parts.transpose(0, 2, 1), coeffs)  # (m, C, 3)
        glossy = np.sum(per_component * colours, axis=1) + np.einsum("mjc,jc->mc", bounce, coeffs)
        return diffuse, glossy

    def front(self, ids: I64) -> NDArray[np.bool_]:
        """(m, n) True where light j is above vertex x's tangent plane."""
        return (self.scene.normals[np.asarray(ids)] @ self.basis.centres.T) > 0
