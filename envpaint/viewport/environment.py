"""The environment panel's lat-long preview of the displayed lights.

The same raster as envpaint.export.environment_image (the Mitsuba layout, negative values
clamped), but the lobes on the preview's directions are kept per basis, so each frame is
one thin (w h, n) x (n, 3) product.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from envpaint.export import lobe_factors
from envpaint.maths.blas import single_threaded
from envpaint.maths.srbf import SRBFBasis

ENV_SIZE = (256, 128)  # (width, height) of the lighting frame's preview


class EnvironmentPreview:
    """``preview(basis, lights)``: (h, w, 3) float32; not thread-safe (one per document)."""

    def __init__(self, size: tuple[int, int] = ENV_SIZE) -> None:
        self.size = size
        self._basis: SRBFBasis | None = None
        self._lobes = np.zeros((0, 0), np.float32)

    def __call__(self, basis: SRBFBasis, lights: NDArray[np.float64], *,
                 add: NDArray[np.float32] | None = None) -> NDArray[np.float32]:
        """``add``: (h, w, 3) radiance added before the clamp (a base HDRI under the signed
        change its lights are)."""
        w, h = self.size
        if self._basis is not basis:
            dirs, exponent = lobe_factors(basis, w, h, "mitsuba")
            lobes = dirs @ exponent
            np.exp(lobes, out=lobes)
            self._basis, self._lobes = basis, lobes
        with single_threaded():  # a thin product; BLAS threads would only spin afterwards
            out = self._lobes @ np.asarray(lights, dtype=np.float32)
        if add is not None:
            out += np.asarray(add, np.float32).reshape(h * w, 3)
        np.maximum(out, 0.0, out=out)
        return out.reshape(h, w, 3)
