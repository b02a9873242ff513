"""The strokes panel (issue 12, item 2): each row shows the colour reached and the
percentage as the engine's attainment has them, a missed stroke says which stroke pulls it
off, a rename survives a reload, and a strength change solves again."""

from __future__ import annotations

import numpy as np

from envpaint.attainment import attainment
from envpaint.project import load_project
from envpaint.workflow import design_from_project

from .conftest import coeffs, open_designer, state, surface_point, wait_revision_above
from .test_editing import _paint
from .ui import choose_tool
from .ui import testid as tid

WARM, COOL = (-0.04, 0.45, 0.1), (0.04, 0.45, 0.1)  # side by side: they pull against each other


def _settle(page, revision: int) -> None:
    wait_revision_above(page, revision)
    page.wait_for_function("window.envpaint.lightingRevision === window.envpaint.revision",
                           timeout=180_000)


def _row(page, sid: str):
    return page.locator(f"[data-testid=stroke-row][data-stroke-id='{sid}']")


def _srgb8(linear: np.ndarray) -> np.ndarray:
    c = np.clip(linear / max(1.0, float(linear.max())), 0, 1)
    s = np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)
    return np.round(s * 255)


def _css_rgb(page, locator) -> np.ndarray:
    text = locator.evaluate("e => getComputedStyle(e).backgroundColor")  # "rgb(r, g, b)"
    return np.array([float(v) for v in text[text.index("(") + 1:-1].split(",")[:3]])


def test_rows_show_the_engines_attainment_names_stay_and_strength_solves(browser, server):
    page = open_designer(browser, server.url)
    choose_tool(page, "diffuse")
    _paint(page, "#ff6020", 1.0, centre=surface_point(page, server.project, WARM),
           half_width=6.0)
    _paint(page, "#2060ff", 1.0, centre=surface_point(page, server.project, COOL),
           half_width=6.0)
    page.wait_for_function("window.envpaint.lightingRevision === window.envpaint.revision",
                           timeout=180_000)
    warm, cool = (s["id"] for s in state(page)["strokes"][-2:])
    names = {s["id"]: s["name"] for s in state(page)["strokes"]}
    assert names[warm] != names[cool] and names[cool].startswith("Stroke ")

    engine = attainment(design_from_project(load_project(server.project)))
    for sid in (warm, cool):
        a, row = engine[sid], _row(page, sid)
        assert row.locator(tid("stroke-reached")).inner_text() == \
            f"{max(0, round(100 * (1 - a.miss)))} %"
        shown = _css_rgb(page, row.locator(tid("stroke-achieved")))
        assert np.abs(shown - _srgb8(np.array(a.achieved))).max() <= 1, (sid, shown)
    missed = [sid for sid in (warm, cool) if engine[sid].status == "missed"]
    assert missed, "two strokes side by side in red and blue cannot both be met"
    other = {warm: cool, cool: warm}
    for sid in missed:  # the row says which stroke pulls it off, by name
        why = _row(page, sid).locator(tid("stroke-why"))
        why.locator("summary").click()
        assert names[other[sid]] in why.inner_text()

    # a rename is kept in the file and survives a reload, in place
    revision = page.evaluate("window.envpaint.revision")
    field = _row(page, warm).locator(tid("stroke-name"))
    field.fill("warm key")
    field.press("Enter")
    _settle(page, revision)
    order = [s["id"] for s in state(page)["strokes"]]
    page.reload()
    page.wait_for_function("window.envpaint.state !== null && window.envpaint.ready",
                           timeout=180_000)
    assert [s["id"] for s in state(page)["strokes"]] == order
    assert _row(page, warm).locator(tid("stroke-name")).input_value() == "warm key"
    assert load_project(server.project).strokes[order.index(warm)].name == "warm key"

    # a stronger stroke solves again and comes closer to its colour
    before, miss = coeffs(page), _row(page, cool).locator(tid("stroke-reached")).inner_text()
    revision = page.evaluate("window.envpaint.revision")
    strength = _row(page, cool).locator(tid("stroke-strength"))
    strength.fill("20")
    strength.press("Tab")
    _settle(page, revision)
    after = {s["id"]: s for s in state(page)["strokes"]}
    assert after[cool]["strength"] == 20
    assert not np.allclose(coeffs(page), before, rtol=1e-4)
    assert after[cool]["attainment"]["miss"] < engine[cool].miss
    assert _row(page, cool).locator(tid("stroke-reached")).inner_text() != miss
    page.screenshot(path="/tmp/strokes_panel.png")
    page.close()
