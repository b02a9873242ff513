"""Precompute: D against a brute-force ray-triangle reference, and the on-disk cache."""

import numpy as np
import pytest
import trimesh

from envpaint.errors import CacheError
from envpaint.materials.brdf import Lambert
from envpaint.maths.sphere import tangent_frames
from envpaint.maths.srbf import SRBFBasis
from envpaint.precompute.cache import ArrayCache, decode, encode
from envpaint.precompute.diffuse import diffuse_transfer
from envpaint.scene import Scene, SceneObject, ground_plane
from tests.tolerance import close, exact


def small_scene() -> Scene:
    box = trimesh.creation.box((0.6, 0.6, 0.6))
    box.apply_translation([0, 0.3, 0])
    box = trimesh.Trimesh(*trimesh.remesh.subdivide(box.vertices, box.faces))
    obj = SceneObject.from_mesh("box", box, Lambert())
    ground = ground_plane([obj], size=2.0, resolution=9, material=Lambert())
    return Scene((obj, ground))


def moller_trumbore_occluded(origin, dirs, tris) -> np.ndarray:
    """Pure numpy: does each ray (origin, dir) hit any triangle (t > 1e-6)?"""
    v0, e1, e2 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    p = np.cross(dirs[:, None, :], e2[None])
    det = np.einsum("tk,rtk->rt", e1, p)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1), 0)
    s = origin - v0
    u = np.einsum("tk,rtk->rt", s, p) * inv
    q = np.cross(s, e1)
    v = np.einsum("rk,tk->rt", dirs, q) * inv
    t = np.einsum("tk,tk->t", e2, q)[None] * inv
    return (ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-6)).any(axis=1)


def test_diffuse_transfer_matches_brute_force():
    scene = small_scene()
    basis = SRBFBasis.icosahedral(162)
    d = diffuse_transfer(scene, basis, samples=2048, threads=2)
    rng = np.random.default_rng(0)
    picks = rng.choice(scene.n_vertices, 12, replace=False)
    tris = scene.vertices[scene.faces]
    k = 20000
    for i in picks:
        n = scene.normals[i]
        t, b = tangent_frames(n[None])
        # uniform hemisphere directions, independent of envpaint's Fibonacci set
        z = rng.uniform(0, 1, k)
        phi = rng.uniform(0, 2 * np.pi, k)
        r = np.sqrt(1 - z * z)
        dirs = (r * np.cos(phi))[:, None] * t + (r * np.sin(phi))[:, None] * b + z[:, None] * n
        origin = scene.vertices[i] + 1e-4 * scene.extent * n
        visible = ~moller_trumbore_occluded(origin, dirs, tris)
        samples = 2 * np.pi * basis.evaluate(dirs) * (visible * z)[:, None]  # (k, n)
        ref = samples.mean(axis=0)
        sigma = samples.std(axis=0) / np.sqrt(k)  # the reference's own Monte Carlo error
        # 4 sigma of the reference's noise, plus 2e-3 for envpaint's 4096-point quadrature
        assert (np.abs(d[i] - ref) < 4 * sigma + 2e-3).all(), (i, np.abs(d[i] - ref).max())
        assert abs(d[i].sum() / ref.sum() - 1) < 0.01, (i, d[i].sum(), ref.sum())


def test_unoccluded_vertex_gets_exact_transfer():
    from envpaint.materials.tables import clamped_cosine

    anchor = SceneObject("a", np.zeros((3, 3)), np.zeros((0, 3), np.int64),
                         np.tile([0, 1.0, 0], (3, 1)), Lambert())
    plane = Scene((ground_plane([anchor], size=1.0, resolution=3, material=Lambert()),))
    basis = SRBFBasis.icosahedral(162)
    d = diffuse_transfer(plane, basis, samples=64)
    exact = clamped_cosine(basis.sharpness, plane.normals @ basis.centres.T)
    close(d, exact, rtol=1e-5, atol=1e-7)


def test_cache_round_trip_and_corruption(tmp_path):
    cache = ArrayCache(tmp_path)
    a = np.random.default_rng(1).normal(size=(50, 7)).astype(np.float32)
    cache.put("k", a)
    exact(cache.get("k"), a)
    raw = cache.path("k").read_bytes()
    for broken in (raw[:-3], raw[:40], b"junk" + raw, raw[:-1] + bytes([raw[-1] ^ 1])):
        with pytest.raises(CacheError):
            decode(broken)
        cache.path("k").write_bytes(broken)
        assert cache.get("k") is None  # a bad entry is a miss, not a crash
    assert decode(encode(a)).dtype == np.float32


