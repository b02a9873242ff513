"""The viewport's fixed layer (a base HDRI, issue 14): the 'fixed' frame's arrays
(envpaint/viewport/fixed.py) and the numpy model of the shader's fixed terms
(fixed_model.py, shader_model.shade(fixed=...)) against the engine's FixedShading
(envpaint/base/shading.py) on the example scene (its stroke, bounces 3) under a generated
sunset HDRI: the lobes' direct glossy light of L - q, the glossy bounce of the layer's
diffuse light, the maps and peaks of B; and with light-sampled peaks (FixedShading.peaks,
.sampled) set by hand: a ring of directions round the sun, some of each vertex's rays
blocked."""

from __future__ import annotations

import copy
from types import SimpleNamespace

import numpy as np
import pytest

from envpaint.base import fis
from envpaint.base.image import BaseMap
from envpaint.errors import InputError
from envpaint.io.envmap import preset_directions
from envpaint.materials.brdf import colours_at
from envpaint.maths.sphere import tangent_frames
from envpaint.project import load_project
from envpaint.viewport.fixed import ALBEDO_BINS, fixed_payload
from envpaint.viewport.fixed_model import fixed_peaks, fixed_radiance
from envpaint.viewport.payload import scene_payload
from envpaint.viewport.shader_model import shade, shadow_catcher
from envpaint.workflow import design_from_project, example_project_path
from tests.e2e.test_prt_consistency import relative_error
from tests.tolerance import close, exact

EYES = (np.array([0.0, 1.2, 3.2]), np.array([2.5, 0.6, -1.8]))
HALF = 2.0**-11  # float16 unit roundoff
SUN = np.array([0.5, 0.6, -0.62]) / np.linalg.norm([0.5, 0.6, -0.62])
PEAKS = 40  # two words of bits a vertex


def sunset(width: int = 256, height: int = 128) -> np.ndarray:
    """A sky gradient and a small sun, in the Mitsuba layout."""
    d = preset_directions("mitsuba", width, height)
    sun = SUN
    sky = 0.2 + 0.3 * np.clip(d[..., 1:2], 0, 1) * np.array([0.4, 0.6, 1.0])
    disc = 40 * np.exp(2000 * (d @ sun - 1))[..., None] * np.array([1.0, 0.9, 0.7])
    return (sky + disc).astype(np.float32)


