"""A placed light dragged on the map canvas shades the model live (issue 15): before the
release, the model's pixels brighten where the bunny mirrors the light's new place and dim
where it mirrored the old one (light.drag's preview lighting frames); the release commits
one change, shaded exactly, and undo puts the light back. Then the latency the user sees:
after an idle spell, from one pointer move of the held drag to the view's first frame
drawn with that move's lighting (the median of several)."""

from __future__ import annotations

import json
import math
import statistics

import numpy as np
import pytest

from envpaint.project import load_project
from envpaint.workflow import scene_from_project

from . import ui
from .conftest import new_project as blank_project
from .conftest import radiance, start_server, state

LUMINANCE = np.array([0.2126, 0.7152, 0.0722])
ON_BUNNY = (0.0, 0.495, 0.2858)
TURN = math.radians(35.0)  # the drag carries the light this far about +Y
INTENSITY = 20.0
IDLE_S = 2.0
LATENCY_MOVES = 5


def _unit(v) -> np.ndarray:
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v)


def turned(c, angle: float) -> list[float]:
    x, y, z = c
    cos, sin = math.cos(angle), math.sin(angle)
    return [cos * x + sin * z, y, -sin * x + cos * z]


def _mirror_centre(scene, eye) -> list[float]:
    """Where a light must be for the bunny to mirror it at ON_BUNNY, seen from ``eye``."""
    k = int(np.argmin(np.linalg.norm(scene.vertices - np.asarray(ON_BUNNY), axis=1)))
    n, v = scene.normals[k], _unit(np.asarray(eye) - scene.vertices[k])
    return _unit(2 * (n @ v) * n - v).tolist()


def mirrors(scene, eye, centre, degrees: float = 12.0) -> np.ndarray:
    """The vertices that mirror ``eye`` into ``centre`` (within ``degrees``)."""
    p, n = scene.vertices, scene.normals
    v = np.asarray(eye) - p
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    r = 2 * np.sum(n * v, axis=1, keepdims=True) * n - v
    facing = np.sum(n * v, axis=1) > 0.2
    return np.nonzero(facing & (r @ np.asarray(centre) > math.cos(math.radians(degrees))))[0]


@pytest.fixture(scope="module")
def lit_server(tmp_path_factory):
    """The blank default scene with one bright rectangle the bunny mirrors at ON_BUNNY."""
    project = blank_project(tmp_path_factory.mktemp("drag"))
    doc = json.loads(project.read_text())
    scene = scene_from_project(load_project(project))
    centre = _mirror_centre(scene, doc["camera"]["eye"])
    # hidden: the page shows it once it is ready, so its 'fixed' frame comes after the page's
    # scene (a fixed frame sent with the greeting can beat the page's model being built)
    doc["lighting"]["lights"] = [{"id": "l1", "shape": "rectangle", "centre": centre,
                                  "size": 0.5, "softness": 0.02, "intensity": INTENSITY,
                                  "hidden": True}]
    project.write_text(json.dumps(doc, indent=2))
    s = start_server(project)
    yield s
    s.stop()


@pytest.fixture
def page(browser, lit_server):
    from .conftest import open_designer

    p = open_designer(browser, lit_server.url)
    yield p
    p.close()


def _luminance(rgb: np.ndarray, ids: np.ndarray) -> float:
    return float((rgb[ids] @ LUMINANCE).mean())


# the time of the next pointermove, and of the view's first frame drawn after it with a
# lighting frame that came after it (window.envpaint: frames().at is the last draw's
# performance.now(); nothing else draws the model while the held drag idles)
WATCH = """() => {
    const e = window.envpaint;
    const log = { inputAt: -1, lit: -1, drawn: -1, drawnAt: -1, count: -1 };
    window.__drag = log;
    window.addEventListener("pointermove", () => {
        log.inputAt = performance.now(); log.lit = e.lightingFrames; log.drawn = e.frames().frames;
    }, { once: true, capture: true });
    const tick = () => {
        const f = e.frames();
        if (log.inputAt >= 0 && e.lightingFrames > log.lit && f.frames > log.drawn) {
            log.drawnAt = f.at;
            log.count = f.frames - log.drawn;
            return;
        }
        requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
}"""


