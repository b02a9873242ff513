"""Painting in the real page: a diffuse stroke and a specular stroke, with real mouse events."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from PIL import Image
from scipy.spatial import cKDTree

from envpaint.precompute.raycast import RayCaster
from envpaint.project import load_project
from envpaint.strokes import Stroke, coverage
from envpaint.workflow import scene_from_project

from .conftest import (
    coeffs,
    drag,
    positions,
    radiance,
    screen,
    state,
    wait_lighting_after,
    wait_revision_above,
)
from .ui import choose_tool, orbit, set_colour

BUNNY_CENTRE = (0.0, 0.45, 0.1)


def _stroke_path(page, centre, half_width_px: float = 40.0) -> list[tuple[float, float]]:
    x, y = screen(page, centre)
    return [(x + dx, y) for dx in np.linspace(-half_width_px, half_width_px, 6)]


def _scene(server):
    scene = scene_from_project(load_project(server.project))
    return scene, RayCaster(scene.vertices, scene.faces), cKDTree(scene.vertices)


def _covered(server, spec: dict) -> tuple[np.ndarray, np.ndarray]:
    """The engine's own constraint set for a stroke as the server recorded it."""
    scene, caster, tree = _scene(server)
    stroke = Stroke(id="probe", brush=spec["brush"], color=np.array(spec["color"]),
                    points=np.array(spec["points"]), radius=spec["radius"],
                    eye=np.array(spec["eye"]))
    return coverage(stroke, scene, caster, tree)


def _hex(linear: np.ndarray) -> tuple[str, float]:
    """An sRGB hex colour and intensity whose product is (about) a linear colour."""
    intensity = float(max(linear.max(), 1e-6))
    c = np.clip(linear / intensity, 0, 1)
    srgb = np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)
    return "#" + "".join(f"{round(v * 255):02x}" for v in srgb), round(intensity, 3)


def test_a_diffuse_stroke_lists_changes_the_environment_and_reaches_its_target(page, server,
                                                                              tmp_path):
    before_env = np.array(page.evaluate("Array.from(window.envpaint.env())"))
    before = radiance(page)
    # a reachable target: the colour shown around the aim point now, warmer and brighter
    scene, caster, _ = _scene(server)
    eye = np.array(page.evaluate("window.envpaint.cameraEye()"))
    ray = np.subtract(BUNNY_CENTRE, eye) / np.linalg.norm(np.subtract(BUNNY_CENTRE, eye))
    hit = caster.first_hit(eye[None], ray[None])
    aim = eye + ray * float(hit["tfar"][0])
    near = np.linalg.norm(scene.vertices - aim, axis=1) < 0.04
    target = before[near].mean(0) * np.array([1.3, 1.1, 0.85])
    colour, intensity = _hex(target)

    choose_tool(page, "diffuse")
    set_colour(page, colour, intensity=intensity)
    revision = page.evaluate("window.envpaint.revision")
    frames = page.evaluate("window.envpaint.lightingFrames")
    drag(page, _stroke_path(page, BUNNY_CENTRE))
    wait_revision_above(page, revision)
    wait_lighting_after(page, frames)
    page.wait_for_function("window.envpaint.state.strokes.length === 1")
    page.wait_for_function("window.envpaint.lightingRevision === window.envpaint.revision")

    # the stroke is in the list
    assert page.locator("[data-testid=stroke-row]").count() == 1
    spec = state(page)["strokes"][0]
    assert spec["brush"] == "diffuse" and len(spec["points"]) >= 2

    # the environment preview changed
    after_env = np.array(page.evaluate("Array.from(window.envpaint.env())"))
    assert after_env.shape == before_env.shape
    assert np.abs(after_env - before_env).mean() > 0.01 * np.abs(before_env).mean()

    # the rendered colour over the painted area moved to the target: within 5% relative
    ids, w = _covered(server, spec)
    assert len(ids) > 20
    painted = np.array(spec["color"])
    now = radiance(page)
    mean_after = (w[:, None] * now[ids]).sum(0) / w.sum()
    mean_before = (w[:, None] * before[ids]).sum(0) / w.sum()
    error = np.linalg.norm(mean_after - painted) / np.linalg.norm(painted)
    assert error < 0.05, (mean_before, mean_after, painted)
    assert np.linalg.norm(mean_before - painted) / np.linalg.norm(painted) > 0.1  # it moved

    # the README's picture of the app (ENVPAINT_SCREENSHOT=docs/designer.png refreshes it)
    shot = Path(os.environ.get("ENVPAINT_SCREENSHOT") or tmp_path / "designer.png")
    page.screenshot(path=str(shot))
    with Image.open(shot) as im:
        assert im.size == (1280, 800)


def test_a_specular_highlight_moves_when_the_camera_orbits(page, server):
    choose_tool(page, "specular")
    set_colour(page, "#ffffff", intensity=4.0)
    revision = page.evaluate("window.envpaint.revision")
    drag(page, _stroke_path(page, (0.1, 0.55, 0.2), 15.0))
    wait_revision_above(page, revision)
    page.wait_for_function("window.envpaint.state.strokes.some(s => s.brush === 'specular')")
    page.wait_for_function("window.envpaint.lightingRevision === window.envpaint.revision")
    spec = [s for s in state(page)["strokes"] if s["brush"] == "specular"][-1]
    ids, w = _covered(server, spec)
    p = positions(page)
    bunny = slice(0, len(_scene(server)[0].objects[0].vertices))

    def peak(rad: np.ndarray) -> np.ndarray:  # centre of the brightest 0.5% of the bunny
        lum = rad[bunny].sum(1)
        top = lum >= np.quantile(lum, 0.995)
        return (p[bunny][top] * lum[top, None]).sum(0) / lum[top].sum()

    lit = radiance(page)
    at_spot_before = (w[:, None] * lit[ids]).sum(0) / w.sum()
    peak_before = peak(lit)
    orbit(page, pixels=300)
    moved = radiance(page)
    at_spot_after = (w[:, None] * moved[ids]).sum(0) / w.sum()
    # view-dependent: the painted spot dims once seen from elsewhere, and the peak moves
    shift = np.linalg.norm(peak(moved) - peak_before)
    assert at_spot_after.sum() < 0.9 * at_spot_before.sum(), (at_spot_after, at_spot_before)
    assert shift > 0.03, shift
    assert coeffs(page).shape[1] == 3
