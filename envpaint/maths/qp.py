"""Non-negative quadratic programs: min 1/2 x^T A x - b^T x subject to x >= 0, A SPD.

Several right-hand sides (the RGB channels) share A and its one Cholesky factorisation.
A channel whose unconstrained solution is already non-negative is done after that single
factorisation; the others are finished by a primal-dual active-set method (Hintermueller,
Ito and Kunisch 2002), which converges in a few steps from the unconstrained sign pattern.

Each active-set step needs the minimiser with the active set pinned at zero. It is found
from whichever system is smaller: the free set's own (|F| x |F|), or, through A^-1 (one
more solve with the shared factor), the Schur complement of the active set (|A| x |A|):
x = x_u - A^-1[:, act] (A^-1[act, act])^-1 x_u[act]. Either is at most n/2 square, so a
step costs at most an eighth of a full factorisation. If the method ever fails to settle,
scipy's Lawson-Hanson NNLS finishes the channel.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import NDArray

F64 = NDArray[np.float64]


def solve_nonnegative(a: F64, b: F64, *, start: NDArray[np.bool_] | None = None,
                      max_iter: int = 60) -> F64:
    """Solve the QP for each column of b (n, C). Returns x (n, C) with x >= 0.

    start : optional (n, C) guess of the active set (True where x = 0), e.g. the previous
    solution's zeros; a good guess settles in one or two steps.
    """
    factor = scipy.linalg.cho_factor(a)
    x = scipy.linalg.cho_solve(factor, b)
    guess = x < 0 if start is None else np.asarray(start, dtype=bool) | (x < 0)
    inverse = _LazyInverse(factor, len(a))
    for c in np.flatnonzero(guess.any(axis=0)):
        x[:, c] = _active_set(a, inverse, b[:, c], x[:, c], guess[:, c], max_iter)
    return x


class _LazyInverse:
    """A^-1 from the shared factor, computed the first time a Schur step needs it."""

    def __init__(self, factor: tuple[F64, bool], n: int) -> None:
        self.factor, self.n = factor, n
        self._value: F64 | None = None

    @property
    def value(self) -> F64:
        if self._value is None:
            self._value = scipy.linalg.cho_solve(self.factor, np.eye(self.n))
        return self._value


def _pinned(a: F64, inverse: _LazyInverse, b: F64, x_free: F64,
            active: NDArray[np.bool_]) -> F64:
    """The minimiser with x[active] = 0; x_free is the unconstrained minimiser."""
    n_act = int(active.sum())
    if n_act == 0:
        return x_free.copy()
    if n_act <= len(b) // 2:
        act = np.flatnonzero(active)
        inv = inverse.value
        schur = inv[np.ix_(act, act)]
        x = x_free - inv[:, act] @ scipy.linalg.solve(schur, x_free[act], assume_a="pos")
        x[act] = 0.0
        return x
    free = ~active
    x = np.zeros_like(b)
    if free.any():
        sub = a[np.ix_(free, free)]
        x[free] = scipy.linalg.solve(sub, b[free], assume_a="pos")
    return x


def _active_set(a: F64, inverse: _LazyInverse, b: F64, x0: F64, active: NDArray[np.bool_],
                max_iter: int) -> F64:
    scale = float(np.mean(np.diag(a)))
    for _ in range(max_iter):
        x = _pinned(a, inverse, b, x0, active)
        multiplier = a @ x - b  # zero on the free set, >= 0 on the active set at the optimum
        new_active = multiplier - scale * x > 0
        if np.array_equal(new_active, active):
            if x.min() >= -1e-12 * max(1.0, float(np.abs(x).max())):
                return np.maximum(x, 0.0)
            break
        active = new_active
    return _nnls(a, b)


def _nnls(a: F64, b: F64) -> F64:
    upper = scipy.linalg.cholesky(a)  # a = U^T U, so the QP is min |U x - U^-T b|^2
    rhs = scipy.linalg.solve_triangular(upper, b, trans="T")
    return scipy.optimize.nnls(upper, rhs, maxiter=50 * len(b))[0]
