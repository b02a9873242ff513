"""Painting in the real page: a diffuse stroke and a specular stroke, with real mouse events."""

from __future__ import annotations

import numpy as np

from envpaint.io.project import load_project
from envpaint.precompute.raycast import RayCaster
from envpaint.strokes import Stroke, coverage
from envpaint.workflow import scene_from_project
from scipy.spatial import cKDTree

from .conftest import (coeffs, drag, positions, radiance, screen, state, wait_lighting_after,
                       wait_revision_above)
from .ui import choose_tool, orbit, set_colour

BUNNY_CENTRE = (0.0, 0.45, 0.1)


def _stroke_path(page, centre, half_width_px: float = 40.0) -> list[tuple[float, float]]:
    x, y = screen(page, centre)
    return [(x + dx, y) for dx in np.linspace(-half_width_px, half_width_px, 6)]


def _covered(server, spec: dict) -> tuple[np.ndarray, np.ndarray]:
    """The engine's own constraint set for a stroke as the server recorded it."""
    scene = scene_from_project(load_project(server.project))
    stroke = Stroke(id="probe", brush=spec["brush"], color=np.array(spec["color"]),
                    points=np.array(spec["points"]), radius=spec["radius"],
                    eye=np.array(spec["eye"]))
    return coverage(stroke, scene, RayCaster(scene), cKDTree(scene.vertices))


def test_a_diffuse_stroke_lists_changes_the_environment_and_reaches_its_target(page, server):
    before_env = np.array(page.evaluate("Array.from(window.envpaint.env())"))
    before = radiance(page)
    # a reachable target: the current colour there, warmer and brighter
    choose_tool(page, "diffuse")
    revision, frames = page.evaluate("window.envpaint.revision"), page.evaluate(
        "window.envpaint.lightingFrames")
    set_colour(page, "#ffb070", intensity=1.0)
    drag(page, _stroke_path(page, BUNNY_CENTRE))
    wait_revision_above(page, revision)
    wait_lighting_after(page, frames)
    page.wait_for_function("window.envpaint.state.strokes.length === 1")

    # the stroke is in the list
    assert page.locator("[data-testid=stroke-row]").count() == 1
    spec = state(page)["strokes"][0]
    assert spec["brush"] == "diffuse" and len(spec["points"]) >= 2

    # the environment preview changed
    after_env = np.array(page.evaluate("Array.from(window.envpaint.env())"))
    assert after_env.shape == before_env.shape
    assert np.abs(after_env - before_env).mean() > 0.01 * np.abs(before_env).mean()

    # the rendered colour over the painted area moved to the target (5% relative)
    ids, w = _covered(server, spec)
    assert len(ids) > 20
    target = np.array(spec["color"])
    now = radiance(page)
    mean_after = (w[:, None] * now[ids]).sum(0) / w.sum()
    mean_before = (w[:, None] * before[ids]).sum(0) / w.sum()
    error = np.linalg.norm(mean_after - target) / np.linalg.norm(target)
    assert error < 0.05, (mean_before, mean_after, target)
    assert np.linalg.norm(mean_before - target) / np.linalg.norm(target) > 0.1  # it moved


def test_a_specular_highlight_moves_when_the_camera_orbits(page, server):
    choose_tool(page, "specular")
    set_colour(page, "#ffffff", intensity=4.0)
    revision = page.evaluate("window.envpaint.revision")
    drag(page, _stroke_path(page, (0.1, 0.55, 0.2), 15.0))
    wait_revision_above(page, revision)
    page.wait_for_function("window.envpaint.state.strokes.some(s => s.brush === 'specular')")
    spec = [s for s in state(page)["strokes"] if s["brush"] == "specular"][-1]
    ids, w = _covered(server, spec)
    p = positions(page)

    bunny = slice(0, len(scene_from_project(load_project(server.project)).objects[0].vertices))

    def peak(rad: np.ndarray) -> np.ndarray:  # where the brightest bunny vertex is
        lum = rad[bunny].sum(1)
        return p[bunny][np.argmax(lum)]

    lit = radiance(page)
    at_spot_before = (w[:, None] * lit[ids]).sum(0) / w.sum()
    peak_before = peak(lit)
    orbit(page, pixels=140)
    moved = radiance(page)
    at_spot_after = (w[:, None] * moved[ids]).sum(0) / w.sum()
    peak_after = peak(moved)
    # view-dependent: the painted spot dims once seen from elsewhere, and the peak moves
    assert at_spot_after.sum() < 0.8 * at_spot_before.sum()
    assert np.linalg.norm(peak_after - peak_before) > 0.03
    assert coeffs(page).shape[1] == 3
