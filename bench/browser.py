"""The browser's forward render: per-frame time of the PRT harness page in headless Chromium
(SwiftShader, WebGL2 in software), when the page and the browser are there.

The page is ``web/dist/harness/prt.html`` (``npm run build`` in ``web/``; the environment
variable ENVPAINT_WEB_DIST points at another build), served from a local HTTP server
(module scripts do not load from file://) together with the design's 'scene' frame
(``envpaint.viewport.scene_payload``, encoded as the server sends it). The page's hook is
``window.prt`` (web/harness/prt.ts): ``load(url)``, ``setLighting(coeffs)`` and
``time(eye, target, frames)``, which renders that many frames, the eye moving a little each
time so the glossy pass reruns, each finished with gl.finish() and a pixel read, and returns
their milliseconds (the shader-compiling first frame left out).

Without the page, the browser or the hook, the row says why it was not measured.
"""

from __future__ import annotations

import contextlib
import functools
import http.server
import os
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from bench.common import EYE, Results, med

ROOT = Path(__file__).resolve().parent.parent
DIST = Path(os.environ.get("ENVPAINT_WEB_DIST", ROOT / "web" / "dist"))
PAGE = DIST / "harness" / "prt.html"
LOOK_AT = [0.0, 0.45, 0.0]  # tests/reference's camera target
CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
        "--ignore-gpu-blocklist", "--disable-background-networking",
        "--disable-component-update", "--no-first-run"]
HOOK = ("load", "setLighting", "time")  # the functions of window.prt the bench calls
WHAT = "browser forward render per frame (headless Chromium, SwiftShader)"


def why_not() -> str | None:
    """The reason the browser row cannot be measured, or None."""
    if not PAGE.exists():
        shown = PAGE.relative_to(ROOT) if PAGE.is_relative_to(ROOT) else PAGE
        return f"{shown} is not built (npm run build in web/)"
    if not CHROMIUM.exists():
        return f"{CHROMIUM} is not installed"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "python playwright is not installed"
    return None


@contextlib.contextmanager
def serve(directory: Path, extra: dict[str, bytes]) -> Iterator[str]:
    """Serve ``directory``, and ``extra`` (path -> bytes) from memory, on a loopback port."""
    handler = functools.partial(_Handler, extra, directory=str(directory))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()


class _Handler(http.server.SimpleHTTPRequestHandler):
    def __init__(self, extra: dict[str, bytes], *args: Any, **kw: Any) -> None:
        self.extra = extra
        super().__init__(*args, **kw)

    def do_GET(self) -> None:
        body = self.extra.get(self.path)
        if body is None:
            super().do_GET()
            return
        self.send_response(200)
        self.send_header("Content-Type", "application/octet-stream")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, format: str, *args: object) -> None:
        pass


def scene_frame(design: Any) -> bytes:
    from envpaint.server.frames import encode_frame
    from envpaint.viewport.payload import scene_payload

    meta, arrays = scene_payload(design)
    return encode_frame({"type": "scene", "gpu": meta}, arrays)


def run_browser(results: Results, designs: list[tuple[str, Any, int]],
                timeout_s: float = 300.0) -> None:
    """One row per (label, design, frames): the median frame time of the harness."""
    reason = why_not()
    if reason:
        results.skip("forward", WHAT, reason)
        return
    from playwright.sync_api import Error, sync_playwright

    extra = {f"/bench/scene{k}.bin": scene_frame(d) for k, (_, d, _) in enumerate(designs)}
    measured: list[tuple[str, Any, list[float], dict[str, Any]]] = []
    try:
        with serve(DIST, extra) as base, sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
            try:
                page = browser.new_page()
                page.set_default_timeout(timeout_s * 1e3)
                page.goto(f"{base}/harness/prt.html")
                page.wait_for_function("() => document.title.includes('ready')")
                has = page.evaluate("(names) => names.every(n => typeof (window.prt || {})[n] "
                                    "=== 'function')", list(HOOK))
                if not has:
                    results.skip("forward", WHAT, "the PRT harness page has no timing hook "
                                 f"(window.prt.{', '.join(HOOK)})")
                    return
                for k, (label, d, frames) in enumerate(designs):
                    info = page.evaluate("(u) => window.prt.load(u)", f"/bench/scene{k}.bin")
                    page.evaluate("(c) => window.prt.setLighting(c)",
                                  d.lighting.ravel().tolist())
                    timing = page.evaluate("([e, t, n]) => window.prt.time(e, t, n)",
                                           [EYE.tolist(), LOOK_AT, frames])
                    measured.append((label, d, [x / 1e3 for x in timing["all"]], info))
            finally:
                browser.close()
    except Error as exc:
        results.skip("forward", WHAT, f"Chromium failed: {str(exc).splitlines()[0]}")
        return
    for label, d, seconds, info in measured:
        results.add("forward", f"{WHAT}, {d.scene.n_vertices:,} vertices, {label}, "
                               f"{d.basis.size} lights", seconds,
                    notes=f"{1 / med(seconds):.1f} frames/s at 512x512; window.prt.time; "
                          f"scene upload and build {info.get('buildMs', float('nan')):.0f} ms; "
                          f"{info.get('renderer', '')}; page {PAGE}",
                    data={"browser": True, "label": label})
