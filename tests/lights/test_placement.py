"""Where a click places a light: Reflection, Illumination and Rim, and their inverses."""

import math

import numpy as np
import pytest

from envpaint.errors import InputError
from envpaint.io.envmap import preset_directions, preset_solid_angles
from envpaint.lights import (
    Light,
    map_position,
    place,
    rasterise,
    reflected_direction,
    rim_direction,
)
from envpaint.lights.placement import DEFAULT_GRAZING
from envpaint.maths.sphere import fibonacci_sphere
from tests.tolerance import close, exact

DEG = math.pi / 180
RNG = np.random.default_rng(15)


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.arccos(np.clip(unit(a) @ unit(b), -1.0, 1.0)))


def clicks(count: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(point, normal, eye) with the point visible: the normal within 89° of the view."""
    out = []
    while len(out) < count:
        point, normal = RNG.normal(size=3), unit(RNG.normal(size=3))
        eye = point + unit(RNG.normal(size=3)) * RNG.uniform(1, 10)
        if unit(eye - point) @ normal > math.cos(89 * DEG):
            out.append((point, normal, eye))
    return out


@pytest.mark.parametrize(("point", "normal", "eye"), clicks(20))
def test_reflection_centre_mirrors_back_to_the_eye(point, normal, eye) -> None:
    centre = place("reflection", point, normal, eye=eye)
    back = 2 * (centre @ normal) * normal - centre
    assert angle(back, eye - point) < 1 * DEG
    close(np.linalg.norm(centre), 1.0, rtol=1e-15)


def test_reflection_highlight_lands_on_the_clicked_point_of_a_chrome_sphere() -> None:
    """On a unit mirror sphere seen from the eye, the visible point whose mirror direction
    sees the rasterised light's brightest centre (its radiance-weighted mean direction on the
    exported map) is the clicked point, within 1° (200k surface points, ~0.5° apart)."""
    eye = np.array([0.3, 0.8, 4.0])
    for clicked in unit(np.array([[0.2, 0.3, 1.0], [-0.7, 0.1, 0.5], [0.4, -0.6, 0.6]])):
        light = Light(size=20 * DEG, aspect=0.5, rotation=0.3,
                      centre=place("reflection", clicked, clicked, eye=eye))
        image = rasterise([light], "mitsuba", 1024, 512, dtype=np.float64)[..., 0]
        weights = image * preset_solid_angles("mitsuba", 1024, 512)
        seen = unit(np.tensordot(weights, preset_directions("mitsuba", 1024, 512), axes=2))
        points = fibonacci_sphere(200_000)  # unit sphere: the normal is the point
        view = unit(eye - points)
        front = np.sum(points * view, axis=1) > 0
        mirror = 2 * np.sum(points * view, axis=1, keepdims=True) * points - view
        best = points[front][np.argmax(mirror[front] @ seen)]
        assert angle(best, clicked) < 1 * DEG


def test_reflection_accepts_a_view_direction() -> None:
    normal, view = unit(np.array([0.0, 1.0, 1.0])), np.array([0.0, 0.0, 1.0])
    close(place("reflection", (0, 0, 0), normal, view=view), [0.0, 1.0, 0.0], rtol=0,
          atol=1e-15)
    close(reflected_direction(normal, reflected_direction(normal, view)), view, rtol=0,
          atol=1e-15)


@pytest.mark.parametrize(("point", "normal", "eye"), clicks(5))
def test_illumination_centre_is_the_normal(point, normal, eye) -> None:
    exact(place("illumination", point, normal, eye=eye), normal / np.linalg.norm(normal))


@pytest.mark.parametrize("grazing", [0.0, 5 * DEG, DEFAULT_GRAZING, 40 * DEG])
@pytest.mark.parametrize(("point", "normal", "eye"), clicks(12))
def test_rim_is_behind_and_grazes(point, normal, eye, grazing) -> None:
    """Rim: c.n = sin g (it lights the point at grazing elevation g), it lies in the plane of
    n and v on the far side, c.v = -sin(ψ - g), so behind wherever ψ > g; and no direction at
    that elevation is further behind (a sweep of 3600 around the normal)."""
    view = unit(eye - point)
    centre = place("rim", point, normal, eye=eye, grazing=grazing)
    psi = angle(normal, view)
    close(centre @ normal, math.sin(grazing), rtol=0, atol=1e-12)
    close(centre @ view, -math.sin(psi - grazing), rtol=0, atol=1e-12)
    close(np.linalg.det(np.stack([centre, normal, view])), 0.0, rtol=0, atol=1e-12)
    if psi > grazing:
        assert centre @ view < 0
    t1 = unit(np.cross(normal, [0.3, 0.5, 0.7]))
    t2 = np.cross(normal, t1)
    a = np.linspace(0, 2 * np.pi, 3600, endpoint=False)[:, None]
    ring = math.sin(grazing) * normal + math.cos(grazing) * (np.cos(a) * t1 + np.sin(a) * t2)
    assert centre @ view <= (ring @ view).min() + 1e-12


def test_rim_at_a_point_facing_the_eye_goes_above() -> None:
    normal = unit(np.array([0.3, 0.2, 1.0]))
    centre = rim_direction(normal, normal)
    close(centre @ normal, math.sin(DEFAULT_GRAZING), rtol=0, atol=1e-12)
    assert centre[1] > 0
    up = rim_direction([0.0, 1.0, 0.0], [0.0, 1.0, 0.0])
    close(up @ [0.0, 1.0, 0.0], math.sin(DEFAULT_GRAZING), rtol=0, atol=1e-12)


def test_bad_placement_inputs_are_input_errors() -> None:
    with pytest.raises(InputError, match="placement method"):
        place("fill", (0, 0, 0), (0, 0, 1), eye=(0, 0, 5))
    with pytest.raises(InputError, match="exactly one of eye"):
        place("rim", (0, 0, 0), (0, 0, 1))
    with pytest.raises(InputError, match="exactly one of eye"):
        place("rim", (0, 0, 0), (0, 0, 1), eye=(0, 0, 5), view=(0, 0, 1))
    with pytest.raises(InputError, match=r"^normal: must be a non-zero"):
        place("reflection", (0, 0, 0), (0, 0, 0), eye=(0, 0, 5))
    with pytest.raises(InputError, match=r"^eye - point: must be a non-zero"):
        place("reflection", (0, 0, 5), (0, 0, 1), eye=(0, 0, 5))
    with pytest.raises(InputError, match="rim grazing angle"):
        place("rim", (0, 0, 0), (0, 0, 1), eye=(0, 1, 5), grazing=2.0)


@pytest.mark.parametrize("preset", ["mitsuba", "threejs"])
@pytest.mark.parametrize("method", ["reflection", "illumination", "rim"])
def test_map_position_is_where_the_placed_light_shows_on_the_map(preset, method) -> None:
    """The canvas marker (u, t) sits on the brightest pixel of the light placed there."""
    point, normal, eye = np.zeros(3), unit(np.array([0.6, 0.5, 0.2])), np.array([1.0, 0.2, 3.0])
    width, height = 720, 360
    u, t = map_position(method, point, normal, eye=eye, preset=preset)
    light = Light(shape="disc", size=6 * DEG, softness=4 * DEG,
                  centre=place(method, point, normal, eye=eye))
    image = rasterise([light], preset, width, height, dtype=np.float64)[..., 0]
    row, col = np.unravel_index(int(np.argmax(image)), image.shape)
    at_row = t * (height - 1) if preset == "mitsuba" else t * height - 0.5  # rows' layouts
    assert abs(u * width - 0.5 - col) <= 1 and abs(at_row - row) <= 1
