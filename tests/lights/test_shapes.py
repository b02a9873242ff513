"""A placed light's value object: validation, JSON, its frame and closed-form solid angles."""

import json
import math

import numpy as np
import pytest

from envpaint.errors import InputError
from envpaint.lights import Light, lights_from_json, lights_to_json, make_light, radiance
from envpaint.lights.shapes import MAX_SIZE
from envpaint.maths.sphere import fibonacci_sphere
from tests.tolerance import close, exact

DEG = math.pi / 180
DIRS = fibonacci_sphere(1_000_000)


def boundary_solid_angle(light: Light, n: int = 200_001) -> float:
    """∫ (1 − 1/sqrt(1 + r(φ)²)) dφ over the gnomonic boundary radius r(φ), by Simpson's rule:
    a check of the closed forms that shares no formula with them."""
    a, b = light.half_extents()
    phi = np.linspace(0.0, 2 * np.pi, n)
    c, s = np.abs(np.cos(phi)), np.abs(np.sin(phi))
    if light.shape == "disc":
        r = a * b / np.sqrt((b * c) ** 2 + (a * s) ** 2)
    else:
        with np.errstate(divide="ignore"):
            r = np.minimum(a / c, b / s)
    f = 1.0 - 1.0 / np.sqrt(1.0 + r * r)
    h = phi[1] - phi[0]
    return float(h / 3 * (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum()))


SHAPES = [
    Light(size=30 * DEG),
    Light(size=100 * DEG, aspect=0.4, rotation=0.3, centre=(1, 2, -0.5)),
    make_light("strip", size=120 * DEG, centre=(0, 0, -1)),
    Light(shape="disc", size=50 * DEG),
    Light(shape="disc", size=70 * DEG, aspect=0.3, rotation=-1.0, centre=(0, 1, 0)),
    Light(size=2 * DEG, aspect=3.0),
]


@pytest.mark.parametrize("light", SHAPES, ids=lambda light: f"{light.shape}-{light.aspect:g}")
def test_solid_angle_closed_form_matches_the_boundary_integral(light: Light) -> None:
    close(light.solid_angle(), boundary_solid_angle(light), rtol=1e-9)


@pytest.mark.parametrize("light", SHAPES[:5], ids=lambda light: f"{light.shape}-{light.aspect:g}")
def test_solid_angle_matches_point_sampled_coverage(light: Light) -> None:
    """The hard-edged radiance sampled at 1e6 near-uniform directions integrates to the closed
    form: the coverage and the formula describe the same shape. The bound is the sampling's
    boundary error, ~ perimeter x spacing / sqrt(samples on the edge), measured < 0.2 %."""
    inside = radiance(light, DIRS)[:, 0] / light.radiance_inside()[0]
    close(inside.sum() * 4 * np.pi / len(DIRS), light.solid_angle(), rtol=2e-3)


def test_round_disc_and_square_closed_forms() -> None:
    alpha = 20 * DEG
    close(Light(shape="disc", size=2 * alpha).solid_angle(), 2 * np.pi * (1 - np.cos(alpha)),
          rtol=1e-14)
    close(Light(size=2 * alpha).solid_angle(), 4 * np.arcsin(np.sin(alpha) ** 2), rtol=1e-14)
    # a tiny light is flat: width x height
    small = Light(size=1e-3, aspect=0.5)
    close(small.solid_angle(), 1e-3 * 0.5e-3, rtol=1e-6)


def test_power_is_radiance_times_solid_angle() -> None:
    light = Light(size=40 * DEG, colour=(1.0, 0.5, 0.25), intensity=8.0)
    close(light.power(), np.array([8.0, 4.0, 2.0]) * light.solid_angle(), rtol=1e-15)


