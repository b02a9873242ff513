"""Interreflected diffuse transfer: light that bounces off the scene's Lambertian parts.

Sloan, Kautz and Snyder 2002 ("Precomputed Radiance Transfer for Real-Time Rendering in
Dynamic, Low-Frequency Lighting Environments", SIGGRAPH; section 5, interreflected
transfer): a ray that the direct pass found blocked brings the radiance the hit point
sends back, and for a Lambertian hit point y that is rho_y / pi times its irradiance
D[y] . L, linear in the lights. With the blocked rays of diffuse.py kept (the triangle and
barycentrics they hit, ``Hits``), every bounce is one sparse product:

    S[x, y] = (4 pi / 2K) sum_{k blocked, hit triangle has y} cos_k w_k(y)
    D_{b+1} = S diag(rho / pi) D_b,        D = D_0 + D_1 + ... + D_B

w_k(y) is the barycentric weight of corner y at the hit (Embree's u, v). A hit on the back
of a surface (the ray meets it from below the interpolated normal) brings nothing, as a
one-sided diffuse BSDF gives. rho is the per-vertex Lambertian albedo; glossy materials
reflect nothing diffusely here (their ``albedo`` part only), the limit stated in
docs/solver.md. Grey albedos keep one D; coloured ones give one chain per channel.
"""

from __future__ import annotations

import functools
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from envpaint.cores import default_threads
from envpaint.precompute.bounce_rows import bounce_rows
from envpaint.precompute.diffuse import Hits
from envpaint.precompute.kernels import bounce_step, renumbered, scaled_rows
from envpaint.scene import Scene

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


def vertex_albedo(scene: Scene) -> F64:
    """The Lambertian albedo (N, 3) of every scene vertex (zero where a material has none)."""
    out = np.zeros((scene.n_vertices, 3))
    for k, obj in enumerate(scene.objects):
        lo, hi = scene.offsets[k], scene.offsets[k + 1]
        per_vertex = obj.material.vertex_colours()
        out[lo:hi] = obj.material.albedo if per_vertex is None else per_vertex[0]
    return out


def hit_corners(scene: Scene, hits: Hits, records: I64, directions: NDArray[np.floating]
                ) -> tuple[I64, F32]:
    """For ``records`` (r,) of ``hits`` whose rays went along ``directions`` (r, 3): the
    hit triangles' corners (r, 3) and their barycentric weights (r, 3), zero where the ray
    meets the back of the triangle."""
    face = hits.face[records]
    corners = scene.faces[face]
    u, v = hits.uv[records, 0], hits.uv[records, 1]
    weights = np.stack([1 - u - v, u, v], axis=1)
    front = np.einsum("rc,rc->r", face_normals(scene)[face], directions.astype(np.float32)) < 0
    return corners, weights * front[:, None]


def face_normals(scene: Scene) -> F32:
    """Unnormalised geometric normals (F, 3) float32, as Embree's Ng (p1 - p0) x (p2 - p0)."""
    p = scene.vertices[scene.faces].astype(np.float32)
    return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])


def record_pairs(bits: NDArray[np.uint8], count: int, ids: I64, hits: Hits
                 ) -> tuple[I64, I64, I64]:
    """The blocked pairs of vertices ``ids``: (i, k, record) with i indexing ``ids``, k the
    direction and record the pair's index into ``hits``."""
    vi, ki = np.nonzero(np.unpackbits(bits[ids], axis=1, count=count))
    first = hits.start[ids]
    # records of vertex i are consecutive from first[i]; vi is sorted, so rank within i
    rank = np.arange(len(vi)) - np.searchsorted(vi, vi)
    return vi, ki, first[vi] + rank


