"""The viewport's fixed layer (a base HDRI, issue 14): the 'fixed' frame's arrays
(envpaint/viewport/fixed.py) and the numpy model of the shader's fixed terms
(fixed_model.py, shader_model.shade(fixed=...)) against the shading formula, evaluated here
from the design's own transfer (blocked bits, directions) and the maps in float32."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from envpaint.io.envmap import preset_directions, sample_preset
from envpaint.project import load_project
from envpaint.viewport.fixed import ALBEDO_BINS, fixed_payload
from envpaint.viewport.fixed_model import fixed_radiance
from envpaint.viewport.payload import scene_payload
from envpaint.viewport.shader_model import shade, shadow_catcher
from envpaint.workflow import design_from_project, example_project_path
from tests.tolerance import close, exact

EYES = (np.array([0.0, 1.2, 3.2]), np.array([2.5, 0.6, -1.8]))
HALF = 2.0**-11  # float16 unit roundoff


@dataclass
class StubFixed:
    """FixedShading's interface (envpaint/base/shading.py), with made-up values."""

    diffuse: np.ndarray
    glossy_maps: list
    albedo_tables: list
    vis_sharpness: list


def smooth_map(height: int, width: int, seed: int) -> np.ndarray:
    """A positive lat-long with detail at every scale the lookup interpolates."""
    d = preset_directions("mitsuba", width, height)
    rng = np.random.default_rng(seed)
    centres = rng.normal(size=(6, 3))
    centres /= np.linalg.norm(centres, axis=1, keepdims=True)
    out = 0.05 + np.einsum("hwk,kc->hwc", np.exp(12 * (d @ centres.T - 1)),
                           rng.uniform(0.2, 3.0, (6, 3)))
    return out.astype(np.float32)


@pytest.fixture(scope="module")
def example():
    design = design_from_project(load_project(example_project_path()))
    rng = np.random.default_rng(3)
    n = design.scene.n_vertices
    comps = len(design.scene.objects[0].material.lobe_colours)
    cos = (np.arange(ALBEDO_BINS) + 0.5) / ALBEDO_BINS
    albedo = np.stack([0.2 + 0.7 * cos ** (p + 1) for p in range(comps)]).astype(np.float32)
    fixed = StubFixed(diffuse=rng.uniform(0.0, 0.5, (n, 3)).astype(np.float32),
                      glossy_maps=[smooth_map(48, 96, 1), None], albedo_tables=[albedo, None],
                      vis_sharpness=[18.0, 0.0])
    meta, arrays = scene_payload(design)
    return design, meta, arrays, fixed, fixed_payload(design, fixed)


def formula(design, fixed: StubFixed, eye, ids) -> np.ndarray:
    """fixed.diffuse + on the bunny colour_p a_p(n.w_o) Ftilde(r) v(x, r) (the lead's
    design, float64)."""
    scene, transfer = design.scene, design.transfer
    p, n = scene.vertices[ids].astype(np.float64), scene.normals[ids].astype(np.float64)
    wo = eye - p
    wo /= np.linalg.norm(wo, axis=1, keepdims=True)
    cos_o = np.sum(wo * n, axis=1)
    r = 2 * cos_o[:, None] * n - wo
    dirs = transfer.directions.astype(np.float64)
    blocked = np.unpackbits(transfer.blocked[ids], axis=1, count=len(dirs)).astype(bool)
    above = n @ dirs.T > 0
    w = np.exp(fixed.vis_sharpness[0] * (r @ dirs.T - 1))
    total = np.sum(w * above, axis=1)
    v = np.where(total > 0, np.sum(w * (above & ~blocked), axis=1) / np.maximum(total, 1e-300), 1)
    cos_bins = (np.arange(ALBEDO_BINS) + 0.5) / ALBEDO_BINS
    a = np.stack([np.interp(cos_o, cos_bins, t) for t in fixed.albedo_tables[0]], axis=1)
    colours = np.asarray(scene.objects[0].material.lobe_colours, np.float64)
    glossy = (a @ colours) * sample_preset(fixed.glossy_maps[0], "mitsuba", r) * v[:, None]
    bunny = (scene.vertex_object[ids] == 0) & (cos_o > 0)
    return fixed.diffuse[ids] + np.where(bunny[:, None], glossy, 0.0)


