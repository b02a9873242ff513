"""tests/tolerance.py: NaN or inf never passes a comparison, where numpy's own would pass it."""

from __future__ import annotations

import numpy as np
import pytest

from tests.tolerance import close, exact

NAN = np.array([1.0, np.nan])


@pytest.mark.parametrize("compare", [lambda a, b: close(a, b, rtol=1e-3), exact])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_value_on_either_side_fails(compare, bad):
    a = np.array([1.0, bad], np.float32)
    with pytest.raises(AssertionError, match="NaN/inf"):
        compare(a, a.copy())  # the same array on both sides, so only the check can fail
    with pytest.raises(AssertionError, match="NaN/inf"):
        compare([1.0, 2.0], a)


def test_numpy_alone_would_let_nan_through():
    np.testing.assert_allclose(NAN, NAN, rtol=1e-3)  # noqa: TID251 -- what the helper guards
    np.testing.assert_array_equal(NAN, NAN)  # noqa: TID251


def test_finite_arrays_are_compared_as_numpy_does():
    close([1.0, 2.0], [1.0005, 2.0], rtol=1e-3)
    close(np.zeros(3), [1e-9, 0, 0], rtol=0, atol=1e-8)
    exact(np.arange(4, dtype=np.uint32), [0, 1, 2, 3])
    with pytest.raises(AssertionError):
        close([1.0, 2.0], [1.01, 2.0], rtol=1e-3)
    with pytest.raises(AssertionError):
        exact([1.0, 2.0], [1.0, np.nextafter(2.0, 3.0)])
    with pytest.raises(AssertionError):
        exact(np.zeros(3), np.zeros(4))  # shapes must match


def test_a_bound_per_element():
    bound = np.array([0.2, 0.0])
    close([1.0, 2.0], [1.1, 2.0], rtol=0, atol=bound)
    with pytest.raises(AssertionError, match="1 of 2 elements beyond their bound"):
        close([1.0, 2.0], [1.1, 2.01], rtol=0, atol=bound)
    with pytest.raises(AssertionError, match="NaN/inf"):
        close([1.0, np.nan], [1.0, np.nan], rtol=0, atol=bound)
