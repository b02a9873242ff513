"""Issue 15: a rectangle light placed in Reflection mode, against the click and Mitsuba 3.

A chrome-like sphere (GGX metal alpha 0.05) and the bunny (GGX metal alpha 0.1, and
Lambert, on a small ground) are clicked from the front (test_mitsuba_forward's EYE) and a
rectangle light placed where the click reflects it (Design.placed_light, "reflection").

(a) The highlight lands on the click, under a rotated environment: among the vertices seen
from the eye near the click (within NEAR: a bunny shows the light in other glints too),
the brightest in the light's own radiance (the design on a black prior) mirrors the eye to
the light's centre within 1 degree; on the sphere so does the highlight's centre, the mean
mirror direction (2 (n.v) n - v) weighted by that radiance over the sphere of mirror
directions (test_the_highlight_lands_on_the_click says why not on the bunny).

(b) The exported map (design.environment: the lobes on a grey prior and the light drawn
sharply) rendered by Mitsuba's ``path`` integrator (max_depth 8) at the front eye and a
held-out one, per vertex by probe rays, against design.radiance (the lobes and the fixed
layer that shades the light). Goals: Lambert mean and median <= 2 %, glossy mean <= 5 %.

Measured (run with -s): the note above the Lambert test. The Lambert bunny meets its goal
(and fails it with the light unshaded); the chrome sphere meets the glossy goal with the
light's peaks light-sampled (base/peaks.py) and fails it with the split-sum alone (one
Gaussian); the GGX bunny does not yet (HELD), though mirroring the ground the light lights
(base/shading.py's glossy bounce) took it from 24.8 to 15.7 %.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from envpaint.design import Design
from envpaint.materials.brdf import GGX, Lambert, Material
from envpaint.precompute.cache import ArrayCache
from envpaint.precompute.raycast import RayCaster
from envpaint.scene import Scene, SceneObject, default_scene
from tests.base.switches import switched

mi = pytest.importorskip("mitsuba")

from tests.reference import mitsuba_scene as ms  # noqa: E402  (needs mitsuba)
from tests.reference.test_mitsuba_forward import EYE, Comparison, compare  # noqa: E402
from tests.reference.test_mitsuba_path import EYES, MAX_DEPTH  # noqa: E402

pytestmark = pytest.mark.slow

WIDTH = 2048  # the export Mitsuba renders
PROBES = 160
SPP, REPEATS = 1024, 2  # path: 4 x SPP traces per repeat
GOAL = {"lambert": 0.02, "glossy": 0.05}
ROTATION = np.array([0.1, 0.8, 0.0])
NEAR = 0.12  # the highlight at the click: vertices this close to it (the bunny is 1 high)
LIGHT = {"shape": "rectangle", "size": 0.35, "aspect": 0.7, "rotation": 0.3,
         "softness": 0.02, "intensity": 20.0}


def sphere(material: Material) -> Scene:
    ball = trimesh.creation.icosphere(subdivisions=5)
    return Scene((SceneObject.from_mesh("ball", ball, material),))


SCENES = {
    "chrome sphere": lambda: sphere(GGX(alpha=0.05, kind="metal", specular=(1.0, 1.0, 1.0))),
    "ggx 0.1 bunny": lambda: default_scene(GGX(alpha=0.1, kind="metal",
                                               specular=(1.0, 1.0, 1.0)), ground_resolution=21),
    "lambert bunny": lambda: default_scene(Lambert((0.8, 0.8, 0.8)), ground_resolution=21),
}
CLICK = {"chrome sphere": np.array([0.35, 0.3, 1.0]), "ggx 0.1 bunny": np.array([0.0, 0.5, 0.3]),
         "lambert bunny": np.array([0.0, 0.5, 0.3])}


def seen(scene: Scene, eye: np.ndarray, obj: int = 0) -> np.ndarray:
    """The vertices of ``obj`` the eye sees (unoccluded, facing it: cos > 0.1)."""
    v, n = scene.vertices, scene.normals
    to_eye = eye - v
    dist = np.linalg.norm(to_eye, axis=1)
    u = to_eye / dist[:, None]
    hit = RayCaster(v, scene.faces).first_hit(np.tile(eye, (len(v), 1)), -u)
    keep = (np.sum(u * n, axis=1) > 0.1) & (hit["primID"] >= 0)
    keep &= (np.abs(hit["tfar"] - dist) < 1e-3) & (scene.vertex_object == obj)
    return np.flatnonzero(keep)


class Case:
    def __init__(self, name: str, cache: ArrayCache) -> None:
        self.name = name
        scene = SCENES[name]()
        bounces = 0 if name == "chrome sphere" else 3
        self.design = d = Design(scene, basis_size=162, samples=256, cache=cache,
                                 bounces=bounces)
        d.set_rotation(ROTATION)  # placed as it shows: kept at R^T in the environment
        self.click = d.nearest_vertex(CLICK[name])
        p, n = d.scene.vertices[self.click], d.scene.normals[self.click]
        self.light = d.placed_light("reflection", p, n, EYE, **LIGHT)
        d.add_light("key", self.light)
        self.grey = d.solver.prior.copy()
        d.set_prior(np.zeros_like(self.grey))
        self.alone = d.radiance(EYE)  # the light's own radiance
        d.set_prior(self.grey)
        self.image = d.environment(WIDTH)
        self.reference: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def highlight_error(self) -> tuple[float, float]:
        """Degrees between the light's centre and the highlight's centre: the mean mirror
        direction (2 (n.v) n - v) over the highlight near the click, weighted by the light's
        own radiance and integrated over the sphere of mirror directions (each face by the
        solid angle its corners' mirror directions span, so a flatter or more curved patch
        of surface does not count more)."""
        d = self.design
        ids = seen(d.scene, EYE)
        near = np.linalg.norm(d.scene.vertices[ids] - d.scene.vertices[self.click], axis=1)
        ids = ids[near < NEAR]  # the highlight at the click, not the light's other glints
        v = EYE - d.scene.vertices
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        n = d.scene.normals
        mirror = 2 * np.sum(n * v, axis=1, keepdims=True) * n - v
        w = self.alone.sum(axis=1)
        w = np.where(w > 0.1 * w[ids].max(), w, 0.0)  # the highlight, not the GGX tails
        inside = np.zeros(len(w), bool)
        inside[ids] = True
        faces = d.scene.faces[inside[d.scene.faces].all(axis=1)]
        m = mirror[faces]  # (f, 3 corners, 3)
        area = 0.5 * np.linalg.norm(np.cross(m[:, 1] - m[:, 0], m[:, 2] - m[:, 0]), axis=1)
        weight = area * w[faces].mean(axis=1)
        mean = (weight[:, None] * m.mean(axis=1)).sum(axis=0)
        mean /= np.linalg.norm(mean)
        centre = np.array(d.shown_lights()[0].centre)  # as it shows, world frame
        angle = math.degrees(math.acos(float(np.clip(mean @ centre, -1, 1))))
        plain = (w[ids, None] * mirror[ids]).sum(axis=0)  # per vertex, for comparison
        plain_angle = math.degrees(math.acos(float(np.clip(
            plain @ centre / np.linalg.norm(plain), -1, 1))))
        brightest = mirror[ids[np.argmax(w[ids])]]
        peak = math.degrees(math.acos(float(np.clip(brightest @ centre, -1, 1))))
        print(f"\n[highlight] {self.name}: its centre {angle:.3f} deg from the light's "
              f"({int((weight > 0).sum())} faces; the per-vertex mean {plain_angle:.2f} deg), "
              f"the brightest vertex {peak:.3f} deg")
        return angle, peak

    def measure(self, obj: int = 0) -> Comparison:
        d = self.design
        ours, theirs, errs = [], [], []
        for e, eye in enumerate((EYE, EYES[0])):
            ids = seen(d.scene, eye, obj)
            ids = np.sort(np.random.default_rng(e).choice(ids, min(PROBES, len(ids)),
                                                          replace=False))
            if e not in self.reference:
                mscene = ms.mitsuba_scene(d.scene, self.image)
                integrator = mi.load_dict({"type": "path", "max_depth": MAX_DEPTH})
                self.reference[e] = ms.trace_radiance(
                    mscene, integrator, ms.probe_rays(d.scene, ids, eye), spp=4 * SPP,
                    repeats=REPEATS)
            ours.append(d.radiance(eye, ids))
            theirs.append(self.reference[e][0])
            errs.append(self.reference[e][1])
        return compare(self.name, np.concatenate(ours), np.concatenate(theirs),
                       np.concatenate(errs))


_CASES: dict[str, Case] = {}


def _case(name: str, cache: ArrayCache) -> Case:
    if name not in _CASES:
        _CASES[name] = Case(name, cache)
    return _CASES[name]


@pytest.fixture
def case(request: pytest.FixtureRequest, ref_cache: ArrayCache) -> Case:
    return _case(request.param, ref_cache)


GLOSSY = ["chrome sphere", "ggx 0.1 bunny"]


@pytest.mark.parametrize("case", GLOSSY, indirect=True)
def test_the_highlight_lands_on_the_click(case: Case) -> None:
    """The brightest vertex near the click mirrors the light's centre within 1 degree, and
    on the sphere the highlight's centre too (measured 0.000 and 0.036 degrees; 45.6 when
    the light is placed without the rotation's R^T). On the bunny the centre is 5.0 degrees
    off (NEAR 0.12; 2.4-6.6 with other radii and light sizes), and as much when each vertex
    is weighted by the light's geometry alone (its radiance in the mirror direction, no
    shading): the bunny's mirror map is uneven around the click, so that centre measures
    its surface, not the light's placement or shading."""
    centre, peak = case.highlight_error()
    assert peak < 1.0
    if case.name == "chrome sphere":
        assert centre < 1.0


