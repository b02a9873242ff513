"""The first view a user gets (web/README.md, "The view settings and the first view"): a new
design is empty and nothing behind it is white; the ground fades into the backdrop; *Open
example* brings the showcase at a view whose backdrop does not clip.

The backdrop's pixels are the ones that change when the backdrop goes from the environment
to grey (everything else on the canvas is drawn over it).
"""

from __future__ import annotations

import base64
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from .conftest import ROOT, URL, open_designer, screen
from .ui import testid as sel
from .ui import wait_view_current

pytestmark = pytest.mark.slow  # SwiftShader: the glossy example twice


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    """`envpaint serve` with no argument, in a new workspace."""
    home = tmp_path_factory.mktemp("workspace") / "home"
    env = dict(os.environ, ENVPAINT_HOME=str(home), PYTHONUNBUFFERED="1")
    log = open(home.parent / "server.log", "ab")
    process = subprocess.Popen([sys.executable, "-m", "envpaint.cli", "serve", "--no-browser"],
                               stdout=subprocess.PIPE, stderr=log, env=env, cwd=ROOT)
    assert process.stdout is not None
    deadline = time.monotonic() + 240
    url = None
    while url is None and time.monotonic() < deadline:
        line = process.stdout.readline().decode(errors="replace")
        if not line and process.poll() is not None:
            raise RuntimeError((home.parent / "server.log").read_text()[-2000:])
        if m := URL.search(line):
            url = m.group(0)
    yield url, home
    process.terminate()
    process.wait(timeout=20)


def _pixels(page) -> np.ndarray:
    d = page.evaluate("window.envpaint.readPixels()")
    rgba = np.frombuffer(base64.b64decode(d["rgba"]), np.uint8)
    return rgba.reshape(d["height"], d["width"], 4)[..., :3]


def _backdrop(page, mode: str) -> np.ndarray:
    page.locator(sel("backdrop")).select_option(mode)
    page.wait_for_function(f"document.querySelector('[data-testid=backdrop]').value === '{mode}'")
    return _pixels(page)


def _clipped_backdrop(page) -> tuple[float, float]:
    """(share of the backdrop's pixels with a channel at 255 in the view as it opened, the
    same with the environment behind the model); the backdrop is put back."""
    chosen = page.locator(sel("backdrop")).input_value()
    shown = _pixels(page)
    env, grey = _backdrop(page, "env"), _backdrop(page, "grey")
    _backdrop(page, chosen)
    behind = (env != grey).any(axis=2)
    assert behind.mean() > 0.2, behind.mean()
    return (float((shown[behind] == 255).any(axis=1).mean()),
            float((env[behind] == 255).any(axis=1).mean()))


def _canvas_pixel(page, point) -> tuple[int, int]:
    """The drawing buffer's (row, column) of a world point (readPixels is top row first)."""
    x, y = screen(page, point)
    rect = page.evaluate("window.envpaint.canvasRect()")
    frame = page.evaluate("window.envpaint.readPixels()")
    col = int((x - rect["left"]) / rect["width"] * frame["width"])
    row = int((y - rect["top"]) / rect["height"] * frame["height"])
    return row, col


def test_a_new_design_is_empty_clips_nothing_and_its_ground_fades(browser, workspace):
    url, _home = workspace
    page = open_designer(browser, url)
    try:
        state = page.evaluate("window.envpaint.state")
        assert state["project"]["name"] == "untitled" and state["strokes"] == []
        assert state["view"] is None  # none saved: the page chose it
        assert page.evaluate("window.envpaint.exposure") == 0
        shown, env = _clipped_backdrop(page)
        print(f"new design: {shown:.1%} of the backdrop clipped")
        assert shown == 0 and env == 0
        # opaque ground near the bunny, the backdrop through it near the ground's edge
        near, far = (_canvas_pixel(page, p) for p in ([0.9, 0.0, 0.6], [1.2, 0.0, -2.6]))
        env_px, grey_px = _backdrop(page, "env"), _backdrop(page, "grey")
        _backdrop(page, "env")
        assert (env_px[near] == grey_px[near]).all(), (env_px[near], grey_px[near])
        assert np.abs(env_px[far].astype(int) - grey_px[far].astype(int)).max() > 60, \
            (env_px[far], grey_px[far])
    finally:
        page.close()


def test_open_example_brings_the_showcase_at_a_view_that_does_not_clip(browser, workspace):
    url, home = workspace
    page = open_designer(browser, url)
    try:
        chosen = page.evaluate("window.envpaint.timings.firstViewChosenMs")
        page.locator(sel("open-example")).click()
        page.wait_for_function("window.envpaint.state.project.name === 'example'"
                               " && window.envpaint.state.strokes.length > 0", timeout=240_000)
        wait_view_current(page)
        # the example has no saved view: the page chooses one once its lit frame is drawn
        page.wait_for_function(f"window.envpaint.timings.firstViewChosenMs > {chosen or 0}",
                               timeout=240_000)
        assert (home / "example.json").is_file()
        shown, env = _clipped_backdrop(page)
        exposure = page.evaluate("window.envpaint.exposure")
        backdrop = page.locator(sel("backdrop")).input_value()
        print(f"example: {exposure:+.1f} EV, backdrop {backdrop}: {shown:.1%} of the backdrop "
              f"clipped ({env:.1%} with the environment behind)")
        assert shown <= 0.01
    finally:
        page.close()
