"""The browser's PRT shading (web/src/prt, in headless Chromium on SwiftShader) against the
engine's forward render, SceneTransfer.radiance, per vertex, read back from a float target.

The page is web/dist/harness/prt.html; the scene frame (envpaint/viewport/payload.py, in the
binary frame format of docs/protocol.md) is served next to it by a small HTTP server.
"""

from __future__ import annotations

import base64
import functools
import http.server
import os
import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from envpaint.project import load_project
from envpaint.server.frames import encode_frame
from envpaint.viewport.payload import scene_payload
from envpaint.viewport.shader_model import shadow_catcher
from envpaint.workflow import design_from_project, example_project_path

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = Path("/usr/bin/chromium")
DIST = Path(os.environ.get("ENVPAINT_WEB_DIST") or ROOT / "web" / "dist")
HARNESS = DIST / "harness" / "prt.html"
ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
        "--ignore-gpu-blocklist", "--disable-background-networking",
        "--disable-component-update", "--no-first-run"]
TARGET = [0.0, 0.45, 0.0]
EYES = ([0.0, 1.2, 3.2], [2.5, 0.6, -1.8])

pytestmark = [
    pytest.mark.e2e,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="no /usr/bin/chromium"),
    pytest.mark.skipif(not HARNESS.exists(), reason="web/dist is not built (npm run build)"),
]


class _Handler(http.server.SimpleHTTPRequestHandler):
    payload = b""

    def log_message(self, *args) -> None:
        pass

    def do_GET(self) -> None:
        if self.path.split("?")[0] == "/scene.bin":
            self.send_response(200)
            self.send_header("Content-Type", "application/octet-stream")
            self.send_header("Content-Length", str(len(self.payload)))
            self.end_headers()
            self.wfile.write(self.payload)
        else:
            super().do_GET()


@pytest.fixture(scope="module")
def design():
    return design_from_project(load_project(example_project_path()))


@pytest.fixture(scope="module")
def site(design) -> Iterator[str]:
    meta, arrays = scene_payload(design)
    handler = type("Handler", (_Handler,), {"payload": encode_frame(
        {"type": "scene", "revision": 0, "gpu": meta}, arrays)})
    server = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(handler, directory=str(DIST)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


@pytest.fixture(scope="module")
def page(site):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        page = browser.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.set_default_timeout(600_000)  # SwiftShader compiles and shades slowly
        page.goto(f"{site}/harness/prt.html")
        page.wait_for_function("window.prt !== undefined")
        page.evaluate("url => window.prt.load(url)", f"{site}/scene.bin")
        page.errors = errors  # type: ignore[attr-defined]
        yield page
        browser.close()


def readback(page, eye) -> np.ndarray:
    data = page.evaluate("([e, t]) => window.prt.readback(e, t)", [eye, TARGET])
    return np.frombuffer(base64.b64decode(data), np.float32).reshape(-1, 3).astype(np.float64)


def relative_error(actual, expected, floor: float = 0.01):
    """Per-vertex max-channel error over the engine's max channel, on vertices brighter
    than ``floor`` times the 99th percentile."""
    mag = expected.max(axis=1)
    lit = mag > floor * np.percentile(mag, 99)
    return np.abs(actual - expected).max(axis=1)[lit] / mag[lit]


def test_browser_radiance_equals_engine(page, design):
    rng = np.random.default_rng(7)
    coeffs = rng.uniform(0.0, 2.0, (design.basis.size, 3))  # random non-negative lights
    page.evaluate("c => window.prt.setLighting(c)", coeffs.ravel().tolist())
    for eye in EYES:
        gpu = readback(page, eye)
        engine = design.transfer.radiance(coeffs, np.array(eye))
        assert np.isfinite(gpu).all()
        err = relative_error(gpu, engine)
        print(f"eye {eye}: {len(err)} lit vertices, relative error max {err.max():.4%}, "
              f"99th percentile {np.percentile(err, 99):.4%}")
        assert err.max() < 0.01
        # the dim ones too, against the frame's brightness
        scale = np.percentile(engine.max(axis=1), 99)
        assert np.abs(gpu - engine).max() < 1e-3 * scale
    assert not page.errors, page.errors


def test_displayed_pixels_are_exposed_radiance_in_srgb(page, design):
    """The mesh pass shows the read-back radiance times 2^stops, sRGB-encoded: checked on
    ground vertices (large, smoothly lit cells), where a pixel's value is its vertex's."""
    coeffs = np.tile([0.3, 0.25, 0.2], (design.basis.size, 1))
    page.evaluate("c => window.prt.setLighting(c)", coeffs.ravel().tolist())
    page.evaluate("s => window.prt.setExposure(s)", -1.0)
    eye = [0.0, 2.0, 2.6]
    # render first: the meshes rerun the radiance pass themselves for the new lights
    pixels = render_pixels(page, eye)
    radiance = readback(page, eye)
    start = int(design.scene.offsets[1])
    points = design.scene.objects[1].vertices
    x, y, _ = project(points, eye)
    to_eye = eye - points
    to_eye /= np.linalg.norm(to_eye, axis=1, keepdims=True)
    seen = ~design.caster.occluded(points + 1e-4 * to_eye, to_eye)  # not behind the bunny
    inside = (np.abs(x) < 0.9) & (np.abs(y) < 0.9) & seen & _opaque_ground(design, points)
    assert inside.sum() > 50
    col = np.round((x[inside] + 1) / 2 * 512 - 0.5).astype(int)
    row = np.round((y[inside] + 1) / 2 * 512 - 0.5).astype(int)  # readPixels: bottom row first
    shown = pixels[row, col, :3] / 255.0
    expected = srgb(radiance[start:][inside] * 0.5)
    assert np.median(np.abs(shown - expected)) < 2 / 255
    assert np.percentile(np.abs(shown - expected), 90) < 4 / 255


def _opaque_ground(design, points):
    """The ground the view draws opaque: within the fade's start (web/src/view/groundFade.ts)
    of the objects' centre; beyond it the ground blends into the backdrop."""
    objects = np.concatenate([o.vertices for o in design.scene.objects if not o.ground])
    lo, hi = objects[:, [0, 2]].min(axis=0), objects[:, [0, 2]].max(axis=0)
    ground = np.concatenate([o.vertices for o in design.scene.objects if o.ground])
    g_lo, g_hi = ground[:, [0, 2]].min(axis=0), ground[:, [0, 2]].max(axis=0)
    centre, reach = (lo + hi) / 2, np.linalg.norm(hi - lo) / 2
    end = max(0.0, float(min(*(centre - g_lo), *(g_hi - centre))))
    start = min(max(2 * reach, 0.5 * end), 0.85 * end)
    return np.linalg.norm(points[:, [0, 2]] - centre, axis=1) < start


def srgb(linear):
    linear = np.clip(linear, 0, 1)
    return np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * linear ** (1 / 2.4) - 0.055)