def test_precompute_is_cached_by_content(tmp_path, monkeypatch):
    from envpaint.precompute import pipeline

    scene, basis = small_scene(), SRBFBasis.icosahedral(162)
    cache = ArrayCache(tmp_path)
    calls = []
    real = pipeline.transfer_hits_and_bounce
    monkeypatch.setattr(pipeline, "transfer_hits_and_bounce",
                        lambda *a, **k: calls.append(1) or real(*a, **k))
    first = pipeline.precompute(scene, basis, samples=64, cache=cache)
    second = pipeline.precompute(small_scene(), basis, samples=64, cache=cache)
    assert len(calls) == 1
    exact(first.diffuse, second.diffuse)
    exact(first.blocked, second.blocked)
    pipeline.precompute(scene, basis, samples=128, cache=cache)  # other settings: a miss
    assert len(calls) == 2


# -- interreflection (precompute/bounce.py) -------------------------------------------------
def moller_trumbore_first(origin, dirs, tris) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pure numpy nearest hits: triangle (-1 where none) and barycentrics u, v per ray."""
    v0, e1, e2 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    p = np.cross(dirs[:, None, :], e2[None])
    det = np.einsum("tk,rtk->rt", e1, p)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1), 0)
    s = origin - v0
    u = np.einsum("tk,rtk->rt", s, p) * inv
    q = np.cross(s, e1)
    v = np.einsum("rk,tk->rt", dirs, q) * inv
    t = np.einsum("tk,tk->t", e2, q)[None] * inv
    valid = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-6)
    t = np.where(valid, t, np.inf)
    best = t.argmin(axis=1)
    rows = np.arange(len(dirs))
    return np.where(np.isfinite(t[rows, best]), best, -1), u[rows, best], v[rows, best]


def test_bounce_rows_built_in_the_ray_loop_equal_those_from_stored_hits():
    """The precompute's S (rows built per chunk from Embree's hits and Ng) is the one a
    cached transfer rebuilds from its stored hits (bounce_matrix)."""
    from envpaint.maths.sphere import fibonacci_sphere
    from envpaint.precompute.bounce import bounce_matrix
    from envpaint.precompute.diffuse import transfer_hits_and_bounce

    scene, basis = small_scene(), SRBFBasis.icosahedral(42)
    _, bits, hits, s = transfer_hits_and_bounce(scene, basis, samples=128, chunk=700)
    assert hits is not None and s is not None and s.nnz > 1000
    rebuilt = bounce_matrix(scene, bits, hits, fibonacci_sphere(256))
    difference = abs(s - rebuilt).max()
    assert difference <= 1e-6 * abs(s).max(), difference


def test_first_bounce_matches_brute_force():
    """D_1 = S diag(rho / pi) D_0 against a Monte Carlo integral of the light the hit points
    send back: rho / pi times D_0 interpolated at the hit, one-sided, over the hemisphere."""
    from envpaint.maths.sphere import fibonacci_sphere
    from envpaint.precompute.bounce import bounce_matrix
    from envpaint.precompute.diffuse import transfer_and_hits

    scene, basis = small_scene(), SRBFBasis.icosahedral(162)
    d0, bits, hits = transfer_and_hits(scene, basis, samples=2048, threads=2)
    s = bounce_matrix(scene, bits, hits, fibonacci_sphere(4096))
    d1 = s @ (0.8 / np.pi * d0)
    tris, faces = scene.vertices[scene.faces], scene.faces
    fn = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    rng = np.random.default_rng(3)
    ground = np.flatnonzero(scene.vertex_object == 1)
    near = ground[np.linalg.norm(scene.vertices[ground][:, [0, 2]], axis=1) < 0.6]
    sides = np.flatnonzero((scene.vertex_object == 0) & (np.abs(scene.normals[:, 1] - 0.2) < 0.5))
    picks = np.concatenate([rng.choice(sides, 4, replace=False), near[:4]])
    k = 20000
    for i in picks:
        n = scene.normals[i]
        t, b = tangent_frames(n[None])
        z, phi = rng.uniform(0, 1, k), rng.uniform(0, 2 * np.pi, k)
        r = np.sqrt(1 - z * z)
        dirs = (r * np.cos(phi))[:, None] * t + (r * np.sin(phi))[:, None] * b + z[:, None] * n
        tri, u, v = moller_trumbore_first(scene.vertices[i] + 1e-4 * scene.extent * n, dirs, tris)
        hit = tri >= 0
        w = np.stack([1 - u - v, u, v], 1)[hit]
        front = np.einsum("rc,rc->r", fn[tri[hit]], dirs[hit]) < 0
        seen = np.einsum("rt,rtj->rj", w * front[:, None], d0[faces[tri[hit]]]) * 0.8 / np.pi
        samples = np.zeros((k, basis.size))
        samples[hit] = 2 * np.pi * seen * z[hit, None]
        ref, sigma = samples.mean(axis=0), samples.std(axis=0) / np.sqrt(k)
        assert (np.abs(d1[i] - ref) < 4 * sigma + 2e-3).all(), (i, np.abs(d1[i] - ref).max())
        total_sigma = samples.sum(axis=1).std() / np.sqrt(k)
        assert ref.sum() > 0.01, (i, ref.sum())
        assert abs(d1[i].sum() - ref.sum()) < 4 * total_sigma + 0.01 * ref.sum(), \
            (i, d1[i].sum(), ref.sum(), total_sigma)


def test_back_faces_bounce_nothing():
    """A plane above the ground faces up: the ground below sees only its back, so the
    ground's transfer is the same with and without bounces."""
    from envpaint.precompute.pipeline import precompute

    anchor = SceneObject("a", np.zeros((1, 3)), np.zeros((0, 3), np.int64),
                         np.array([[0, 1.0, 0]]), Lambert())
    low = ground_plane([anchor], size=2.0, resolution=9, material=Lambert())
    high = SceneObject("roof", low.vertices * [0.3, 1, 0.3] + [0, 0.3, 0], low.faces,
                       low.normals, Lambert(), False)
    scene, basis = Scene((high, low)), SRBFBasis.icosahedral(162)
    direct = precompute(scene, basis, samples=128, bounces=0).diffuse
    bounced = precompute(scene, basis, samples=128, bounces=3).diffuse
    assert np.unpackbits(precompute(scene, basis, samples=128).blocked[81:]).any()  # shadowed
    exact(bounced, direct)


