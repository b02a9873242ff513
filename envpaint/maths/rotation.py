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


@dataclass
class DragSolver:
    """The minimum-norm rotation update that keeps the colour under the cursor (eq. in 4.3).

    colour_at(J) -> (3,) is the rendered colour at the current cursor point v1 under the
    rotation J; target is I_v0, the colour at the drag's start. Each ``step``:

        dI = I_v0 - I_v1(J),  Jac = dI_v1/dJ (3 x 3, central differences),
        dJ = Jac^T (Jac Jac^T + mu I)^-1 dI,  J += epsilon dJ.
    """

    colour_at: Callable[[F64], F64]
    target: F64
    angles: F64
    epsilon: float = 0.05
    mu: float = 1e-6
    h: float = 1e-4

    def jacobian(self) -> F64:
        jac = np.empty((3, 3))
        for k in range(3):
            e = np.zeros(3)
            e[k] = self.h
            jac[:, k] = (self.colour_at(self.angles + e) - self.colour_at(self.angles - e)) / (
                2 * self.h
            )
        return jac

    def step(self) -> float:
        """One iteration. Returns |dI| before the step, relative to |I_v0|."""
        d_i = self.target - self.colour_at(self.angles)
        jac = self.jacobian()
        scale = max(float(np.abs(jac).max()), 1e-12)
        mu = self.mu * scale * scale
        d_j = jac.T @ np.linalg.solve(jac @ jac.T + mu * np.eye(3), d_i)
        self.angles = self.angles + self.epsilon * d_j
        return float(np.linalg.norm(d_i) / max(np.linalg.norm(self.target), 1e-12))

    def run(self, *, tol: float = 1e-3, max_steps: int = 2000) -> int:
        """Step until the relative colour error is below ``tol``. Returns the steps taken."""
        for k in range(max_steps):
            if self.step() < tol:
                return k + 1
        return max_steps
