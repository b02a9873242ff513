"""glTF metallic-roughness: per-vertex sampling, agreement with GGX, energy."""

import numpy as np
import pytest
import trimesh
from PIL import Image

from envpaint.design import Design, constant_prior
from envpaint.materials.brdf import GGX
from envpaint.materials.gltf import GltfPBR, load_gltf_meshes
from envpaint.precompute.cache import ArrayCache
from envpaint.scene import Scene, SceneObject
from tests.tolerance import close

EYE = np.array([0.0, 0.5, 3.0])


def sphere_glb(path, *, base=(1.0, 1.0, 1.0, 1.0), metallic=1.0, roughness=1.0,
               textures=True):
    mesh = trimesh.creation.icosphere(subdivisions=3)
    uv = np.stack([np.mod(np.arctan2(mesh.vertices[:, 0], mesh.vertices[:, 2]) / (2 * np.pi), 1),
                   (mesh.vertices[:, 1] + 1) / 2], axis=1)
    kw = {}
    if textures:
        colour = np.zeros((4, 4, 3), np.uint8)
        colour[:, :2] = [255, 0, 0]  # left half red, right half blue
        colour[:, 2:] = [0, 0, 255]
        mr = np.zeros((4, 4, 3), np.uint8)
        mr[..., 1] = 128  # roughness 0.5
        mr[..., 2] = np.array([0, 0, 255, 255], np.uint8)[None, :]  # metallic 0 | 1
        kw = dict(baseColorTexture=Image.fromarray(colour),
                  metallicRoughnessTexture=Image.fromarray(mr))
    mat = trimesh.visual.material.PBRMaterial(baseColorFactor=list(base), metallicFactor=metallic,
                                              roughnessFactor=roughness, **kw)
    mesh.visual = trimesh.visual.TextureVisuals(uv=uv, material=mat)
    mesh.export(path)
    return path


def test_textures_are_sampled_per_vertex(tmp_path):
    (_, mesh, material), = load_gltf_meshes(sphere_glb(tmp_path / "s.glb"))
    u = np.mod(np.arctan2(mesh.vertices[:, 0], mesh.vertices[:, 2]) / (2 * np.pi), 1)
    # texel centres at u = 1/8, 3/8 (red) and 5/8, 7/8 (blue); bilinear mixes across u = 0, 1/2
    left, right = (u > 0.15) & (u < 0.35), (u > 0.65) & (u < 0.85)
    assert np.allclose(material.base[left], [1, 0, 0], atol=1e-6)  # sRGB 255 -> linear 1
    assert np.allclose(material.base[right], [0, 0, 1], atol=1e-6)
    assert np.allclose(material.metallic[left], 0) and np.allclose(material.metallic[right], 1)
    assert np.allclose(material.roughness, 128 / 255, atol=1e-6)
    assert len(mesh.vertices) == 642  # the UV seam was welded


def test_metallic_gltf_equals_ggx_metal(tmp_path):
    """metallic = 1, no textures: the glTF BRDF is GGX metal with F0 = base, alpha = r^2."""
    r = np.sqrt(0.3)
    (_, mesh, material), = load_gltf_meshes(
        sphere_glb(tmp_path / "m.glb", base=(0.9, 0.6, 0.3, 1.0), roughness=r, textures=False))
    cache = ArrayCache(tmp_path / "cache")
    a = Design(Scene((SceneObject.from_mesh("s", mesh, material),)), cache=cache)
    ggx = GGX(alpha=0.3, kind="metal", specular=tuple(material.base[0]))
    b = Design(Scene((SceneObject.from_mesh("s", mesh, ggx),)), cache=cache)
    lights = np.random.default_rng(0).uniform(0, 1, (a.basis.size, 3))
    a.coefficients = b.coefficients = lights
    ra, rb = a.radiance(EYE), b.radiance(EYE)
    seen = np.sum((EYE - mesh.vertices) * a.scene.normals, axis=1) > 0.2
    close(ra[seen], rb[seen], rtol=1e-5, atol=1e-7)


def directional_albedo(material, cos_o: float) -> np.ndarray:
    """int f cos dw over the hemisphere by brute force (local frame), for one view angle."""
    from envpaint.maths.sphere import fibonacci_sphere

    d = fibonacci_sphere(200_000)
    d = d[d[:, 1] > 0][:, [0, 2, 1]]
    wo = np.array([np.sqrt(1 - cos_o**2), 0.0, cos_o])
    f = material.glossy_parts(d, np.broadcast_to(wo, d.shape)) @ material.lobe_colours
    return f.sum(axis=0) * 2 * np.pi / len(d)


def test_gltf_furnace_matches_the_directional_albedo(tmp_path):
    """A white dielectric under a constant environment of 1 reflects its directional albedo.

    The glTF spec's Fresnel mix is not strictly energy-conserving: its albedo is 0.997 facing
    the view and rises to ~1.05 at grazing angles (measured by brute force), so the bound is
    the BRDF's own albedo, not 1."""
    (_, mesh, _), = load_gltf_meshes(sphere_glb(tmp_path / "w.glb", metallic=0.0,
                                                roughness=0.5, textures=False))
    material = GltfPBR(base=np.ones((len(mesh.vertices), 3)),
                       metallic=np.zeros(len(mesh.vertices)),
                       roughness=np.full(len(mesh.vertices), 0.5))
    d = Design(Scene((SceneObject.from_mesh("s", mesh, material),)),
               cache=ArrayCache(tmp_path / "cache"))
    d.coefficients = constant_prior(d.basis, (1.0, 1.0, 1.0))
    r = d.radiance(EYE)
    to_eye = EYE - mesh.vertices
    cos_o = np.sum(to_eye * d.scene.normals, axis=1) / np.linalg.norm(to_eye, axis=1)
    lobe = GltfPBR(base=np.ones((1, 3)), metallic=np.zeros(1), roughness=np.full(1, 0.5))
    for i in np.flatnonzero(cos_o > 0.2)[::25]:
        expected = directional_albedo(lobe, cos_o[i])
        close(r[i], expected, rtol=0.02, err_msg=f"cos_o {cos_o[i]:.2f}")


@pytest.mark.parametrize("values", [[0.1, 0.1], [0.1, 0.9, 0.5, 0.3]])
def test_roughness_levels_interpolate(values):
    n = len(values)
    m = GltfPBR(base=np.full((n, 3), 0.5), metallic=np.zeros(n), roughness=np.array(values))
    mats, w = m.levels()
    assert np.allclose(w.sum(axis=1), 1)
    levels = np.array([x.roughness for x in mats])
    close(w @ levels, np.clip(values, levels[0], levels[-1]), rtol=1e-12)


def test_bad_gltf_values():
    from envpaint.errors import InputError

    with pytest.raises(InputError, match="roughness"):
        GltfPBR(base=np.zeros((1, 3)), metallic=np.zeros(1), roughness=np.array([1.5]))
