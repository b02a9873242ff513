"""The rotate tool lands the grabbed highlight under the cursor (issue 12, item 4).

A glossy metal bunny under one sun (an HDRI prior, no strokes) shows one distinct
highlight. The test finds it in the canvas' pixels, drags it some tens of pixels with the
rotate tool, and looks for the grabbed colour again: the nearest pixel of that colour to
where the cursor was released must be within 10 px, and the highlight must stay a spot.
The colour alone is not enough (the paper's drag matched it by brightening the model and
turning the light only part of the way), so the committed rotation must also carry the
light that made the highlight (the mirror direction at the grabbed point) to the mirror
direction at the cursor, with no twist about it.
"""

from __future__ import annotations

import base64
import json
from pathlib import Path

import numpy as np
import pytest

from envpaint.io.hdr import save_hdr
from envpaint.maths.grab import grab_direction
from envpaint.maths.rotation import euler_matrix
from envpaint.precompute.raycast import RayCaster
from envpaint.project import load_project
from envpaint.workflow import example_project_path, scene_from_project

from . import ui
from .conftest import drag, open_designer, screen, start_server, state, wait_revision_above
from .ui import choose_tool, wait_fixed_shown

SPOT = np.array([0.237, 0.403, 0.327])  # a smooth, camera-facing part of the flank whose mirror
# direction looks up into the sky (one below the horizon is shadowed by the ground: no highlight)
EXPOSURE = -2.0  # keeps the highlight below white, so its colour can be told apart
COLOUR_TOL = 24.0  # 8-bit sRGB distance that still counts as the grabbed colour
LANDING_PX = 10.0
CARRY_DEG = 2.0  # the grabbed light ends this close to the cursor's mirror direction


def _sun_project(folder: Path) -> tuple[Path, np.ndarray]:
    """The example scene with a metal bunny, lit by one sun placed so that it is mirrored
    towards the camera at SPOT; no strokes."""
    folder.mkdir(parents=True, exist_ok=True)
    doc = json.loads(example_project_path().read_text())
    doc["scene"]["objects"][0]["material"] = {"type": "ggx", "alpha": 0.15, "kind": "metal",
                                              "f0": [0.9, 0.9, 0.9]}
    doc["strokes"] = []
    project = folder / "design.json"
    project.write_text(json.dumps(doc))
    scene = scene_from_project(load_project(project))
    near = np.linalg.norm(scene.vertices - SPOT, axis=1) < 0.03
    normal = scene.normals[near].mean(axis=0)
    normal /= np.linalg.norm(normal)
    view = np.array(doc["camera"]["eye"]) - SPOT
    view /= np.linalg.norm(view)
    sun = 2 * (normal @ view) * normal - view
    h, w = 128, 256  # Mitsuba layout: u = atan2(d.x, -d.z) / 2 pi, t = acos(d.y) / pi
    t = (np.arange(h) + 0.5) / h * np.pi
    u = (np.arange(w) + 0.5) / w * 2 * np.pi
    dirs = np.stack([np.sin(t)[:, None] * np.sin(u)[None], np.broadcast_to(np.cos(t)[:, None],
                     (h, w)), -np.sin(t)[:, None] * np.cos(u)[None]], axis=-1)
    sky = 0.03 + 60.0 * np.exp((dirs @ sun - 1.0) / 0.003)
    save_hdr(folder / "sun.hdr", np.repeat(sky[..., None], 3, axis=-1).astype(np.float32))
    doc["lighting"]["prior"] = {"type": "hdri", "path": "sun.hdr", "preset": "mitsuba"}
    project.write_text(json.dumps(doc))
    return project, sun


def _mirror_direction(page, scene, caster, pixel, image) -> np.ndarray:
    """The mirror direction (a metal's grab direction) at the surface under a canvas pixel."""
    cam = page.evaluate("window.envpaint.camera()")
    eye, target = np.array(cam["eye"]), np.array(cam["target"])
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    h, w = image.shape[:2]
    t = np.tan(np.radians(cam["fov_y"]) / 2)
    x = ((pixel[0] + 0.5) / w * 2 - 1) * t * cam["aspect"]
    y = (1 - (pixel[1] + 0.5) / h * 2) * t
    ray = forward + x * right + y * up
    ray /= np.linalg.norm(ray)
    hit = caster.first_hit(eye[None], ray[None])
    assert hit["primID"][0] >= 0, pixel
    point = eye + ray * float(hit["tfar"][0])
    v = int(np.argmin(np.linalg.norm(scene.vertices - point, axis=1)))
    return grab_direction(scene.vertices[v], scene.normals[v], eye, 1.0)