def render_pixels(page, eye) -> np.ndarray:
    """(512, 512, 4) RGBA8 of the display path, bottom row first."""
    return np.frombuffer(base64.b64decode(page.evaluate(
        "([e, t]) => window.prt.render(e, t)", [eye, TARGET])), np.uint8).reshape(512, 512, 4)


def project(points, eye):
    """Harness camera (35 degrees, square 512 canvas): pixel x, y in [-1, 1] and depth."""
    eye = np.asarray(eye, np.float64)
    forward = np.array(TARGET) - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0, 1, 0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = points - eye
    depth = rel @ forward
    f = 1.0 / np.tan(np.radians(35) / 2)
    return (rel @ right) / depth * f, (rel @ up) / depth * f, depth


def ground_pixels(design, eye, margin: float = 0.9):
    """Ground vertex indices (into the ground object) the harness camera sees clear of the
    bunny's silhouette (2 px), and the pixel (row from the bottom, column) of each."""
    points = design.scene.objects[1].vertices
    x, y, depth = project(points, eye)
    to_eye = np.asarray(eye) - points
    to_eye /= np.linalg.norm(to_eye, axis=1, keepdims=True)
    seen = ~design.caster.occluded(points + 1e-4 * to_eye, to_eye)  # not behind the bunny
    bx, by, _ = project(design.scene.objects[0].vertices, eye)
    bunny = np.zeros((516, 516), bool)
    bc = np.clip(np.round((bx + 1) / 2 * 512 - 0.5).astype(int), -2, 513) + 2
    br = np.clip(np.round((by + 1) / 2 * 512 - 0.5).astype(int), -2, 513) + 2
    for dr in range(-2, 3):
        for dc in range(-2, 3):
            bunny[np.clip(br + dr, 0, 515), np.clip(bc + dc, 0, 515)] = True
    col = np.round((x + 1) / 2 * 512 - 0.5).astype(int)
    row = np.round((y + 1) / 2 * 512 - 0.5).astype(int)
    ok = (np.abs(x) < margin) & (np.abs(y) < margin) & (depth > 0) & seen
    ok[ok] &= ~bunny[row[ok] + 2, col[ok] + 2]
    inside = np.flatnonzero(ok)
    return inside, row[inside], col[inside]