def bounce_matrix(scene: Scene, bits: NDArray[np.uint8], hits: Hits, directions: F64,
                  *, chunk: int = 8192) -> sp.csr_matrix:
    """S (N, N) float32 from stored hits (a cached direct transfer): the cosine-weighted
    quadrature of what each vertex's blocked rays hit, by corner (the module docstring).
    The precompute builds the same rows in its ray loop (diffuse.transfer_hits_and_bounce)."""
    count, n = len(directions), scene.n_vertices
    normals, dirs = scene.normals.astype(np.float32), directions.astype(np.float32)
    geometric = face_normals(scene)
    blocks = []
    for s in range(0, n, chunk):
        ids = np.arange(s, min(s + chunk, n))
        vi, ki, rec = record_pairs(bits, count, ids, hits)
        face = hits.face[rec]
        front = np.einsum("rc,rc->r", geometric[face], dirs[ki]) < 0
        cos = np.einsum("pc,pc->p", normals[ids[vi]], dirs[ki]) * np.float32(4 * np.pi / count)
        blocks.append(bounce_rows(scene.faces, face, hits.uv[rec, 0], hits.uv[rec, 1], front,
                                  cos, vi, len(ids), n))
    return sp.vstack(blocks, format="csr")


def interreflect(direct: F32, s: sp.csr_matrix, albedo: F64, bounces: int,
                 *, threads: int | None = None, points: F64 | None = None) -> F32:
    """D_0 + ... + D_B (N, n) float32 when ``albedo`` (N, 3) is grey, else (N, n, 3).
    The products run by blocks of rows on ``threads`` threads (a compiled kernel that
    releases the GIL; scipy's sums). With the vertices' ``points`` (N, 3) they run with
    the vertices renumbered along a Morton curve, so that the rows of D one row of S reads
    are near those of its neighbours (a third less time here; every sum in the same
    order, so the same bits)."""
    s.sum_duplicates()  # a no-op for the precompute's S, whose rows are summed already
    grey = bool(np.all(albedo == albedo[:, :1]))
    order = morton_order(points) if points is not None else np.arange(s.shape[0])
    place = np.empty_like(order)
    place[order] = np.arange(len(order))
    # S's rows in that order, its columns renamed, without the columns of vertices that
    # reflect no diffuse light (a metal's: they add rho / pi D = 0 to every product, so the
    # products keep their bits and skip the work, a third of S's entries for the bench's
    # metal bunny)
    indptr, indices, data = renumbered(s.indptr, s.indices, s.data.astype(direct.dtype, copy=False),
                                       order, place, np.any(albedo != 0, axis=1))
    channels = [albedo[:, 0]] if grey else [albedo[:, c] for c in range(3)]
    workers = threads or default_threads()
    bounds = np.linspace(0, s.shape[0], 4 * workers + 1).astype(int)
    out = []
    with ThreadPoolExecutor(workers) as pool:
        for rho in channels:
            scale = (rho / np.pi).astype(np.float32).take(order)
            total, lit = direct.copy(), scaled_rows(direct, order, scale)
            for _ in range(bounces):
                # one pass per bounce: term = S @ lit, total += term, the next lit (kernels.py)
                lit_next = np.empty_like(lit)
                rows = functools.partial(bounce_step, indptr, indices, data, lit, scale,
                                         order=order, total=total, lit_next=lit_next)
                list(pool.map(rows, bounds[:-1], bounds[1:]))
                lit = lit_next
            out.append(total)
    return out[0] if grey else np.stack(out, axis=2)


def morton_order(points: F64, bits: int = 10) -> I64:
    """The indices of ``points`` (N, 3) sorted along a Morton (Z-order) curve over their
    bounding cube, ``bits`` per axis."""
    lo = points.min(axis=0)
    side = max(float((points.max(axis=0) - lo).max()), 1e-30)
    cell = np.minimum((points - lo) / side * (1 << bits), (1 << bits) - 1).astype(np.int64)
    code = np.zeros(len(points), np.int64)
    for b in range(bits):
        for axis in range(3):
            code |= ((cell[:, axis] >> b) & 1) << (3 * b + axis)
    return np.argsort(code, kind="stable")
