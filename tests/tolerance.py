"""The one way tests compare arrays: numpy's comparisons, but NaN or inf on either side fails.

``np.testing.assert_allclose`` and ``assert_array_equal`` count NaN == NaN as a match, so two
engine outputs that both went NaN would pass. Direct use of those is banned by ruff (TID251,
pyproject.toml); compare with ``close`` (a tolerance) or ``exact`` (bit for bit) instead.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def _finite(name: str, a: np.ndarray, err_msg: str) -> None:
    if a.dtype.kind in "fc" and not np.isfinite(a).all():
        bad = int(np.size(a) - np.count_nonzero(np.isfinite(a)))
        raise AssertionError(f"{name} has {bad} NaN/inf value(s) of {np.size(a)} {err_msg}")


def close(actual: npt.ArrayLike, expected: npt.ArrayLike, *, rtol: float,
          atol: float | npt.ArrayLike = 0.0, err_msg: str = "") -> None:
    """|actual - expected| <= atol + rtol * |expected| everywhere, and both sides finite.

    atol may be an array (broadcast against the two): a bound worked out per element.
    """
    actual, expected = np.asarray(actual), np.asarray(expected)
    _finite("actual", actual, err_msg)
    _finite("expected", expected, err_msg)
    bound = np.asarray(atol, dtype=np.float64)
    if bound.ndim == 0:
        np.testing.assert_allclose(actual, expected, rtol=rtol, atol=float(bound),
                                   err_msg=err_msg)
        return
    assert actual.shape == expected.shape, f"shapes {actual.shape} != {expected.shape} {err_msg}"
    error, allowed = np.abs(actual - expected), bound + rtol * np.abs(expected)
    beyond = error > allowed
    if beyond.any():
        worst = np.unravel_index(int(np.argmax(error - allowed)), error.shape)
        raise AssertionError(
            f"{int(np.count_nonzero(beyond))} of {error.size} elements beyond their bound; "
            f"worst at {tuple(int(i) for i in worst)}: {actual[worst]} vs {expected[worst]}, "
            f"allowed {allowed[worst]:.3g} {err_msg}")


def exact(actual: npt.ArrayLike, expected: npt.ArrayLike, err_msg: str = "") -> None:
    """Equal value for value (same shape, any dtype), and both sides finite."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    _finite("actual", actual, err_msg)
    _finite("expected", expected, err_msg)
    np.testing.assert_array_equal(actual, expected, err_msg=err_msg)
