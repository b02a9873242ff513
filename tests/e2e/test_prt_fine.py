"""The refined lights in the browser (issue 14; envpaint/viewport/fine.py, radiance.glsl
PRT_FINE, PrtScene.setFine) in headless Chromium on SwiftShader against the engine's
Design.radiance, per vertex: the example with refinement on after its specular stroke and a
bright dab on its highlight (as tests/viewport/test_fine.py). The gate: at the refined
highlight the view is the engine within the PRT tolerance (test_prt_consistency's 1 %),
and the same page without the fine lobes is far off. And the frame time with and without."""

from __future__ import annotations

import functools
import http.server
import threading
from collections.abc import Iterator

import numpy as np
import pytest

from envpaint.server.frames import encode_frame
from tests.e2e.test_prt_consistency import (
    ARGS,
    CHROMIUM,
    DIST,
    EYES,
    HARNESS,
    TARGET,
    readback,
    relative_error,
)
from tests.e2e.test_prt_fixed import _Handler
from tests.viewport.test_fine import refined  # noqa: F401  (the refined design, a fixture)

pytestmark = [
    pytest.mark.e2e,
    pytest.mark.slow,  # the example's fine table, and SwiftShader
    pytest.mark.skipif(not CHROMIUM.exists(), reason="no /usr/bin/chromium"),
    pytest.mark.skipif(not HARNESS.exists(), reason="web/dist is not built (npm run build)"),
]
ROTATION = [0.0, 0.0, 0.0]


def _lighting(fine_meta, fine) -> bytes:
    return encode_frame({"type": "lighting", "revision": 0, "seq": -1, "preview": False,
                         "rotation": ROTATION, "fine": fine_meta}, fine)


@pytest.fixture(scope="module")
def page(refined) -> Iterator:  # noqa: F811
    from playwright.sync_api import sync_playwright

    design, meta, arrays, fine_meta, fine = refined
    assert fine_meta is not None
    files = {"/scene.bin": encode_frame({"type": "scene", "revision": 0, "gpu": meta}, arrays),
             "/fine.bin": _lighting(fine_meta, fine), "/coarse.bin": _lighting(None, {})}
    handler = type("Handler", (_Handler,), {"files": files})
    server = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(handler, directory=str(DIST)))
    threading.Thread(target=server.serve_forever, daemon=True).start()
    site = f"http://127.0.0.1:{server.server_address[1]}"
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        page = browser.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.set_default_timeout(600_000)
        page.goto(f"{site}/harness/prt.html")
        page.wait_for_function("window.prt !== undefined")
        page.evaluate("url => window.prt.load(url)", f"{site}/scene.bin")
        page.evaluate("([c, r]) => window.prt.setLighting(c, r)",
                      [design.lighting.ravel().tolist(), ROTATION])
        page.errors = errors  # type: ignore[attr-defined]
        page.site = site  # type: ignore[attr-defined]
        yield page
        browser.close()
    server.shutdown()
    server.server_close()


def test_browser_fine_lobes_are_the_engine_at_the_refined_highlight(page, refined):  # noqa: F811
    design, _, _, fine_meta, _ = refined
    eye = np.array(EYES[0])
    engine = design.radiance(eye)
    coarse = design.transfer.radiance(design.lighting, eye)
    assert page.evaluate("url => window.prt.loadFine(url)",
                         f"{page.site}/fine.bin") == fine_meta["count"]
    gpu = readback(page, EYES[0])
    assert page.evaluate("url => window.prt.loadFine(url)", f"{page.site}/coarse.bin") == 0
    without = readback(page, EYES[0])
    err = relative_error(gpu, engine)
    mag = engine.max(axis=1)
    lit = mag > 0.01 * np.percentile(mag, 99)
    share = (engine - coarse).max(axis=1)[lit] / mag[lit]
    spot = share > 0.2  # the lit vertices the fine lobes add more than a fifth to
    off = relative_error(without, engine)
    print(f"{fine_meta['count']} fine lobes, {spot.sum()} highlight vertices: browser vs "
          f"engine max {err[spot].max():.4%}, all lit max {err.max():.4%}, 99th "
          f"{np.percentile(err, 99):.4%}; without the fine lobes at the highlight min "
          f"{off[spot].min():.3f}, max {off[spot].max():.3f}")
    assert spot.sum() >= 30
    assert err.max() < 0.01  # test_prt_consistency's tolerance
    assert off[spot].min() > 0.1  # the gate: without them the view is far off
    assert not page.errors, page.errors


def test_frame_time_with_and_without_fine_lobes(page, refined):  # noqa: F811
    """Figures for the report (docs/viewport.md), not a bound."""
    times: dict[str, list[float]] = {}
    for name in ("coarse", "fine", "coarse", "fine"):
        page.evaluate("url => window.prt.loadFine(url)", f"{page.site}/{name}.bin")
        times.setdefault(name, []).append(
            page.evaluate("([e, t]) => window.prt.time(e, t, 3)", [EYES[0], TARGET])["median"])
    print("frame time (median ms): " + ", ".join(f"{k} {v}" for k, v in times.items()))
    assert all(np.isfinite(v).all() and min(v) > 0 for v in times.values())
    assert not page.errors, page.errors