def test_shadow_catcher_pixels(page, design):
    """Plate mode on the ground (web/src/prt/mesh.frag.glsl): a pixel at a shadowed ground
    vertex shows plate * clamp(with / without, 0, 1) of the numpy model (shader_model), times
    the exposure; where no triangle around a vertex is shadowed (few: the bunny blocks some
    direction of 99.7% of the ground's vertices), exactly the plate; with the shadow catcher
    off, exactly the plate everywhere."""
    meta, arrays = scene_payload(design)
    coeffs = np.random.default_rng(3).uniform(0.0, 1.0, (design.basis.size, 3))
    coeffs[:40] *= 6  # some strong lights, for a clear shadow
    page.evaluate("c => window.prt.setLighting(c)", coeffs.ravel().tolist())
    plate8 = np.array([200, 170, 120])
    c = plate8 / 255
    plate = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    ids, _, without, ratio = shadow_catcher(meta, arrays, coeffs)
    without_js = page.evaluate("p => window.prt.setPlate(p, true)", plate8.tolist())
    assert np.allclose(without_js, without[0], rtol=1e-6)
    start = int(design.scene.offsets[1])
    local = ids - start
    eye = [0.0, 2.0, 2.6]
    inside, row, col = ground_pixels(design, eye)
    faces = design.scene.objects[1].faces
    near_shadow = np.zeros(len(local), bool)  # a vertex of a triangle with a shadowed corner
    shadowed = arrays["shadowed"][ids] > 0
    near_shadow[faces[shadowed[faces].any(axis=1)].ravel()] = True
    for stops in (0.0, -1.0):
        page.evaluate("s => window.prt.setExposure(s)", stops)
        shown = render_pixels(page, eye)[row, col, :3].astype(np.float64)
        expected = np.round(srgb(plate * ratio[inside] * 2.0 ** stops) * 255)
        dark = shadowed[inside] & (ratio[inside].min(axis=1) < 0.9)
        clear = ~near_shadow[inside]
        assert dark.sum() > 30
        diff = np.abs(shown - expected)
        print(f"exposure {stops:+g}: {dark.sum()} shadowed pixels (ratio down to "
              f"{ratio[inside][dark].min():.3f}): |8-bit error| median "
              f"{np.median(diff[dark]):.1f}, max {diff[dark].max():.0f}, "
              f"90th percentile {np.percentile(diff[dark], 90):.1f}; {clear.sum()} clear pixels, "
              f"max error {diff[clear].max(initial=0):.0f}")
        assert np.median(diff[dark]) <= 1.0
        assert np.percentile(diff[dark], 90) <= 3.0
        assert diff[clear].max(initial=0) == 0  # the plate itself
    page.evaluate("s => window.prt.setExposure(s)", 0.0)
    page.evaluate("p => window.prt.setPlate(p, false)", plate8.tolist())
    off = render_pixels(page, eye)[row, col, :3].astype(np.float64)
    assert np.abs(off - np.round(srgb(plate) * 255)).max() == 0
    page.evaluate("() => window.prt.setPlate(null, false)")


def test_the_frame_timer_the_bench_reads(page, design):
    """window.prt.time, with which bench/browser.py times frames with a moving eye (the
    glossy pass reruns each frame): one finite, positive time per frame after the first,
    and their median. How long a frame takes is the benchmark's figure (docs/benchmarks.md),
    not a test's: on a shared machine under SwiftShader any bound is either loose enough to
    mean nothing or a flake. A frame that hangs fails on the page's 600 s timeout."""
    page.evaluate("c => window.prt.setLighting(c)",
                  np.full(design.basis.size * 3, 0.5).tolist())
    timing = page.evaluate("([e, t]) => window.prt.time(e, t, 3)", [EYES[0], TARGET])
    print(f"frame time, {design.scene.n_vertices} vertices, {design.basis.size} lights: "
          f"median {timing['median']:.0f} ms of {[round(t) for t in timing['all']]}")
    times = timing["all"]
    assert len(times) == 3 and all(np.isfinite(t) and t > 0 for t in times), timing
    assert timing["median"] == sorted(times)[1], timing
    assert not page.errors, page.errors
