"""The environment panel's preview is the exported raster: one lat-long raster in the engine
(envpaint.export.lobe_factors), kept per basis by the preview."""

from __future__ import annotations

import numpy as np

from envpaint.export import environment_image
from envpaint.maths.srbf import SRBFBasis
from envpaint.viewport import ENV_SIZE, EnvironmentPreview
from tests.tolerance import exact


def test_the_preview_is_the_exported_image() -> None:
    basis = SRBFBasis.icosahedral(162)
    lights = np.random.default_rng(7).normal(0.4, 0.5, (basis.size, 3))  # some < 0: clamped
    preview = EnvironmentPreview()
    shown = preview(basis, lights)
    exact(shown, environment_image(basis, lights, *ENV_SIZE, preset="mitsuba"))
    assert (shown == 0).any() and shown.max() > 1
    other = np.random.default_rng(8).random((basis.size, 3))
    exact(preview(basis, other), environment_image(basis, other, *ENV_SIZE))  # kept lobes
