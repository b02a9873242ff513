"""Placed lights in a design: fixed in the solve, drawn sharply into exports, turned with
the environment, and shaded through the fixed layer."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from envpaint.design import Design
from envpaint.errors import StrokeError
from envpaint.lights import make_light, rasterise
from envpaint.lights.placed import rotated
from envpaint.materials import Lambert
from envpaint.maths.rotation import euler_matrix
from envpaint.scene import Scene, SceneObject
from envpaint.strokes import Stroke
from tests.tolerance import close, exact

EYE = np.array([0.0, 0.0, 5.0])


@pytest.fixture(scope="module")
def sphere() -> Design:
    ball = trimesh.creation.icosphere(subdivisions=3)
    return Design(Scene((SceneObject.from_mesh("ball", ball, Lambert((0.8, 0.8, 0.8))),)),
                  samples=64, bounces=0)


def key_light() -> object:
    return make_light("rectangle", centre=(0.3, 0.5, 0.81), size=0.5, aspect=0.6,
                      rotation=0.4, softness=0.02, intensity=12.0)


def test_an_export_draws_the_light_sharply_on_the_lobes(sphere: Design) -> None:
    d = sphere
    d.set_rotation(np.zeros(3))
    plain = d.environment(1024, 512)
    d.add_light("key", key_light(), name="key")
    try:
        got = d.environment(1024, 512)
        close(got - plain, rasterise([key_light()], "mitsuba", 1024, 512), rtol=0, atol=1e-4)
    finally:
        d.remove_light("key")
    exact(d.environment(1024, 512), plain)


def test_a_light_turns_rigidly_with_the_environment(sphere: Design) -> None:
    d = sphere
    angles = np.array([0.2, 0.9, -0.3])
    d.set_rotation(angles)
    plain = d.environment(512, 256)
    d.add_light("key", key_light())
    try:
        shown = rotated(key_light(), euler_matrix(angles))
        close(d.shown_lights()[0].centre, euler_matrix(angles) @ np.array(key_light().centre),
              rtol=0, atol=1e-12)
        close(d.environment(512, 256) - plain, rasterise([shown], "mitsuba", 512, 256),
              rtol=0, atol=1e-4)
    finally:
        d.remove_light("key")
        d.set_rotation(np.zeros(3))


def test_reflection_placement_mirrors_back_to_the_eye_under_a_rotation(sphere: Design) -> None:
    d = sphere
    d.set_rotation(np.array([0.0, 0.7, 0.1]))
    try:
        i = d.nearest_vertex(np.array([0.3, 0.2, 0.93]))
        p, n = d.scene.vertices[i], d.scene.normals[i]
        light = d.placed_light("reflection", p, n, EYE, size=0.2)
        d.add_light("glint", light)
        shown = np.array(d.shown_lights()[0].centre)
        back = 2 * (shown @ n) * n - shown  # the light's centre mirrored about the normal
        view = (EYE - p) / np.linalg.norm(EYE - p)
        assert np.degrees(np.arccos(np.clip(back @ view, -1, 1))) < 1e-6
    finally:
        d.lights.clear()
        d.set_rotation(np.zeros(3))


def test_a_light_is_fixed_and_the_strokes_solve_for_the_rest(sphere: Design) -> None:
    """A stroke asking for the colour the light alone gives needs no lobes for it: the
    solved lights stay at the prior, and hiding the light brings the lobes up instead."""
    d = sphere
    d.add_light("key", key_light())
    try:
        i = d.nearest_vertex(0.97 * np.array(key_light().centre))
        target = d.radiance(EYE, np.array([i]))[0]
        point = d.scene.vertices[i]
        d.add_stroke(Stroke("s", "diffuse", tuple(target), (tuple(point),), 0.05,
                            tuple(5 * np.array(key_light().centre))))
        with_light = d.coefficients.copy()
        d.update_light("key", hidden=True)
        assert d.coefficients.sum() > with_light.sum() * 1.05  # the lobes make up for it
        d.update_light("key", hidden=False)
        close(d.coefficients, with_light, rtol=0, atol=1e-9)
        with pytest.raises(StrokeError):
            d.update_light("nope", hidden=True)
    finally:
        d.remove_stroke("s")
        d.lights.clear()