def _rotation_about(matrix: np.ndarray, axis: np.ndarray) -> float:
    """The twist (degrees) of a rotation about a unit axis (its swing-twist split)."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(matrix).as_quat()
    return abs(float(np.degrees(2 * np.arctan2(np.array([x, y, z]) @ axis, w))))


@pytest.fixture(scope="module")
def sun_server(tmp_path_factory):
    project, _ = _sun_project(tmp_path_factory.mktemp("sun"))
    s = start_server(project)
    yield s
    s.stop()


def _pixels(page) -> tuple[np.ndarray, dict]:
    """The canvas as (h, w, 3) 8-bit sRGB floats, and its client rect."""
    shot = page.evaluate("window.envpaint.readPixels()")
    rgba = np.frombuffer(base64.b64decode(shot["rgba"]), np.uint8)
    image = rgba.reshape(shot["height"], shot["width"], 4)[..., :3].astype(np.float64)
    return image, page.evaluate("window.envpaint.canvasRect()")


def _to_pixel(rect: dict, image: np.ndarray, x: float, y: float) -> np.ndarray:
    h, w = image.shape[:2]
    return np.array([(x - rect["left"]) * w / rect["width"] - 0.5,
                     (y - rect["top"]) * h / rect["height"] - 0.5])


def _to_client(rect: dict, image: np.ndarray, pixel: np.ndarray) -> tuple[float, float]:
    h, w = image.shape[:2]
    return (rect["left"] + (pixel[0] + 0.5) * rect["width"] / w,
            rect["top"] + (pixel[1] + 0.5) * rect["height"] / h)


def _matching(image: np.ndarray, colour: np.ndarray) -> np.ndarray:
    """(k, 2) pixel (x, y) of every pixel within COLOUR_TOL of ``colour``."""
    ys, xs = np.nonzero(np.linalg.norm(image - colour, axis=-1) < COLOUR_TOL)
    return np.stack([xs, ys], axis=1).astype(np.float64)


def _set_exposure(page, stops: float) -> None:
    field = page.locator(ui.testid("exposure-value"))
    field.fill(str(stops))
    field.press("Enter")
    field.blur()
    page.wait_for_function(f"window.envpaint.exposure === {stops}")


def test_a_dragged_highlight_lands_under_the_released_cursor(browser, sun_server):
    page = open_designer(browser, sun_server.url)
    try:
        page.locator(ui.testid("backdrop")).select_option("grey")
        _set_exposure(page, EXPOSURE)
        wait_fixed_shown(page)  # the sun as loaded, not only its lobes (a race otherwise)
        image, rect = _pixels(page)
        # the highlight: the brightest pixel within 40 px of where the sun is mirrored
        centre = _to_pixel(rect, image, *screen(page, SPOT))
        yy, xx = np.mgrid[:image.shape[0], :image.shape[1]]
        window = np.hypot(xx - centre[0], yy - centre[1]) < 40
        luminance = np.where(window, image.mean(axis=-1), -1)
        y0, x0 = np.unravel_index(int(np.argmax(luminance)), luminance.shape)
        grabbed = image[y0 - 1:y0 + 2, x0 - 1:x0 + 2].reshape(-1, 3).mean(axis=0)
        assert grabbed.mean() > image[window].mean(axis=-1).mean() + 40, grabbed  # a spot
        before = _matching(image, grabbed)
        start = np.array([x0, y0], np.float64)
        release = start + np.array([-24.0, -16.0])  # up and left, onto the flank
        a, b = _to_client(rect, image, start), _to_client(rect, image, release)

        choose_tool(page, "rotate")
        revision = page.evaluate("window.envpaint.revision")
        drag(page, [a, *[(a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t)
                         for t in np.linspace(0.2, 1, 5)]], steps=3)
        wait_revision_above(page, revision, timeout=400_000)
        wait_fixed_shown(page)  # rebuilt at the released rotation
        image, rect = _pixels(page)
        after = _matching(image, grabbed)
        rotation = state(page)["rotation"]
        miss = float(np.min(np.linalg.norm(after - release, axis=1))) if len(after) else np.inf
        print(f"rotate landing: grabbed {grabbed.round(1).tolist()} at {start.tolist()}, "
              f"released at {release.tolist()}, nearest match {miss:.1f} px, matching pixels "
              f"{len(before)} -> {len(after)}, rotation {np.degrees(rotation).round(1)} deg")
        scene = scene_from_project(load_project(sun_server.project))
        caster = RayCaster(scene.vertices, scene.faces)
        g0 = _mirror_direction(page, scene, caster, start, image)
        g1 = _mirror_direction(page, scene, caster, release, image)
        turn = euler_matrix(np.array(rotation))  # from no rotation at the start
        carried = float(np.degrees(np.arccos(np.clip((turn @ g0) @ g1, -1, 1))))
        twist = _rotation_about(turn, g0)
        print(f"rotate landing: the grabbed light ends {carried:.1f} deg from the cursor's "
              f"mirror direction ({np.degrees(np.arccos(np.clip(g0 @ g1, -1, 1))):.1f} deg "
              f"away at the start), twist about it {twist:.1f} deg")
        assert miss <= LANDING_PX, (miss, rotation)
        assert len(after) <= 4 * len(before) + 20, (len(before), len(after))  # still a spot
        assert carried <= CARRY_DEG, (carried, rotation)
        assert twist <= CARRY_DEG, (twist, rotation)
    finally:
        page.close()