def test_a_drag_on_the_map_canvas_shades_the_model_before_the_release(page, lit_server):
    shown = page.evaluate("window.envpaint.revision")
    page.locator(ui.testid("light-visibility")).click()
    page.wait_for_function(f"window.envpaint.revision > {shown}", timeout=180_000)
    ui.wait_fixed_shown(page)
    scene = scene_from_project(load_project(lit_server.project))
    eye = page.evaluate("window.envpaint.camera().eye")
    [light] = state(page)["lights"]
    start = light["centre"]
    end = turned(start, TURN)
    old_ids, new_ids = mirrors(scene, eye, start), mirrors(scene, eye, end)
    assert len(old_ids) > 10 and len(new_ids) > 10
    ui.idle_view(page, 1.0)
    before = radiance(page)
    revision = page.evaluate("window.envpaint.revision")

    canvas = page.locator(ui.testid("light-map"))
    canvas.scroll_into_view_if_needed()
    a = page.evaluate("d => window.envpaint.mapToScreen(d)", start)
    b = page.evaluate("d => window.envpaint.mapToScreen(d)", end)
    frames = page.evaluate("window.envpaint.lightingFrames")
    page.mouse.move(*a)
    page.mouse.down()
    page.mouse.move(*b, steps=10)
    page.wait_for_function(f"window.envpaint.lightingFrames > {frames}", timeout=60_000)
    ui.idle_view(page, 1.5)  # the newest position's frame is in
    during = radiance(page)
    assert page.evaluate("window.envpaint.revision") == revision  # nothing committed yet
    gain_new = _luminance(during, new_ids) - _luminance(before, new_ids)
    gain_old = _luminance(during, old_ids) - _luminance(before, old_ids)
    print(f"\nthe model during the drag: {gain_new:+.3f} where it mirrors the new place, "
          f"{gain_old:+.3f} at the old (mean luminance of {len(new_ids)}, {len(old_ids)} vertices)")
    assert gain_new > 0.05 and gain_old < -0.05

    # the latency: after an idle spell, one move of the held drag until the view draws it
    waits = []
    for k in range(LATENCY_MOVES):
        ui.idle_view(page, IDLE_S)
        page.evaluate(WATCH)
        step = page.evaluate("d => window.envpaint.mapToScreen(d)",
                             turned(start, TURN * (1.0 - 0.1 * (k + 1))))
        page.mouse.move(*step)
        page.wait_for_function("window.__drag.drawnAt >= 0", timeout=60_000)
        log = page.evaluate("window.__drag")
        waits.append(log["drawnAt"] - log["inputAt"])
        assert log["count"] == 1, log  # the one frame drawn since the move: the lighting's
    median = statistics.median(waits)
    print(f"a drag move after {IDLE_S:.0f} s idle to the view's frame with it: median "
          f"{median:.0f} ms ({', '.join(f'{w:.0f}' for w in waits)})")

    page.mouse.move(*b)
    page.mouse.up()
    page.wait_for_function(f"window.envpaint.revision === {revision + 1}", timeout=180_000)
    moved = state(page)["lights"][0]["centre"]
    assert math.degrees(math.acos(min(1.0, float(np.dot(_unit(moved), _unit(end)))))) < 3.0
    ui.wait_fixed_shown(page)
    page.wait_for_function("window.envpaint.lightingRevision === window.envpaint.revision")
    ui.idle_view(page, 1.0)
    after = radiance(page)
    assert _luminance(after, new_ids) - _luminance(before, new_ids) > 0.05
    page.locator(ui.testid("undo")).click()
    page.wait_for_function(f"window.envpaint.revision === {revision + 2}", timeout=180_000)
    back = state(page)["lights"][0]["centre"]
    assert np.allclose(back, start, atol=1e-9)
