"""The rotate tool lands the grabbed light under the cursor, with no roll (issue 12, item 4)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from envpaint.design import Design, constant_prior
from envpaint.grab import Grab
from envpaint.materials.brdf import GGX, Lambert
from envpaint.maths.grab import euler_angles, grab_direction, minimal_rotation
from envpaint.maths.rotation import euler_matrix
from envpaint.scene import Scene, SceneObject
from tests.tolerance import close

EYE = np.array([0.0, 0.0, 4.0])
SUN = np.array([0.3, 0.4, 1.0]) / np.linalg.norm([0.3, 0.4, 1.0])


def test_minimal_rotation_takes_a_to_b_about_their_cross_product():
    rng = np.random.default_rng(3)
    for _ in range(20):
        a, b = rng.normal(size=3), rng.normal(size=3)
        r = minimal_rotation(a, b)
        close(r @ (a / np.linalg.norm(a)), b / np.linalg.norm(b), rtol=0, atol=1e-12)
        close(r.T @ r, np.eye(3), rtol=0, atol=1e-12)
        axis = np.cross(a, b)
        close(r @ axis, axis, rtol=0, atol=1e-12)  # the axis stays put: no roll about a or b
    close(minimal_rotation(SUN, SUN), np.eye(3), rtol=0, atol=0)
    close(minimal_rotation(SUN, -SUN) @ SUN, -SUN, rtol=0, atol=1e-12)


def test_euler_angles_invert_euler_matrix():
    rng = np.random.default_rng(4)
    for _ in range(20):
        j = rng.uniform(-1.4, 1.4, 3)
        close(euler_angles(euler_matrix(j)), j, rtol=0, atol=1e-10)


def test_grab_direction_is_the_mirror_for_reflection_and_the_normal_for_diffuse():
    p, n = np.zeros(3), np.array([0.0, 0.0, 1.0])
    eye = np.array([1.0, 0.0, 1.0])
    close(grab_direction(p, n, eye, 0.0), n, rtol=0, atol=1e-12)
    close(grab_direction(p, n, eye, 1.0), np.array([-1.0, 0.0, 1.0]) / np.sqrt(2), rtol=0,
          atol=1e-12)


def _sphere_design(material, cache) -> Design:
    mesh = trimesh.creation.icosphere(subdivisions=4)
    design = Design(Scene([SceneObject.from_mesh("ball", mesh, material)]), cache=cache,
                    samples=64)
    lights = constant_prior(design.basis, (0.02, 0.02, 0.02))
    lights[int(np.argmax(design.basis.centres @ SUN))] += 40.0  # one bright lobe: a sun
    design.set_prior(lights)
    return design


def _brightest_front_vertex(design: Design) -> int:
    scene = design.scene
    front = np.flatnonzero(scene.normals @ (EYE / np.linalg.norm(EYE)) > 0.2)
    luminance = design.radiance(EYE, front).mean(axis=1)
    return int(front[np.argmax(luminance)])


@pytest.mark.parametrize("material", [GGX(alpha=0.1, kind="metal"), Lambert(0.8)],
                         ids=["ggx-0.1", "lambert"])
def test_the_grabbed_highlight_lands_under_the_cursor(material, cache):
    design = _sphere_design(material, cache)
    scene = design.scene
    start = _brightest_front_vertex(design)
    # a cursor 25 degrees away on the visible side
    target_normal = euler_matrix(np.array([0.0, 0.0, 0.0])) @ scene.normals[start]
    target_normal = minimal_rotation(SUN, np.array([-0.2, -0.1, 1.0])) @ target_normal
    cursor = int(np.argmax(scene.normals @ target_normal))
    grab = Grab.begin(design.transfer, design.lighting, design.rotation, start, EYE)
    design.set_rotation(grab.to(cursor))
    landed = _brightest_front_vertex(design)
    gap = np.degrees(np.arccos(np.clip(scene.normals[landed] @ scene.normals[cursor], -1, 1)))
    moved = np.degrees(np.arccos(np.clip(scene.normals[start] @ scene.normals[cursor], -1, 1)))
    assert moved > 15
    # the lights sit on a 162-lobe grid (neighbours 17 degrees apart), but a rotation moves
    # the lobes themselves, so the peak follows to within the mesh's own spacing (~4 deg)
    assert gap < 5.0, (gap, moved)


def test_a_small_drag_is_a_small_rotation_with_no_roll(cache):
    design = _sphere_design(GGX(alpha=0.1, kind="metal"), cache)
    start = _brightest_front_vertex(design)
    scene = design.scene
    neighbours = np.argsort(-(scene.normals @ scene.normals[start]))[1:4]
    grab = Grab.begin(design.transfer, design.lighting, design.rotation, start, EYE)
    for cursor in neighbours:
        g0, g1 = grab.direction(start), grab.direction(int(cursor))
        delta = euler_matrix(grab.to(int(cursor))) @ euler_matrix(design.rotation).T
        angle = np.degrees(np.arccos(np.clip((np.trace(delta) - 1) / 2, -1, 1)))
        step = np.degrees(np.arccos(np.clip(g0 @ g1, -1, 1)))
        assert angle == pytest.approx(step, abs=1e-6)  # exactly the grab directions' angle
        axis = np.cross(g0, g1)
        close(delta @ axis, axis, rtol=0, atol=1e-9)  # about g0 x g1: no roll