def test_no_base_no_frame(example):
    design, *_ = example
    assert getattr(design, "fixed", None) is None
    assert fixed_payload(design) == (None, {})


def test_fixed_frame_layout(example):
    _design, meta, _arrays, fixed, (fmeta, farrays) = example
    for name, a in farrays.items():
        assert a.flags.c_contiguous and a.dtype.name in ("float32", "uint16"), name
    exact(farrays["fixedDiffuse"], fixed.diffuse)
    assert fmeta["vertices"] == meta["vertices"] and fmeta["objects"][1] is None
    bunny = fmeta["objects"][0]
    assert bunny["levels"] == [{"width": 96, "height": 48, "y": 0, "lamV": 18.0}]
    image = farrays[bunny["glossyArray"]].view(np.float16)
    assert image.shape == (48, 96, 4) and (image[..., 3] == 0).all()
    exact(image[..., :3], fixed.glossy_maps[0].astype(np.float16))
    albedo = farrays[bunny["albedoArray"]]
    assert albedo.shape == (1, ALBEDO_BINS, 4) and (albedo[0, :, 3] == 0).all()
    exact(albedo[0, :, :3], fixed.albedo_tables[0].T)


@pytest.mark.parametrize("eye", EYES, ids=["front", "back"])
def test_shader_model_is_the_formula(example, eye):
    """Within the maps' half-float rounding, glossy bunny and diffuse ground alike."""
    design, meta, arrays, fixed, (fmeta, farrays) = example
    ids = np.arange(0, design.scene.n_vertices, 5)
    model = fixed_radiance(meta, arrays, fmeta, farrays, eye, ids)
    glossy = (model - fixed.diffuse[ids])[ids < meta["objects"][0]["vertexCount"]]
    assert (glossy.max(axis=1) > 0.05).mean() > 0.15  # of the bunny; half faces away
    close(model, formula(design, fixed, eye, ids), rtol=2 * HALF, atol=1e-7)


def test_shade_adds_the_fixed_layer(example):
    design, meta, arrays, _fixed, frame = example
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
    _design, meta, arrays, _fixed, (fmeta, farrays) = example
    ids = np.arange(0, meta["objects"][0]["vertexCount"], 5)
    model = fixed_radiance(meta, arrays, fmeta, farrays, EYES[0], ids)
    open_ = {**arrays, "blockRange": np.zeros_like(arrays["blockRange"])}  # nothing blocked
    unshadowed = fixed_radiance(meta, open_, fmeta, farrays, EYES[0], ids)
    assert np.abs(unshadowed - model).max() > 0.1 * np.abs(model).max()


def test_shadow_catcher_with_a_base(example):
    """The ground's fixed share where the object blocks nothing is its 'without'."""
    design, meta, arrays, fixed, _frame = example
    lights = np.full((design.basis.size, 3), 0.3)
    flat = StubFixed(fixed.diffuse.copy(), fixed.glossy_maps, fixed.albedo_tables,
                     fixed.vis_sharpness)
    ground = slice(meta["objects"][1]["vertexOffset"], None)
    open_ = arrays["shadowed"][ground] == 0
    flat.diffuse[ground][open_] = [0.2, 0.3, 0.4]
    fmeta, farrays = fixed_payload(design, flat)
    assert fmeta is not None
    exact(np.asarray(fmeta["groundWithout"]), np.array([0.2, 0.3, 0.4], np.float32))
    ids, with_, without, ratio = shadow_catcher(meta, arrays, lights, fixed=(fmeta, farrays))
    _, with0, without0, _ = shadow_catcher(meta, arrays, lights)
    close(with_ - with0, flat.diffuse[ids], rtol=0, atol=1e-6)
    close(without - without0, np.broadcast_to([0.2, 0.3, 0.4], without.shape), rtol=0,
          atol=1e-6)
    exact(ratio[open_], np.ones_like(ratio[open_]))
