"""envpaint's analytic materials against Mitsuba 3's own BSDF plugins.

Two levels, for each of ``RoughPlastic`` (Mitsuba's ``roughplastic``, GGX) and the restricted
``Principled`` (Mitsuba's ``principled`` with base_color, metallic, roughness, specular):

- BRDF level: ``brdf_cos(w_i, w_o)`` against ``bsdf.eval(ctx, si, wo)`` on random direction
  pairs, to 1e-3 relative. Mitsuba's wo is the light direction (envpaint's w_i) and si.wi
  the view direction (envpaint's w_o); its eval includes the light's cosine, like brdf_cos.
  This catches a wrong formula, a wrong precomputed table (roughplastic's transmittance
  and internal reflectance) or swapped directions before any rendering.
- Scene level: the default scene (bunny on the ground) with the material on the bunny,
  the protocol of test_mitsuba_forward.py: 600 visible bunny vertices, random non-negative
  lights U(0, 1) on the 162 lobes, the exported 2048 x 1024 raster, Mitsuba's ``direct``
  integrator; mean relative error <= 5%.

Run with ``pytest -s`` to see the measured errors.
"""

from __future__ import annotations

import numpy as np
import pytest

from envpaint.design import Design
from envpaint.errors import InputError
from envpaint.materials.brdf import Material
from envpaint.materials.plastic import (
    TRANSMITTANCE_RES,
    Principled,
    RoughPlastic,
    rough_reflectance,
)
from envpaint.precompute.cache import ArrayCache
from envpaint.scene import default_scene

mi = pytest.importorskip("mitsuba")
dr = pytest.importorskip("drjit")

from tests.reference import mitsuba_scene as ms  # noqa: E402  (needs mitsuba)
from tests.reference.test_mitsuba_forward import (  # noqa: E402
    EYE,
    N_PROBES,
    RASTER_WIDTH,
    compare,
    mitsuba_radiance,
    visible_vertices,
)

pytestmark = pytest.mark.slow

TOL_BRDF = 1e-3
TOL_SCENE = 0.05
N_PAIRS = 4096

PLASTIC = RoughPlastic(diffuse_reflectance=(0.5, 0.3, 0.2), alpha=0.3)
PRINCIPLED = Principled(base_color=(0.8, 0.45, 0.2), metallic=0.5, roughness=0.55)
#: BRDF-level cases: the scene materials plus corners of the parameter space
BRDF_CASES = {
    "plastic": PLASTIC,
    "plastic nonlinear, rough, other iors": RoughPlastic(
        diffuse_reflectance=(0.9, 0.1, 0.6), alpha=0.8, int_ior=1.7, ext_ior=1.2,
        specular_reflectance=(0.9, 0.8, 0.7), nonlinear=True),
    "plastic smooth": RoughPlastic(diffuse_reflectance=(0.2, 0.7, 0.4), alpha=0.05),
    "principled": PRINCIPLED,
    "principled dielectric": Principled(base_color=(0.3, 0.6, 0.9), roughness=0.3),
    "principled metal": Principled(base_color=(0.95, 0.64, 0.54), metallic=1.0, roughness=0.4,
                                   specular=0.2),
}


# -- Mitsuba counterparts (ms.mitsuba_bsdf knows both materials) ----------------------------


