"""Placed lights rasterised into lat-long maps: the window against a brute-force evaluation,
closed-form integrals, the seam and the poles, and the edge's 90→10 % width vs softness."""

import dataclasses
import math

import numpy as np
import pytest

from envpaint.errors import InputError
from envpaint.io.envmap import PRESETS, preset_directions, preset_solid_angles, sample_preset
from envpaint.lights import Light, add_lights, coverage, make_light, rasterise
from envpaint.lights.field import edge_normals
from tests.tolerance import close

DEG = math.pi / 180

LIGHTS = {
    "front": Light(size=40 * DEG, aspect=0.6, rotation=0.4, softness=2 * DEG, centre=(0.3, 0.2, 1)),
    "seam": Light(size=30 * DEG, softness=1 * DEG, centre=(0, 0, -1)),  # Mitsuba's u = 0
    "seam-threejs": Light(size=30 * DEG, centre=(-1, 0, 0)),  # three.js's u = 0
    "pole": Light(shape="disc", size=20 * DEG, centre=(0, 1, 0)),
    "over-pole": Light(size=50 * DEG, aspect=0.3, rotation=1.0, centre=(0.1, 1, 0.05)),
    "south": make_light("strip", size=120 * DEG, softness=3 * DEG, centre=(0.2, -0.8, 0.5)),
    "ellipse": Light(shape="disc", size=60 * DEG, aspect=0.4, softness=4 * DEG,
                     rotation=-0.7, centre=(-0.5, 0.3, -0.4)),
    "tiny": Light(size=0.5 * DEG, centre=(0.7, -0.1, 0.7)),
    "huge": Light(size=150 * DEG, aspect=0.9, centre=(0, 0.2, 1)),
}


def footprint(preset: str, width: int, height: int) -> tuple[float, float]:
    rows = 1 if preset == "mitsuba" else 0  # Mitsuba's rows run pole to pole: H - 1 steps
    return math.pi / (height - rows), 2 * math.pi / width


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("name", sorted(LIGHTS))
def test_windowed_raster_equals_coverage_at_every_pixel(preset: str, name: str) -> None:
    """The window (rows, columns wrapped at the seam, whole rows over a pole) loses nothing:
    the raster equals the coverage evaluated at every pixel direction of the preset."""
    light, (width, height) = LIGHTS[name], (720, 360)
    image = rasterise([light], preset, width, height, dtype=np.float64)
    dirs = preset_directions(preset, width, height)
    expected = coverage(light, dirs, footprint(preset, width, height))[..., None]
    # the window rebuilds each direction from its row and column, a few ulps from
    # preset_directions; the ramp's slope (1 / pixel) turns that into < 1e-11
    close(image, expected * light.radiance_inside(), rtol=0, atol=1e-10)
    assert expected.max() > 0.1  # the light is in the map (tiny is under a pixel)


@pytest.mark.parametrize("preset", ["mitsuba", "threejs"])
@pytest.mark.parametrize("name", sorted(LIGHTS))
def test_raster_integral_matches_the_closed_form_power(preset: str, name: str) -> None:
    """Σ pixel x solid angle = radiance x solid angle. A hard edge is a box-filtered linear
    ramp, which keeps the edge's place whatever the sampling: measured < 7e-5 at 2048 x 1024
    (the lat-long quadrature's own error). A soft edge is a smoothstep centred on the edge,
    exact to first order; the second order (the ramp's spread times the edge's curvature, and
    the rounded corners) measured -0.02 % (rectangle, 2° edge) to +0.73 % (ellipse of 13° minor
    radius, 4° edge)."""
    light, (width, height) = LIGHTS[name], (2048, 1024)
    hard = dataclasses.replace(light, softness=0.0)
    for shape, rtol in ((hard, 1e-4), (light, 1e-2)):
        image = rasterise([shape], preset, width, height, dtype=np.float64)
        total = np.tensordot(preset_solid_angles(preset, width, height), image, axes=2)
        close(total, shape.power(), rtol=rtol, err_msg=f"softness {shape.softness}")