#: measured (mean, median, p90) with the light in the fixed layer, split-sum -> the peaks
#: light-sampled (base/peaks.py): the Lambert bunny 1.37, 0.35, 3.2 %; the chrome sphere
#: 5.36, 2.75, 12.9 % -> 3.56, 1.70, 10.1 %; the GGX 0.1 bunny 28.2, 20.6, 69.7 % -> 24.8,
#: 9.6, 68.4 % -> 15.7, 3.3, 58 % (bias -24 -> -14 %) with the layer's glossy bounce (a
#: blocked direction brings B's diffuse light at its hit: the bunny mirrors the lit ground).
#: Left: light that reaches the metal bunny from itself (glossy to glossy) and the ground's
#: light from the bunny's reflections (glossy to diffuse), neither carried. The bunny is
#: held at its measured level; its goal is a strict xfail.
HELD = {"ggx 0.1 bunny": 0.17}


def test_the_lambert_view_matches_mitsubas_render_of_the_export(vectorised: None,
                                                                ref_cache: ArrayCache) -> None:
    case = _case("lambert bunny", ref_cache)
    result = case.measure()
    assert result.mean <= GOAL["lambert"] and result.median <= GOAL["lambert"], str(result)


def test_the_lambert_goal_needs_the_lights_shading(vectorised: None, ref_cache: ArrayCache,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """The gate can fail: the same design shown without its fixed layer (the light not
    shaded, Design.fixed_at None) against the same render."""
    case = _case("lambert bunny", ref_cache)
    monkeypatch.setattr(Design, "fixed_at", lambda self, *args, **kwargs: None)
    result = case.measure()
    assert result.mean > GOAL["lambert"], f"{result} meets the goal without the light"


@pytest.mark.parametrize("case", [
    "chrome sphere",
    pytest.param("ggx 0.1 bunny", marks=pytest.mark.xfail(strict=True, reason=(
        "issue 14/15: 15.7 % mean (bias -14 %): the light reaching the metal bunny from "
        "itself (glossy to glossy) and the ground's light from its reflections are not "
        "carried")))], indirect=True)
def test_the_glossy_goal(vectorised: None, case: Case) -> None:
    result = case.measure()
    assert result.mean <= GOAL["glossy"], str(result)


def test_the_glossy_bunny_is_held_at_its_measured_error(vectorised: None,
                                                        ref_cache: ArrayCache,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """The gate can fail: without the layer's glossy bounce (shading.GLOSSY_BOUNCE off) the
    bunny mirrors a black ground (measured 24.8 %)."""
    case = _case("ggx 0.1 bunny", ref_cache)
    result = case.measure()
    assert result.mean <= HELD["ggx 0.1 bunny"], str(result)
    with switched(case.design, monkeypatch, GLOSSY_BOUNCE=False):
        unbounced = case.measure()
    assert unbounced.mean > HELD["ggx 0.1 bunny"], f"{unbounced} is held without the bounce"


@pytest.mark.parametrize("case", ["chrome sphere"], indirect=True)
def test_the_glossy_goal_needs_the_peaks(vectorised: None, case: Case,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """The gate can fail: the light not light-sampled (the split-sum alone of one Gaussian,
    shading.SAMPLED, MIXTURE and FILTERED off) against the same render (measured 5.36 %
    mean; 4.15 % with the lobe's mixture of Gaussians, whose tails reach the light, and
    3.85 % by filtered importance sampling of the map that holds the light)."""
    with switched(case.design, monkeypatch, SAMPLED=False, MIXTURE=False, FILTERED=False):
        result = case.measure()
    assert result.mean > GOAL["glossy"], f"{result} meets the goal without the peaks"
