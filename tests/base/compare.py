"""How an exported map is compared with the HDRI it came from.

relative_l1: the solid-angle-weighted L1 over all pixels and channels, divided by the
input's: sum omega |E - B| / sum omega |B| (the share of the input's power that is wrong).
peak_ratio: the export's brightest luminance near a direction over the input's there.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from envpaint.io.envmap import preset_directions, preset_solid_angles

F64 = NDArray[np.float64]
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


def relative_l1(actual: NDArray, expected: NDArray, preset: str,
                mask: NDArray[np.bool_] | None = None) -> float:
    """sum omega |actual - expected| / sum omega |expected| over the pixels in ``mask``."""
    assert actual.shape == expected.shape, (actual.shape, expected.shape)
    h, w = expected.shape[:2]
    omega = preset_solid_angles(preset, w, h)
    if mask is not None:
        omega = omega * mask
    err = np.abs(actual.astype(np.float64) - expected.astype(np.float64)).sum(axis=-1)
    ref = np.abs(expected.astype(np.float64)).sum(axis=-1)
    return float((omega * err).sum() / (omega * ref).sum())


def near(direction: F64, preset: str, width: int, height: int, degrees: float
         ) -> NDArray[np.bool_]:
    """The pixels within ``degrees`` of a unit direction."""
    dirs = preset_directions(preset, width, height)
    return np.asarray(dirs @ direction > np.cos(np.radians(degrees)))


def peak_ratio(actual: NDArray, expected: NDArray, mask: NDArray[np.bool_]) -> float:
    """max luminance of ``actual`` over max luminance of ``expected``, inside ``mask``."""
    a = actual.astype(np.float64) @ LUMINANCE
    b = expected.astype(np.float64) @ LUMINANCE
    return float(a[mask].max() / b[mask].max())
