"""envpaint with interreflection against Mitsuba 3's ``path`` integrator (max_depth 8).

Artists render the exported map in a path tracer, so the view should agree with one: the
interreflected transfer (precompute/bounce.py) against ``path`` on the default scene, a
Lambert and a glossy (GGX metal, alpha 0.3) bunny on the 0.8 ground, lit by the exported
raster of random lights U(0, 1) on the 162 lobes. The vertices are seen from two eyes that
no other test uses (held-out views) and read by probe rays as in test_mitsuba_forward.py.

Error measure per vertex: |envpaint - mitsuba|_1 / |mitsuba|_1 over RGB; the checks bound
its median and p90 per material. The same checks fail at bounces=0 (the direct transfer,
a median 24 % too dark on the Lambert bunny): ``test_direct_transfer_fails_the_path_checks``.
Run with ``pytest -s`` to see the measured errors.
"""

from __future__ import annotations

import numpy as np
import pytest

from envpaint.design import Design
from envpaint.materials.brdf import GGX, Lambert
from envpaint.precompute.cache import ArrayCache
from envpaint.precompute.raycast import RayCaster
from envpaint.scene import Scene, default_scene

mi = pytest.importorskip("mitsuba")

from tests.reference import mitsuba_scene as ms  # noqa: E402  (needs mitsuba)
from tests.reference.test_mitsuba_forward import Comparison, compare  # noqa: E402

pytestmark = pytest.mark.slow

#: held-out views: behind the bunny on its right, and high on its left
EYES = (np.array([2.6, 1.0, -1.8]), np.array([-2.4, 2.2, 1.6]))
LOOK_AT = np.array([0.0, 0.45, 0.0])
PROBES = 160  # per material and eye
SPP, REPEATS = 1024, 2
MAX_DEPTH = 8
RASTER_WIDTH = 2048

#: goals per material: (median, p90) of the relative error. Measured at 3 bounces: Lambert
#: bunny 0.25 % / 0.9 %, ground 0.2 % / 0.7 %, metal bunny 2.6 % / 36 % (its reflection of
#: itself, glossy to glossy, is not carried), ground under it 5.4 % / 17 % (the light the
#: metal sends to the ground, glossy to diffuse, is not carried: the same at bounces=0).
GOALS = {"Lambert bunny": (0.02, 0.04), "ground": (0.02, 0.04),
         "GGX metal bunny": (0.05, 0.40), "ground under the metal bunny": (0.07, 0.20)}


def design(material, cache: ArrayCache, lights: np.ndarray, bounces: int | None) -> Design:
    options = {} if bounces is None else {"bounces": bounces}
    d = Design(default_scene(material), basis_size=162, samples=256, cache=cache, **options)
    d.coefficients = lights
    return d


def metal() -> GGX:
    return GGX(alpha=0.3, kind="metal", specular=(1.0, 1.0, 1.0))


def seen_from(scene: Scene, eye: np.ndarray, obj: int, count: int, seed: int) -> np.ndarray:
    """``count`` vertices of object ``obj`` in the eye's 35-degree cone, facing it
    (cos > 0.1) and unoccluded; ground vertices within 1.2 of the bunny (its bounce)."""
    v, n = scene.vertices, scene.normals
    to_eye = eye - v
    dist = np.linalg.norm(to_eye, axis=1)
    u = to_eye / dist[:, None]
    view = (LOOK_AT - eye) / np.linalg.norm(LOOK_AT - eye)
    keep = (-u @ view > np.cos(np.radians(35))) & (np.sum(u * n, axis=1) > 0.1)
    hit = RayCaster(v, scene.faces).first_hit(np.tile(eye, (len(v), 1)), -u)
    keep &= (hit["primID"] >= 0) & (np.abs(hit["tfar"] - dist) < 1e-3)
    keep &= scene.vertex_object == obj
    if scene.objects[obj].ground:
        keep &= np.linalg.norm(v[:, [0, 2]] - LOOK_AT[[0, 2]], axis=1) < 1.2
    ids = np.flatnonzero(keep)
    assert len(ids) >= count, f"only {len(ids)} candidate vertices"
    return np.sort(np.random.default_rng(seed).choice(ids, count, replace=False))


def path_radiance(scene: Scene, image: np.ndarray, ids: np.ndarray, eye: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Mitsuba ``path``'s radiance (m, 3) towards ``eye`` at vertices ``ids``, its std error."""
    mscene = ms.mitsuba_scene(scene, image)
    rays = ms.probe_rays(scene, ids, eye)
    integrator = mi.load_dict({"type": "path", "max_depth": MAX_DEPTH})
    return ms.trace_radiance(mscene, integrator, rays, spp=SPP, repeats=REPEATS)


def measure(d: Design, image: np.ndarray, obj: int, name: str,
            reference: dict[str, tuple]) -> Comparison:
    """envpaint against ``path`` on object ``obj`` from both eyes; Mitsuba's values are
    kept in ``reference`` by case (the name before any comma), so the bounces=0 check
    reuses them."""
    ours, theirs, errs = [], [], []
    case = name.split(",")[0]
    for e, eye in enumerate(EYES):
        ids = seen_from(d.scene, eye, obj, PROBES, seed=10 * e + obj)
        if (case, e) not in reference:
            reference[case, e] = path_radiance(d.scene, image, ids, eye)
        ours.append(d.radiance(eye, ids))
        theirs.append(reference[case, e][0])
        errs.append(reference[case, e][1])
    return compare(name, np.concatenate(ours), np.concatenate(theirs), np.concatenate(errs))


def meets(result: Comparison) -> bool:
    median, p90 = GOALS[result.name.split(",")[0]]
    return result.median <= median and result.p90 <= p90


# -- fixtures ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def environment(ref_cache: ArrayCache, lights: np.ndarray) -> np.ndarray:
    return design(Lambert((0.8, 0.8, 0.8)), ref_cache, lights, 0).environment(RASTER_WIDTH)


@pytest.fixture(scope="module")
def reference() -> dict[str, tuple]:
    return {}


CASES = [("Lambert bunny", Lambert((0.8, 0.8, 0.8)), 0), ("ground", Lambert((0.8, 0.8, 0.8)), 1),
         ("GGX metal bunny", metal(), 0), ("ground under the metal bunny", metal(), 1)]


@pytest.mark.parametrize(("name", "material", "obj"), CASES, ids=[c[0] for c in CASES])
def test_interreflected_view_matches_path(vectorised: None, ref_cache: ArrayCache,
                                          lights: np.ndarray, environment: np.ndarray,
                                          reference: dict, name: str, material, obj: int) -> None:
    result = measure(design(material, ref_cache, lights, None), environment, obj, name,
                     reference)
    assert meets(result), f"{result}; goal (median, p90) {GOALS[name]}"


# the ground under the metal bunny gets no bounce from it (glossy to diffuse): no check
@pytest.mark.parametrize(("name", "material", "obj"), CASES[:3], ids=[c[0] for c in CASES[:3]])
def test_direct_transfer_fails_the_path_checks(vectorised: None, ref_cache: ArrayCache,
                                               lights: np.ndarray, environment: np.ndarray,
                                               reference: dict, name: str, material,
                                               obj: int) -> None:
    """The checks above have the power to fail: without the bounce they do."""
    result = measure(design(material, ref_cache, lights, 0), environment, obj, name,
                     reference)
    assert not meets(result), f"{result} meets the path goals without interreflection"
    assert result.bias < 0, "the direct transfer should be too dark"