def test_bounces_add_light_and_colour_per_channel():
    from envpaint.precompute.pipeline import precompute

    basis = SRBFBasis.icosahedral(162)
    grey = small_scene()
    direct = precompute(grey, basis, samples=64, bounces=0)
    one = precompute(grey, basis, samples=64, bounces=1)
    three = precompute(grey, basis, samples=64, bounces=3)
    assert one.diffuse_rgb is None and three.diffuse.shape == direct.diffuse.shape
    assert (one.diffuse >= direct.diffuse).all() and (three.diffuse >= one.diffuse).all()
    assert three.diffuse.sum() > 1.01 * direct.diffuse.sum()
    # a red box: the bounce differs by channel; its grey channel is the grey scene's
    box, ground = grey.objects
    red = Scene((SceneObject(box.name, box.vertices, box.faces, box.normals,
                             Lambert((0.8, 0.1, 0.1))), ground))
    coloured = precompute(red, basis, samples=64, bounces=3)
    assert coloured.diffuse_rgb is not None and coloured.diffuse_rgb.shape[2] == 3
    close(coloured.diffuse_rgb[..., 0], three.diffuse, rtol=1e-5, atol=1e-6)
    assert (coloured.diffuse_rgb[..., 1] < coloured.diffuse_rgb[..., 0] - 1e-4).any()
    lights = np.ones((162, 3))
    rgb = coloured.radiance(lights, np.array([0, 2.0, 2.0]), np.arange(len(box.vertices)))
    assert (rgb[:, 0] > 3 * rgb[:, 1]).all()  # red, and the ground's bounce is in it


def test_glossy_receiver_gets_the_bounce():
    """A glossy component that is exactly Lambertian (f cos = albedo / pi cos) must receive
    the same bounced light as the Lambert material of that albedo."""
    from envpaint.materials.brdf import Material
    from envpaint.precompute.pipeline import precompute

    class LambertLobe(Material):
        @property
        def lobe_colours(self):
            return np.array([[0.6, 0.6, 0.6]])

        def glossy_parts(self, wi, wo):
            return np.where((wi[..., 2] > 0) & (wo[..., 2] > 0), wi[..., 2] / np.pi, 0.0)[..., None]

        def key(self):
            return {"type": "LambertLobe"}

    box, ground = small_scene().objects
    basis, eye = SRBFBasis.icosahedral(162), np.array([0.5, 1.5, 2.0])

    def render(material, bounces):
        scene = Scene((SceneObject(box.name, box.vertices, box.faces, box.normals, material),
                       ground))
        t = precompute(scene, basis, samples=128, bounces=bounces)
        return t.radiance(np.ones((162, 3)), eye, np.arange(len(box.vertices)))

    lobe, lambert = render(LambertLobe((0, 0, 0)), 1), render(Lambert((0.6, 0.6, 0.6)), 1)
    direct = render(Lambert((0.6, 0.6, 0.6)), 0)
    front = np.sum((eye - box.vertices) * box.normals, axis=1) > 0
    assert (lambert[front] > direct[front] * 1.01).any()
    # the glossy table is tabulated, the Lambertian D exact: 2 % apart at most
    close(lobe[front], lambert[front], rtol=0.02, atol=1e-3)
