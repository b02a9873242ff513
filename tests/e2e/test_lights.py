"""Placed lights in the real page (issue 15): the light tool places a rectangle in Reflection
mode where the hover marker said it would go, its row in the Strokes list resizes and
brightens it, a drag on the Lights panel's map canvas moves it (on the model too: the
view's shading follows), a drag on the model with the light tool re-places it (one undo
step), its row renames it, undo brings each step back, and GET /api/export shows the
light's region bright each time (at the new place after the drag, the old place back to
the prior) while the list follows. Then a painted stroke's region on the map canvas
selects its row, and the row's selection marks the region; a preset light's match toggle
lets that stroke set its colour x intensity (the row shows it) and undo fixes it back."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from envpaint.io.envmap import preset_directions, sample_preset
from envpaint.lights.shapes import Light
from envpaint.project import load_project
from envpaint.workflow import scene_from_project
from tests.base.compare import LUMINANCE, relative_l1

from . import ui
from .conftest import radiance, screen, state
from .test_editing import _paint

WIDTH, PRESET = 1024, "mitsuba"
BUNNY_CENTRE = (0.0, 0.45, 0.1)
SIZE_DEG, INTENSITY = 50.0, 8.0


def _export(server) -> np.ndarray:
    return ui.export_map(server, WIDTH, PRESET)


def _light(s: dict) -> Light:
    return Light(**{k: s[k] for k in ("shape", "centre", "size", "aspect", "rotation",
                                      "softness", "colour", "intensity")})


def _inside(light: Light, scale: float = 0.7) -> np.ndarray:
    """The export's pixels inside the light's shape shrunk by ``scale`` (clear of its edge)."""
    dirs = preset_directions(PRESET, WIDTH, WIDTH // 2)
    e1, e2, c = light.frame()
    along = dirs @ c
    a, b = light.half_extents()
    x, y = (dirs @ e1) / np.maximum(along, 1e-9), (dirs @ e2) / np.maximum(along, 1e-9)
    return (along > 0) & (np.abs(x) <= scale * a) & (np.abs(y) <= scale * b)


def _far(*lights: Light) -> np.ndarray:
    """Pixels more than a full light width from every centre given."""
    dirs = preset_directions(PRESET, WIDTH, WIDTH // 2)
    return np.all([dirs @ np.asarray(lt.centre) < math.cos(lt.size) for lt in lights], axis=0)


def _luminance(image: np.ndarray, mask: np.ndarray) -> float:
    return float((image[mask].astype(np.float64) @ LUMINANCE).mean())


def _angle(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return math.degrees(math.acos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))


def _rows(page) -> list[str]:
    return page.eval_on_selector_all(ui.testid("light-row"),
                                     "rows => rows.map(r => r.dataset.lightId)")


def _shading_changes(page, before: np.ndarray, *, timeout: float = 180.0) -> float:
    """Waits until the view's shading differs from ``before`` (its fixed layer re-shaded by
    the server's 'fixed' frame); returns the largest change."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        change = float(np.abs(radiance(page) - before).max())
        if page.evaluate("window.envpaint.fixedVisible()") and change > 0.05:
            return change
        time.sleep(1.0)
    raise AssertionError("the view's shading did not follow the light")


def _map_click(page, direction) -> None:
    """A click on the map canvas at a world direction."""
    page.mouse.click(*page.evaluate("d => window.envpaint.mapToScreen(d)", list(direction)))


def _cell_centre(d) -> list[float]:
    """The centre of the map canvas' 5-degree region cell holding direction d
    (web/src/ui/strokeRegion.ts, 72 x 36 cells in the Mitsuba layout)."""
    x, y, z = np.asarray(d, float) / np.linalg.norm(d)
    u, t = (math.atan2(x, -z) / (2 * math.pi)) % 1.0, math.acos(np.clip(y, -1, 1)) / math.pi
    u, t = (math.floor(u * 72) + 0.5) / 72, (min(math.floor(t * 36), 35) + 0.5) / 36
    phi, theta = 2 * math.pi * u, math.pi * t
    return [math.sin(phi) * math.sin(theta), math.cos(theta), -math.cos(phi) * math.sin(theta)]


