"""Closed forms of Gaussian SRBFs, checked against quadrature and identities."""

import numpy as np
import pytest

from envpaint.maths.rotation import euler_matrix
from envpaint.maths.sphere import equirect_directions, equirect_solid_angles, fibonacci_sphere
from envpaint.maths.srbf import (
    SRBFBasis,
    lobe,
    lobe_integral,
    product_integral,
    product_lobe,
)
from tests.tolerance import close

DIRS = fibonacci_sphere(200_000)
W = 4 * np.pi / len(DIRS)


@pytest.mark.parametrize("lam", [0.5, 4.0, 15.9, 62.9])
def test_lobe_integral_matches_quadrature(lam):
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    close(lobe(DIRS, axis, lam).sum() * W, lobe_integral(lam), rtol=2e-4)


@pytest.mark.parametrize(("lam1", "lam2", "cos"), [(3.0, 7.0, 0.3), (15.9, 15.9, 0.9),
                                                   (15.9, 15.9, -1.0), (10.0, 2.0, -0.4)])
def test_product_integral_matches_quadrature(lam1, lam2, cos):
    a = np.array([0.0, 0.0, 1.0])
    b = np.array([np.sqrt(1 - cos * cos), 0.0, cos])
    quad = (lobe(DIRS, a, lam1) * lobe(DIRS, b, lam2)).sum() * W
    close(product_integral(cos, lam1, lam2), quad, rtol=5e-4, atol=1e-9)


def test_product_of_lobes_is_a_lobe():
    a = np.array([1.0, 0, 0])
    b = np.array([0, 0.6, 0.8])
    axis, lam, amp = product_lobe(a, 5.0, b, 9.0)
    close(lobe(DIRS, a, 5.0) * lobe(DIRS, b, 9.0), amp * lobe(DIRS, axis, lam), rtol=1e-9)


def test_product_integral_is_stable_for_sharp_lobes():
    v = product_integral(np.array([1.0, 0.99, -1.0]), 2000.0, 2000.0)
    assert np.isfinite(v).all()
    close(v[0], lobe_integral(4000.0), rtol=1e-9)


def test_rotation_identity():
    """G(R^T w; xi) == G(w; R xi)."""
    r = euler_matrix(np.array([0.3, -1.1, 2.0]))
    xi = np.array([0.0, 1.0, 0.0])
    close(lobe(DIRS @ r, xi, 15.9), lobe(DIRS, r @ xi, 15.9), rtol=1e-12)


@pytest.mark.parametrize("n", [162, 642, 2562])
def test_constant_environment_is_reproduced(n):
    basis = SRBFBasis.icosahedral(n)
    coeffs = basis.solve_gram(np.full((n, 1), lobe_integral(basis.sharpness)))
    err = np.abs(basis.radiance(coeffs, fibonacci_sphere(20000))[:, 0] - 1).max()
    assert err < 1e-3, f"max error {err:.2e} for {n} lights (lambda = {basis.sharpness:.1f})"


def test_sharpness_follows_neighbour_rule():
    for n, expected in [(162, 15.5), (642, 61), (2562, 243)]:
        assert abs(SRBFBasis.icosahedral(n).sharpness / expected - 1) < 0.05


def test_projection_of_a_known_lobe_recovers_it():
    """A lobe on centre 7 projects to the unit vector e_7 (it is in the span)."""
    basis = SRBFBasis.icosahedral(162)
    w, h = 1024, 513
    dirs = equirect_directions(w, h).reshape(-1, 3)
    values = basis.evaluate(dirs)[:, 7:8]
    coeffs = basis.project(dirs, equirect_solid_angles(w, h).ravel(), values)
    expected = np.zeros((162, 1))
    expected[7] = 1
    close(coeffs, expected, rtol=0, atol=5e-3)


def test_projection_of_an_off_centre_lobe_is_l2_optimal():
    """The projected coefficients give the smallest L2 error of all coefficient vectors."""
    basis = SRBFBasis.icosahedral(162)
    axis = np.array([0.2, 0.9, 0.3]) / np.linalg.norm([0.2, 0.9, 0.3])
    f = lobe(DIRS, axis, 30.0)[:, None]
    l = basis.project(DIRS, np.full(len(DIRS), W), f)
    err = lambda c: np.sum((basis.radiance(c, DIRS) - f) ** 2)  # noqa: E731
    rng = np.random.default_rng(1)
    for _ in range(5):
        assert err(l) < err(l + 1e-3 * rng.normal(size=l.shape))


def test_rotation_operator_moves_lights_exactly_for_symmetries():
    """The icosahedron maps onto itself under a 72 degree turn about a vertex, so P(R) is
    a permutation there and rotating then projecting loses nothing."""
    basis = SRBFBasis.icosahedral(162)
    axis = basis.centres[0]
    angle = 2 * np.pi / 5
    from scipy.spatial.transform import Rotation

    r = Rotation.from_rotvec(axis * angle).as_matrix()
    p = basis.rotation_operator(r)
    rng = np.random.default_rng(0)
    coeffs = rng.uniform(0, 1, (162, 3))
    rotated = p @ coeffs
    probe = fibonacci_sphere(5000)
    close(basis.radiance(rotated, probe), basis.radiance(coeffs, probe @ r), rtol=1e-6,
          atol=1e-6)
