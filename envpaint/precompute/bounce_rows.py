"""Rows of the bounce matrix S (precompute/bounce.py) from what a chunk's blocked rays hit."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

F32 = NDArray[np.float32]


def bounce_rows(faces: NDArray[np.integer], face: NDArray[np.int32], u: F32, v: F32,
                front: NDArray[np.bool_], cos_weight: F32, rows: NDArray[np.int64],
                m: int, n: int) -> sp.csr_matrix:
    """S's rows (m, n) float32 for records (r,) of a chunk: the hit triangle ``face``,
    Embree's barycentrics u, v, ``front`` (the ray met the triangle's front),
    cos_weight = (4 pi / 2K) cos_k and ``rows`` (ascending) the receiving vertex in the
    chunk. Each record gives its hit's three corners their barycentric weight; repeats
    are summed."""
    weights = np.stack([1 - u - v, u, v], axis=1) * (cos_weight * front)[:, None]
    indptr = np.zeros(m + 1, np.int64)
    np.cumsum(np.bincount(rows, minlength=m), out=indptr[1:])
    corners = np.asarray(faces, np.int32).take(face, axis=0)
    out = sp.csr_matrix((weights.astype(np.float32).ravel(), corners.ravel(), 3 * indptr),
                        shape=(m, n))
    # through CSC and back (two counting sorts) the columns come out sorted, with repeats
    # adjacent in record order: summing them is linear (sorting each row took twice as long)
    by_column = out.tocsc()
    by_column.sum_duplicates()
    return by_column.tocsr()
