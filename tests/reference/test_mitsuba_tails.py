"""Visibility in the tails: envpaint's direct transfer against Mitsuba 3 ``direct`` on a
scene no other test or tuning used (a torus, a sphere and a box on the ground, 38k
vertices), at the default 256 visibility samples per vertex.

The means were within goal long before these checks (Lambert 2 %, GGX 4 %); what they
guard is the worst vertices: the contact shadows, the torus's hole, the box's foot, and
glossy receivers whose reflection points into the ground or another object. Per material
they bound the p95 of the per-vertex relative error |envpaint - mitsuba|_1 / |mitsuba|_1
and the bias (mean signed (sum ours - sum theirs) / sum theirs), both seen from two eyes.
Lambert: everything Lambert 0.8. GGX: the three objects GGX metal alpha 0.25 (Mitsuba's
``roughconductor``, F = 1), the ground Lambert 0.8. Run with ``pytest -s`` for the errors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
import trimesh

from envpaint.design import Design
from envpaint.materials.brdf import GGX, Lambert, Material
from envpaint.materials.tables import clamped_cosine
from envpaint.maths.srbf import SRBFBasis
from envpaint.precompute.cache import ArrayCache
from envpaint.precompute.pipeline import precompute
from envpaint.precompute.raycast import RayCaster
from envpaint.scene import Scene, SceneObject, ground_plane

mi = pytest.importorskip("mitsuba")

from tests.reference import mitsuba_scene as ms  # noqa: E402  (needs mitsuba)

pytestmark = pytest.mark.slow

EYES = (np.array([1.6, 1.5, 2.4]), np.array([-2.2, 1.1, -1.3]))
LOOK_AT = np.array([0.0, 0.2, 0.0])
PROBES = 300  # per eye and material
SPP, REPEATS = 4096, 2
RASTER_WIDTH = 2048
SAMPLES = 256  # the default visibility samples per hemisphere

#: goals per material: (p95, |bias|) of the relative error (issue 13)
GOALS = {"Lambert": (0.04, 0.01), "GGX metal": (0.08, 0.01)}


def flat_box(size: float, n: int) -> trimesh.Trimesh:
    """A cube of side ``size`` centred at 0, each face an n x n grid of its own vertices
    (flat normals, sharp edges), wound outwards."""
    t = np.linspace(-0.5, 0.5, n)
    a, b = (x.ravel() for x in np.meshgrid(t, t, indexing="ij"))
    i = np.arange(n - 1)
    q = (i[:, None] * n + i[None, :]).ravel()
    grid = np.concatenate([np.stack([q, q + n, q + 1], 1), np.stack([q + 1, q + n, q + n + 1], 1)])
    points, faces = [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            p = np.zeros((n * n, 3))
            p[:, axis], p[:, (axis + 1) % 3], p[:, (axis + 2) % 3] = 0.5 * sign, a, b
            f = grid
            normal = np.cross(p[f[0, 1]] - p[f[0, 0]], p[f[0, 2]] - p[f[0, 0]])
            if normal[axis] * sign < 0:
                f = f[:, ::-1]
            faces.append(f + sum(len(x) for x in points))
            points.append(p)
    return trimesh.Trimesh(np.concatenate(points) * size, np.concatenate(faces), process=False)


def placed(mesh: trimesh.Trimesh, angle: float, offset: tuple[float, float, float]
           ) -> trimesh.Trimesh:
    mesh = mesh.copy()
    mesh.apply_transform(trimesh.transformations.rotation_matrix(angle, [0, 1, 0]))
    mesh.apply_translation(offset)
    return mesh


def unseen_scene(material: Material) -> Scene:
    """The torus lying flat, the sphere and the turned box on a 4 x 4 Lambert 0.8 ground."""
    torus = trimesh.creation.torus(0.45, 0.15, major_sections=128, minor_sections=80)
    torus.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    objects = [
        SceneObject.from_mesh("torus", placed(torus, 0.0, (0.75, 0.15, 0.35)), material),
        SceneObject.from_mesh("sphere", placed(trimesh.creation.icosphere(5, radius=0.35),
                                               0.0, (-0.85, 0.35, 0.25)), material),
        SceneObject.from_mesh("box", placed(flat_box(0.55, 36), 0.5, (0.0, 0.275, -0.8)),
                              material),
    ]
    ground = ground_plane(objects, size=4.0, resolution=101, material=Lambert((0.8, 0.8, 0.8)))
    return Scene((*objects, ground))


def seen_from(scene: Scene, eye: np.ndarray, count: int, seed: int, *, ground: bool,
              shadowed: np.ndarray | None = None) -> np.ndarray:
    """``count`` vertices facing ``eye`` (cos > 0.1) and unoccluded from it: the objects',
    and where ``ground`` also the ground's within 0.9 (across) of an object's centre."""
    v, n = scene.vertices, scene.normals
    to_eye = eye - v
    dist = np.linalg.norm(to_eye, axis=1)
    u = to_eye / dist[:, None]
    keep = np.sum(u * n, axis=1) > 0.1
    hit = RayCaster(v, scene.faces).first_hit(np.tile(eye, (len(v), 1)), -u)
    keep &= (hit["primID"] >= 0) & (np.abs(hit["tfar"] - dist) < 1e-3)
    centres = np.array([o.vertices.mean(axis=0) for o in scene.objects if not o.ground])
    across = np.linalg.norm(v[:, None, [0, 2]] - centres[None, :, [0, 2]], axis=2).min(axis=1)
    on_ground = np.array([o.ground for o in scene.objects])[scene.vertex_object]
    keep &= ~on_ground | (ground & (across < 0.9))
    if shadowed is not None:
        keep &= shadowed
    ids = np.flatnonzero(keep)
    assert len(ids) >= count, f"only {len(ids)} candidate vertices"
    return np.sort(np.random.default_rng(seed).choice(ids, count, replace=False))


def direct_radiance(scene: Scene, image: np.ndarray, ids: np.ndarray, eye: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Mitsuba ``direct``'s radiance (m, 3) towards ``eye`` at vertices ``ids``, its error."""
    mscene = ms.mitsuba_scene(scene, image)
    rays = ms.probe_rays(scene, ids, eye)
    hit = ms.hit_distances(mscene, rays)
    missed = np.abs(hit - rays.offset) > 1e-2 * rays.offset
    assert not missed.any(), f"{missed.sum()} probe rays did not hit their target face"
    integrator = ms.direct_integrator(emitter_samples=1, bsdf_samples=1)
    return ms.trace_radiance(mscene, integrator, rays, spp=SPP, repeats=REPEATS)


