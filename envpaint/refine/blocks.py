"""One stroke's share of the joint normal equations for the fine lights.

The prior mode's stroke term (maths/solver.py) on the joined rows R_i = [T_i, F_i] (coarse
n, fine s) is E_k = |c_k - Rbar_k X|^2 + beta sum_i w_i |(R_i - Rbar_k) X|^2 / M_k with
X = [L; L_f]. Its coarse block is the coarse Contribution's own hessian; this module gives
the rest, the coarse-fine and the fine-fine blocks, with the same weights (FLATNESS, LOCK),
so that the coarse block plus these equals Contribution.build on the joined rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from envpaint.maths.solver import FLATNESS, LOCK

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class FineBlocks:
    """cross (C, n, s), fine (C, s, s), moment (s, 3), weight (s,) the strength x falloff-
    weighted mean brush weight, trace (s,) the unlocked fine hessian's diagonal (channel
    mean); C = 1 when every row is the same in all channels. All times the strength."""

    cross: F64
    fine: F64
    moment: F64
    weight: F64
    trace: F64


def _grey(rows: F64) -> bool:
    return bool(np.array_equal(rows[..., 0], rows[..., 1])
                and np.array_equal(rows[..., 0], rows[..., 2]))


def fine_blocks(coarse: F64, fine: F64, targets: F64, falloff: F64, w_brush: F64, *,
                strength: float = 1.0, locked: bool = False) -> FineBlocks:
    """coarse rows (m, n, 3), fine rows (m, s, 3), targets (m, 3), falloff (m,), the fine
    lights' brush weights (m, s) (maths/solver.py brush_weights)."""
    falloff = np.asarray(falloff, dtype=np.float64)
    mass = float(falloff.sum())
    mean_c = np.einsum("mnc,m->nc", coarse, falloff) / mass
    mean_f = np.einsum("mnc,m->nc", fine, falloff) / mass
    target = falloff @ targets / mass
    channels = [0] if _grey(coarse) and _grey(fine) else [0, 1, 2]
    w = falloff * (FLATNESS / mass)
    mean_weight = (LOCK if locked else 1.0) - FLATNESS
    cross = np.stack([(coarse[..., c] * w[:, None]).T @ fine[..., c]
                      + mean_weight * np.outer(mean_c[:, c], mean_f[:, c]) for c in channels])
    ff = np.stack([(fine[..., c] * w[:, None]).T @ fine[..., c]
                   + mean_weight * np.outer(mean_f[:, c], mean_f[:, c]) for c in channels])
    moment = np.einsum("mnc,m,mc->nc", fine, w, targets) + mean_weight * mean_f * target
    trace = (np.einsum("mnc,m->n", fine**2, w) + (1.0 - FLATNESS) * np.sum(mean_f**2, 1)) / 3
    s = float(strength)
    return FineBlocks(s * cross, s * ff, s * moment, s * (falloff @ w_brush) / mass, s * trace)
