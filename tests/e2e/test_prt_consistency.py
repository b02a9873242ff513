"""The browser's PRT shading (web/src/prt, in headless Chromium on SwiftShader) against the
engine's forward render, SceneTransfer.radiance, per vertex, read back from a float target.

The page is web/dist/harness/prt.html; the scene frame (envpaint/server/gpu.py, in the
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

from envpaint.io.project import load_project
from envpaint.server.frames import encode_frame
from envpaint.server.gpu import scene_payload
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
    assert not page.errors, page.errors  # type: ignore[attr-defined]


def test_displayed_pixels_are_exposed_radiance_in_srgb(page, design):
    """The mesh pass shows the read-back radiance times 2^stops, sRGB-encoded: checked on
    ground vertices (large, smoothly lit cells), where a pixel's value is its vertex's."""
    coeffs = np.tile([0.3, 0.25, 0.2], (design.basis.size, 1))
    page.evaluate("c => window.prt.setLighting(c)", coeffs.ravel().tolist())
    page.evaluate("s => window.prt.setExposure(s)", -1.0)
    eye = [0.0, 2.0, 2.6]
    # render first: the meshes rerun the radiance pass themselves for the new lights
    pixels = np.frombuffer(base64.b64decode(page.evaluate(
        "([e, t]) => window.prt.render(e, t)", [eye, TARGET])), np.uint8).reshape(512, 512, 4)
    radiance = readback(page, eye)
    ground = design.scene.objects[1]
    start = int(design.scene.offsets[1])
    points = ground.vertices
    # project with the harness camera (35 degree vertical field of view, square canvas)
    forward = np.array(TARGET) - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0, 1, 0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = points - eye
    depth = rel @ forward
    f = 1.0 / np.tan(np.radians(35) / 2)
    x = (rel @ right) / depth * f
    y = (rel @ up) / depth * f
    to_eye = eye - points
    to_eye /= np.linalg.norm(to_eye, axis=1, keepdims=True)
    seen = ~design.caster.occluded(points + 1e-4 * to_eye, to_eye)  # not behind the bunny
    inside = (np.abs(x) < 0.9) & (np.abs(y) < 0.9) & seen
    assert inside.sum() > 50
    col = np.round((x[inside] + 1) / 2 * 512 - 0.5).astype(int)
    row = np.round((y[inside] + 1) / 2 * 512 - 0.5).astype(int)  # readPixels: bottom row first
    shown = pixels[row, col, :3] / 255.0
    linear = np.clip(radiance[start:][inside] * 0.5, 0, 1)
    srgb = np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * linear ** (1 / 2.4) - 0.055)
    assert np.median(np.abs(shown - srgb)) < 2 / 255
    assert np.percentile(np.abs(shown - srgb), 90) < 4 / 255


def test_frame_time(page, design):
    """Frames with a moving eye (the glossy pass reruns each frame), on SwiftShader."""
    page.evaluate("c => window.prt.setLighting(c)",
                  np.full(design.basis.size * 3, 0.5).tolist())
    timing = page.evaluate("([e, t]) => window.prt.time(e, t, 3)", [EYES[0], TARGET])
    print(f"frame time, {design.scene.n_vertices} vertices, {design.basis.size} lights: "
          f"median {timing['median']:.0f} ms of {[round(t) for t in timing['all']]}")
    assert timing["median"] < 120_000
