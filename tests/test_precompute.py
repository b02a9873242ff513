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
    real = pipeline.visibility_and_transfer
    monkeypatch.setattr(pipeline, "visibility_and_transfer",
                        lambda *a, **k: calls.append(1) or real(*a, **k))
    first = pipeline.precompute(scene, basis, samples=64, cache=cache)
    second = pipeline.precompute(small_scene(), basis, samples=64, cache=cache)
    assert len(calls) == 1
    exact(first.diffuse, second.diffuse)
    exact(first.blocked, second.blocked)
    pipeline.precompute(scene, basis, samples=128, cache=cache)  # other settings: a miss
    assert len(calls) == 2