def test_frame_is_orthonormal_with_width_along_the_horizon() -> None:
    for centre in [(0, 0, 1), (1, 0.3, 0), (0.2, -0.9, 0.1), (0, 1, 0), (0, -1, 0)]:
        e1, e2, c = Light(centre=centre).frame()
        close(np.stack([e1, e2, c]) @ np.stack([e1, e2, c]).T, np.eye(3), rtol=0, atol=1e-14)
        close(e1[1], 0.0, rtol=0, atol=1e-15)
        assert e2[1] >= 0
    # at +Z, the width runs towards -X: to the right on the map (u grows from +Z past -X)
    e1, e2, _ = Light(centre=(0, 0, 1)).frame()
    exact(e1, [-1.0, 0.0, 0.0])
    exact(e2, [0.0, 1.0, 0.0])
    # a quarter turn swaps the axes
    r1, r2, _ = Light(centre=(0, 0, 1), rotation=np.pi / 2).frame()
    close(np.stack([r1, r2]), np.stack([e2, -e1]), rtol=0, atol=1e-15)


def test_json_round_trip_is_exact() -> None:
    for light in SHAPES:
        doc = json.loads(json.dumps(light.to_dict()))
        back = Light.from_dict(doc)
        assert back == light
        assert back.to_dict() == light.to_dict()


def test_from_dict_defaults_and_strip_aspect() -> None:
    assert Light.from_dict({}) == Light()
    assert Light.from_dict({"shape": "strip"}).aspect == 0.15
    assert make_light("strip").aspect == 0.15
    assert Light.from_dict({"shape": "strip", "aspect": 0.5}).aspect == 0.5


def test_centre_is_normalised_and_unit_kept() -> None:
    light = Light(centre=(0, 3, 4))
    exact(np.asarray(light.centre), [0.0, 0.6, 0.8])
    unit = (0.6, 0.0, 0.8)
    assert Light(centre=unit).centre == unit


BAD = [
    ({"shape": "triangle"}, "light.shape"),
    ({"centre": (0, 0, 0)}, "light.centre"),
    ({"centre": (0, 1)}, "light.centre"),
    ({"centre": (0, float("nan"), 1)}, "light.centre"),
    ({"centre": "up"}, "light.centre"),
    ({"size": 0.0}, "light.size"),
    ({"size": MAX_SIZE + 0.01}, "light.size"),
    ({"size": "big"}, "light.size"),
    ({"size": True}, "light.size"),
    ({"aspect": -1.0}, "light.aspect"),
    ({"size": 150 * DEG, "aspect": 2.0}, "light.aspect"),
    ({"rotation": float("inf")}, "light.rotation"),
    ({"softness": -0.1}, "light.softness"),
    ({"size": 150 * DEG, "softness": 0.4}, "light.softness"),
    ({"colour": (1, -1, 1)}, "light.colour"),
    ({"colour": (1, 1)}, "light.colour"),
    ({"intensity": -2.0}, "light.intensity"),
    ({"intensity": float("nan")}, "light.intensity"),
]


@pytest.mark.parametrize(("fields", "name"), BAD, ids=[f"{n}-{i}" for i, (_, n) in enumerate(BAD)])
def test_bad_values_give_one_line_errors_naming_the_field(fields: dict, name: str) -> None:
    with pytest.raises(InputError) as info:
        Light(**fields)
    message = str(info.value)
    assert message.startswith(name + ":") and "\n" not in message, message


def test_from_dict_errors_name_the_file_and_the_entry() -> None:
    with pytest.raises(InputError, match=r"^scene\.json: lights\[2\]\.size: must be in"):
        Light.from_dict({"size": -1}, where="lights[2]", source="scene.json")
    with pytest.raises(InputError, match=r"^lights\[0\]: unknown field\(s\) radius$"):
        Light.from_dict({"radius": 1}, where="lights[0]")
    with pytest.raises(InputError, match=r"^light: expected an object"):
        Light.from_dict([1, 2])


def test_a_list_of_lights_round_trips_and_names_the_entry() -> None:
    text = json.dumps(lights_to_json(SHAPES))
    assert lights_from_json(json.loads(text)) == SHAPES
    docs = json.loads(text)
    docs[3]["intensity"] = -1
    with pytest.raises(InputError, match=r"^a\.json: lights\[3\]\.intensity: must be in"):
        lights_from_json(docs, source="a.json")
    with pytest.raises(InputError, match=r"^a\.json: lights: expected a list"):
        lights_from_json({}, source="a.json")
