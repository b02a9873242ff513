"""Analytic BRDFs (Phong, Blinn-Phong, Ward) and the material presets.

Properties first (reciprocity, positivity, horizon, energy by quadrature and by a white
furnace), then the tables against brute-force quadrature, then behaviour: the specular
brush paints a sharp, view-dependent highlight on every glossy material.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from envpaint.design import Design, constant_prior
from envpaint.errors import InputError
from envpaint.materials.analytic import BlinnPhong, Phong, Ward, blinn_phong_normalisation
from envpaint.materials.brdf import GGX, Lambert, Material
from envpaint.materials.merl import MeasuredBRDF, tabulate
from envpaint.materials.plastic import RoughPlastic
from envpaint.materials.presets import PRESETS, preset
from envpaint.materials.tables import table_shape
from envpaint.maths.srbf import SRBFBasis
from envpaint.precompute.cache import ArrayCache
from envpaint.precompute.pipeline import glossy_table
from envpaint.scene import Scene, SceneObject, default_scene
from envpaint.strokes import Stroke
from tests.conftest import EYE
from tests.tolerance import close

WHITE = (1.0, 1.0, 1.0)
BLACK = (0.0, 0.0, 0.0)
#: energy-conserving at their limit: all reflectance in the glossy lobe
LIMIT = {
    "phong": Phong(BLACK, WHITE, 50.0),
    "phong-1": Phong(BLACK, WHITE, 1.0),
    "blinn-phong": BlinnPhong(BLACK, WHITE, 200.0),
    "blinn-phong-8": BlinnPhong(BLACK, WHITE, 8.0),
    "ward": Ward(BLACK, WHITE, 0.2),
    "ward-rough": Ward(BLACK, WHITE, 0.6),
    "ggx-metal": GGX(alpha=0.3, kind="metal", specular=WHITE),
}
#: Schlick GGX over an uncoupled Lambertian base gains energy at oblique views (see
#: test_ggx_dielectric_gains_energy_at_grazing); it conserves it up to this view angle
#: (the directional albedo is 1.0022 at 45 deg)
GGX_DIELECTRIC = GGX(WHITE, alpha=0.15, kind="dielectric")
DIELECTRIC_MAX_VIEW = np.radians(40.0)
#: the glossy materials of the brush tests
GLOSSY = {
    "phong": Phong((0.1, 0.1, 0.1), (0.8, 0.8, 0.8), 50.0),
    "blinn-phong": BlinnPhong((0.1, 0.1, 0.1), (0.8, 0.8, 0.8), 200.0),
    "ward": Ward((0.1, 0.1, 0.1), (0.8, 0.8, 0.8), 0.2),
    "roughplastic": RoughPlastic(diffuse_reflectance=(0.1, 0.1, 0.1), alpha=0.15),
    # a measured BRDF: GGX (alpha 0.2, aluminium-bronze's F0) tabulated in MERL's layout
    "measured": MeasuredBRDF(tabulate(GGX(alpha=0.2, kind="metal",
                                          specular=(0.82, 0.66, 0.45)))),
    **PRESETS,  # "plastic" is the GGX plastic (dielectric, alpha 0.15)
}
ANALYTIC = [GLOSSY["phong"], GLOSSY["blinn-phong"], GLOSSY["ward"],
            BlinnPhong((0.2, 0.2, 0.2), (0.5, 0.5, 0.5), 8.0, normalisation="rtr")]
#: the default 162-light basis's lobe sharpness (15.89), so that the tables checked here are the
#: ones the bunny tests use, built once into the shared cache
SHARPNESS = SRBFBasis.icosahedral(162).sharpness


def hemisphere_grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Midpoint (theta, phi) grid over the upper hemisphere: directions (n, 2n, 3), dw (n, 2n)."""
    t = (np.arange(n) + 0.5) * (np.pi / 2 / n)
    p = (np.arange(2 * n) + 0.5) * (np.pi / n)
    tt, pp = np.meshgrid(t, p, indexing="ij")
    w = np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], axis=-1)
    return w, np.sin(tt) * (np.pi / 2 / n) * (np.pi / n)


def directional_albedo(material: Material, theta_o: float, n: int = 500) -> np.ndarray:
    """int f(w_i, w_o) cos(theta_i) dw_i (RGB) by brute-force midpoint quadrature."""
    wi, dw = hemisphere_grid(n)
    wo = np.array([np.sin(theta_o), 0.0, np.cos(theta_o)])
    return np.einsum("abc,ab->c", material.brdf_cos(wi, wo), dw)


