"""The solver: the QP against scipy's NNLS, the paper's eq. 11, and our prior mode."""

import numpy as np
import pytest
import scipy.optimize

from envpaint.maths.qp import solve_nonnegative
from envpaint.maths.solver import Contribution, LightingSolver, SolverSettings, brush_weights
from tests.tolerance import close


def _random_qp(rng, n=40, m=60):
    t = rng.normal(size=(m, n))
    return t.T @ t + 1e-2 * np.eye(n), t.T @ rng.normal(size=(m, 3))


@pytest.mark.parametrize("seed", range(5))
def test_nonnegative_qp_matches_scipy_nnls(seed):
    rng = np.random.default_rng(seed)
    a, b = _random_qp(rng)
    x = solve_nonnegative(a, b)
    upper = np.linalg.cholesky(a).T
    for c in range(3):
        ref = scipy.optimize.nnls(upper, np.linalg.solve(upper.T, b[:, c]))[0]
        close(x[:, c], ref, rtol=1e-6, atol=1e-8)
    assert (x >= 0).all()


def _rows(rng, m, n=30):
    r = np.abs(rng.normal(size=(m, n)))
    return np.repeat(r[:, :, None], 3, axis=2)


def _part(rows, colour, mode, brush="diffuse"):
    m = len(rows)
    front = np.ones(rows.shape[:2], bool)
    return Contribution.build(rows, np.tile(colour, (m, 1)), np.ones(m),
                              brush_weights(rows, front, brush), mode)


def test_paper_mode_is_eq_11():
    """The solution satisfies (T^T T + kappa diag(W)^2) L = T^T c with W = sum of W_x."""
    rng = np.random.default_rng(3)
    rows = _rows(rng, 12)
    solver = LightingSolver(30, SolverSettings(mode="paper"))
    solver.add("s", _part(rows, [1.0, 0.5, 0.2], "paper"))
    l = solver.solve()
    t = rows[..., 0]
    w = brush_weights(rows, np.ones((12, 30), bool), "diffuse").sum(axis=0)
    lhs = (t.T @ t + 1e-4 * np.diag(w**2)) @ l
    close(lhs, t.T @ np.tile([1.0, 0.5, 0.2], (12, 1)), rtol=1e-6, atol=1e-9)


def test_brush_weights_follow_the_paper():
    rows = np.array([[[4.0] * 3, [2.0] * 3, [1.0] * 3]])
    front = np.array([[True, True, False]])
    close(brush_weights(rows, front, "diffuse"), [[1.0, 0.5, 0.0]], rtol=1e-12)
    close(brush_weights(rows, front, "specular"), [[0.0, 0.5, 0.0]], rtol=1e-12)


def test_untouched_lights_keep_the_prior():
    rng = np.random.default_rng(4)
    rows = _rows(rng, 20)
    rows[:, 10:] = 0  # no stroke reaches lights 10..29
    solver = LightingSolver(30)
    solver.prior = rng.uniform(0.2, 1.0, (30, 3))
    solver.add("s", _part(rows, [2.0, 1.0, 0.5], "prior"))
    l = solver.solve()
    close(l[10:], solver.prior[10:], rtol=1e-9)
    assert (l >= 0).all()


def test_no_strokes_gives_the_prior():
    solver = LightingSolver(5)
    solver.prior = np.full((5, 3), 0.3)
    close(solver.solve(), solver.prior, rtol=0)


def test_incremental_add_equals_batch_and_remove_restores():
    rng = np.random.default_rng(5)
    a, b = _rows(rng, 8), _rows(rng, 9)
    one = LightingSolver(30)
    one.add("a", _part(a, [1, 1, 1], "prior"))
    before = one.solve()
    one.add("b", _part(b, [0.2, 0.1, 0.0], "prior"))
    both = LightingSolver(30)
    both.add("ab", _part(np.concatenate([a, b]), [1, 1, 1], "prior"))
    assert not np.allclose(one.solve(), both.solve())  # different targets: sanity
    one.remove("b")
    close(one.solve(), before, rtol=1e-12)


def test_consistent_data_is_met():
    """Targets made from known non-negative lights are reproduced (prior mode)."""
    rng = np.random.default_rng(6)
    rows = _rows(rng, 200)
    truth = rng.uniform(0, 1, (30, 3))
    solver = LightingSolver(30)
    t = rows[..., 0]
    part = Contribution.build(rows, t @ truth, np.ones(200),
                              brush_weights(rows, np.ones((200, 30), bool), "diffuse"), "prior")
    solver.add("s", part)
    residual = np.abs(t @ solver.solve() - t @ truth) / np.abs(t @ truth)
    assert residual.mean() < 1e-2, residual.mean()