def _selected(page, sid: str) -> bool:
    return page.locator(f"[data-stroke-id='{sid}']").get_attribute("aria-selected") == "true"


def _wait_light(page, condition: str) -> dict:
    try:
        page.wait_for_function("(() => { const l = window.envpaint.state.lights; "
                               f"return {condition}; }})()")
    except Exception as exc:  # say what the page holds instead
        shown = state(page)
        raise AssertionError(f"no state with {condition}: revision {shown['revision']}, "
                             f"lights {shown['lights']}") from exc
    ui.wait_view_current(page)
    return state(page)


@pytest.mark.slow
def test_place_resize_drag_undo_and_export(page, server):
    prior = _export(server)
    unlit = radiance(page)

    # the light tool, Reflection, a rectangle: hovering shows where the point reflects
    page.keyboard.press("l")
    page.wait_for_function("window.envpaint.tool === 'light'")
    page.locator(ui.testid("light-tool-method")).select_option("reflection")
    page.locator(ui.testid("light-tool-shape")).select_option("rectangle")
    x, y = screen(page, BUNNY_CENTRE)
    page.mouse.move(x - 3, y)
    page.mouse.move(x, y)
    page.wait_for_function("window.envpaint.lightMarker() !== null")
    marker = page.evaluate("window.envpaint.lightMarker()")
    assert page.locator(ui.testid("light-map")).get_attribute("data-marker") == "shown"
    page.mouse.click(x, y)
    placed = _wait_light(page, "l.length === 1")["lights"][0]
    assert _angle(placed["centre"], marker) < 1.0  # the server's Reflection = the marker
    assert _rows(page) == [placed["id"]]
    row = page.locator(f"[data-light-id={placed['id']}]")
    assert row.get_attribute("aria-selected") == "true"  # the new light is selected

    # resize and brighten it in its row: one light.update each
    for field, value in (("light-size", SIZE_DEG), ("light-intensity", INTENSITY)):
        box = row.locator(ui.testid(field))
        box.fill(str(value))
        box.press("Enter")
    size = math.radians(SIZE_DEG)
    lit = _wait_light(page, f"l.length === 1 && l[0].intensity === {INTENSITY}"
                            f" && Math.abs(l[0].size - {size}) < 1e-6")["lights"][0]
    assert page.locator(ui.testid("light-size")).input_value() == str(int(SIZE_DEG))
    first = _light(lit)
    _shading_changes(page, unlit)  # the light shades the model (the fixed layer)
    shaded = radiance(page)
    exported = _export(server)
    at_first = _inside(first)
    assert _luminance(exported, at_first) > 4 * _luminance(prior, at_first)
    assert relative_l1(exported, prior, PRESET, _far(first)) <= 0.02

    # drag it on the map canvas, a quarter turn about +Y
    c = np.asarray(lit["centre"])
    target = np.array([c[2], c[1], -c[0]])  # Ry(90°) c: u moves a quarter of the width
    canvas = page.locator(ui.testid("light-map"))
    canvas.scroll_into_view_if_needed()
    start = page.evaluate("d => window.envpaint.mapToScreen(d)", c.tolist())
    end = page.evaluate("d => window.envpaint.mapToScreen(d)", target.tolist())
    page.mouse.move(*start)
    page.mouse.down()
    page.mouse.move(*end, steps=12)
    page.mouse.up()
    x0 = repr(float(c[0]))
    moved = _wait_light(page, f"l.length === 1 && Math.abs(l[0].centre[0] - {x0}) > 1e-3")
    moved = moved["lights"][0]
    assert _angle(moved["centre"], target) < 2.0  # a canvas pixel is ~1.3 degrees
    assert _rows(page) == [placed["id"]] and moved["size"] == lit["size"]
    second = _light(moved)
    _shading_changes(page, shaded)  # and moves on the model too
    dragged = _export(server)
    at_second = _inside(second)
    assert _luminance(dragged, at_second) > 4 * _luminance(prior, at_second)
    assert relative_l1(dragged, prior, PRESET, at_first) <= 0.02  # the old place: the prior again
    assert relative_l1(dragged, prior, PRESET, _far(first, second)) <= 0.02
    # the page's own map (the env preview the canvas draws) has it there too
    shape = page.evaluate("window.envpaint.envShape()")
    preview = np.array(page.evaluate("Array.from(window.envpaint.env())")).reshape(shape)
    shown = sample_preset(preview, PRESET, np.array([second.centre, first.centre])) @ LUMINANCE
    assert shown[0] > 4 * shown[1]

    # drag it on the model with the light tool: it follows on the map, one update on release
    x, y = screen(page, BUNNY_CENTRE)
    revision = page.evaluate("window.envpaint.revision")
    before = radiance(page)
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 30, y - 12, steps=8)
    page.wait_for_function("id => document.querySelector('[data-testid=light-map]')"
                           ".dataset.dragging === id", arg=placed["id"])
    assert page.evaluate("window.envpaint.revision") == revision  # nothing sent yet
    page.mouse.up()
    marker = page.evaluate("window.envpaint.lightMarker()")
    drag_revision = revision
    x1 = repr(float(moved["centre"][0]))
    on_model = _wait_light(page, f"l.length === 1 && Math.abs(l[0].centre[0] - {x1}) > 1e-3")
    revision = on_model["revision"]
    on_model = on_model["lights"][0]
    assert revision == drag_revision + 1  # one change, one undo step
    assert _angle(on_model["centre"], marker) < 1.0  # placed by Reflection where the drag ended
    assert _angle(on_model["centre"], moved["centre"]) > 5.0
    assert _rows(page) == [placed["id"]] and on_model["size"] == lit["size"]
    third = _light(on_model)
    preview = np.array(page.evaluate("Array.from(window.envpaint.env())")).reshape(shape)
    shown = sample_preset(preview, PRESET, np.array([third.centre, second.centre])) @ LUMINANCE
    assert shown[0] > 4 * shown[1]  # the map shows it at the new place, not the old
    _shading_changes(page, before)  # and the view's fixed layer follows

    # a click on the map selects the light in the list; off every light, nothing
    canvas.scroll_into_view_if_needed()
    _map_click(page, -np.asarray(third.centre))
    page.wait_for_function(f"document.querySelector('[data-light-id={placed['id']}]')"
                           ".getAttribute('aria-selected') === 'false'")
    _map_click(page, third.centre)
    page.wait_for_function(f"document.querySelector('[data-light-id={placed['id']}]')"
                           ".getAttribute('aria-selected') === 'true'")

    # rename it in its row
    name = row.locator(ui.testid("light-name"))
    name.fill("Key softbox")
    name.press("Enter")
    renamed = _wait_light(page, "l.length === 1 && l[0].name === 'Key softbox'")
    # the one change since the drag (the clicks on the map moved nothing: selecting the
    # light there reflows the list above the canvas, which is no drag)
    assert renamed["revision"] == revision + 1
    assert renamed["lights"][0]["centre"] == on_model["centre"]
    assert row.locator(ui.testid("light-name")).input_value() == "Key softbox"

    # undo: the name, then the drag on the model, then the map drag, the list one row
    page.locator(ui.testid("undo")).click()
    _wait_light(page, "l.length === 1 && l[0].name === 'Light 1'")
    assert page.locator(ui.testid("light-name")).input_value() == "Light 1"
    page.locator(ui.testid("undo")).click()
    again = _wait_light(page, f"l.length === 1 && Math.abs(l[0].centre[0] - {x1}) < 1e-9")
    assert _angle(again["lights"][0]["centre"], moved["centre"]) < 1e-4
    page.locator(ui.testid("undo")).click()
    back = _wait_light(page, f"l.length === 1 && Math.abs(l[0].centre[0] - {x0}) < 1e-9")
    back = back["lights"][0]
    assert _angle(back["centre"], lit["centre"]) < 1e-4 and _rows(page) == [placed["id"]]
    undone = _export(server)
    assert relative_l1(undone, exported, PRESET) <= 0.01
    for _ in range(3):  # the intensity, the size, the placement
        revision = page.evaluate("window.envpaint.revision")
        page.locator(ui.testid("undo")).click()
        page.wait_for_function(f"window.envpaint.revision > {revision}")
    _wait_light(page, "l.length === 0")
    assert _rows(page) == []
    page.wait_for_function("!window.envpaint.fixedVisible()")
    assert relative_l1(_export(server), prior, PRESET) <= 0.01

    # a diffuse stroke's region: where its vertices' normals point, in its colour
    ui.choose_tool(page, "diffuse")
    _paint(page, "#ff8040", 1.0, centre=BUNNY_CENTRE, half_width=6.0)
    ui.wait_view_current(page)
    stroke = state(page)["strokes"][-1]
    sid = stroke["id"]
    page.wait_for_function("id => document.querySelector('[data-testid=light-map]')"
                           ".dataset.regions.split(' ').includes(id)", arg=sid)
    scene = scene_from_project(load_project(server.project))
    mid = np.asarray(stroke["points"][len(stroke["points"]) // 2])
    normal = scene.normals[int(np.argmin(np.linalg.norm(scene.vertices - mid, axis=1)))]
    inside = _cell_centre(normal)
    assert not _selected(page, sid)
    canvas.scroll_into_view_if_needed()
    page.mouse.move(*page.evaluate("d => window.envpaint.mapToScreen(d)", inside))
    page.wait_for_function("id => document.querySelector('[data-testid=light-map]')"
                           ".dataset.hovered === id", arg=sid)
    assert "map-hover" in (page.locator(f"[data-stroke-id='{sid}']").get_attribute("class") or "")
    _map_click(page, inside)
    page.wait_for_function(f"document.querySelector(\"[data-stroke-id='{sid}']\")"
                           ".getAttribute('aria-selected') === 'true'")
    page.wait_for_function("id => document.querySelector('[data-testid=light-map]')"
                           ".dataset.selectedRegion === id", arg=sid)
    page.screenshot(path="/tmp/e2e_lights_region.png")
    _map_click(page, _cell_centre(-normal))  # the far side of the sphere: no region, none selected
    page.wait_for_function(f"document.querySelector(\"[data-stroke-id='{sid}']\")"
                           ".getAttribute('aria-selected') === 'false'")
    page.wait_for_function("document.querySelector('[data-testid=light-map]')"
                           ".dataset.selectedRegion === ''")
    # the list's selection marks the region on the map
    page.locator(f"[data-stroke-id='{sid}']").click()
    page.wait_for_function("id => document.querySelector('[data-testid=light-map]')"
                           ".dataset.selectedRegion === id", arg=sid)

    # match this colour: a preset's light, then its row's toggle lets the stroke set its
    # colour x intensity; the row, the state and the map follow, and undo fixes it back
    page.locator(ui.testid("light-preset")).select_option("soft-overhead")
    overhead = _wait_light(page, "l.length === 1")["lights"][0]
    assert overhead["match"] is False
    row = page.locator(f"[data-light-id={overhead['id']}]")
    if row.get_attribute("aria-selected") != "true":
        row.locator(".chip.light").click()  # selected: its numbers show (not on a field)
    page.wait_for_function(f"document.querySelector('[data-light-id={overhead['id']}]')"
                           ".getAttribute('aria-selected') === 'true'")
    revision = page.evaluate("window.envpaint.revision")
    row.locator(ui.testid("light-match")).click()
    matched = _wait_light(page, "l.length === 1 && l[0].match")
    assert matched["revision"] == revision + 1  # one change, one undo step
    solved = matched["lights"][0]
    k0 = np.asarray(overhead["colour"]) * overhead["intensity"]
    k = np.asarray(solved["colour"]) * solved["intensity"]
    assert np.abs(k - k0).max() > 0.05 * k0.max()  # the stroke moved it
    assert k[0] > k[2]  # towards the orange painted
    page.wait_for_function(f"document.querySelector('[data-light-id={overhead['id']}] "
                           "[data-testid=light-match]').getAttribute('aria-pressed') === 'true'")
    shown = float(row.locator(ui.testid("light-intensity")).input_value())
    assert abs(shown - solved["intensity"]) <= 0.005 + 1e-9
    page.locator(ui.testid("undo")).click()
    back = _wait_light(page, "l.length === 1 && !l[0].match")["lights"][0]
    assert back["intensity"] == overhead["intensity"] and back["colour"] == overhead["colour"]
