"""The fixed layer's shading against a closed form: a sphere (convex, so it neither shadows
nor lights itself) under a small sun over a sky."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from envpaint.base import BaseMap
from envpaint.design import Design
from envpaint.io.envmap import preset_directions, preset_solid_angles
from envpaint.materials import Lambert
from envpaint.scene import Scene, SceneObject
from tests.tolerance import close

SUN = np.array([0.3, 0.8, -0.52]) / np.linalg.norm([0.3, 0.8, -0.52])
SUN_RADIUS = np.radians(1.5)
SUN_RADIANCE = 3e4
SKY = np.array([0.2, 0.3, 0.5])


def sun_and_sky(width: int = 2048) -> tuple[np.ndarray, np.ndarray]:
    """A map (H, W, 3) in the Mitsuba layout and the sun's power (3,) as it integrates."""
    h = width // 2
    dirs = preset_directions("mitsuba", width, h)
    disc = np.arccos(np.clip(dirs @ SUN, -1, 1)) < SUN_RADIUS
    image = np.broadcast_to(SKY, (h, width, 3)).copy()
    image[disc] += SUN_RADIANCE * np.array([1.0, 0.9, 0.7])
    omega = preset_solid_angles("mitsuba", width, h)
    return image.astype(np.float32), np.einsum("hw,hwc->c", omega * disc, image - SKY)


def sphere_scene(material) -> Scene:
    ball = trimesh.creation.icosphere(subdivisions=3)
    return Scene((SceneObject.from_mesh("ball", ball, material),))


@pytest.fixture(scope="module")
def lambert_sphere() -> Design:
    return Design(sphere_scene(Lambert((0.8, 0.8, 0.8))), samples=64, bounces=0)


def test_a_sun_lights_a_sphere_as_the_cosine_law_says(lambert_sphere: Design) -> None:
    """Unoccluded, the radiance is rho / pi (sun power max(0, n.s) + pi sky): the lobes
    blur the sun over 20 degrees, the fixed layer puts it back, to 2 % of the peak."""
    image, power = sun_and_sky()
    d = lambert_sphere
    d.set_base(BaseMap(image, "mitsuba"))
    n = d.scene.normals
    expected = 0.8 / np.pi * (power[None, :] * np.maximum(n @ SUN, 0.0)[:, None]
                              + np.pi * SKY[None, :])
    got = d.radiance(np.array([0.0, 0.0, 5.0]))
    peak = expected.max()
    close(got / peak, expected / peak, rtol=0, atol=0.02)
    lobes_only = d.transfer.radiance(d.lighting, np.array([0.0, 0.0, 5.0]))
    assert np.abs(lobes_only - expected).max() / peak > 0.05  # the blur the layer removes
