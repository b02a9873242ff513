"""Issue 14: an unpainted base HDRI exports as itself, at its own size and layout.

The maps are tests/base/maps.py's (a 5e4 sun over a sunset sky, a studio of crisp
softboxes, an overcast sky), loaded as the base of the default scene's design and exported
with ``design.environment`` at the input's size and preset. The gates are the issue's:
relative L1 <= 2 % (solid-angle weighted, tests/base/compare.py) and the sun's peak within
5 %; the sky away from the sun is held to the same 2 % so the sun's power cannot hide it.
The fixed layer's design (B - P_B . G on top of the lobes) makes it exact, so 1e-4 is held too.
Under a rotation R the export is compared with the input looked up at R^T w (bilinear, as
a host reads a rotated map: envpaint.io.envmap.sample_preset).

Before the base layer, the export was the base's projection on the 162 lobes: relative L1
2.78 (sunset), 1.37 (studio), 0.04 (overcast) and the sun's peak at 0.7-0.8 % of its value
(test_the_lobe_projection_alone_fails_the_gate keeps that figure honest).
"""

from __future__ import annotations

import numpy as np
import pytest

from envpaint.base.image import BaseMap
from envpaint.design import Design, project_samples
from envpaint.io.envmap import PRESETS, environment_samples, preset_directions, sample_preset
from envpaint.maths.rotation import euler_matrix
from envpaint.scene import default_scene
from tests.base import compare, maps

L1_GATE, PEAK_GATE = 0.02, 0.05  # the issue's
# The design's own claim: unpainted, the lobes add P(R)P_B and the layer takes it off again,
# so what is left is float32 rounding of that sum (measured 2e-8 to 9e-7).
EXACT = 1e-4
ANGLES = np.array([0.3, -0.7, 0.2])  # radians: tilts the sun off its elevation too
SIZES = ((256, 128), (1024, 512))


@pytest.fixture(scope="module")
def transfer(cache):
    """The default bunny on a coarse ground, 162 lobes, 64 samples: one per module."""
    return Design(default_scene(ground_resolution=11), basis_size=162, samples=64,
                  cache=cache).transfer


@pytest.fixture
def design(transfer) -> Design:
    return Design(transfer.scene, transfer=transfer)


def sun_mask(preset: str, width: int, height: int, rotation: np.ndarray | None = None,
             degrees: float = 3.0) -> np.ndarray:
    sun = maps.SUN_DIRECTION if rotation is None else rotation @ maps.SUN_DIRECTION
    return compare.near(sun, preset, width, height, degrees)


def check(name: str, out: np.ndarray, expected: np.ndarray, preset: str,
          rotation: np.ndarray | None = None) -> None:
    """Every gate measured, then all reported at once (so each one is seen to fail)."""
    h, w = expected.shape[:2]
    assert out.shape == expected.shape and out.dtype == np.float32
    l1 = compare.relative_l1(out, expected, preset)
    failed = [f"relative L1 {l1:.4g} > {L1_GATE}"] if l1 > L1_GATE else []
    if l1 > EXACT:
        failed.append(f"relative L1 {l1:.3g} > {EXACT}: unpainted is the base itself")
    if name == "sunset":
        sky = ~sun_mask(preset, w, h, rotation, degrees=5.0)
        l1_sky = compare.relative_l1(out, expected, preset, sky)
        if l1_sky > L1_GATE:
            failed.append(f"sky beyond 5 deg of the sun: relative L1 {l1_sky:.4g}")
        peak = compare.peak_ratio(out, expected, sun_mask(preset, w, h, rotation))
        if abs(peak - 1.0) > PEAK_GATE:
            failed.append(f"sun peak at {peak:.4f} of the input's")
    assert not failed, f"{name} {preset} {w}x{h}: " + "; ".join(failed)


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("name", maps.NAMES)
def test_unpainted_base_exports_as_itself(design: Design, name: str, preset: str,
                                          size: tuple[int, int]) -> None:
    width, height = size
    img = maps.image(name, width, height, preset)
    design.set_base(BaseMap(img, preset))
    check(name, design.environment(width, height, preset=preset), img, preset)


@pytest.mark.slow
@pytest.mark.parametrize("preset", PRESETS)
def test_unpainted_sunset_at_2k(design: Design, preset: str) -> None:
    img = maps.image("sunset", 2048, 1024, preset)
    design.set_base(BaseMap(img, preset))
    check("sunset", design.environment(2048, 1024, preset=preset), img, preset)


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("name", ["sunset", "studio"])
def test_rotated_base_exports_as_the_input_rotated(design: Design, name: str, preset: str,
                                                   size: tuple[int, int]) -> None:
    width, height = size
    img = maps.image(name, width, height, preset)
    design.set_base(BaseMap(img, preset))
    design.set_rotation(ANGLES)
    rotation = euler_matrix(ANGLES)
    expected = sample_preset(img, preset, preset_directions(preset, width, height) @ rotation)
    check(name, design.environment(width, height, preset=preset),
          expected.astype(np.float32), preset, rotation)


@pytest.mark.parametrize("preset", ["mitsuba", "threejs"])
def test_base_in_one_layout_exports_in_another(design: Design, preset: str) -> None:
    """A base read in one preset and written in another: the same directions, so the same
    radiance as the map rasterised in the second layout, up to the bilinear lookup."""
    other = "threejs" if preset == "mitsuba" else "mitsuba"
    design.set_base(BaseMap(maps.image("overcast", 1024, 512, preset), preset))
    check("overcast", design.environment(1024, 512, preset=other),
          maps.image("overcast", 1024, 512, other), other)


def test_the_lobe_projection_alone_fails_the_gate(design: Design) -> None:
    """The old export (the base's 162-lobe projection as the prior, no base layer) misses
    both gates by far: the gates above measure the base layer, not the sky's smoothness."""
    img = maps.image("sunset", 256, 128, "mitsuba")
    design.set_prior(project_samples(design.basis, *environment_samples(img, "mitsuba")))
    out = design.environment(256, 128, preset="mitsuba")
    assert compare.relative_l1(out, img, "mitsuba") > 50 * L1_GATE
    assert compare.peak_ratio(out, img, sun_mask("mitsuba", 256, 128)) < 0.05


def test_constant_base_changes_nothing(design: Design) -> None:
    """A constant colour stays a valid base: today's projects export as before."""
    before = design.environment(256, 128)
    design.set_base(BaseMap(np.full((64, 128, 3), 0.5, np.float32), "mitsuba"))
    compare_l1 = compare.relative_l1(design.environment(256, 128), before, "mitsuba")
    assert compare_l1 <= 1e-3, compare_l1
