"""The fixed layer's light-sampled peaks (envpaint/base/peaks.py)."""

from __future__ import annotations

import numpy as np

from envpaint.base.peaks import PEAK_RAYS, SampledPeaks, glossy_sum, peak_samples
from envpaint.io.envmap import preset_directions, preset_solid_angles
from envpaint.materials import GGX
from envpaint.maths.sphere import tangent_frames
from tests.base import maps
from tests.tolerance import close, exact


def _peaks_of(name: str, width: int = 512) -> tuple[np.ndarray, ...]:
    """The brightest texels of a test map: dirs, luminance power, RGB power, solid angles."""
    image = maps.image(name, width).reshape(-1, 3).astype(np.float64)
    dirs = preset_directions("mitsuba", width, width // 2).reshape(-1, 3)
    omega = preset_solid_angles("mitsuba", width, width // 2).reshape(-1)
    power = image * omega[:, None]
    size = power @ np.array([0.2126, 0.7152, 0.0722])
    keep = size > 20 * size.mean()
    return dirs[keep], size[keep], power[keep], omega[keep]


def test_many_peak_texels_become_at_most_256_samples_that_keep_their_power() -> None:
    dirs, size, power, omega = _peaks_of("studio")
    assert len(dirs) > 4 * PEAK_RAYS  # the softboxes: thousands of texels
    got, got_power, spacing = peak_samples(dirs, size, power, omega)
    assert PEAK_RAYS // 2 < len(got) <= PEAK_RAYS
    close(got_power.sum(axis=0), power.sum(axis=0), rtol=1e-9)
    close(np.linalg.norm(got, axis=1), np.ones(len(got)), rtol=1e-9)
    # stratified over the peaks: every texel is near a sample (within ~1.5 spacings)
    nearest = np.arccos(np.clip(dirs @ got.T, -1, 1)).min(axis=1)
    assert nearest.max() < 1.5 * spacing and 0.0 < spacing < np.radians(5.0)
    again = peak_samples(dirs, size, power, omega)
    exact(again[0], got)  # deterministic


def test_a_few_peak_texels_are_their_own_samples() -> None:
    dirs, size, power, omega = _peaks_of("sunset")
    assert 0 < len(dirs) <= PEAK_RAYS
    got, got_power, spacing = peak_samples(dirs, size, power, omega)
    exact(got, dirs)
    exact(got_power, power)
    assert spacing == 0.0


def test_the_glossy_sum_is_the_brdf_times_each_samples_power() -> None:
    """One vertex, two samples, one blocked: the sum is f_p(d, w_o) cos P of the open one,
    evaluated here in a frame of our own (the result cannot depend on the tangents)."""
    m = GGX(alpha=0.2, kind="metal")
    n = np.array([[0.0, 0.6, 0.8]])
    wo = np.array([[0.3, 0.2, 0.9]]) / np.linalg.norm([0.3, 0.2, 0.9])
    d = np.array([[0.1, 0.9, 0.3], [-0.5, 0.4, 0.7]])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    power = np.array([[1.0, 2.0, 3.0], [5.0, 5.0, 5.0]])
    blocked = np.packbits(np.array([[False, True]]), axis=1)
    peaks = SampledPeaks(d, power, blocked, 0.0)
    got = glossy_sum(m, n, wo, peaks, peaks.open(np.array([0])))
    t, b = tangent_frames(n)
    t, b = -b, t  # another tangent frame about the same normal
    frame = np.stack([t[0], b[0], n[0]])
    f = m.glossy_parts(frame @ d[0], frame @ wo[0])  # (C,)
    close(got[0], f[:, None] * power[0][None, :], rtol=1e-5)  # float32 inside
    assert np.all(f > 0)
