"""One stroke's term in the joint normal equations, as weighted rows whose Gram it is.

Contribution.build (maths/solver.py, prior mode) gives a stroke with rows R_i (falloff w_i,
mass M, strength s, targets c_i) the hessian and moment

    H = s (beta sum_i w_i R_i R_i^T / M + mu Rbar Rbar^T),  m = s (beta sum_i w_i R_i c_i / M
        + mu Rbar cbar),   mu = (LOCK if locked else 1) - beta,  beta = FLATNESS.

So H = X^T X and m = X^T y for the m + 1 weighted rows X = [sqrt(s beta w_i / M) R_i;
sqrt(s mu) Rbar] and values y = [sqrt(s beta w_i / M) c_i; sqrt(s mu) cbar]. On the joined
rows R_i = [T_i, F_i] (coarse, fine), stacking every stroke's X gives the whole joint
system in one product; its coarse block is the coarse solver's own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from envpaint.maths.solver import FLATNESS, LOCK

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class WeightedRows:
    """rows (m + 1, k, 3) and values (m + 1, 3): per channel, X^T X and X^T y are the
    stroke's hessian and moment over the k lights of the rows given (times the strength);
    trace (k,) the unlocked hessian's diagonal, channel mean (the solver's ``trace``)."""

    rows: F64
    values: F64
    trace: F64


def weighted_rows(rows: F64, targets: F64, falloff: F64, *, strength: float = 1.0,
                  locked: bool = False) -> WeightedRows:
    """rows (m, k, 3), targets (m, 3), falloff (m,): the stroke's weighted rows."""
    falloff = np.asarray(falloff, dtype=np.float64)
    mass = float(falloff.sum())
    mean_row = np.einsum("mkc,m->kc", rows, falloff) / mass
    target = falloff @ targets / mass
    each = np.sqrt(strength * FLATNESS * falloff / mass)
    mean = np.sqrt(strength * ((LOCK if locked else 1.0) - FLATNESS))
    trace = strength * (np.einsum("mkc,m->k", rows**2, FLATNESS * falloff / mass)
                        + (1.0 - FLATNESS) * np.sum(mean_row**2, axis=1)) / 3
    return WeightedRows(np.concatenate([rows * each[:, None, None], mean * mean_row[None]]),
                        np.concatenate([targets * each[:, None], mean * target[None]]), trace)


def is_grey(rows: F64) -> bool:
    """Whether rows (..., 3) are the same in every channel."""
    return bool(np.array_equal(rows[..., 0], rows[..., 1])
                and np.array_equal(rows[..., 0], rows[..., 2]))