def mitsuba_eval(material: Material, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """Mitsuba's ``eval`` (n, 3) for envpaint's light directions wi and view directions wo."""
    bsdf = mi.load_dict(ms.mitsuba_bsdf(material))
    ctx = mi.BSDFContext()
    if ms.is_vectorised():
        si = dr.zeros(mi.SurfaceInteraction3f, len(wi))
        si.wi = mi.Vector3f(np.ascontiguousarray(wo.T, dtype=np.float32))
        value = bsdf.eval(ctx, si, mi.Vector3f(np.ascontiguousarray(wi.T, dtype=np.float32)))
        return np.array(mi.Color3f(value), dtype=np.float64).T
    out = []
    for light, view in zip(wi, wo, strict=True):
        si = mi.SurfaceInteraction3f()
        si.wi = mi.Vector3f(*map(float, view))
        out.append(list(bsdf.eval(ctx, si, mi.Vector3f(*map(float, light)))))
    return np.array(out, dtype=np.float64)


def random_pairs(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """n pairs of unit directions (float32-exact) above the horizon, cos >= 0.01: uniform
    on the hemisphere, and a third of the views near the mirror of the light (the peak)."""
    rng = np.random.default_rng(seed)

    def hemisphere(m: int) -> np.ndarray:
        v = rng.normal(size=(m, 3))
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        v[:, 2] = np.maximum(np.abs(v[:, 2]), 0.01)
        return v / np.linalg.norm(v, axis=1, keepdims=True)

    wi, wo = hemisphere(n), hemisphere(n)
    k = n // 3
    mirror = wi[:k] * [-1.0, -1.0, 1.0] + 0.15 * rng.normal(size=(k, 3))
    mirror[:, 2] = np.maximum(mirror[:, 2], 0.05)
    wo[:k] = mirror / np.linalg.norm(mirror, axis=1, keepdims=True)
    # the exact float32 directions Mitsuba sees
    return wi.astype(np.float32).astype(np.float64), wo.astype(np.float32).astype(np.float64)


# -- fixtures ------------------------------------------------------------------------------
def _design(material: Material, cache: ArrayCache, lights: np.ndarray) -> Design:
    d = Design(default_scene(material), basis_size=162, samples=256, cache=cache, bounces=0)
    d.coefficients = lights
    return d


@pytest.fixture(scope="module")
def plastic(ref_cache: ArrayCache, lights: np.ndarray) -> Design:
    return _design(PLASTIC, ref_cache, lights)


@pytest.fixture(scope="module")
def principled(ref_cache: ArrayCache, lights: np.ndarray) -> Design:
    return _design(PRINCIPLED, ref_cache, lights)


@pytest.fixture(scope="module")
def environment(plastic: Design) -> np.ndarray:
    img = plastic.environment(RASTER_WIDTH)
    assert np.isfinite(img).all() and img.min() >= 0.0
    return img


@pytest.fixture(scope="module")
def bunny_ids(plastic: Design) -> np.ndarray:
    scene = plastic.scene
    ids = visible_vertices(scene, EYE)
    ids = ids[scene.vertex_object[ids] == 0]
    assert len(ids) >= N_PROBES, f"only {len(ids)} candidate vertices"
    return np.sort(np.random.default_rng(1).choice(ids, N_PROBES, replace=False))


# -- parameters ------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs", [
    {"alpha": 0.0}, {"alpha": 1.5}, {"alpha": float("nan")}, {"int_ior": 0.0},
    {"ext_ior": -1.0}, {"int_ior": 1.3, "ext_ior": 1.3}, {"diffuse_reflectance": (0.5, 1.2, 0.1)},
    {"specular_reflectance": (0.5, 0.5)}, {"diffuse_reflectance": "red"},
])
def test_rough_plastic_rejects_bad_parameters(kwargs: dict) -> None:
    with pytest.raises(InputError):
        RoughPlastic(**kwargs)


@pytest.mark.parametrize("kwargs", [
    {"metallic": -0.1}, {"roughness": 1.1}, {"specular": float("inf")},
    {"base_color": (0.1, 0.2, -0.3)},
])
def test_principled_rejects_bad_parameters(kwargs: dict) -> None:
    with pytest.raises(InputError):
        Principled(**kwargs)


def test_components_carry_all_colour_and_key_what_they_depend_on() -> None:
    assert PLASTIC.albedo == (0.0, 0.0, 0.0) and PRINCIPLED.albedo == (0.0, 0.0, 0.0)
    recoloured = RoughPlastic(diffuse_reflectance=(0.1, 0.9, 0.4), alpha=0.3)
    assert recoloured.key() == PLASTIC.key()  # one table serves every colour
    assert RoughPlastic(alpha=0.31).key() != RoughPlastic(alpha=0.3).key()
    assert RoughPlastic(int_ior=1.6).key() != RoughPlastic().key()
    assert Principled(base_color=(0.1, 0.2, 0.3)).key() == Principled().key()
    assert Principled(roughness=0.4).key() != Principled().key()


