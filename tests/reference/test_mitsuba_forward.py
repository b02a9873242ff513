"""envpaint's forward render against Mitsuba 3 (docs/solver.md, "How we know it is right").

The same meshes (our per-vertex normals), materials and exported lat-long raster are
rendered by Mitsuba's ``direct`` integrator, and its radiance is read at chosen vertices
by probe rays traced from the eye side. The lights are random and non-negative,
L = U(0, 1) on the 162 lobes: a smooth but rich environment.

Error measure: per vertex, |envpaint - mitsuba|_1 / |mitsuba|_1 over RGB; the checks bound
the mean over the vertices. Mitsuba's own noise (reported as ``noise``, the mean relative
standard error) counts against envpaint, so the bounds are slightly conservative.
Run with ``pytest -s`` to see the measured errors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from envpaint.design import Design
from envpaint.materials.brdf import GGX, Lambert
from envpaint.materials.tables import clamped_cosine
from envpaint.maths.sphere import equirect_directions
from envpaint.precompute.cache import ArrayCache
from envpaint.precompute.raycast import RayCaster
from envpaint.scene import Scene, default_scene

mi = pytest.importorskip("mitsuba")

from tests.reference import mitsuba_scene as ms  # noqa: E402  (needs mitsuba)

pytestmark = pytest.mark.slow

EYE = np.array([0.0, 1.2, 3.2])
LOOK_AT = np.array([0.0, 0.45, 0.0])
HALF_FOV = np.radians(35.0)
N_PROBES = 600  # vertices per check (>= 500 asked)
RASTER_WIDTH = 2048  # 2048 x 1024; at 4096 Mitsuba's values change by < 1e-4 (relative)
SPP, REPEATS = 4096, 2  # per ray: 2 x 4096 traces of 1 emitter + 1 BSDF sample (MIS)

TOL_LAMBERT = 0.02
TOL_GGX = 0.05


# -- fixtures ------------------------------------------------------------------------------
def _design(scene: Scene, cache: ArrayCache, lights: np.ndarray) -> Design:
    d = Design(scene, basis_size=162, samples=256, cache=cache, bounces=0)  # as `direct`
    d.coefficients = lights
    return d


@pytest.fixture(scope="module")
def lambert(ref_cache: ArrayCache, lights: np.ndarray) -> Design:
    return _design(default_scene(Lambert((0.8, 0.8, 0.8))), ref_cache, lights)


@pytest.fixture(scope="module")
def ggx(ref_cache: ArrayCache, lights: np.ndarray) -> Design:
    metal = GGX(alpha=0.3, kind="metal", specular=(1.0, 1.0, 1.0))
    return _design(default_scene(metal), ref_cache, lights)


@pytest.fixture(scope="module")
def environment(lambert: Design) -> np.ndarray:
    img = lambert.environment(RASTER_WIDTH)
    assert img.shape == (RASTER_WIDTH // 2, RASTER_WIDTH, 3)
    assert np.isfinite(img).all() and img.min() >= 0.0
    return img


def visible_vertices(scene: Scene, eye: np.ndarray, *, min_cos: float = 0.1) -> np.ndarray:
    """Vertices in the view cone, front-facing (cos > min_cos) and unoccluded from ``eye``.

    Grazing vertices (cos <= 0.1, beyond 84 degrees) are left out: there, a point 2% of an
    edge into a face already sees a different normal and view angle than the vertex.
    """
    v, n = scene.vertices, scene.normals
    to_eye = eye - v
    dist = np.linalg.norm(to_eye, axis=1)
    u = to_eye / dist[:, None]
    view = (LOOK_AT - eye) / np.linalg.norm(LOOK_AT - eye)
    in_cone = -u @ view > np.cos(HALF_FOV)
    front = np.sum(u * n, axis=1) > min_cos
    hit = RayCaster(v, scene.faces).first_hit(np.tile(eye, (len(v), 1)), -u)
    unoccluded = (hit["primID"] >= 0) & (np.abs(hit["tfar"] - dist) < 1e-3)
    return np.flatnonzero(in_cone & front & unoccluded)


def _pick(ids: np.ndarray, seed: int) -> np.ndarray:
    assert len(ids) >= N_PROBES, f"only {len(ids)} candidate vertices"
    return np.sort(np.random.default_rng(seed).choice(ids, N_PROBES, replace=False))


@pytest.fixture(scope="module")
def bunny_ids(lambert: Design) -> np.ndarray:
    scene = lambert.scene
    ids = visible_vertices(scene, EYE)
    return _pick(ids[scene.vertex_object[ids] == 0], seed=1)


@pytest.fixture(scope="module")
def ground_ids(lambert: Design) -> np.ndarray:
    """Visible ground vertices that the bunny shadows: more than 3% of their cosine-weighted
    unit environment blocked (by envpaint's D, used here only to choose them)."""
    scene, transfer = lambert.scene, lambert.transfer
    ids = visible_vertices(scene, EYE)
    ids = ids[scene.vertex_object[ids] == 1]
    c = clamped_cosine(transfer.basis.sharpness, scene.normals[ids] @ transfer.basis.centres.T)
    seen = transfer.diffuse[ids].sum(axis=1) / c.sum(axis=1)
    return _pick(ids[seen < 0.97], seed=2)


# -- measuring -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Comparison:
    name: str
    count: int
    mean: float  # mean over vertices of |a - b|_1 / |b|_1
    median: float
    p90: float
    bias: float  # mean signed (sum a - sum b) / sum b: > 0 where envpaint is brighter
    noise: float  # mean relative standard error of Mitsuba's estimate

    def __str__(self) -> str:
        return (f"{self.name}: mean relative error {100 * self.mean:.2f}% over {self.count} "
                f"vertices (median {100 * self.median:.2f}%, p90 {100 * self.p90:.2f}%, "
                f"bias {100 * self.bias:+.2f}%, Mitsuba noise {100 * self.noise:.2f}%)")


def compare(name: str, ours: np.ndarray, theirs: np.ndarray, stderr: np.ndarray) -> Comparison:
    assert np.isfinite(ours).all() and np.isfinite(theirs).all()
    ref = theirs.sum(axis=1)
    assert (ref > 0).all(), "Mitsuba returned black vertices"
    rel = np.abs(ours - theirs).sum(axis=1) / ref
    result = Comparison(name, len(rel), float(rel.mean()), float(np.median(rel)),
                        float(np.quantile(rel, 0.9)),
                        float(np.mean((ours.sum(axis=1) - ref) / ref)),
                        float(np.mean(stderr.sum(axis=1) / ref)))
    print(f"\n[mitsuba] {result}")
    return result


def mitsuba_radiance(scene: Scene, image: np.ndarray, ids: np.ndarray, *, spp: int = SPP,
                     repeats: int = REPEATS) -> tuple[np.ndarray, np.ndarray]:
    """Mitsuba's radiance (m, 3) towards EYE at vertices ``ids`` and its standard error."""
    mscene = ms.mitsuba_scene(scene, image)
    rays = ms.probe_rays(scene, ids, EYE)
    hit = ms.hit_distances(mscene, rays)
    missed = np.abs(hit - rays.offset) > 1e-2 * rays.offset
    assert not missed.any(), f"{missed.sum()} probe rays did not hit their target face"
    integrator = ms.direct_integrator(emitter_samples=1, bsdf_samples=1)
    return ms.trace_radiance(mscene, integrator, rays, spp=spp, repeats=repeats)


# -- the raster and the meshes Mitsuba sees --------------------------------------------------
def test_mitsuba_reads_the_raster_in_envpaints_layout(variant: str) -> None:
    """At the direction envpaint gives pixel (j, i), Mitsuba's envmap returns that pixel.

    A random raster, so a half-texel or one-pixel shift, or a flip, gives a large error.
    Rows 0 and H-1 are the poles (one direction each) and are left out.
    """
    h, w = 16, 32
    img = np.random.default_rng(5).uniform(0.0, 1.0, (h, w, 3)).astype(np.float32)
    emitter = mi.load_dict(ms.envmap_emitter(img))
    dirs = equirect_directions(w, h)[1:-1].reshape(-1, 3)
    seen = ms.emitter_radiance(emitter, dirs)
    err = np.abs(seen - img[1:-1].reshape(-1, 3)).max()
    assert err < 1e-5, f"Mitsuba does not read envpaint's layout: max |diff| {err:.3g}"


def test_meshes_carry_our_normals_and_probes_hit_their_faces(variant: str,
                                                             lambert: Design) -> None:
    scene = lambert.scene
    for obj in scene.objects:
        n = ms.mesh_normals(ms.mitsuba_mesh(obj))
        assert np.abs(n - obj.normals).max() < 1e-6, obj.name
    mscene = ms.mitsuba_scene(scene, np.ones((8, 16, 3)))
    ids = visible_vertices(scene, EYE)
    rays = ms.probe_rays(scene, ids, EYE)
    hit = ms.hit_distances(mscene, rays)
    assert np.abs(hit - rays.offset).max() < 1e-2 * rays.offset


# -- forward comparisons ---------------------------------------------------------------------
def test_lambert_bunny_matches_mitsuba(vectorised: None, lambert: Design,
                                       environment: np.ndarray, bunny_ids: np.ndarray) -> None:
    theirs, err = mitsuba_radiance(lambert.scene, environment, bunny_ids)
    result = compare("Lambert bunny", lambert.radiance(EYE, bunny_ids), theirs, err)
    assert result.mean <= TOL_LAMBERT, str(result)


def test_ground_shadow_matches_mitsuba(vectorised: None, lambert: Design,
                                       environment: np.ndarray, ground_ids: np.ndarray) -> None:
    theirs, err = mitsuba_radiance(lambert.scene, environment, ground_ids)
    result = compare("ground in the bunny's shadow", lambert.radiance(EYE, ground_ids),
                     theirs, err)
    assert result.mean <= TOL_LAMBERT, str(result)


def test_ggx_metal_bunny_matches_mitsuba(vectorised: None, ggx: Design,
                                         environment: np.ndarray, bunny_ids: np.ndarray) -> None:
    """The glossy transfer T' ~ (D / C) B (docs/solver.md, "Transfer") against the exact integral.

    The test below without the ground and the Lambert checks isolate the glossy tables,
    the BRDF and D; this one adds the ground, which cuts the mirror directions of the
    bunny's sides (the eye is above, looking down).
    """
    theirs, err = mitsuba_radiance(ggx.scene, environment, bunny_ids)
    result = compare("GGX metal bunny (alpha 0.3, F0 1)", ggx.radiance(EYE, bunny_ids),
                     theirs, err)
    assert result.mean <= TOL_GGX, str(result)


def test_ggx_metal_bunny_without_ground_matches_mitsuba(
        vectorised: None, ggx: Design, ref_cache: ArrayCache, lights: np.ndarray,
        environment: np.ndarray, bunny_ids: np.ndarray) -> None:
    """The same vertices with only the bunny's self-occlusion: this separates the glossy
    tables and BRDF (checked here) from occlusion by a large occluder (the ground)."""
    alone = _design(Scene((ggx.scene.objects[0],)), ref_cache, lights)
    theirs, err = mitsuba_radiance(alone.scene, environment, bunny_ids)
    result = compare("GGX metal bunny, no ground", alone.radiance(EYE, bunny_ids), theirs, err)
    assert result.mean <= TOL_GGX, str(result)


@pytest.mark.parametrize("wrong", ["mirrored in u", "rolled a quarter turn"])
def test_comparison_catches_a_wrong_raster_layout(vectorised: None, lambert: Design,
                                                  environment: np.ndarray,
                                                  bunny_ids: np.ndarray, wrong: str) -> None:
    """The Lambert check has the power to fail: a mis-oriented export breaks it."""
    if wrong == "mirrored in u":
        image = environment[:, ::-1]
    else:
        image = np.roll(environment, environment.shape[1] // 4, axis=1)
    theirs, err = mitsuba_radiance(lambert.scene, image, bunny_ids, spp=1024)
    result = compare(f"Lambert bunny, raster {wrong}", lambert.radiance(EYE, bunny_ids),
                     theirs, err)
    assert result.mean > TOL_LAMBERT, str(result)
