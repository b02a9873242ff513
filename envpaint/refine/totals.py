"""Running sums of the strokes' fine blocks over the index positions of the fine lobes.

With X_k a stroke's weighted rows (blocks.py) split into coarse columns C_k and fine columns
F_k, the joint system's extra blocks are sum_k C_k^T F_k (coarse-fine), sum_k F_k^T F_k
(fine-fine) and sum_k F_k^T y_k, plus the fine brush weights and hessian diagonals. A
stroke adds (or, removed, subtracts) its own share over the fine columns that are non-zero
in its rows, so its cost grows with what it reaches, not with the index.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


class Totals:
    """cross (C, n, cap), gram (C, cap, cap), moment (cap, 3), weight (cap,), trace (cap,):
    sums over the strokes counted; C is 1 while every stroke counted is grey."""

    def __init__(self, n: int) -> None:
        self.n, self.channels, self.cap = n, 1, 0
        self.cross = np.zeros((1, n, 0))
        self.gram = np.zeros((1, 0, 0))
        self.moment = np.zeros((0, 3))
        self.weight = np.zeros(0)
        self.trace = np.zeros(0)

    def reserve(self, size: int, channels: int) -> None:
        """Room for ``size`` fine columns and ``channels`` (1 or 3) channels."""
        if size <= self.cap and channels <= self.channels:
            return
        cap, c = max(size, self.cap, min(2 * self.cap, 1 << 15)), max(channels, self.channels)
        k = self.cap
        cross, gram = np.zeros((c, self.n, cap)), np.zeros((c, cap, cap))
        cross[:, :, :k] = self.cross
        gram[:, :k, :k] = self.gram
        self.cross, self.gram = cross, gram
        for name in ("moment", "weight", "trace"):
            old = getattr(self, name)
            new = np.zeros((cap, *old.shape[1:]))
            new[:k] = old
            setattr(self, name, new)
        self.cap, self.channels = cap, c

    def add_diagonal(self, at: I64, trace: F64, weight: F64, sign: float = 1.0) -> None:
        """Adds sign x a stroke's hessian diagonal (trace) and brush weight at positions at."""
        self.reserve(int(at.max(initial=-1)) + 1, self.channels)
        self.weight[at] += sign * weight
        self.trace[at] += sign * trace

    def add(self, coarse: F64, old: F64, old_at: I64, new: F64, new_at: I64, values: F64,
            sign: float = 1.0, *, grey: bool | None = None) -> None:
        """Adds sign x one stroke's share for the fine positions ``new_at`` (f,), whose
        weighted rows are ``new`` (r, f, 3), given its coarse rows (r, n, 3) and the rows
        ``old`` (r, o, 3) of positions ``old_at`` (o,) counted before (their cross terms with
        the new ones) and values (r, 3). Columns of zeros add nothing: the caller may leave
        them out (``nonzero_columns``) or keep a run of positions whole. ``grey``: whether
        all the rows are (is_grey), if the caller knows."""
        if grey is None:
            grey = is_grey(coarse) and is_grey(old) and is_grey(new)
        self.reserve(int(max(new_at.max(initial=-1), old_at.max(initial=-1))) + 1,
                     1 if grey else 3)
        if len(new_at) == 0:
            return
        # a run of positions (a new lobe's columns) by slices: 2-4x faster than np.ix_
        run = int(new_at[-1]) - int(new_at[0]) + 1 == len(new_at)
        at: slice | I64 = slice(int(new_at[0]), int(new_at[-1]) + 1) if run else new_at
        self.moment[at] += sign * np.einsum("rfc,rc->fc", new, values)
        for c in range(self.channels):
            k = 0 if grey else c
            f = new[..., k]
            self.cross[c][:, at] += sign * (coarse[..., k].T @ f)
            if run:
                self.gram[c][at, at] += sign * (f.T @ f)
            else:
                self.gram[c][np.ix_(new_at, new_at)] += sign * (f.T @ f)
            if len(old_at):
                both = sign * (old[..., k].T @ f)
                if run:
                    self.gram[c][old_at, at] += both
                    self.gram[c][at, old_at] += both.T
                else:
                    self.gram[c][np.ix_(old_at, new_at)] += both
                    self.gram[c][np.ix_(new_at, old_at)] += both.T


def is_grey(rows: F64) -> bool:
    """Whether rows (..., 3) are the same in every channel."""
    return bool(np.array_equal(rows[..., 0], rows[..., 1])
                and np.array_equal(rows[..., 0], rows[..., 2]))


def nonzero_columns(rows: F64) -> I64:
    """Columns (k,) of rows (r, k, 3) with any non-zero entry."""
    return np.flatnonzero(np.any(rows != 0, axis=(0, 2)))
