"""The viewport's fixed layer (a base HDRI, issue 14): the 'fixed' frame's arrays
(envpaint/viewport/fixed.py) and the numpy model of the shader's fixed terms
(fixed_model.py, shader_model.shade(fixed=...)) against the engine's FixedShading
(envpaint/base/shading.py) on the example scene under a generated sunset HDRI."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from envpaint.base.image import BaseMap
from envpaint.errors import InputError
from envpaint.io.envmap import preset_directions
from envpaint.project import load_project
from envpaint.viewport.fixed import ALBEDO_BINS, fixed_payload
from envpaint.viewport.fixed_model import fixed_radiance
from envpaint.viewport.payload import scene_payload
from envpaint.viewport.shader_model import shade, shadow_catcher
from envpaint.workflow import design_from_project, example_project_path
from tests.tolerance import close, exact

EYES = (np.array([0.0, 1.2, 3.2]), np.array([2.5, 0.6, -1.8]))
HALF = 2.0**-11  # float16 unit roundoff


def sunset(width: int = 256, height: int = 128) -> np.ndarray:
    """A sky gradient and a small sun, in the Mitsuba layout."""
    d = preset_directions("mitsuba", width, height)
    sun = np.array([0.5, 0.6, -0.62]) / np.linalg.norm([0.5, 0.6, -0.62])
    sky = 0.2 + 0.3 * np.clip(d[..., 1:2], 0, 1) * np.array([0.4, 0.6, 1.0])
    disc = 40 * np.exp(2000 * (d @ sun - 1))[..., None] * np.array([1.0, 0.9, 0.7])
    return (sky + disc).astype(np.float32)


@pytest.fixture(scope="module")
def example():
    design = design_from_project(load_project(example_project_path()))
    meta, arrays = scene_payload(design)
    plain = fixed_payload(design)
    design.set_base(BaseMap(sunset()))
    return design, meta, arrays, plain, fixed_payload(design)


def test_no_base_no_frame_and_the_scene_payload_is_unchanged(example):
    design, meta, arrays, plain, _ = example
    assert plain == (None, {})
    meta2, arrays2 = scene_payload(design)  # with the base
    assert meta2 == meta and arrays2.keys() == arrays.keys()
    for name in arrays:
        exact(arrays2[name], arrays[name])


def test_fixed_frame_layout(example):
    design, meta, _, _, (fmeta, farrays) = example
    fixed = design.fixed
    for name, a in farrays.items():
        assert a.flags.c_contiguous and a.dtype.name in ("float32", "uint16", "uint8"), name
    exact(farrays["fixedDiffuse"], fixed.diffuse)
    exact(farrays["fixedIrradiance"], fixed.irradiance)
    assert fmeta["vertices"] == meta["vertices"] and fmeta["objects"][1] is None
    bunny = fmeta["objects"][0]
    maps = fixed.glossy_maps[0]
    # the coat's two components have their own widths; the base under it is broad
    assert [c["map"] for c in bunny["components"]] == [0, 1, -1]
    exact(np.array([c["lamV"] for c in bunny["components"]]), fixed.vis_sharpness[0])
    h, w = bunny["height"], bunny["width"]
    image = farrays[bunny["glossyArray"]].view(np.float16)
    assert image.shape == (2 * h, w, 4) and (image[..., 3] == 0).all()
    for c in (0, 1):
        exact(image[c * h : (c + 1) * h, :, :3], maps[c].astype(np.float16))
    albedo = farrays[bunny["albedoArray"]]
    assert albedo.shape == (ALBEDO_BINS, 4) and (albedo[:, 3] == 0).all()
    exact(albedo[:, :3], fixed.albedo_tables[0].T)


def test_identical_maps_are_sent_once(example):
    design, *_ = example
    fixed = copy.copy(design.fixed)
    maps = fixed.glossy_maps[0].copy()
    maps[1] = maps[0]
    fixed.glossy_maps = [maps, None]
    fmeta, farrays = fixed_payload(design, fixed)
    assert fmeta is not None
    assert [c["map"] for c in fmeta["objects"][0]["components"]] == [0, 0, -1]
    assert farrays["fixedGlossy.0"].shape[0] == fmeta["objects"][0]["height"]


def test_a_fixed_layer_of_another_shape_is_refused(example):
    design, *_ = example
    fixed = copy.copy(design.fixed)
    fixed.albedo_tables = [fixed.albedo_tables[0][:2], None]
    with pytest.raises(InputError, match="fixed layer of 'bunny'"):
        fixed_payload(design, fixed)


@pytest.mark.parametrize("eye", EYES, ids=["front", "back"])
def test_shader_model_is_the_engine(example, eye):
    """Within the maps' half-float rounding: the bound is HALF times the engine's glossy
    shading of |F| (each term's magnitude; the layer is signed, so terms cancel)."""
    design, meta, arrays, _, (fmeta, farrays) = example
    fixed = design.fixed
    ids = np.arange(0, design.scene.n_vertices, 5)
    model = fixed_radiance(meta, arrays, fmeta, farrays, eye, ids)
    engine = fixed.radiance(ids, eye)
    magnitude = copy.copy(fixed)
    magnitude.glossy_maps = [None if m is None else np.abs(m) for m in fixed.glossy_maps]
    magnitude.irradiance = np.abs(fixed.irradiance)
    bound = HALF * magnitude.glossy(ids, eye) + 1e-6 * np.abs(engine).max()
    glossy = fixed.glossy(ids, eye)[ids < meta["objects"][0]["vertexCount"]]
    # not a trivial comparison: the glossy term is large at a few % of the bunny (6.9 %
    # since the broad coat component reads the base's own irradiance)
    assert (np.abs(glossy).max(axis=1) > 0.1 * np.abs(glossy).max()).mean() > 0.03
    close(model, engine, rtol=0, atol=bound)


def test_shade_adds_the_fixed_layer(example):
    design, meta, arrays, _, frame = example
    ids = np.arange(0, design.scene.n_vertices, 41)
    lights = np.random.default_rng(2).uniform(0, 1, (design.basis.size, 3))
    both = shade(meta, arrays, lights, EYES[1], ids, fixed=frame)
    fmeta, farrays = frame
    parts = shade(meta, arrays, lights, EYES[1], ids) + fixed_radiance(
        meta, arrays, fmeta, farrays, EYES[1], ids)
    exact(both, parts)
    exact(shade(meta, arrays, lights, EYES[1], ids, fixed=(None, {})),
          shade(meta, arrays, lights, EYES[1], ids))


def test_the_visible_fraction_matters(example):
    """v(x, r) darkens the occluded places: without it the model would be far off."""
    _, meta, arrays, _, (fmeta, farrays) = example
    ids = np.arange(0, meta["objects"][0]["vertexCount"], 5)
    model = fixed_radiance(meta, arrays, fmeta, farrays, EYES[0], ids)
    open_ = {**arrays, "blockRange": np.zeros_like(arrays["blockRange"])}  # nothing blocked
    unshadowed = fixed_radiance(meta, open_, fmeta, farrays, EYES[0], ids)
    assert np.abs(unshadowed - model).max() > 0.1 * np.abs(model).max()


def test_shadow_catcher_with_a_base(example):
    """The ground's fixed 'without' is the engine's fixed diffuse radiance where nothing is
    blocked; where the layer's rays found the bunny (fixedShadowed: the sun's shadow, which
    the precompute's directions may miss) the ratio comes from the two."""
    design, meta, arrays, _, (fmeta, farrays) = example
    diffuse = design.fixed.diffuse
    lights = np.full((design.basis.size, 3), 0.3)
    ground = meta["objects"][1]["vertexOffset"]
    flags = farrays["fixedShadowed"]
    assert not flags[:ground].any()
    open_ = ground + np.flatnonzero((arrays["shadowed"][ground:] == 0) & (flags[ground:] == 0))
    sun_only = ground + np.flatnonzero((arrays["shadowed"][ground:] == 0) & (flags[ground:] > 0))
    # the layer casts rays only from vertices some precompute direction finds blocked
    # (base/shading.py), so a vertex the precompute calls open is open to the sun too
    assert len(open_) > 10 and len(sun_only) == 0
    close(diffuse[open_], np.broadcast_to(fmeta["groundWithout"], (len(open_), 3)),
          rtol=1e-5)
    ids, with_, without, ratio = shadow_catcher(meta, arrays, lights, fixed=(fmeta, farrays))
    _, with0, without0, _ = shadow_catcher(meta, arrays, lights)
    close(with_ - with0, diffuse[ids], rtol=0, atol=1e-6)
    close(without - without0, np.broadcast_to(fmeta["groundWithout"], without.shape),
          rtol=0, atol=1e-6)
    exact(ratio[open_ - ground], 1.0)
    shadowed = ground + np.flatnonzero(flags[ground:] > 0)
    assert len(shadowed) > 0 and (ratio[shadowed - ground] < 1).all()