def test_coloured_rows_solve_each_channel():
    rng = np.random.default_rng(7)
    rows = _rows(rng, 50)
    rows[..., 1] *= 0.5  # a coloured material: channel rows differ
    truth = rng.uniform(0, 1, (30, 3))
    targets = np.einsum("mnc,nc->mc", rows, truth)
    part = Contribution.build(rows, targets, np.ones(50),
                              brush_weights(rows, np.ones((50, 30), bool), "diffuse"), "prior")
    assert part.hessian.shape == (3, 30, 30)
    solver = LightingSolver(30)
    solver.add("s", part)
    fit = np.einsum("mnc,nc->mc", rows, solver.solve())
    assert np.abs(fit - targets).mean() / targets.mean() < 1e-2


@pytest.mark.parametrize("seed", range(4))
def test_nonnegative_qp_with_many_or_few_active(seed):
    """Both branches of the pinned solve (Schur complement and free set) give NNLS's answer."""
    rng = np.random.default_rng(10 + seed)
    a, _ = _random_qp(rng, n=50, m=80)
    shift = -3.0 if seed % 2 else 0.5  # mostly negative or mostly positive unconstrained x
    b = a @ (rng.normal(size=(50, 3)) + shift)
    x = solve_nonnegative(a, b)
    upper = np.linalg.cholesky(a).T
    for c in range(3):
        ref = scipy.optimize.nnls(upper, np.linalg.solve(upper.T, b[:, c]))[0]
        close(x[:, c], ref, rtol=1e-6, atol=1e-8)


def test_warm_start_gives_the_cold_answer():
    """The solver starts from its last active set; the answer must not depend on it."""
    rng = np.random.default_rng(20)
    warm = LightingSolver(30)
    for k in range(4):
        rows = _rows(rng, 15)
        warm.add(k, _part(rows, rng.uniform(0, 2, 3), "prior"))
        cold = LightingSolver(30)
        for key in warm.keys:
            cold.add(key, warm._parts[key])
        got = warm.solve()
        close(got, cold.solve(), rtol=1e-8, atol=1e-10)
        # a deliberately wrong guess: everything pinned at zero
        a = np.eye(30) + 0.1
        b = a @ rng.uniform(-1, 1, (30, 3))
        close(solve_nonnegative(a, b, start=np.ones((30, 3), bool)), solve_nonnegative(a, b),
              rtol=1e-9, atol=1e-12)


def _three_strokes(rng, locked=False):
    """a and b see the same lights and want different colours; c sees other lights."""
    rows = _rows(rng, 10)
    rows[:, 15:] = 0
    far = _rows(rng, 10)
    far[:, :15] = 0
    solver = LightingSolver(30)
    solver.prior = np.full((30, 3), 0.2)
    for key, r, colour in (("a", rows, [2.0, 2.0, 2.0]), ("b", rows, [0.5, 0.5, 0.5]),
                           ("c", far, [1.0, 1.0, 1.0])):
        m = len(r)
        solver.add(key, Contribution.build(r, np.tile(colour, (m, 1)), np.ones(m),
                                           brush_weights(r, np.ones((m, 30), bool), "diffuse"),
                                           "prior", locked=locked and key == "a"))
    return solver


def test_influence_is_what_removing_a_stroke_does():
    """E[b, a] = Tbar_a (x - x without b's term), the rest of the system kept, checked by
    solving the reduced system directly; a and b pull against each other, c is apart."""
    solver = _three_strokes(np.random.default_rng(30))
    x = solver.solve()
    keys, effect = solver.influence(x)
    a, rhs = solver.system()
    mass = solver._total.mass
    for b, key in enumerate(keys):
        part = solver.part(key)
        without = np.zeros_like(x)
        for c in range(3):  # the reduced system on the same free lights
            free = x[:, c] > 0
            reduced = (a[0] - part.hessian[0] / mass)[np.ix_(free, free)]
            without[free, c] = np.linalg.solve(reduced, (rhs - part.moment / mass)[free, c])
        for k, other in enumerate(keys):
            row = solver.part(other).mean_row
            expected = np.einsum("nc,nc->c", row, x - without)
            close(effect[b, k], expected, rtol=1e-6, atol=1e-9)
    mean = {k: np.einsum("nc,nc->c", solver.part(k).mean_row, x) for k in keys}
    assert mean["a"][0] < 2.0 and mean["b"][0] > 0.5  # a compromise
    assert effect[keys.index("b"), keys.index("a")][0] < -0.1  # b drags a down
    assert effect[keys.index("a"), keys.index("b")][0] > 0.1  # a lifts b
    assert abs(effect[keys.index("c"), keys.index("a")][0]) < 1e-3  # c is not involved


def test_a_lock_holds_its_colour():
    solver = _three_strokes(np.random.default_rng(31), locked=True)
    x = solver.solve()
    got = np.einsum("nc,nc->c", solver.part("a").mean_row, x)
    close(got, np.full(3, 2.0), rtol=2e-3)