MATERIALS = {"Lambert": Lambert((0.8, 0.8, 0.8)),
             "GGX metal": GGX(alpha=0.25, kind="metal", specular=(1.0, 1.0, 1.0))}


@dataclass(frozen=True)
class Tails:
    name: str
    count: int
    median: float
    p95: float
    bias: float  # mean of (sum ours - sum theirs) / sum theirs: > 0 where envpaint is brighter
    noise: float  # p95 of Mitsuba's relative standard error

    def __str__(self) -> str:
        return (f"{self.name}: over {self.count} vertices median {100 * self.median:.2f}%, "
                f"p95 {100 * self.p95:.2f}%, bias {100 * self.bias:+.2f}% "
                f"(Mitsuba noise p95 {100 * self.noise:.2f}%)")


def tails(name: str, ours: np.ndarray, theirs: np.ndarray, stderr: np.ndarray) -> Tails:
    assert np.isfinite(ours).all() and np.isfinite(theirs).all()
    ref = theirs.sum(axis=1)
    assert (ref > 0).all(), "Mitsuba returned black vertices"
    rel = np.abs(ours - theirs).sum(axis=1) / ref
    result = Tails(name, len(rel), float(np.median(rel)), float(np.quantile(rel, 0.95)),
                   float(np.mean((ours.sum(axis=1) - ref) / ref)),
                   float(np.quantile(stderr.sum(axis=1) / ref, 0.95)))
    print(f"\n[mitsuba] {result}")
    return result


def probes(name: str) -> tuple[Scene, list[np.ndarray]]:
    """The scene of material ``name`` and its probed vertices per eye."""
    scene = unseen_scene(MATERIALS[name])
    lambert = name == "Lambert"
    mask = shadowed(scene) if lambert else None
    return scene, [seen_from(scene, eye, PROBES, seed=e, ground=lambert, shadowed=mask)
                   for e, eye in enumerate(EYES)]


def shadowed(scene: Scene, *, samples: int = 64) -> np.ndarray:
    """(N,) True where more than a fifth of the cosine-weighted sky is blocked, by a
    coarse transfer of its own (64 samples): the contact shadows, the hole, the feet."""
    basis = SRBFBasis.icosahedral(162)
    d = precompute(scene, basis, samples=samples, bounces=0).diffuse
    c = clamped_cosine(basis.sharpness, scene.normals @ basis.centres.T)
    return d.sum(axis=1) < 0.8 * c.sum(axis=1)


def envpaint_radiance(scene: Scene, ids: list[np.ndarray], cache: ArrayCache,
                      lights: np.ndarray, samples: int = SAMPLES) -> np.ndarray:
    d = Design(scene, basis_size=162, samples=samples, cache=cache, bounces=0)  # as `direct`
    d.coefficients = lights
    return np.concatenate([d.radiance(eye, i) for eye, i in zip(EYES, ids, strict=True)])


def mitsuba_radiance(scene: Scene, ids: list[np.ndarray], image: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    parts = [direct_radiance(scene, image, i, eye) for eye, i in zip(EYES, ids, strict=True)]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


@pytest.fixture(scope="module")
def environment(ref_cache: ArrayCache, lights: np.ndarray) -> np.ndarray:
    d = Design(unseen_scene(MATERIALS["Lambert"]), basis_size=162, samples=16, cache=ref_cache,
               bounces=0)
    d.coefficients = lights
    return d.environment(RASTER_WIDTH)


@pytest.mark.parametrize("name", list(MATERIALS))
def test_tails_match_mitsuba_direct(vectorised: None, ref_cache: ArrayCache,
                                    lights: np.ndarray, environment: np.ndarray,
                                    name: str) -> None:
    scene, ids = probes(name)
    theirs, err = mitsuba_radiance(scene, ids, environment)
    result = tails(name, envpaint_radiance(scene, ids, ref_cache, lights), theirs, err)
    p95, bias = GOALS[name]
    assert result.p95 <= p95 and abs(result.bias) <= bias, f"{result}; goal p95 {p95}, bias {bias}"
