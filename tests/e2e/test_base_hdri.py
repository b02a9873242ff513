"""Starting from an HDRI in the real page (issue 14): the Environment panel's "Start from
HDRI…" uploads a generated sunset (a 3-degree sun over a sky gradient), the page shows it
(the preview, the fixed layer), one stroke is painted, and GET /api/export is the HDRI
outside the stroke's reach with the sun kept; undo takes the stroke, then the HDRI, out."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from envpaint.io.envmap import preset_directions, preset_solid_angles
from envpaint.precompute.raycast import RayCaster
from envpaint.project import load_project
from envpaint.strokes import Stroke, coverage
from envpaint.workflow import scene_from_project
from tests.base import maps
from tests.base.compare import near, peak_ratio, relative_l1

from . import ui
from .conftest import drag, screen, state, wait_revision_above
from .ui import choose_tool, set_colour

WIDTH, PRESET = 1024, "mitsuba"
BUNNY_CENTRE = (0.0, 0.45, 0.1)
#: directions this far behind the stroke's mean normal (cosine) are beyond its lights' reach:
#: a diffuse stroke moves lobes over its vertices' upper hemispheres, 20 degrees wide each
FAR = -0.2


def _reduced(image: np.ndarray, width: int) -> np.ndarray:
    """The image at ``width``, each pixel the solid-angle-weighted mean of its block (the sun
    holds 90 % of the power, so a point sample would not do)."""
    k = image.shape[1] // width
    omega = preset_solid_angles(PRESET, image.shape[1], image.shape[0])[..., None]

    def blocks(a: np.ndarray) -> np.ndarray:
        return a.reshape(a.shape[0] // k, k, width, k, a.shape[2]).sum(axis=(1, 3))

    return blocks(omega * image) / blocks(omega)


def _export(server) -> np.ndarray:
    return ui.export_map(server, WIDTH, PRESET)


def _far_side(server, spec: dict) -> np.ndarray:
    """The export's pixels behind the stroke: its covered vertices' mean normal, as the
    engine places the stroke the server recorded."""
    scene = scene_from_project(load_project(server.project))
    stroke = Stroke(id="probe", brush=spec["brush"], color=np.array(spec["color"]),
                    points=np.array(spec["points"]), radius=spec["radius"],
                    eye=np.array(spec["eye"]))
    ids, _ = coverage(stroke, scene, RayCaster(scene.vertices, scene.faces),
                      cKDTree(scene.vertices))
    assert len(ids) > 0
    normal = scene.normals[ids].mean(axis=0)
    normal /= np.linalg.norm(normal)
    return preset_directions(PRESET, WIDTH, WIDTH // 2) @ normal < FAR


@pytest.mark.slow
def test_start_from_an_hdri_paint_export_and_undo(page, server, tmp_path: Path):
    base = maps.write(tmp_path / "Sunset.exr", "sunset", WIDTH, preset=PRESET)
    sun = near(maps.SUN_DIRECTION, PRESET, WIDTH, WIDTH // 2, 2.0)
    before = state(page)
    assert before["priorImage"] is None

    # start from the HDRI: the state names it, the preview is it, the fixed layer is shown
    page.locator(ui.testid("prior-image-file")).set_input_files(str(tmp_path / "Sunset.exr"))
    page.wait_for_function("window.envpaint.state.priorImage !== null"
                           " && window.envpaint.fixedVisible()", timeout=300_000)
    started = state(page)
    assert started["priorImage"] == {"path": "environments/Sunset.exr", "preset": PRESET}
    assert page.locator(ui.testid("prior-image")).inner_text() == "Sunset.exr"
    shape = page.evaluate("window.envpaint.envShape()")
    shown = np.array(page.evaluate("Array.from(window.envpaint.env())")).reshape(shape)
    assert relative_l1(shown, _reduced(base, shape[1]), PRESET) < 0.01
    exported = _export(server)
    assert relative_l1(exported, base, PRESET) <= 0.02  # unpainted: the HDRI itself

    # one stroke in front: the far side and the sun are the HDRI's still
    choose_tool(page, "diffuse")
    set_colour(page, "#ff8040", intensity=1.5)
    revision = page.evaluate("window.envpaint.revision")
    x, y = screen(page, BUNNY_CENTRE)
    drag(page, [(x + dx, y) for dx in np.linspace(-40.0, 40.0, 6)])
    wait_revision_above(page, revision)
    page.wait_for_function("window.envpaint.state.strokes.length === 1")
    painted = _export(server)
    far = _far_side(server, state(page)["strokes"][0])
    assert relative_l1(painted, exported, PRESET) > 0.01  # the stroke changed the map
    assert relative_l1(painted, base, PRESET, far) <= 0.02
    assert far[sun].all() and abs(peak_ratio(painted, base, sun) - 1.0) <= 0.05

    # undo: the stroke (the HDRI again), then the HDRI (the constant prior back)
    page.locator(ui.testid("undo")).click()
    page.wait_for_function("window.envpaint.state.strokes.length === 0")
    assert relative_l1(_export(server), base, PRESET) <= 0.02
    page.locator(ui.testid("undo")).click()
    page.wait_for_function("window.envpaint.state.priorImage === null"
                           " && !window.envpaint.fixedVisible()")
    after = state(page)
    assert after["prior"] == before["prior"]
    assert page.locator(ui.testid("prior-image")).inner_text() == ""
