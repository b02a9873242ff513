"""Compiled (numba) loops of the precompute: the arithmetic of the numpy code they replace,
in its order, so the same bits, in one pass over memory instead of several.

Every kernel releases the GIL (``nogil``) so that one chunk's bookkeeping runs while
another thread casts rays, and is cached on disk (``cache=True``: beside this file, else
in the user's cache directory; where neither is writable it compiles in memory on each
run). No ``fastmath``: LLVM then neither fuses multiply-adds nor reorders sums.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np
from numba import njit
from numpy.typing import NDArray

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
Kernel = TypeVar("Kernel", bound=Callable[..., Any])


def compiled(function: Kernel) -> Kernel:
    """``function`` compiled without the GIL, cached on disk where numba finds a writable
    place (it raises when there is none: then compiled on each run instead)."""
    try:
        return cast(Kernel, njit(cache=True, nogil=True)(function))
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return cast(Kernel, njit(nogil=True)(function))


@compiled
def ray_arrays(cos: F32, lifted: F32, dirs: F32) -> tuple[NDArray[np.int32], F32, F32]:
    """The rays of a chunk, vertex by vertex, directions ascending, where ``cos`` (m, 2K)
    is positive: their (vertex, direction) pair's flat index into ``cos``, origins
    (``lifted`` (m, 3), the lifted vertices) and directions, as float32 rows of four."""
    m, count = cos.shape
    rays = 0
    for i in range(m):
        for k in range(count):
            rays += cos[i, k] > 0
    flat = np.empty(rays, np.int32)
    origins = np.empty((rays, 4), np.float32)
    directions = np.empty((rays, 4), np.float32)
    r = 0
    for i in range(m):
        for k in range(count):
            if cos[i, k] > 0:
                flat[r] = i * count + k
                for c in range(3):
                    origins[r, c] = lifted[i, c]
                    directions[r, c] = dirs[k, c]
                origins[r, 3] = directions[r, 3] = 0
                r += 1
    return flat, origins, directions


@compiled
def blocked_records(flat: NDArray[np.int32], hit: NDArray[np.bool_], count: int, m: int
                    ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.uint8]]:
    """For the rays ``flat`` of ray_arrays, those that ``hit``: their index among the rays,
    the blocked records per vertex (m,) and the blocked bits (m, 2K / 8), as np.packbits
    of blocked > 0 (a cast ray's cosine is positive)."""
    hits = 0
    for r in range(len(hit)):
        hits += hit[r]
    records = np.empty(hits, np.int64)
    per_row = np.zeros(m, np.int64)
    bits = np.zeros((m, (count + 7) // 8), np.uint8)
    h = 0
    for r in range(len(hit)):
        if hit[r]:
            records[h] = r
            h += 1
            i, k = divmod(flat[r], count)
            per_row[i] += 1
            bits[i, k >> 3] |= np.uint8(128 >> (k & 7))
    return records, per_row, bits


@compiled
def hit_arrays(records: NDArray[np.int64], prim: NDArray[np.int32], u: F32, v: F32, ng: F32,
               flat: NDArray[np.int32], dirs: F32, count: int
               ) -> tuple[NDArray[np.int32], F32, NDArray[np.bool_]]:
    """What the rays ``records`` hit: the triangle, Embree's (u, v) and whether the ray met
    its front (Ng . w < 0, summed as np.einsum sums three terms)."""
    face = np.empty(len(records), np.int32)
    uv = np.empty((len(records), 2), np.float32)
    front = np.empty(len(records), np.bool_)
    for h in range(len(records)):
        r = records[h]
        face[h], uv[h, 0], uv[h, 1] = prim[r], u[r], v[r]
        k = flat[r] % count
        dot = np.float32(0)
        for c in range(3):
            dot += ng[r, c] * dirs[k, c]
        front[h] = dot < 0
    return face, uv, front


@compiled
def bounce_rows_csr(faces: NDArray[np.int32], face: NDArray[np.int32], u: F32, v: F32,
                    front: NDArray[np.bool_], cos_weight: F32, per_row: NDArray[np.int64],
                    n: int) -> tuple[NDArray[np.int64], NDArray[np.int32], F32]:
    """bounce_rows.bounce_rows as CSR arrays: each record's weights (1 - u - v, u, v) *
    (cos_weight * front) into its hit's corners, repeats summed in record order, columns
    ascending (scipy's CSC round trip and sum_duplicates, the same sums)."""
    m = len(per_row)
    indptr = np.zeros(m + 1, np.int64)
    indices = np.empty(3 * len(face), np.int32)
    data = np.empty(3 * len(face), np.float32)
    # a row's sums by column, dense (reset after each row), and whether a column has one
    sums = np.zeros(n, np.float32)
    seen = np.zeros(n, np.bool_)
    weights = np.empty(3, np.float32)
    start, out = 0, 0
    for i in range(m):
        row_start = out
        for r in range(start, start + per_row[i]):
            scale = cos_weight[r] * np.float32(front[r])
            weights[0] = (np.float32(1) - u[r] - v[r]) * scale
            weights[1] = u[r] * scale
            weights[2] = v[r] * scale
            for c in range(3):
                col = faces[face[r], c]
                if seen[col]:
                    sums[col] += weights[c]
                else:
                    seen[col] = True
                    sums[col] = weights[c]
                    indices[out] = col
                    out += 1
        start += per_row[i]
        for p in range(row_start, out):
            col = indices[p]
            data[p] = sums[col]
            seen[col] = False
        indptr[i + 1] = out
    # columns ascending in each row: to the columns and back, two counting sorts (each row
    # is far longer than a sort of it is fast)
    col_start = np.zeros(n + 1, np.int64)
    for p in range(out):
        col_start[indices[p] + 1] += 1
    for c in range(n):
        col_start[c + 1] += col_start[c]
    row_of, value = np.empty(out, np.int32), np.empty(out, np.float32)
    for i in range(m):
        for p in range(indptr[i], indptr[i + 1]):
            q = col_start[indices[p]]
            col_start[indices[p]] += 1
            row_of[q], value[q] = i, data[p]
    fill = indptr[:-1].copy()
    q = 0
    for c in range(n):
        while q < col_start[c]:  # the column's entries; col_start[c] is now its end
            p = fill[row_of[q]]
            fill[row_of[q]] += 1
            indices[p], data[p] = c, value[q]
            q += 1
    return indptr, indices[:out].copy(), data[:out].copy()


@compiled
def interpolate(mu: F64, values: F64, grid: F64, slope: F64, scale: float) -> F64:
    """materials/tables.clamped_cosine of a 2D ``mu`` (its arithmetic: np.interp's bits)."""
    last = len(values) - 2
    out = np.empty(mu.shape, np.float64)
    for i in range(mu.shape[0]):
        for j in range(mu.shape[1]):
            x = min(max(mu[i, j], -1.0), 1.0) if mu[i, j] == mu[i, j] else mu[i, j]
            if x >= 1.0:
                out[i, j] = values[-1]
                continue
            s = (x + 1.0) * scale
            s = 0.0 if not s > 0.0 else s  # fmax(NaN, 0) is 0
            at = int(min(s, last))
            if grid[at] > x:
                at -= 1
            out[i, j] = slope[at] * (x - grid[at]) + values[at]
    return out


@compiled
def bounce_step(indptr: NDArray[np.int64], indices: NDArray[np.int32], data: F32, lit: F32,
                scale: F32, a: int, b: int, order: NDArray[np.int64], total: F32,
                lit_next: F32) -> None:
    """Rows [a, b) of one bounce on renumbered vertices (row p is vertex order[p]):
    term = S @ lit (scipy's csr_matvecs sums: zero, then each entry's product in order),
    total[order] += term and lit_next = scale[:, None] * term."""
    width = lit.shape[1]
    row = np.empty(width, lit.dtype)
    for p in range(a, b):
        row[:] = 0
        for jj in range(indptr[p], indptr[p + 1]):
            w = data[jj]
            j = indices[jj]
            for c in range(width):
                row[c] += w * lit[j, c]
        i = order[p]
        for c in range(width):
            total[i, c] += row[c]
            lit_next[p, c] = scale[p] * row[c]


@compiled
def scaled_rows(rows: F32, order: NDArray[np.int64], scale: F32) -> F32:
    """scale[:, None] * rows[order]."""
    out = np.empty((len(order), rows.shape[1]), rows.dtype)
    for p in range(len(order)):
        for c in range(rows.shape[1]):
            out[p, c] = scale[p] * rows[order[p], c]
    return out


@compiled
def renumbered(indptr: NDArray[np.integer], indices: NDArray[np.integer], data: F32,
               order: NDArray[np.int64], place: NDArray[np.int64], keep: NDArray[np.bool_]
               ) -> tuple[NDArray[np.int64], NDArray[np.int32], F32]:
    """CSR rows ``order`` of a matrix, only the entries in columns ``keep``, column j
    renamed ``place[j]``; each row's entries in their order (scipy's s[order], a column
    mask and place.take(indices) in one pass)."""
    m = len(order)
    out_ptr = np.zeros(m + 1, np.int64)
    for p in range(m):
        kept = 0
        for jj in range(indptr[order[p]], indptr[order[p] + 1]):
            kept += keep[indices[jj]]
        out_ptr[p + 1] = out_ptr[p] + kept
    out_indices = np.empty(out_ptr[m], np.int32)
    out_data = np.empty(out_ptr[m], data.dtype)
    for p in range(m):
        q = out_ptr[p]
        for jj in range(indptr[order[p]], indptr[order[p] + 1]):
            if keep[indices[jj]]:
                out_indices[q] = place[indices[jj]]
                out_data[q] = data[jj]
                q += 1
    return out_ptr, out_indices, out_data