# -- BRDF level ------------------------------------------------------------------------------
@pytest.mark.parametrize("name", list(BRDF_CASES))
def test_brdf_matches_mitsuba_eval(variant: str, name: str) -> None:
    material = BRDF_CASES[name]
    n = N_PAIRS if ms.is_vectorised() else 512
    wi, wo = random_pairs(n, seed=len(name))
    ours = material.brdf_cos(wi, wo)
    theirs = mitsuba_eval(material, wi, wo)
    assert np.isfinite(ours).all() and np.isfinite(theirs).all()
    scale = np.abs(theirs).max(axis=1)
    assert (scale > 0).all()
    rel = np.abs(ours - theirs).max(axis=1) / scale
    print(f"\n[mitsuba] {name}: brdf_cos vs eval, max relative error {rel.max():.2e} "
          f"(median {np.median(rel):.1e}) over {n} pairs")
    assert rel.max() <= TOL_BRDF, f"{name}: worst pair wi={wi[rel.argmax()]} wo={wo[rel.argmax()]}"


def test_brdf_check_catches_a_wrong_transmittance_table(variant: str) -> None:
    """The BRDF check has the power to fail: 1 - (rough reflectance), which Mitsuba 2 used,
    instead of Mitsuba 3's rough transmittance, differs by up to ~25% at grazing angles."""
    mu = np.maximum(1e-6, np.linspace(0.0, 1.0, TRANSMITTANCE_RES))
    wrong = RoughPlastic(diffuse_reflectance=(0.5, 0.3, 0.2), alpha=0.3)
    object.__setattr__(wrong, "_table", 1.0 - rough_reflectance(mu, wrong.alpha, wrong.eta))
    wi, wo = random_pairs(512, seed=11)
    theirs = mitsuba_eval(PLASTIC, wi, wo)
    rel = np.abs(wrong.brdf_cos(wi, wo) - theirs).max(axis=1) / np.abs(theirs).max(axis=1)
    print(f"\n[mitsuba] plastic with 1 - R as transmittance: max relative error {rel.max():.2e}")
    assert rel.max() > 10 * TOL_BRDF


def test_brdf_is_zero_below_either_horizon(variant: str) -> None:
    wi, wo = random_pairs(64, seed=3)
    down = wi * [1.0, 1.0, -1.0]
    for material in (PLASTIC, PRINCIPLED):
        assert not material.brdf_cos(down, wo).any()
        assert not material.brdf_cos(wi, down).any()
        assert not mitsuba_eval(material, down, wo).any()  # Mitsuba agrees (front side)


# -- scene level -----------------------------------------------------------------------------
def test_rough_plastic_bunny_matches_mitsuba(vectorised: None, plastic: Design,
                                             environment: np.ndarray,
                                             bunny_ids: np.ndarray) -> None:
    theirs, err = mitsuba_radiance(plastic.scene, environment, bunny_ids)
    result = compare("roughplastic bunny (GGX alpha 0.3, rho (0.5, 0.3, 0.2))",
                     plastic.radiance(EYE, bunny_ids), theirs, err)
    assert result.mean <= TOL_SCENE, str(result)


def test_principled_bunny_matches_mitsuba(vectorised: None, principled: Design,
                                          environment: np.ndarray,
                                          bunny_ids: np.ndarray) -> None:
    theirs, err = mitsuba_radiance(principled.scene, environment, bunny_ids)
    result = compare("principled bunny (metallic 0.5, roughness 0.55)",
                     principled.radiance(EYE, bunny_ids), theirs, err)
    assert result.mean <= TOL_SCENE, str(result)