def hand_peaks(fixed, n_vertices: int, seed: int = 3, count: int = PEAKS):
    """``fixed`` with ``count`` peaks round the sun (power 0.02-0.05 each), a fifth of each
    vertex's rays blocked at random, and the bunny's coat components 0 and 2 sampled (the
    broad one too: the frame does what the flags say)."""
    rng = np.random.default_rng(seed)
    dirs = SUN + 0.15 * rng.normal(size=(count, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    power = rng.uniform(0.02, 0.05, (count, 3))
    bits = rng.uniform(size=(n_vertices, count)) < 0.2
    out = copy.copy(fixed)
    out.peaks = SimpleNamespace(directions=dirs, power=power,
                                blocked=np.packbits(bits, axis=1))
    out.sampled = [np.array([True, False, True]), None]
    return out, bits


def peak_sum(design, peaked, bits, ids, eye):
    """The contract's sum_c colour_c sum_s (1 - bit) f_c(d_s, w_o) P_s (m, 3) over the
    sampled components, from the material's own glossy_parts in the tangent frame."""
    scene = design.scene
    material = scene.objects[0].material
    n, p = scene.normals[ids], scene.vertices[ids]
    wo = eye - p
    wo /= np.linalg.norm(wo, axis=1, keepdims=True)
    t, b = tangent_frames(n)
    frame = np.stack([t, b, n], axis=1)
    wi = np.einsum("mij,pj->mpi", frame, peaked.peaks.directions)
    parts = material.glossy_parts(wi, np.einsum("mij,mj->mi", frame, wo)[:, None])
    parts = parts * peaked.sampled[0] * ~bits[ids][:, :, None]
    colours = colours_at(material, ids - scene.offsets[0])[1]  # (m, C, 3)
    per = np.einsum("mpc,pk->mck", parts, peaked.peaks.power)
    return np.where((np.sum(n * wo, axis=1) > 0)[:, None], np.einsum("mck,mck->mk", per,
                                                                      colours), 0.0)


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
        assert a.flags.c_contiguous and a.dtype.name in ("float32", "uint16", "uint8",
                                                         "uint32"), name
        assert a.dtype.name != "uint32" or name == "fixedPeakBlocked"
    exact(farrays["fixedDiffuse"], fixed.diffuse)
    exact(farrays["fixedIrradiance"], fixed.base_irradiance)
    exact(farrays["fixedLobes"], fixed.layer.lobes.astype(np.float32))
    assert farrays["fixedLobes"].shape == (design.basis.size, 3) and fmeta["version"] == 4
    assert fmeta["vertices"] == meta["vertices"] and fmeta["objects"][1] is None
    bunny = fmeta["objects"][0]
    maps = fixed.glossy_maps[0]
    # the coat's two components read one level stack (both sample the peaks: B without
    # them); the base under it is broad
    assert [c["map"] for c in bunny["components"]] == [0, 0, -1]
    assert bunny["filtered"] == {"alpha": fixed.fis_alpha[0], "samples": fis.SAMPLES,
                                 "levels": fis.LEVELS, "footprint": fis.FOOTPRINT,
                                 "components": [True, True, False]}
    power = farrays["fixedDirectionPower"]
    assert power.shape == (2, len(design.transfer.directions), 4) and (power[..., 3] == 0).all()
    for row, without_peaks in enumerate((False, True)):
        exact(power[row, :, :3], fixed.direction_power[without_peaks].astype(np.float32))
    h, w = bunny["height"], bunny["width"]
    image = farrays[bunny["glossyArray"]].view(np.float16)
    assert image.shape == (fis.LEVELS * h, w, 4) and (image[..., 3] == 0).all()
    for lv in range(fis.LEVELS):
        exact(image[lv * h : (lv + 1) * h, :, :3], fixed.fis_levels[True][lv].astype(np.float16))
    split, sarrays = fixed_payload(design, _split_sum(fixed))
    assert split is not None and split["objects"][0]["filtered"] is None
    assert [c["map"] for c in split["objects"][0]["components"]] == [0, 1, -1]
    image = sarrays["fixedGlossy.0"].view(np.float16)
    for c in (0, 1):
        exact(image[c * h : (c + 1) * h, :, :3], maps[c].astype(np.float16))
    albedo = farrays[bunny["albedoArray"]]
    assert albedo.shape == (ALBEDO_BINS, 4) and (albedo[:, 3] == 0).all()
    exact(albedo[:, :3], fixed.albedo_tables[0].T)


def test_the_sunset_samples_its_sun(example):
    """The engine light-samples the sun for the coat's two narrow components; the frame
    carries its peaks, and none without sampled components."""
    design, _, _, _, (fmeta, farrays) = example
    fixed = design.fixed
    assert fmeta["objects"][0]["sampled"] == [bool(x) for x in fixed.sampled[0]] == [
        True, True, False]
    assert fmeta["peaks"]["count"] == len(fixed.peaks.directions) > 0
    exact(farrays["fixedPeaks"][0, :, :3], fixed.peaks.directions.astype(np.float32))
    plain = copy.copy(fixed)
    plain.peaks, plain.sampled = None, [None, None]
    pmeta, parrays = fixed_payload(design, plain)
    assert pmeta is not None and pmeta["peaks"] is None
    assert "fixedPeaks" not in parrays and "fixedPeakBlocked" not in parrays
    assert pmeta["objects"][0]["sampled"] == [False, False, False]


def _split_sum(fixed):
    """``fixed`` with every narrow component on the split-sum (no level stacks)."""
    out = copy.copy(fixed)
    out.fis_alpha = [None] * len(fixed.fis_alpha)
    return out


def test_identical_maps_are_sent_once(example):
    design, *_ = example
    fixed = _split_sum(design.fixed)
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


def engine_radiance(design, lights, eye, ids):
    """The engine's view: the lobes' forward render plus the fixed layer's radiance."""
    return design.transfer.radiance(lights, eye, ids) + design.fixed.radiance(ids, eye)


def lights_for(design, name):
    """'unpainted': the base's own lobes q (the view is B); 'painted': the example's
    stroke solved on top of the sunset (L != q)."""
    return design.fixed.layer.lobes if name == "unpainted" else design.lighting


@pytest.fixture(scope="module")
def compared(example):
    """(ids, {(lights, eye): (model, engine)}) at every 11th vertex."""
    design, meta, arrays, _, frame = example
    ids = np.arange(0, design.scene.n_vertices, 11)
    out = {}
    for name in ("unpainted", "painted"):
        lights = lights_for(design, name)
        for e, eye in enumerate(EYES):
            out[name, e] = (shade(meta, arrays, lights, eye, ids, fixed=frame),
                            engine_radiance(design, lights, eye, ids))
    return ids, out


@pytest.mark.slow  # the engine's view at 3,600 vertices, four times: about a minute
@pytest.mark.parametrize("eye", range(len(EYES)), ids=["front", "back"])
@pytest.mark.parametrize("lights", ["unpainted", "painted"])
def test_shader_model_is_the_engine(example, compared, lights, eye):
    """The model's lobes (direct glossy of L - q, bounce of D L + the layer's diffuse) plus
    the frame's terms against SceneTransfer.radiance(L) + FixedShading.radiance: within the
    maps' half-float rounding (measured 2.1e-4 to 3.8e-4 relative at most)."""
    design, meta, *_ = example
    ids, values = compared
    model, engine = values[lights, eye]
    err = relative_error(model, engine)
    print(f"{lights} eye {eye}: relative error max {err.max():.2e}, 99th "
          f"{np.percentile(err, 99):.2e}")
    assert err.max() < 1e-3
    # not a trivial comparison: the layer's glossy part is large at a good share of the
    # bunny (the sun's highlight, light-sampled, is its largest value by far)
    bunny = ids < meta["objects"][0]["vertexCount"]
    glossy = np.abs(design.fixed.glossy(ids[bunny], EYES[eye])).max(axis=1)
    assert (glossy > 0.1 * np.percentile(glossy, 99)).mean() > 0.03
    if lights == "unpainted":  # the view is G(B): no lobe quadrature error, no negatives
        assert model.min() > -1e-6 * np.abs(engine).max()


@pytest.mark.slow
def test_the_lobes_q_and_the_bounce_of_the_layer_matter(example, compared):
    """Without the lobes' - q (their direct glossy light of L) the model would be far from
    the engine; without the layer's diffuse light in the glossy bounce, off on the coat
    where its blocked rays meet the sunlit ground."""
    design, meta, arrays, _, (fmeta, farrays) = example
    ids, values = compared
    lights = lights_for(design, "painted")
    engine = values["painted", 0][1]
    no_q = shade(meta, arrays, lights, EYES[0], ids,
                 fixed=(fmeta, {**farrays, "fixedLobes": np.zeros_like(farrays["fixedLobes"])}))
    err = relative_error(no_q, engine)
    print(f"without - q: relative error median {np.median(err):.1%}, max {err.max():.1%}")
    assert np.median(err) > 0.03
    # the bounce alone: a layer of zero diffuse light, its diffuse radiance added back
    dark = {**farrays, "fixedDiffuse": np.zeros_like(farrays["fixedDiffuse"])}
    no_bounce = shade(meta, arrays, lights, EYES[0], ids, fixed=(fmeta, dark)) + farrays[
        "fixedDiffuse"][ids]
    err = relative_error(no_bounce, engine)
    print(f"without the layer's bounce: relative error > 1 % at {(err > 0.01).mean():.1%}"
          f" of the lit vertices, max {err.max():.1%}")
    assert err.max() > 0.02  # measured 3.6 %; the model with it 0.04 %


def test_shade_adds_the_fixed_layer(example):
    """The layer's share (shade with zero lights) does not depend on the lights: the view
    is linear in L, and with (None, {}) it is the lobes' alone."""
    design, meta, arrays, _, frame = example
    ids = np.arange(0, design.scene.n_vertices, 41)
    lights = np.random.default_rng(2).uniform(0, 1, (design.basis.size, 3))
    both = shade(meta, arrays, lights, EYES[1], ids, fixed=frame)
    parts = shade(meta, arrays, lights, EYES[1], ids) + shade(
        meta, arrays, np.zeros_like(lights), EYES[1], ids, fixed=frame)
    close(both, parts, rtol=1e-9, atol=1e-12)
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


@pytest.fixture(scope="module")
def peaked(example):
    design = example[0]
    fixed, bits = hand_peaks(design.fixed, design.scene.n_vertices)
    return fixed, bits, fixed_payload(design, fixed)


def test_peaks_layout(example, peaked):
    meta = example[1]
    fixed, bits, (fmeta, farrays) = peaked
    peaks = fmeta["peaks"]
    assert peaks["count"] == PEAKS and peaks["words"] == 2
    table = farrays[peaks["directionsArray"]]
    assert table.dtype == np.float32 and table.shape == (2, PEAKS, 4) and (table[..., 3] == 0).all()
    exact(table[0, :, :3], fixed.peaks.directions.astype(np.float32))
    exact(table[1, :, :3], fixed.peaks.power.astype(np.float32))
    words = farrays[peaks["blockedArray"]]
    assert words.dtype == np.uint32 and words.shape == (meta["vertices"], 2)
    s = np.arange(PEAKS)
    exact((words[:, s // 32] >> (s % 32)) & 1, bits.astype(np.uint32))
    assert fmeta["objects"][0]["sampled"] == [True, False, True]
    assert fmeta["objects"][0]["level"] == 0


def test_peaks_of_another_shape_are_refused(example, peaked):
    design, *_ = example
    fixed = copy.copy(peaked[0])
    fixed.peaks = SimpleNamespace(directions=fixed.peaks.directions,
                                  power=fixed.peaks.power, blocked=fixed.peaks.blocked[:, :2])
    with pytest.raises(InputError, match="fixed layer's peaks"):
        fixed_payload(design, fixed)
    fixed.sampled = [np.array([True, False]), None]
    with pytest.raises(InputError, match="sampled flags"):
        fixed_payload(design, fixed)
    fixed.peaks, fixed.sampled = None, [np.array([True, False, False]), None]
    with pytest.raises(InputError, match="samples peaks it does not have"):
        fixed_payload(design, fixed)


@pytest.mark.parametrize("eye", EYES, ids=["front", "back"])
def test_model_peak_sum_is_the_contract(example, peaked, eye):
    """The model's peak sum (brdf.glsl's code on the frame's float32 directions, power and
    words) against the contract's sum from the material's own glossy_parts, for peaks
    across two words, random bits and sampled flags set by hand."""
    design, meta, arrays, *_ = example
    fixed, bits, (fmeta, farrays) = peaked
    ids = np.arange(0, meta["objects"][0]["vertexCount"], 3)
    expected = peak_sum(design, fixed, bits, ids, eye)
    model = fixed_peaks(meta["objects"][0], arrays, fmeta, fmeta["objects"][0], farrays,
                        eye, ids)
    # not trivial: the peaks light a good share of the bunny
    assert (np.abs(expected).max(axis=1) > 0.05 * np.abs(expected).max()).mean() > 0.03
    close(model, expected, rtol=1e-4, atol=1e-6 * np.abs(expected).max())


def test_the_peaks_matter(example):
    """Without its peak sum the model would be far from the engine on the sunlit coat."""
    design, meta, arrays, _, (fmeta, farrays) = example
    ids = np.arange(0, meta["objects"][0]["vertexCount"], 5)
    lights = design.fixed.layer.lobes
    engine = engine_radiance(design, lights, EYES[0], ids)
    without = shade(meta, arrays, lights, EYES[0], ids, fixed=({**fmeta, "peaks": None}, farrays))
    assert np.abs(without - engine).max() > 0.1 * np.abs(engine).max()


def test_the_filtered_sampling_matters(example):
    """The model skipping the filtered importance sampling (the frame's ``filtered`` null:
    the coat's components read their stack's level 0 at the mirror direction, times a_p)
    is far from the model that the engine test above holds to 4e-4: the gate can fail."""
    _, meta, arrays, _, (fmeta, farrays) = example
    ids = np.arange(0, meta["objects"][0]["vertexCount"], 7)
    skipped = copy.deepcopy(fmeta)
    skipped["objects"][0]["filtered"] = None
    for eye in EYES:
        full = fixed_radiance(meta, arrays, fmeta, farrays, eye, ids)
        split = fixed_radiance(meta, arrays, skipped, farrays, eye, ids)
        err = relative_error(split, full)
        print(f"eye {eye}: the model without the filtered sampling is off by > 1 % at "
              f"{(err > 0.01).mean():.1%} of the vertices, max {err.max():.1%}")
        assert (err > 0.01).mean() > 0.05
