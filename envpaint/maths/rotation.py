"""Rotating the environment, and the drag solver of section 4.3 of the paper.

The rotation is R(J) for Euler angles J = (alpha, beta, gamma) about the world X, Y, Z axes
(extrinsic, applied in that order): R = Rz(gamma) Ry(beta) Rx(alpha). Rotating the
environment by R gives L_R(w) = L(R^T w); its coefficients on the fixed centres are
P(R) l with P(R) = Gram^-1 B(R) (SRBFBasis.rotation_operator), always applied to the
unrotated coefficients so that rotations never blur as they accumulate.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

F64 = NDArray[np.float64]


def euler_matrix(angles: F64) -> F64:
    """(3, 3) rotation matrix R(J) for J = (alpha, beta, gamma) radians."""
    return Rotation.from_euler("xyz", np.asarray(angles, dtype=np.float64)).as_matrix()


def _axis_matrices(angles: F64) -> tuple[list[F64], list[F64]]:
    """Rx(alpha), Ry(beta), Rz(gamma) and their derivatives in their own angle."""
    mats, ders = [], []
    for axis, t in enumerate(np.asarray(angles, dtype=np.float64)):
        i, j = [(1, 2), (2, 0), (0, 1)][axis]
        c, s = np.cos(t), np.sin(t)
        m, d = np.eye(3), np.zeros((3, 3))
        m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
        d[i, i], d[i, j], d[j, i], d[j, j] = -s, -c, c, -s
        mats.append(m)
        ders.append(d)
    return mats, ders


def euler_derivatives(angles: F64) -> F64:
    """dR/dJ_k for k = alpha, beta, gamma: (3, 3, 3), with R = Rz Ry Rx."""
    (rx, ry, rz), (dx, dy, dz) = _axis_matrices(angles)
    return np.stack([rz @ ry @ dx, rz @ dy @ rx, dz @ ry @ rx])


@dataclass
class DragSolver:
    """The minimum-norm rotation update that keeps the colour under the cursor (eq. in 4.3).

    evaluate(J) -> (I_v1 (3,), dI_v1/dJ (3, 3)) is the rendered colour at the cursor point v1
    under the rotation J and its Jacobian; target is I_v0, the colour at the drag's start.
    Each ``step``:

        dI = I_v0 - I_v1(J),  dJ = Jac^T (Jac Jac^T + mu I)^-1 dI,  J += epsilon dJ.
    """

    evaluate: Callable[[F64], tuple[F64, F64]]
    target: F64
    angles: F64
    epsilon: float = 0.05
    mu: float = 1e-6

    def step(self) -> float:
        """One iteration. Returns |dI| before the step, relative to |I_v0|."""
        colour, jac = self.evaluate(self.angles)
        d_i = self.target - colour
        scale = max(float(np.abs(jac).max()), 1e-12)
        mu = self.mu * scale * scale
        d_j = jac.T @ np.linalg.solve(jac @ jac.T + mu * np.eye(3), d_i)
        self.angles = self.angles + self.epsilon * d_j
        return float(np.linalg.norm(d_i)) / max(float(np.linalg.norm(self.target)), 1e-12)

    def run(self, *, tol: float = 1e-3, max_steps: int = 2000) -> int:
        """Step until the relative colour error is below ``tol``. Returns the steps taken.

        Where no rotation gives v1 the colour of v0 the steps circle the nearest colour that
        one can, without settling; after ``max_steps`` the angles are the best ones seen.
        """
        best = (np.inf, self.angles)
        for k in range(max_steps):
            before = self.angles
            error = self.step()  # the error at ``before``
            if error < tol:
                return k + 1
            if error < best[0]:
                best = (error, before)
        self.angles = best[1]
        return max_steps
