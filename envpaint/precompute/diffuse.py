"""Per-vertex diffuse transfer with visibility: D[x, j] = int G_j V(x, w) max(0, w . n_x) dw.

The unoccluded part C_j(n_x) is exact (a 1D table, materials/tables.py); only what is
blocked is estimated by quadrature, over a fixed spherical Fibonacci set of 2K directions
(about K over each vertex's hemisphere; directions below the horizon cast no ray):

    D[x, j] = C(n_x . xi_j) - (4 pi / 2K) sum_k (1 - V_xk) max(0, w_k . n_x) G_j(w_k).

The directions are shared by every vertex, so the sum is one matrix product per chunk, and
an unoccluded vertex gets its exact transfer whatever K is. With ``keep_hits`` the rays
find their nearest hit instead of any, and what each blocked ray hit (triangle and
barycentrics) is kept for the interreflected transfer (precompute/bounce.py).
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from envpaint.materials.tables import cosine_segments
from envpaint.maths.blas import single_threaded
from envpaint.maths.sphere import fibonacci_sphere
from envpaint.maths.srbf import SRBFBasis
from envpaint.precompute.kernels import (
    blocked_records,
    bounce_rows_csr,
    hit_arrays,
    interpolate,
    ray_arrays,
)
from envpaint.precompute.raycast import RayCaster
from envpaint.scene import Scene

F32 = NDArray[np.float32]
Progress = Callable[[int, int], None]

#: ray origins are lifted off the surface by this fraction of the scene extent
RAY_OFFSET = 1e-4
#: below this fraction of blocked (vertex, direction) pairs a chunk's blocked part is a
#: sparse product (the dense one costs the same whatever is blocked)
SPARSE = 0.05


def unoccluded(basis: SRBFBasis, normals: NDArray[np.float64]) -> NDArray[np.float64]:
    """C(n . xi_j) (m, n) for normals (m, 3), once per run of equal consecutive normals
    when runs halve the work (a flat ground's vertices share one)."""
    starts = np.flatnonzero(np.r_[True, np.any(normals[1:] != normals[:-1], axis=1)])
    segments = cosine_segments(float(basis.sharpness))
    if 2 * len(starts) > len(normals):
        return interpolate(normals @ basis.centres.T, *segments)
    once = interpolate(normals[starts] @ basis.centres.T, *segments)
    return np.repeat(once, np.diff(np.r_[starts, len(normals)]), axis=0)


@dataclass(frozen=True, eq=False)
class Hits:
    """What the blocked rays hit, one record per set bit of ``blocked`` in row-major order
    (vertex by vertex, directions ascending): face (R,) int32 global triangle, uv (R, 2)
    float32 Embree barycentrics (the point is (1 - u - v) p0 + u p1 + v p2); vertex x's
    records are [start[x], start[x + 1])."""

    face: NDArray[np.int32]
    uv: F32
    start: NDArray[np.int64]


def diffuse_transfer(scene: Scene, basis: SRBFBasis, **options: Any) -> F32:
    """D : (N, n) float32 alone; ``options`` are those of ``visibility_and_transfer``."""
    return visibility_and_transfer(scene, basis, **options)[0]


def visibility_and_transfer(scene: Scene, basis: SRBFBasis, **options: Any
                            ) -> tuple[F32, NDArray[np.uint8]]:
    """D and the blocked bits of ``transfer_and_hits``, without the hits (cheaper rays)."""
    d, bits, _, _ = transfer_hits_and_bounce(scene, basis, keep_hits=False, **options)
    return d, bits


def transfer_and_hits(scene: Scene, basis: SRBFBasis, **options: Any
                      ) -> tuple[F32, NDArray[np.uint8], Hits | None]:
    """D, its blocked bits and hits of ``transfer_hits_and_bounce``, without S."""
    d, bits, hits, _ = transfer_hits_and_bounce(scene, basis, bounce=False, **options)
    return d, bits, hits


def transfer_hits_and_bounce(
    scene: Scene,
    basis: SRBFBasis,
    *,
    samples: int = 256,
    chunk: int = 4096,
    threads: int | None = None,
    progress: Progress | None = None,
    keep_hits: bool = True,
    bounce: bool = True,
) -> tuple[F32, NDArray[np.uint8], Hits | None, sp.csr_matrix | None]:
    """D (N, n) float32 for every scene vertex, its blocked directions (N, 2K / 8) uint8,
    bit-packed along ``fibonacci_sphere(2 * samples)``, which the glossy transfer reuses,
    what they hit (None unless ``keep_hits``) and, with ``bounce`` (and ``keep_hits``),
    the bounce matrix S of precompute/bounce.py, built chunk by chunk from the hits.

    samples : directions per hemisphere (K); threads : ray-casting threads (all cores).
    """
    caster = RayCaster(scene.vertices, scene.faces, threads=threads)
    dirs32 = fibonacci_sphere(2 * samples).astype(np.float32)
    count = len(dirs32)
    weight = np.float32(4 * np.pi / count)
    lobes = basis.evaluate(dirs32.astype(np.float64)).astype(np.float32) * weight
    offset = np.float32(RAY_OFFSET * scene.extent)
    points, normals = scene.vertices.astype(np.float32), scene.normals.astype(np.float32)
    faces32 = np.ascontiguousarray(scene.faces, np.int32)
    out = np.empty((scene.n_vertices, basis.size), np.float32)
    bits = np.empty((scene.n_vertices, (count + 7) // 8), np.uint8)
    starts = range(0, scene.n_vertices, chunk)
    bounce = bounce and keep_hits

    def run(s: int) -> tuple[int, Any]:
        n = normals[s : s + chunk]
        m = len(n)
        cos = n @ dirs32.T  # (m, 2K)
        # the rays, vertex by vertex, directions ascending, as float32 rows of four passed
        # to Embree as strided (r, 3) views; the bookkeeping after them is compiled
        # (precompute/kernels.py) and runs while the other threads cast
        flat, origins, directions = ray_arrays(cos, points[s : s + chunk] + offset * n, dirs32)
        if keep_hits:
            found = caster.first_hit(origins[:, :3], directions[:, :3])
            hit = found["primID"] >= 0
        else:
            hit = caster.occluded(origins[:, :3], directions[:, :3])
        records, per_row, bits[s : s + chunk] = blocked_records(flat, hit, count, m)
        shut = flat.take(records)
        cos_shut = cos.ravel().take(shut)
        exact = unoccluded(basis, scene.normals[s : s + chunk])
        if len(shut) < SPARSE * cos.size:  # few blocked rays (a ground far from things)
            indptr = np.zeros(m + 1, np.int64)
            np.cumsum(per_row, out=indptr[1:])
            lost = sp.csr_matrix((cos_shut, shut % np.int32(count), indptr),
                                 shape=cos.shape) @ lobes
        else:
            blocked = np.zeros(cos.shape, np.float32)
            blocked.ravel()[shut] = cos_shut
            lost = blocked @ lobes
        out[s : s + chunk] = np.maximum(exact - lost, 0.0)
        if not keep_hits:
            return m, None
        face, uv, front = hit_arrays(records, found["primID"], found["u"], found["v"],
                                     found["Ng"], flat, dirs32, count)
        rows = None
        if bounce:
            indptr, columns, values = bounce_rows_csr(faces32, face, uv[:, 0], uv[:, 1], front,
                                                      cos_shut * weight, per_row,
                                                      scene.n_vertices)
            rows = sp.csr_matrix((values, columns, indptr), shape=(m, scene.n_vertices))
        return m, (face, uv, rows, per_row)

    done, records = 0, []
    # Threads overlap one chunk's ray casting (GIL released) with another's numpy work;
    # BLAS threads on top of them only contend (a tenth more CPU time, maths/blas.py)
    with ThreadPoolExecutor(max(1, caster.threads)) as pool, single_threaded():
        for m, record in pool.map(run, starts):
            done += m
            records.append(record)
            if progress is not None:
                progress(done, scene.n_vertices)
    if not keep_hits:
        return out, bits, None, None
    start = np.zeros(scene.n_vertices + 1, np.int64)
    np.cumsum(np.concatenate([r[3] for r in records]), out=start[1:])
    hits = Hits(np.concatenate([r[0] for r in records]), np.concatenate([r[1] for r in records]),
                start)
    s_matrix = sp.vstack([r[2] for r in records], format="csr") if bounce else None
    return out, bits, hits, s_matrix
