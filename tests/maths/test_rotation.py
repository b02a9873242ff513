"""Rotation: Euler derivatives, the product integral's slope and the drag's Jacobian."""

import numpy as np

from envpaint.maths.rotation import DragSolver, euler_derivatives, euler_matrix
from envpaint.maths.srbf import product_integral, product_integral_slope
from tests.tolerance import close


def test_euler_derivatives_match_finite_differences():
    j = np.array([0.4, -1.2, 2.1])
    h = 1e-6
    for k, d in enumerate(euler_derivatives(j)):
        e = np.zeros(3)
        e[k] = h
        close(d, (euler_matrix(j + e) - euler_matrix(j - e)) / (2 * h), rtol=0, atol=1e-8)


def test_product_integral_slope():
    c = np.array([-1.0, -0.9999999, -0.5, 0.0, 0.7, 0.999])
    for lam in (15.9, 62.9):
        value, slope = product_integral_slope(c, lam)
        close(value, product_integral(c, lam, lam), rtol=1e-9)
        inner = c[1:-1]
        h = 1e-7
        f = lambda x: product_integral(x, lam, lam)  # noqa: E731, B023
        fd = (f(inner + h) - f(inner - h)) / (2 * h)
        close(slope[1:-1], fd, rtol=1e-5, atol=1e-12)
    # the limit at the antipode agrees with its neighbour
    close(slope[0], slope[1], rtol=1e-3)


def test_drag_converges_to_a_reachable_target():
    """I(J) = M J for a fixed 3 x 3 M: the drag walks J to M^-1 I_target."""
    m = np.array([[2.0, 0.3, 0.0], [0.1, 1.5, 0.2], [0.0, 0.4, 1.0]])
    solver = DragSolver(lambda j: (m @ j, m), np.array([1.0, 0.5, 0.2]), np.zeros(3))
    steps = solver.run(tol=1e-4)
    assert steps < 400
    close(m @ solver.angles, [1.0, 0.5, 0.2], rtol=2e-4)


def test_drag_to_an_unreachable_colour_keeps_its_best_step():
    """I(J) = (sin J0, 0, 0) never reaches 1.5: the steps circle the peak at J0 = pi/2
    without settling, so ``run`` must leave the best angles seen, not the last ones."""
    errors: dict[float, float] = {}

    def evaluate(j):
        colour = np.array([np.sin(j[0]), 0.0, 0.0])
        errors[float(j[0])] = abs(1.5 - colour[0]) / 1.5
        return colour, np.diag([np.cos(j[0]), 0.0, 0.0])

    solver = DragSolver(evaluate, np.array([1.5, 0.0, 0.0]), np.array([1.2, 0.0, 0.0]))
    assert solver.run(tol=1e-3, max_steps=300) == 300
    best = min(errors.values())
    assert best < 1 / 3 + 1e-3  # a step came near the peak, sin J0 = 1
    assert abs(1.5 - np.sin(solver.angles[0])) / 1.5 == best
