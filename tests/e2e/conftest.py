"""End-to-end fixtures: a real `envpaint serve` subprocess and headless Chromium.

The server runs on a copy of the bundled example project in a temporary folder; the
browser is Debian's Chromium driven by Playwright, rendering WebGL2 with SwiftShader.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from envpaint.workflow import example_project_path

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = Path("/usr/bin/chromium")
DIST = Path(os.environ.get("ENVPAINT_WEB_DIST") or ROOT / "web" / "dist") / "index.html"
URL = re.compile(r"http://127\.0\.0\.1:(\d+)/\?token=([A-Za-z0-9_\-]+)")
BROWSER_ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                "--ignore-gpu-blocklist", "--disable-background-networking",
                "--disable-component-update", "--no-first-run"]


def _missing() -> str | None:
    if not CHROMIUM.exists():
        return "Debian's chromium is not installed (./run test installs it)"
    if not DIST.exists():
        return "web/dist is not built (./run test builds it)"
    return None


def pytest_collection_modifyitems(config, items):
    reason = _missing()
    ours = [i for i in items if "tests/e2e" in str(i.fspath).replace(os.sep, "/")]
    if ours and reason and os.environ.get("ENVPAINT_REQUIRE_E2E"):  # set by ./run test
        raise pytest.UsageError(f"end-to-end tests cannot run: {reason}")
    for item in ours:
        item.add_marker(pytest.mark.e2e)
        if reason:
            item.add_marker(pytest.mark.skip(reason=reason))


@dataclass
class Server:
    """A running `envpaint serve` on a project file."""

    project: Path
    process: subprocess.Popen
    port: int
    token: str

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/?token={self.token}"

    @property
    def origin(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def stop(self, *, kill: bool = False) -> None:
        if self.process.poll() is None:
            if kill:
                self.process.kill()
            else:
                self.process.terminate()
            try:
                self.process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


def start_server(project: Path, *, port: int = 0, timeout: float = 240.0) -> Server:
    """Start the server on ``project`` and wait for its URL line (first launch precomputes)."""
    env = dict(os.environ, ENVPAINT_HOME=str(project.parent / "home"), PYTHONUNBUFFERED="1")
    cmd = [sys.executable, "-m", "envpaint.cli", "serve", str(project), "--no-browser"]
    if port:
        cmd += ["--port", str(port)]
    log = open(project.parent / "server.log", "ab")
    process = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=log, env=env, cwd=ROOT)
    assert process.stdout is not None
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = process.stdout.readline().decode(errors="replace")
        if not line and process.poll() is not None:
            raise RuntimeError(f"envpaint serve exited with {process.returncode}: "
                               + (project.parent / "server.log").read_text()[-2000:])
        if m := URL.search(line):
            return Server(project, process, int(m.group(1)), m.group(2))
    process.kill()
    raise RuntimeError("envpaint serve printed no URL in time")


def new_project(folder: Path) -> Path:
    """The bundled default scene with its example strokes removed: a blank design."""
    folder.mkdir(parents=True, exist_ok=True)
    project = folder / "design.json"
    doc = json.loads(example_project_path().read_text())
    doc["strokes"] = []
    project.write_text(json.dumps(doc, indent=2))
    return project


@pytest.fixture(scope="module")
def server(tmp_path_factory) -> Iterator[Server]:
    s = start_server(new_project(tmp_path_factory.mktemp("project")))
    yield s
    s.stop()


@pytest.fixture(scope="module")
def browser():
    """Per module: Playwright's sync API runs an event loop on this thread while it lives,
    which would break the asyncio tests that xdist may run next in the same worker."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=BROWSER_ARGS, headless=True)
        yield b
        b.close()


def open_designer(browser, url: str, *, width: int = 1280, height: int = 800):
    """A fresh page on the designer, returned once the first shaded frame is drawn."""
    page = browser.new_page(viewport={"width": width, "height": height}, accept_downloads=True)
    page.set_default_timeout(120_000)  # SwiftShader on a busy 2-core machine is slow
    page.goto(url)
    page.wait_for_function("window.envpaint && window.envpaint.ready === true", timeout=180_000)
    return page


@pytest.fixture
def page(browser, server):
    p = open_designer(browser, server.url)
    yield p
    p.close()


# ----------------------------------------------------------------------- page helpers


def coeffs(page) -> np.ndarray:
    flat = page.evaluate("Array.from(window.envpaint.coeffs())")
    return np.array(flat, np.float64).reshape(-1, 3)


def radiance(page) -> np.ndarray:
    """Per-vertex linear radiance (N, 3) as the browser shades it, read from a float target."""
    return np.array(page.evaluate("Array.from(window.envpaint.readbackRadiance())"),
                    np.float64).reshape(-1, 3)


def positions(page) -> np.ndarray:
    return np.array(page.evaluate("Array.from(window.envpaint.vertexPositions())"),
                    np.float64).reshape(-1, 3)


def state(page) -> dict:
    return page.evaluate("window.envpaint.state")


def screen(page, point) -> tuple[float, float]:
    x, y = page.evaluate("p => window.envpaint.worldToScreen(p)", [float(v) for v in point])
    return float(x), float(y)


def wait_revision_above(page, revision: int, timeout: float = 180_000) -> None:
    page.wait_for_function(f"window.envpaint.revision > {revision}", timeout=timeout)


def wait_lighting_after(page, count: int, timeout: float = 180_000) -> None:
    page.wait_for_function(f"window.envpaint.lightingFrames > {count}", timeout=timeout)


def drag(page, points, *, button: str = "left", steps: int = 4) -> None:
    """Real mouse events along screen points: press at the first, move through, release."""
    page.mouse.move(*points[0])
    page.mouse.down(button=button)
    for p in points[1:]:
        page.mouse.move(*p, steps=steps)
    page.mouse.up(button=button)


def surface_point(page, project: Path, aim) -> np.ndarray:
    """Where the camera ray towards ``aim`` first meets the scene (the engine's own ray cast)."""
    from envpaint.precompute.raycast import RayCaster
    from envpaint.project import load_project
    from envpaint.workflow import scene_from_project

    scene = scene_from_project(load_project(project))
    eye = np.array(page.evaluate("window.envpaint.cameraEye()"), np.float64)
    ray = np.subtract(aim, eye) / np.linalg.norm(np.subtract(aim, eye))
    hit = RayCaster(scene.vertices, scene.faces).first_hit(eye[None], ray[None])
    assert hit["primID"][0] >= 0, f"the camera ray towards {aim} misses the scene"
    return eye + ray * float(hit["tfar"][0])
