"""Export, persistence across reload and restart, and the browser matching the engine."""

from __future__ import annotations

import numpy as np
import OpenEXR

from envpaint.project import load_project
from envpaint.workflow import design_from_project
from tests.tolerance import close

from .conftest import coeffs, drag, open_designer, radiance, screen, start_server, state
from .ui import choose_tool, export_environment, set_colour


def _paint_one(page) -> None:
    choose_tool(page, "diffuse")
    set_colour(page, "#c08040", intensity=1.5)
    x, y = screen(page, (0.0, 0.45, 0.1))
    n = len(state(page)["strokes"])
    drag(page, [(x - 30, y), (x, y + 5), (x + 30, y)])
    page.wait_for_function(f"window.envpaint.state.strokes.length === {n + 1}")
    page.wait_for_function("window.envpaint.lightingRevision === window.envpaint.revision")


def test_export_writes_an_exr_the_test_can_parse(page, tmp_path):
    _paint_one(page)
    path = export_environment(page, tmp_path, fmt="exr", width=1024, preset="mitsuba")
    with OpenEXR.File(str(path)) as f:
        pixels = f.channels()["RGB"].pixels
    assert pixels.shape == (512, 1024, 3)
    assert np.isfinite(pixels).all() and pixels.min() >= 0 and pixels.max() > 0


def test_the_browser_shades_like_the_engine(page, server):
    _paint_one(page)
    shown = radiance(page)
    camera = page.evaluate("window.envpaint.cameraEye()")
    design = design_from_project(load_project(server.project))
    close(design.lighting, coeffs(page), rtol=1e-5, atol=1e-6)
    engine = design.radiance(np.array(camera))
    lit = engine.max(1) > 0.02 * engine.max()
    rel = np.abs(shown[lit] - engine[lit]).max(1) / engine[lit].max(1)
    assert rel.max() < 0.01, (np.percentile(rel, 99), rel.max())  # the issue: 1% per vertex


def test_reload_and_restart_bring_the_design_back(browser, tmp_path):
    from .conftest import new_project

    server = start_server(new_project(tmp_path / "p"))
    try:
        page = open_designer(browser, server.url)
        _paint_one(page)
        _paint_one(page)
        strokes, lights = state(page)["strokes"], coeffs(page)
        page.reload()
        page.wait_for_function("window.envpaint && window.envpaint.ready === true")
        assert state(page)["strokes"] == strokes
        assert np.array_equal(coeffs(page), lights)
        page.close()
    finally:
        server.stop()
    server = start_server(server.project, port=server.port)
    try:
        page = open_designer(browser, server.url)
        assert state(page)["strokes"] == strokes
        close(coeffs(page), lights, rtol=1e-4, atol=1e-6)
        page.close()
    finally:
        server.stop()