def test_a_light_on_the_seam_is_split_across_both_edges_symmetrically() -> None:
    width, height = 1024, 512
    image = rasterise([LIGHTS["seam"]], "mitsuba", width, height)[..., 0]
    lit = np.flatnonzero(image.max(axis=0) > 0)
    assert lit.min() == 0 and lit.max() == width - 1  # both ends of the file
    assert width // 2 not in lit  # and not the far side
    # Mitsuba's columns sit at u = (i + 0.5) / W, symmetric about u = 0: column i mirrors W-1-i
    close(image, image[:, ::-1], rtol=0, atol=1e-6)


def test_a_light_on_the_pole_lights_the_top_rows_evenly() -> None:
    image = rasterise([LIGHTS["pole"]], "mitsuba", 1024, 512)[..., 0]
    assert image[0].min() == 1.0  # row 0 is the pole itself in Mitsuba's layout
    ring = image[25]  # ~8.8° from the pole: inside the 10° disc, near its edge
    assert 0.0 < ring.min() and ring.max() - ring.min() < 1e-6


def test_add_lights_adds_onto_a_map() -> None:
    base = np.full((256, 512, 3), 0.25, dtype=np.float32)
    lights = [LIGHTS["front"], LIGHTS["ellipse"]]
    add_lights(base, lights, "threejs")
    close(base, 0.25 + rasterise(lights, "threejs", 512, 256), rtol=0, atol=1e-6)


def test_bad_maps_and_presets_are_input_errors() -> None:
    with pytest.raises(InputError, match="unknown environment preset"):
        rasterise([LIGHTS["front"]], "unity", 64, 32)
    with pytest.raises(InputError, match="out of range"):
        rasterise([LIGHTS["front"]], "mitsuba", 1, 32)
    with pytest.raises(InputError, match=r"expected an \(H, W, 3\)"):
        add_lights(np.zeros((32, 64)), [LIGHTS["front"]], "mitsuba")


# --- the edge --------------------------------------------------------------------------

def fall_width(profile: np.ndarray, step: float) -> float:
    """Distance between the 90 % and 10 % crossings of a profile falling from 1 to 0."""
    def crossing(level: float) -> float:
        i = int(np.flatnonzero(profile < level)[0])
        a, b = profile[i - 1], profile[i]
        return (i - 1 + (a - level) / (a - b)) * step
    return crossing(0.1) - crossing(0.9)


def edge_profile(image: np.ndarray, preset: str, light: Light, edge: int,
                 span: float, samples: int = 4001) -> tuple[np.ndarray, float]:
    """The exported map sampled (bilinear, as a host reads it) along the great circle that
    crosses edge ``edge`` of a rectangle at its midpoint, from inside to outside."""
    m = edge_normals(light)[edge]
    c = np.asarray(light.centre)
    mid = c - (c @ m) * m
    mid /= np.linalg.norm(mid)
    t = np.linspace(span, -span, samples)  # signed distance from the edge, inside first
    dirs = np.cos(t)[:, None] * mid + np.sin(t)[:, None] * m
    return sample_preset(image, preset, dirs)[:, 0], float(t[0] - t[1])


SOFTNESS = [0.5 * DEG, 1 * DEG, 2 * DEG, 5 * DEG]


@pytest.mark.parametrize("softness", SOFTNESS, ids=lambda s: f"{math.degrees(s):g}deg")
def test_edge_falls_90_to_10_within_the_softness(softness: float) -> None:
    """Measured on a 4096 x 2048 map across all four edges of a tilted, rotated rectangle
    crossing the seam: 90→10 % equals the softness, within 1 % + a quarter pixel (the pixel
    blurs it in quadrature, and the bilinear read adds a little)."""
    preset, width, height = "mitsuba", 4096, 2048
    light = Light(size=50 * DEG, aspect=0.5, rotation=0.6, softness=softness,
                  centre=(-0.3, 0.5, -1.0))
    image = rasterise([light], preset, width, height)
    pixel = 2 * math.pi / width
    for edge in range(4):
        profile, step = edge_profile(image, preset, light, edge, span=4 * softness + 4 * pixel)
        measured = fall_width(profile, step)
        assert abs(measured - softness) < 0.01 * softness + 0.25 * pixel, (edge, measured)


