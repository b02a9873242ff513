"""The fixed layer's glossy part by filtered importance sampling (base/fis.py) against the
exact integral on a convex GGX sphere, and its pieces against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from envpaint.base import BaseMap, fis, shading
from envpaint.base.prefilter import albedo_at, directional_albedo
from envpaint.design import Design
from envpaint.io.envmap import preset_directions, preset_solid_angles
from envpaint.materials import GGX
from envpaint.materials.analytic import Phong
from tests.base.test_fixed_shading import sphere_scene
from tests.tolerance import close


def horizon_map(width: int = 1024) -> np.ndarray:
    """A sky over a dark ground with a bright band at the horizon and a warm patch: sharp
    edges, no texel a peak (all under 5x the mean), so only the maps carry it."""
    dirs = preset_directions("mitsuba", width, width // 2)
    y = dirs[..., 1]
    image = np.where((y > 0)[..., None], [0.4, 0.6, 1.0], [0.15, 0.12, 0.1])
    image = image + np.where((np.abs(y) < 0.12)[..., None], [2.0, 1.6, 1.1], 0.0)
    patch = dirs @ np.array([0.6, 0.5, -0.62]) > 0.93
    return (image + np.where(patch[..., None], [1.5, 0.6, 0.2], 0.0)).astype(np.float32)


def test_the_samples_integrate_the_lobe() -> None:
    """With a constant map the estimate is the directional albedo a_p (to 1 % of the
    total), at normal and grazing views; the pdf is GGX's visible-normal density (its
    integral over the sphere is 1)."""
    material = GGX(alpha=0.25, kind="metal")
    cos_o = np.array([0.95, 0.5, 0.15])
    n = np.tile([0.0, 0.0, 1.0], (3, 1))
    wo = np.stack([np.sqrt(1 - cos_o**2), np.zeros(3), cos_o], 1)
    stack = np.ones((fis.LEVELS, 64, 128, 3), np.float32)
    got = fis.filtered(material, 0.25, {True: stack}, n, wo, count=256)[True][..., 0]
    expected = albedo_at(directional_albedo(material), cos_o)
    close(got, expected, rtol=0, atol=0.01 * expected.sum(axis=1).max())
    wi, pdf = fis.vndf_samples(0.25, wo[1:2], fis.hammersley(4096))
    assert np.all(pdf > 0) and np.all(np.isfinite(wi))


@pytest.mark.slow  # ~15 s: the exact integral per vertex
def test_a_ggx_sphere_sees_the_horizon_as_the_exact_integral(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """GGX metal (alpha 0.1) under the horizon map: the fixed layer's glossy part plus the
    lobes' against int B f_p cos dw on the full map. Filtered importance sampling follows the
    lobe's stretched shape at grazing views, the split-sum's one blur per component
    does not (FILTERED off): measured 0.84 % and 10.2 % mean."""
    monkeypatch.setattr(shading, "FILTERED", True)
    d = Design(sphere_scene(GGX(alpha=0.1, kind="metal")), samples=64, bounces=0)
    d.set_base(BaseMap(horizon_map(), "mitsuba"), under=True)
    eye = np.array([0.0, 0.4, 6.0])
    n, p = d.scene.normals, d.scene.vertices
    wo = (eye - p) / np.linalg.norm(eye - p, axis=1, keepdims=True)
    ids = np.flatnonzero(np.sum(wo * n, axis=1) > 0.05)[::4]
    dirs = preset_directions("mitsuba", 1024, 512).reshape(-1, 3)
    omega = preset_solid_angles("mitsuba", 1024, 512).reshape(-1)
    values = horizon_map().reshape(-1, 3).astype(np.float64) * omega[:, None]
    material = d.scene.objects[0].material
    frames = fis.sample_frames(n[ids], wo[ids])
    expected = np.stack([
        material.glossy_parts(dirs @ frames[j].T, frames[j] @ wo[i]) @ material.lobe_colours
        * values for j, i in enumerate(ids)]).sum(axis=1)
    lobes = d.transfer.radiance_parts(d.lighting, eye, ids)[1]

    def error() -> float:
        fixed = d.fixed
        assert fixed is not None
        view = lobes + fixed.glossy(ids, eye)
        return float(np.abs(view - expected).sum(axis=1).mean() / expected.sum(axis=1).mean())

    assert d.fixed is not None and d.fixed.fis_alpha[0] == 0.1
    filtered = error()
    monkeypatch.setattr(shading, "FILTERED", False)
    d._fixed.clear()
    split = error()
    print(f"\n[fis] GGX 0.1 sphere, horizon map: filtered {100 * filtered:.2f} %, split-sum "
          f"{100 * split:.2f} %")
    assert filtered <= 0.02
    assert split > 2 * filtered


def test_a_brdf_without_a_sampler_keeps_the_split_sum(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(shading, "FILTERED", True)
    assert shading.filtered_alpha(Phong(exponent=50.0)) is None
    assert shading.filtered_alpha(GGX(alpha=0.3)) == 0.3
