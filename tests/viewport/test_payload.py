"""The viewport's PRT data (envpaint/viewport/payload.py) and the numpy model of its shader
(shader_model.py) against the engine's forward render, SceneTransfer.radiance."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from envpaint.design import Design
from envpaint.errors import InputError
from envpaint.materials.analytic import BlinnPhong, Phong, Ward
from envpaint.materials.brdf import GGX, Material
from envpaint.materials.gltf import GltfPBR
from envpaint.materials.merl import MeasuredBRDF, tabulate
from envpaint.materials.plastic import Principled, RoughPlastic
from envpaint.project import load_project
from envpaint.scene import default_scene
from envpaint.viewport.payload import lighting_arrays, scene_payload
from envpaint.viewport.shader_model import shade
from envpaint.workflow import design_from_project, example_project_path
from tests.tolerance import exact

EYES = (np.array([0.0, 1.2, 3.2]), np.array([2.5, 0.6, -1.8]))


def relative_error(actual, expected, floor: float = 0.01):
    """Per-vertex max-channel error over the expected max channel, on vertices brighter
    than ``floor`` times the 99th percentile (dimmer ones are reported as 0)."""
    mag = expected.max(axis=1)
    lit = mag > floor * np.percentile(mag, 99)
    err = np.abs(actual - expected).max(axis=1) / np.maximum(mag, 1e-30)
    assert np.isfinite(actual).all()
    return np.where(lit, err, 0.0), lit


@pytest.fixture(scope="module")
def example():
    design = design_from_project(load_project(example_project_path()))
    return design, *scene_payload(design)


def lights(n: int, seed: int = 0):
    return np.random.default_rng(seed).uniform(0.0, 2.0, (n, 3))


def test_payload_layout(example):
    design, meta, arrays = example
    scene = design.scene
    for name, a in arrays.items():
        assert a.flags.c_contiguous, name
        assert a.dtype.name in ("float32", "uint32", "int32", "uint16", "uint8"), name
    n = scene.n_vertices
    assert arrays["positions"].shape == (n, 3) and arrays["normals"].shape == (n, 3)
    exact(arrays["indices"], scene.faces)
    assert arrays["indices"].dtype == np.uint32
    assert [o["name"] for o in meta["objects"]] == [o.name for o in scene.objects]
    assert sum(o["vertexCount"] for o in meta["objects"]) == n
    assert sum(o["faceCount"] for o in meta["objects"]) == len(scene.faces)
    for k, o in enumerate(meta["objects"]):
        assert o["vertexOffset"] == scene.offsets[k]
        assert o["glossy"] == scene.objects[k].material.glossy
        faces = arrays["indices"][o["faceOffset"] : o["faceOffset"] + o["faceCount"]]
        assert faces.min() >= o["vertexOffset"]
        assert faces.max() < o["vertexOffset"] + o["vertexCount"]
    assert meta["objects"][0]["glossy"] and not meta["objects"][1]["glossy"]
    assert meta["lights"] == design.basis.size and meta["directions"] == 512
    assert lighting_arrays(design) == {}


def test_blocked_runs_are_the_precompute_bits(example):
    """Each blocked entry is face << blockedBits | direction: the precompute's blocked bits,
    and the triangle the ray hit (the glossy bounce)."""
    design, meta, arrays = example
    transfer = design.transfer
    bits = np.unpackbits(transfer.blocked, axis=1, count=meta["directions"])
    flat = arrays["blocked"].ravel().astype(np.int64)
    start, count = arrays["blockRange"].astype(np.int64).T
    bunny = meta["objects"][0]
    assert meta["bounce"] and 1 << meta["blockedBits"] == meta["directions"]
    assert meta["rayOffset"] == pytest.approx(1e-4 * design.scene.extent, rel=1e-6)
    for v in range(0, bunny["vertexCount"], 97):
        run = flat[start[v] : start[v] + count[v]]
        exact(run & (meta["directions"] - 1), np.flatnonzero(bits[v]))
        records = slice(transfer.hits.start[v], transfer.hits.start[v] + count[v])
        exact(run >> meta["blockedBits"], transfer.hits.face[records])
    ground = slice(meta["objects"][1]["vertexOffset"], None)
    assert (count[ground] == 0).all()  # a Lambertian object needs none: D holds its shadows
    assert bunny["maxBlocked"] == count.max() > 0


def test_diffuse_transfer_as_half_floats(example):
    design, meta, arrays = example
    texels = meta["diffuse"]["texels"]
    d = arrays["diffuse"].view(np.float16).reshape(-1, texels * 4)[: meta["vertices"]]
    full = design.transfer.diffuse
    assert (d[:, meta["lights"] :] == 0).all()
    err = np.abs(d[:, : meta["lights"]].astype(np.float64) - full)
    assert (err <= 2.0**-11 * np.abs(full) + 6e-8).all()  # half-float rounding, subnormals


@pytest.mark.parametrize("eye", EYES, ids=["front", "back"])
def test_shader_model_equals_engine_on_the_example(example, eye):
    design, meta, arrays = example
    coeffs = lights(design.basis.size, seed=1)
    ids = np.arange(0, design.scene.n_vertices, 3)
    engine = design.transfer.radiance(coeffs, eye, ids)
    err, lit = relative_error(shade(meta, arrays, coeffs, eye, ids), engine)
    assert lit.sum() > 0.5 * len(ids)  # the bunny is black where it faces away (GGX: no albedo)
    assert err.max() < 1e-3, err.max()  # measured 0.0065% (half-float D), glossy bounce in


def test_without_the_seen_directions_it_would_not_do(example):
    """Why the shader walks every direction above the horizon, not only the blocked ones:
    the visible fraction with the table's B / (4 pi / 2K) in place of the quadrature over
    all directions (which needs no walk) is far off, as is no glossy bounce."""
    design, meta, arrays = example
    transfer, material = design.transfer, design.scene.objects[0].material
    coeffs, eye = lights(design.basis.size, seed=1), EYES[0]
    ids = np.arange(0, meta["objects"][0]["vertexCount"], 7)
    n = transfer.scene.normals[ids]
    wo = eye - transfer.scene.vertices[ids]
    wo /= np.linalg.norm(wo, axis=1, keepdims=True)
    cos_o = np.sum(wo * n, axis=1)
    table = transfer.tables[0].lookup(cos_o[:, None], n @ transfer.basis.centres.T,
                                      _cos_dphi(wo, n, transfer.basis.centres))
    bits = np.unpackbits(transfer.blocked[ids], axis=1, count=len(transfer.directions))
    seen, _ = transfer._visible_glossy(bits, n, wo, material)
    hidden, _ = transfer._blocked_glossy(*np.nonzero(bits), n, wo, material)
    cheap = np.clip(1 - np.divide(hidden, table, out=np.zeros_like(table), where=table > 0), 0, 1)
    colours = material.lobe_colours
    mix = lambda f: np.einsum("mjp,jc,pc->mc", np.where(  # noqa: E731
        (cos_o > 0)[:, None, None], table * f, 0.0), coeffs, colours)
    engine = transfer.radiance(coeffs, eye, ids)
    model = shade(meta, arrays, coeffs, eye, ids)
    err, _ = relative_error(model - mix(seen) + mix(cheap), engine)
    assert np.percentile(err, 99) > 0.05, np.percentile(err, 99)
    err, lit = relative_error(shade(dict(meta, bounce=False), arrays, coeffs, eye, ids), engine)
    assert np.median(err[lit]) > 0.05, np.median(err[lit])  # the ground's light, measured 21%


def _cos_dphi(wo, n, centres):
    cos_o = np.sum(wo * n, axis=1)[:, None]
    cos_xi = n @ centres.T
    tangential = wo @ centres.T - cos_o * cos_xi
    norm = np.sqrt(np.maximum(1 - cos_o**2, 0) * np.maximum(1 - cos_xi**2, 0))
    return np.divide(tangential, norm, out=np.ones_like(tangential), where=norm > 1e-9)


def gltf_material(count: int) -> GltfPBR:
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, count)
    return GltfPBR(base=rng.uniform(0.1, 0.9, (count, 3)), metallic=(t > 0.5).astype(float),
                   roughness=0.25 + 0.6 * t)  # four roughness levels, blended per vertex


MATERIALS = {
    "roughplastic": lambda n: RoughPlastic(diffuse_reflectance=(0.6, 0.3, 0.2), alpha=0.15),
    "phong50": lambda n: Phong((0.5, 0.5, 0.5), specular=(0.4, 0.4, 0.4), exponent=50.0),
    "blinn-phong": lambda n: BlinnPhong((0.3, 0.5, 0.3), specular=(0.5, 0.4, 0.3), exponent=200.0),
    "ward": lambda n: Ward((0.4, 0.4, 0.6), specular=(0.3, 0.3, 0.3), alpha=0.15),
    "principled": lambda n: Principled(base_color=(0.8, 0.5, 0.2), metallic=0.3, roughness=0.4),
    "ggx-metal": lambda n: GGX(alpha=0.1, kind="metal", specular=(0.9, 0.6, 0.3)),
    "gltf": gltf_material,
    "merl": lambda n: MeasuredBRDF(tabulate(GGX((0.3, 0.3, 0.3), alpha=0.2)), name="ggx"),
}


GREY = ("phong50", "ggx-metal", "merl")  # grey albedos: one D for every channel


@pytest.mark.parametrize("name", MATERIALS)
def test_shader_model_equals_engine_for_every_material(name):
    bunny_vertices = 29394
    # the glossy bounce too, but not coloured interreflection: with coloured albedos the
    # engine's D differs by channel (diffuse_rgb) and the payload sends the channels' mean
    design = Design(default_scene(MATERIALS[name](bunny_vertices)),
                    **({} if name in GREY else {"bounces": 0}))
    meta, arrays = scene_payload(design)
    brdf = meta["objects"][0]["brdf"]
    assert brdf["type"] != "table" or name == "merl"  # analytic in GLSL unless measured
    coeffs = lights(design.basis.size, seed=2)
    ids = np.arange(0, bunny_vertices, 11)
    for eye in EYES:
        engine = design.transfer.radiance(coeffs, eye, ids)
        err, lit = relative_error(shade(meta, arrays, coeffs, eye, ids), engine)
        assert lit.sum() > 0.3 * len(ids)
        assert err.max() < 2e-3, (name, err.max())


@dataclass(frozen=True)
class SmoothLobe(Material):
    """A material the shader has no GLSL twin for: sampled on the MERL grid instead."""

    @property
    def lobe_colours(self):
        return np.array([[0.5, 0.5, 0.5]])

    def glossy_parts(self, wi, wo):
        return np.where((wi[..., 2] > 0) & (wo[..., 2] > 0),
                        wi[..., 2] * (1 + wi[..., 2] * wo[..., 2]) / (2 * np.pi), 0.0)[..., None]

    def key(self):
        return {"type": "SmoothLobe"}


def test_an_unknown_material_is_sampled():
    design = Design(default_scene(SmoothLobe((0.3, 0.3, 0.3))))  # grey: bounces too
    meta, arrays = scene_payload(design)
    assert meta["objects"][0]["brdf"]["type"] == "table"
    coeffs, ids = lights(design.basis.size, seed=4), np.arange(0, 29394, 13)
    engine = design.transfer.radiance(coeffs, EYES[0], ids)
    err, _ = relative_error(shade(meta, arrays, coeffs, EYES[0], ids), engine)
    assert np.percentile(err, 99) < 5e-3 and err.max() < 0.02, err.max()


@dataclass(frozen=True)
class FiveParts(SmoothLobe):
    @property
    def lobe_colours(self):
        return np.full((5, 3), 0.1)

    def glossy_parts(self, wi, wo):
        return np.repeat(super().glossy_parts(wi, wo), 5, axis=-1)


def test_too_many_components_is_an_input_error():
    with pytest.raises(InputError, match="at most 4"):
        scene_payload(Design(default_scene(FiveParts())))
