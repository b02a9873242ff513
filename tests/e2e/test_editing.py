"""Editing strokes, undo/redo and the rotate tool, through the page's own controls."""

from __future__ import annotations

import numpy as np

from .conftest import (
    coeffs,
    drag,
    positions,
    radiance,
    screen,
    state,
    surface_point,
    wait_lighting_after,
    wait_revision_above,
)
from .ui import choose_tool, set_colour

SPOT = (0.0, 0.45, 0.1)


def _paint(page, colour: str, intensity: float, centre=SPOT, half_width: float = 30.0) -> None:
    set_colour(page, colour, intensity=intensity)
    x, y = screen(page, centre)
    n = len(state(page)["strokes"])
    revision = page.evaluate("window.envpaint.revision")
    drag(page, [(x + dx, y) for dx in np.linspace(-half_width, half_width, 5)])
    wait_revision_above(page, revision)
    page.wait_for_function(f"window.envpaint.state.strokes.length === {n + 1}")


def _settled(page) -> np.ndarray:
    """Coefficients once the lighting frame answering the latest change has arrived."""
    page.wait_for_function("window.envpaint.lightingRevision === window.envpaint.revision",
                           timeout=180_000)
    return coeffs(page)


def test_recolouring_resolves_and_undo_redo_restore_exact_coefficients(page):
    choose_tool(page, "diffuse")
    _paint(page, "#4080ff", 1.0)
    painted = _settled(page)

    frames = page.evaluate("window.envpaint.lightingFrames")
    set_colour(page, "#ff6020", intensity=2.0)
    page.locator("[data-testid=stroke-recolour]").first.click()
    wait_lighting_after(page, frames)
    recoloured = _settled(page)
    assert state(page)["strokes"][0]["color"][0] > state(page)["strokes"][0]["color"][2]
    assert not np.allclose(recoloured, painted, rtol=1e-3)

    revision = page.evaluate("window.envpaint.revision")
    page.keyboard.press("Control+z")
    wait_revision_above(page, revision)
    assert np.array_equal(_settled(page), painted)

    revision = page.evaluate("window.envpaint.revision")
    page.keyboard.press("Control+Shift+z")
    wait_revision_above(page, revision)
    assert np.array_equal(_settled(page), recoloured)


def test_a_rotate_drag_carries_the_lighting_with_the_cursor(page, server):
    grab = surface_point(page, server.project, (-0.15, 0.45, 0.1))
    drop = surface_point(page, server.project, (0.15, 0.45, 0.1))
    choose_tool(page, "diffuse")  # a warm bright side and a dim blue side to tell apart
    _paint(page, "#ff8040", 3.0, centre=grab, half_width=8.0)
    _paint(page, "#4060ff", 0.3, centre=drop, half_width=8.0)
    _settled(page)
    p = positions(page)
    before = radiance(page)
    a, b = screen(page, grab), screen(page, drop)

    def near(point, rad):  # mean colour of the vertices around a surface point
        d = np.linalg.norm(p - point, axis=1)
        assert (d < 0.04).sum() > 5
        return rad[d < 0.04].mean(0)

    choose_tool(page, "rotate")
    revision = page.evaluate("window.envpaint.revision")
    drag(page, [a, *[(a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t)
                     for t in np.linspace(0.1, 1, 8)]], steps=3)
    wait_revision_above(page, revision, timeout=300_000)  # the drag iterates to convergence
    _settled(page)
    after = radiance(page)
    assert abs(np.array(state(page)["rotation"])).max() > 1e-3
    # the lighting moved with the drag: the colours around both points changed. Where the
    # grabbed light lands, with no roll, is tests/e2e/test_rotate.py's to show: the drag
    # carries the light (envpaint/grab.py), not section 4.3's colour match under the cursor,
    # which brightened the whole model and rolled the environment (issue 12)
    for point in (grab, drop):
        moved = np.linalg.norm(near(point, after) - near(point, before))
        assert moved > 0.02 * np.linalg.norm(near(point, before)), (point, moved)


def test_escape_while_painting_brings_the_committed_lights_back(page):
    choose_tool(page, "diffuse")
    committed = _settled(page)
    strokes = state(page)["strokes"]
    set_colour(page, "#ff2000", intensity=4.0)
    x, y = screen(page, SPOT)
    page.mouse.move(x - 30, y)
    page.mouse.down()
    page.mouse.move(x + 30, y, steps=6)
    for _ in range(600):  # the live preview arrives: the view shows the stroke's lights
        if not np.allclose(coeffs(page), committed, rtol=1e-3):
            break
        page.wait_for_timeout(100)
    else:
        raise AssertionError("no preview of the stroke reached the page")
    page.keyboard.press("Escape")
    page.mouse.up()
    for _ in range(600):  # preview.drop: the engine sends the committed lights back
        if np.array_equal(coeffs(page), committed):
            break
        page.wait_for_timeout(100)
    else:
        raise AssertionError("the cancelled stroke's lights stayed on screen")
    page.wait_for_timeout(500)
    assert np.array_equal(coeffs(page), committed)
    assert state(page)["strokes"] == strokes  # nothing was recorded
