"""The fixed layer's shading against a closed form: a sphere (convex, so it neither shadows
nor lights itself) under a small sun over a sky."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from envpaint.base import BaseMap, shading
from envpaint.design import Design
from envpaint.io.envmap import preset_directions, preset_solid_angles
from envpaint.materials import GGX, Lambert
from envpaint.maths.sphere import tangent_frames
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


@pytest.mark.slow  # ~20 s each: the exact integral over the 1024 x 512 map per vertex
@pytest.mark.parametrize("alpha", [0.05, 0.25])
def test_a_glossy_sphere_reflects_the_sun_as_the_exact_integral(
        alpha: float, monkeypatch: pytest.MonkeyPatch) -> None:
    """GGX metal under the sun and sky: the glossy view (the lobes' glossy part plus the
    fixed layer's) against int B f_p cos dw on the full map, relative to it. The peaks
    light-sampled meet 5 % mean (measured 0.36 % at alpha 0.25, 0.47 % at 0.05, the rest by
    filtered importance sampling); the split-sum alone (shading.SAMPLED and FILTERED off) is
    106 % (alpha 0.25) and more off: the GGX tails that reach the sun (the sun importance
    sampled in the map instead of light-sampled: 15 % at 0.05)."""
    image, _ = sun_and_sky(1024)
    d = Design(sphere_scene(GGX(alpha=alpha, kind="metal")), samples=64, bounces=0)
    d.set_base(BaseMap(image, "mitsuba"), under=True)
    eye = np.array([0.0, 0.0, 6.0])
    n, p = d.scene.normals, d.scene.vertices
    wo = (eye - p) / np.linalg.norm(eye - p, axis=1, keepdims=True)
    ids = np.flatnonzero(np.sum(wo * n, axis=1) > 0.1)[::20]
    dirs = preset_directions("mitsuba", 1024, 512).reshape(-1, 3)
    omega = preset_solid_angles("mitsuba", 1024, 512).reshape(-1)
    fixed = d.fixed
    assert fixed is not None
    values = fixed.layer.base.evaluate(dirs, fixed.layer.rotation).astype(np.float64)
    values *= omega[:, None]
    material = d.scene.objects[0].material
    t, b = tangent_frames(n[ids])
    expected = np.stack([
        material.glossy_parts(dirs @ np.stack([t[j], b[j], n[i]]).T,
                              np.stack([t[j], b[j], n[i]]) @ wo[i])
        @ material.lobe_colours * values for j, i in enumerate(ids)]).sum(axis=1)
    total = expected.sum(axis=1)
    lobes = d.transfer.radiance_parts(d.lighting, eye, ids)[1]

    def error() -> float:
        got = d.fixed
        assert got is not None
        view = lobes + got.glossy(ids, eye)
        return float(np.abs(view - expected).sum(axis=1).mean() / total.mean())

    assert fixed.peaks is not None and fixed.sampled[0] is not None and fixed.sampled[0].all()
    sampled = error()
    monkeypatch.setattr(shading, "SAMPLED", False)
    monkeypatch.setattr(shading, "FILTERED", False)  # the split-sum, not the sampled map
    d._fixed.clear()
    split = error()
    print(f"\n[glossy] GGX {alpha} sphere: sampled {100 * sampled:.2f} %, split-sum "
          f"{100 * split:.1f} %")
    assert sampled <= 0.05
    assert split > 0.3  # the split-sum alone
