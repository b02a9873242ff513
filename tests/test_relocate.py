"""Strokes follow a changed mesh when it is close, and are orphaned when it is not."""

from __future__ import annotations

import dataclasses

import numpy as np
import trimesh

from envpaint.materials.brdf import Lambert
from envpaint.relocate import SurfaceProjector, relocate
from envpaint.scene import Scene, SceneObject
from envpaint.strokes import Stroke

EYE = np.array([0.0, 0.5, 3.0])


def _scene(mesh: trimesh.Trimesh) -> Scene:
    return Scene((SceneObject.from_mesh("ball", mesh, Lambert(0.8)),))


def _stroke(name: str, points) -> Stroke:
    return Stroke(name, "diffuse", np.array([0.5, 0.4, 0.3]), np.asarray(points, float), 0.1,
                  EYE)


def test_closest_points_lie_on_the_surface_and_are_nearest():
    sphere = trimesh.creation.icosphere(subdivisions=3)
    projector = SurfaceProjector(_scene(sphere))
    rng = np.random.default_rng(1)
    points = rng.normal(size=(40, 3))
    points *= rng.uniform(0.8, 1.3, (40, 1)) / np.linalg.norm(points, axis=1, keepdims=True)
    on, dist = projector.closest(points)
    # the same answer as trimesh's exhaustive search over every face
    exact, exact_dist, _ = trimesh.proximity.closest_point_naive(sphere, points)
    assert np.allclose(on, exact, atol=1e-9) and np.allclose(dist, exact_dist, atol=1e-9)


def test_a_slightly_changed_mesh_keeps_every_stroke_on_it():
    old = trimesh.creation.icosphere(subdivisions=3)
    new = old.copy()
    new.apply_scale(1.01)  # 1 % larger: 0.35 % of the scene's diagonal
    a = _stroke("top", old.vertices[old.vertices[:, 1] > 0.95])
    b = _stroke("front", old.vertices[old.vertices[:, 2] > 0.95])
    result = relocate([a, b], _scene(new))
    assert result.orphaned == []
    assert [s.id for s in result.strokes] == ["top", "front"]
    for s in result.strokes:
        assert np.allclose(np.linalg.norm(s.points, axis=1), 1.01, atol=2e-3)  # on the new one
        assert 0.005 < result.moved[s.id] < 0.02


def test_strokes_far_from_the_new_mesh_are_orphaned_and_kept_unchanged():
    old = trimesh.creation.icosphere(subdivisions=3)
    new = trimesh.creation.box(extents=(0.6, 0.6, 0.6))
    on_top = _stroke("top", old.vertices[old.vertices[:, 1] > 0.95])
    result = relocate([on_top], _scene(new))
    assert result.orphaned == ["top"]
    assert result.strokes[0] is on_top


def test_only_the_points_near_the_new_surface_move_the_rest_are_dropped():
    old = trimesh.creation.icosphere(subdivisions=3)
    upper = np.flatnonzero((old.vertices[old.faces][:, :, 1] >= 0).all(axis=1))
    half = old.submesh([upper], append=True)  # the upper half only
    ring = old.vertices[np.abs(old.vertices[:, 2]) > 0.9]  # crosses the cut
    stroke = _stroke("ring", ring)
    result = relocate([stroke], _scene(half))
    kept = result.strokes[0].points
    assert 0 < len(kept) < len(ring)
    assert (kept[:, 1] >= -1e-9).all()  # dropped: the points of the missing half
    assert dataclasses.replace(stroke, points=kept).id == "ring" and result.orphaned == []