def random_directions(rng: np.random.Generator, m: int) -> np.ndarray:
    v = rng.normal(size=(m, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


# -- properties -----------------------------------------------------------------------
ALL = {**LIMIT, "ggx-dielectric": GGX_DIELECTRIC, **GLOSSY}


@pytest.mark.parametrize("name", sorted(ALL))
def test_reciprocal_non_negative_and_zero_below_the_horizon(name):
    m = ALL[name]
    rng = np.random.default_rng(7)
    wi, wo = random_directions(rng, 4000), random_directions(rng, 4000)
    fwd, back = m.brdf_cos(wi, wo), m.brdf_cos(wo, wi)
    assert np.isfinite(fwd).all() and (fwd >= 0).all()
    above = (wi[:, 2] > 1e-3) & (wo[:, 2] > 1e-3)
    # f = brdf_cos / cos_i must be symmetric: f(wi, wo) cos_o == f(wo, wi) cos_i
    # the measured table is float32, and its lookups round at ~1e-7
    rtol = 1e-5 if name == "measured" else 1e-9
    close(fwd[above] * wo[above, 2:], back[above] * wi[above, 2:], rtol=rtol, atol=1e-12)
    below = (wi[:, 2] <= 0) | (wo[:, 2] <= 0)
    assert below.sum() > 1000 and (fwd[below] == 0).all()
    assert (m.glossy_parts(wi, wo)[below] == 0).all()
    assert fwd[above].max() > 0


@pytest.mark.parametrize("name", sorted(LIMIT))
def test_directional_albedo_is_at_most_one(name):
    """int f cos dw <= 1 for views from 0 to 89 degrees (midpoint quadrature, 500 x 1000)."""
    m = LIMIT[name]
    albedo = np.array([directional_albedo(m, np.radians(a)) for a in (0, 15, 30, 45, 60, 75,
                                                                         85, 89)])
    assert albedo.max() <= 1.0 + 2e-3, albedo[:, 0]  # 2e-3: quadrature error at n = 500
    assert albedo.max() > 0.3


def test_phong_and_exact_blinn_phong_albedo_is_one_at_normal_incidence():
    for m in (LIMIT["phong"], LIMIT["phong-1"], LIMIT["blinn-phong"], LIMIT["blinn-phong-8"]):
        close(directional_albedo(m, 0.0, n=1200), np.ones(3), rtol=2e-3)


def test_rtr_blinn_phong_overshoots_and_its_bound_is_enforced():
    """(n + 8) / (8 pi) is not energy-conserving: 7.5% over at n = 8, so ks = 1 is refused and
    ks = 1 / rho(n) gives albedo 1 at normal incidence."""
    rho = blinn_phong_normalisation(8.0, "rtr") / blinn_phong_normalisation(8.0)
    close(rho, 1.0746, rtol=1e-3)
    with pytest.raises(InputError, match="specular"):
        BlinnPhong(BLACK, WHITE, 8.0, normalisation="rtr")
    m = BlinnPhong(BLACK, (1 / rho,) * 3, 8.0, normalisation="rtr")
    close(directional_albedo(m, 0.0, n=1200), np.ones(3), rtol=2e-3)


def test_ggx_dielectric_conserves_energy_at_every_view():
    """The base is seen through the coat, (1 - F(cos_i))(1 - F(cos_o)): with albedo 1 the
    directional albedo stays <= 1 out to grazing views (it was 1.24 at 89 degrees with a
    constant (1 - F0) base)."""
    for a in (0, 20, 40, 60, 75, 85, 89):
        assert directional_albedo(GGX_DIELECTRIC, np.radians(a)).max() <= 1.0 + 2e-3


# -- bad parameters -------------------------------------------------------------------
@pytest.mark.parametrize(("make", "word"), [
    (lambda: Phong(BLACK, WHITE, -1.0), "exponent"),
    (lambda: Phong(BLACK, WHITE, float("nan")), "exponent"),
    (lambda: BlinnPhong(BLACK, WHITE, -3.0), "exponent"),
    (lambda: BlinnPhong(BLACK, WHITE, float("inf")), "exponent"),
    (lambda: Ward(BLACK, WHITE, -0.1), "alpha"),
    (lambda: Ward(BLACK, WHITE, 0.0), "alpha"),
    (lambda: Ward(BLACK, WHITE, float("nan")), "alpha"),
    (lambda: Phong((1.2, 0.0, 0.0), BLACK, 10.0), "albedo"),
    (lambda: Ward(BLACK, (0.5, 1.5, 0.5), 0.2), "specular"),
    (lambda: BlinnPhong(BLACK, (0.5, float("nan"), 0.5), 10.0), "specular"),
    (lambda: Phong((-0.1, 0.0, 0.0), BLACK, 10.0), "albedo"),
    (lambda: Phong((0.6, 0.5, 0.5), (0.5, 0.5, 0.5), 10.0), "albedo \\+ specular"),
    (lambda: Ward((0.3, 0.3, 0.3), (0.3, 0.8, 0.3), 0.2), "albedo \\+ specular"),
    (lambda: BlinnPhong((0.5, 0.5, 0.5), (0.6, 0.6, 0.6), 10.0), "albedo \\+ specular"),
    (lambda: Phong(BLACK, (1.0, 1.0), 10.0), "specular"),
    (lambda: BlinnPhong(BLACK, WHITE, 10.0, normalisation="bogus"), "normalisation"),
])
def test_bad_parameters_raise_input_error_naming_them(make, word):
    with pytest.raises(InputError, match=word):
        make()


def test_presets():
    assert set(PRESETS) == {"plastic", "rough-metal", "gold-paint", "aluminium-bronze"}
    assert preset("gold-paint") is PRESETS["gold-paint"]
    with pytest.raises(InputError, match="aluminium-bronze, gold-paint, plastic, rough-metal"):
        preset("teflon")
    for m in PRESETS.values():
        assert m.glossy
        assert max(directional_albedo(m, np.radians(a), n=400).max() for a in (0, 45)) < 1.0


def test_key_holds_the_shape_parameter_only():
    a, b = Phong((0.1,) * 3, (0.2,) * 3, 30.0), Phong((0.3,) * 3, (0.6,) * 3, 30.0)
    assert a.key() == b.key() == {"type": "Phong", "exponent": 30.0}
    assert Ward(BLACK, WHITE, 0.2).key() != Ward(BLACK, WHITE, 0.3).key()
    assert BlinnPhong(exponent=8.0).key() != BlinnPhong(BLACK, (0.9,) * 3, 8.0, "rtr").key()
    for m in ANALYTIC:
        assert m.lobe_colours.shape == (1, 3)
        close(m.lobe_colours[0], np.asarray(m.specular), rtol=0)


# -- tables against quadrature --------------------------------------------------------
@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> ArrayCache:
    return ArrayCache(tmp_path_factory.mktemp("analytic"))


def lobe_quadrature(material: Material, wo: np.ndarray, xi: np.ndarray, n: int = 400
                    ) -> np.ndarray:
    """int G(w; xi, lam) f_p(w, wo) cos dw (C,) by midpoint quadrature over the hemisphere."""
    w, dw = hemisphere_grid(n)
    g = np.exp(SHARPNESS * (w @ xi - 1.0))
    return np.einsum("abc,ab->c", material.glossy_parts(w, wo), g * dw)


TABLE_CASES = {"phong": ANALYTIC[0], "blinn-phong": ANALYTIC[1], "ward": ANALYTIC[2],
               "blinn-phong-rtr": ANALYTIC[3], **PRESETS}


@pytest.mark.parametrize("name", sorted(TABLE_CASES))
def test_table_agrees_with_quadrature_at_nodes(cache, name):
    """At nodes around the mirror configuration (peak) and off it, within 1% of the node's
    value, or 1e-3 of the table's peak where the value itself is that small."""
    m = TABLE_CASES[name]
    table = glossy_table(m, SHARPNESS, cache)  # build_glossy_table, through the cache
    assert table is not None
    n_o, n_xi, n_phi, theta_max = table_shape(SHARPNESS, m.angular_width())
    t_o, t_xi = np.linspace(0, np.pi / 2, n_o), np.linspace(0, theta_max, n_xi)
    d_phi = np.linspace(0, np.pi, n_phi)
    worst = 0.0
    for i in (0, 8, 15):
        j0 = int(np.argmin(np.abs(t_xi - t_o[i])))
        for j, k in ((j0, n_phi - 1), (j0 + 2, n_phi - 1), (j0 + 1, n_phi // 2), (1, 0)):
            wo = np.array([np.sin(t_o[i]), 0.0, np.cos(t_o[i])])
            xi = np.array([np.sin(t_xi[j]) * np.cos(d_phi[k]), np.sin(t_xi[j]) * np.sin(d_phi[k]),
                           np.cos(t_xi[j])])
            want, got = lobe_quadrature(m, wo, xi), table.values[:, i, j, k]
            scale = np.maximum(np.abs(want), 0.1 * table.values.max(axis=(1, 2, 3)))
            worst = max(worst, float((np.abs(got - want) / scale).max()))
    assert worst < 0.01, worst


# -- white furnace --------------------------------------------------------------------
FURNACE_EYE = np.array([0.0, 0.0, 4.0])


def furnace(material: Material, cache: ArrayCache) -> tuple[np.ndarray, np.ndarray]:
    """Radiance (m, 3) of an unit sphere's eye-facing vertices under a constant environment
    of 1, and each vertex's view angle (m,)."""
    mesh = trimesh.creation.icosphere(subdivisions=3)
    design = Design(Scene((SceneObject.from_mesh("sphere", mesh, material),)), cache=cache)
    design.coefficients = constant_prior(design.basis, (1.0, 1.0, 1.0))
    v, n = design.scene.vertices, design.scene.normals
    wo = FURNACE_EYE - v
    cos_o = np.sum(wo * n, axis=1) / np.linalg.norm(wo, axis=1)
    ids = np.flatnonzero(cos_o > 0.05)
    return design.radiance(FURNACE_EYE, ids), np.arccos(cos_o[ids])


def test_white_furnace_lambert_is_one(cache):
    radiance, _ = furnace(Lambert(WHITE), cache)
    close(radiance, np.ones_like(radiance), rtol=0.01)




@pytest.mark.parametrize("name", sorted(LIMIT))
def test_white_furnace_energy_conserving_materials_are_at_most_one(cache, name):
    radiance, _ = furnace(LIMIT[name], cache)
    assert np.isfinite(radiance).all()
    # 1%: D quadrature and table interpolation
    assert radiance.max() <= 1.01, radiance.max()
    assert radiance.max() > 0.3


def test_white_furnace_ggx_dielectric_up_to_40_degrees(cache):
    radiance, view = furnace(GGX_DIELECTRIC, cache)
    assert radiance[view <= DIELECTRIC_MAX_VIEW].max() <= 1.01


# -- the specular brush on the bunny --------------------------------------------------
#: Painted where the surface is smooth and its mirror direction is open sky. The point
#: (-0.25, 0.55, 0.33) of the paper-figure tests lies on a crease (normals 40 deg apart
#: within the 0.05 brush) whose mirror direction from EYE looks into the ground: no light
#: can make a highlight there, and the solve lights the surroundings instead.
SPOT = np.array([-0.25, 0.48, 0.28])
#: the second eye: EYE rotated 30 degrees about +Y (around the bunny, which stands on x = z = 0)
_T = np.radians(30.0)
EYE2 = np.array([[np.cos(_T), 0, np.sin(_T)], [0, 1, 0], [-np.sin(_T), 0, np.cos(_T)]]) @ EYE
LUMA = np.array([0.2126, 0.7152, 0.0722])  # Rec. 709 luminance of linear RGB


@pytest.fixture(scope="module")
def bunny_transfer(cache):
    """name -> transfer of the default scene; the visibility precompute is shared (cached)."""
    out = {}

    def get(name: str):
        if name not in out:
            material = Lambert((0.8, 0.8, 0.8)) if name == "lambert" else GLOSSY[name]
            out[name] = Design(default_scene(material), cache=cache).transfer
        return out[name]

    return get


def painted(transfer, brush: str):
    design = Design(transfer.scene, transfer=transfer)
    prior = design.coefficients.copy()
    bunny = design.scene.objects[0]
    p = bunny.vertices[np.argmin(np.linalg.norm(bunny.vertices - SPOT, axis=1))]
    stroke = Stroke("hi", brush, [3, 3, 3], [p], 0.05, EYE)
    design.add_stroke(stroke)
    return design, stroke, p, prior


def weighted_colour(design: Design, stroke: Stroke, eye: np.ndarray) -> np.ndarray:
    ids, w = design.constraints(stroke)
    return (design.radiance(eye, ids) * w[:, None]).sum(0) / w.sum()


def test_spot_is_smooth_and_sees_open_sky(bunny_transfer):
    """The preconditions of the highlight tests (see SPOT)."""
    design, stroke, p, _ = painted(bunny_transfer("lambert"), "specular")
    ids, _ = design.constraints(stroke)
    n = design.scene.normals[ids]
    assert np.degrees(np.arccos(np.clip(n @ n.mean(0) / np.linalg.norm(n.mean(0)), -1, 1)).max()
                      ) < 10
    i = design.nearest_vertex(p)
    normal = design.scene.normals[i]
    wo = (EYE - p) / np.linalg.norm(EYE - p)
    mirror = 2 * (wo @ normal) * normal - wo
    hit = design.caster.first_hit((p + 1e-3 * normal)[None], mirror[None])
    assert hit["primID"][0] < 0 and mirror[1] > 0.2


def highlight_figures(design: Design, stroke: Stroke, p: np.ndarray) -> dict[str, float]:
    bunny = design.scene.objects[0]
    v, n = bunny.vertices, bunny.normals
    dist = np.linalg.norm(v - p, axis=1)
    front = np.sum((EYE - v) * n, axis=1) > 0
    front2 = np.sum((EYE2 - v) * n, axis=1) > 0
    colour = weighted_colour(design, stroke, EYE)
    ring = np.flatnonzero((dist > 0.15) & (dist < 0.3) & front)
    near = np.flatnonzero((dist < 0.15) & front & front2)
    peak1 = near[np.argmax(design.radiance(EYE, near) @ LUMA)]
    peak2 = near[np.argmax(design.radiance(EYE2, near) @ LUMA)]
    return {
        "colour": colour,
        "ring": float(np.median(design.radiance(EYE, ring) @ LUMA) / (colour @ LUMA)),
        "shift": float(np.linalg.norm(v[peak1] - v[peak2])),
    }


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(GLOSSY))
def test_specular_brush_makes_a_sharp_view_dependent_highlight(bunny_transfer, name):
    """Specular [3, 3, 3], radius 0.05, at SPOT from EYE, at the default transport (with
    interreflection). Measures:
    (a) the falloff-weighted mean colour of the painted vertices is 3 within 10%;
    (b) 'ring': the median luminance of the eye-facing bunny vertices 0.15-0.3 away over the
        painted luminance (the median: the bunny has other patches with the same normal,
        which rightly show the same highlight) is < 0.75 and below the diffuse brush's
        (the paper's Fig. 3: the same stroke with the diffuse brush lights its surroundings
        more). Not the direct-only bound 0.5 (measured 0.33-0.39 at bounces=0): the bounces
        carry the key light's glossy and diffuse reflections off the ground and bunny onto
        the ring, 0.17-0.28 of the painted luminance; the lights themselves are as sharp
        (the bounces=3 solution rendered direct-only gives 0.37-0.42);
    (c) the brightest vertex within 0.15 of the spot (facing both eyes) moves by > 0.04
        between EYE and EYE2. On the Lambertian bunny it does not move at all
        (test_lambert_highlight_does_not_move)."""
    design, stroke, p, _ = painted(bunny_transfer(name), "specular")
    got = highlight_figures(design, stroke, p)
    diffuse = highlight_figures(*painted(bunny_transfer(name), "diffuse")[:3])
    close(got["colour"], np.full(3, 3.0), rtol=0.10)
    assert got["ring"] < 0.75, got
    assert got["ring"] < diffuse["ring"], (got, diffuse)
    assert got["shift"] > 0.04, got


def test_lambert_highlight_does_not_move(bunny_transfer):
    design, stroke, p, _ = painted(bunny_transfer("lambert"), "specular")
    assert highlight_figures(design, stroke, p)["shift"] == 0.0


def participation_ratio(change: np.ndarray) -> float:
    """(sum w)^2 / sum w^2 of the added light w_j = sum_c max(0, change_jc)."""
    w = np.clip(change, 0, None).sum(axis=1)
    return float(w.sum() ** 2 / (w**2).sum())


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(GLOSSY))
def test_specular_brush_gives_a_sharper_environment_than_diffuse(bunny_transfer, name):
    spread = {}
    for brush in ("diffuse", "specular"):
        design, _, _, prior = painted(bunny_transfer(name), brush)
        spread[brush] = participation_ratio(design.coefficients - prior)
    assert spread["specular"] < spread["diffuse"], spread