def test_round_disc_edge_width() -> None:
    softness, width, height = 2 * DEG, 4096, 2048
    light = Light(shape="disc", size=40 * DEG, softness=softness, centre=(0.0, 0.3, 1.0))
    image = rasterise([light], "threejs", width, height)
    c = np.asarray(light.centre)
    side = np.cross(c, [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    t = np.linspace(20 * DEG - 4 * softness, 20 * DEG + 4 * softness, 4001)
    dirs = np.cos(t)[:, None] * c + np.sin(t)[:, None] * side
    profile = sample_preset(image, "threejs", dirs)[:, 0]
    measured = fall_width(profile, float(t[1] - t[0]))
    assert abs(measured - softness) < 0.01 * softness + 0.25 * 2 * math.pi / width, measured


def test_a_hard_edge_is_one_pixel_wide() -> None:
    width, height = 4096, 2048
    light = Light(size=30 * DEG, centre=(0, 0, 1))
    image = rasterise([light], "mitsuba", width, height)[..., 0]
    pixel = 2 * math.pi / width
    # the equator row crosses the vertical edges at right angles; Mitsuba's row H/2 - 1/2 ...
    row = image[height // 2]
    lit = np.flatnonzero(row > 0.0)
    ramp = (row > 0.0) & (row < 1.0)
    assert 0 < ramp.sum() <= 4  # one partial pixel per edge, two at most
    assert lit.size * pixel == pytest.approx(30 * DEG, abs=2 * pixel)


@pytest.mark.parametrize("centre", [(0.0, 0.0, 1.0), (0.5, 0.8, -0.3), (0.1, -0.95, 0.1)])
def test_a_hard_edge_spans_one_pixel_in_any_direction(centre) -> None:
    """A hard edge is a box filter one pixel wide in the file's own pixels, whatever its angle
    and latitude: a partial pixel of coverage c >= 1/2 has an 8-neighbour at 0 (the one a
    diagonal step across the edge reaches, at c - 1), one below 1/2 a neighbour at 1. All but
    the pixels at the corners pass (two edges cross there)."""
    light = Light(size=40 * DEG, aspect=0.6, rotation=0.5, centre=centre)
    image = rasterise([light], "mitsuba", 1024, 512, dtype=np.float64)[..., 0]
    padded = np.pad(np.pad(image, ((0, 0), (1, 1)), mode="wrap"), ((1, 1), (0, 0)),
                    mode="edge")  # u wraps; the poles repeat
    shifts = [padded[1 + dy:padded.shape[0] - 1 + dy, 1 + dx:padded.shape[1] - 1 + dx]
              for dy in (-1, 0, 1) for dx in (-1, 0, 1) if dy or dx]
    low, high = np.min(shifts, axis=0), np.max(shifts, axis=0)
    e1, e2, c = light.frame()
    a, b = light.half_extents()
    corners = np.stack([c + sa * a * e1 + sb * b * e2 for sa in (-1, 1) for sb in (-1, 1)])
    corners /= np.linalg.norm(corners, axis=1, keepdims=True)
    near = (preset_directions("mitsuba", 1024, 512) @ corners.T).max(axis=-1) > np.cos(
        3 * 2 * np.pi / 1024)  # within three pixels of a corner
    partial = (image > 1e-9) & (image < 1 - 1e-9) & ~near
    ok = np.where(image >= 0.5, low <= 1e-9, high >= 1 - 1e-9)
    assert partial.sum() > 300
    assert ok[partial].all(), np.argwhere(partial & ~ok)[:5].tolist()
