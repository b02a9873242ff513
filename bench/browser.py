"""The browser's forward render: per-frame time of the PRT harness page in headless Chromium
(SwiftShader, WebGL2 in software), when the page and the browser are there.

The page is ``web/dist/harness/prt.html`` (``npm run build`` in ``web/``), served from a local
HTTP server (module scripts do not load from file://). The measurement needs a timing hook
on the page: a function, found at one of ``HOOKS``, that renders ``n`` frames and resolves to
their times in milliseconds (each frame finished on the GPU, e.g. by ``gl.finish()``):

    window.prtHarness.renderFrames(n: number): Promise<number[]>

Without the page, the browser or the hook, the row says why it was not measured.
"""

from __future__ import annotations

import contextlib
import functools
import http.server
import threading
from collections.abc import Iterator
from pathlib import Path

from bench.common import Results, med

ROOT = Path(__file__).resolve().parent.parent
DIST = ROOT / "web" / "dist"
PAGE = DIST / "harness" / "prt.html"
CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
        "--ignore-gpu-blocklist", "--disable-background-networking",
        "--disable-component-update", "--no-first-run"]
HOOKS = ("prtHarness.renderFrames", "envpaintHarness.renderFrames", "harness.renderFrames")
WHAT = "browser forward render per frame (headless Chromium, SwiftShader)"


def why_not() -> str | None:
    """The reason the browser row cannot be measured, or None."""
    if not PAGE.exists():
        return f"{PAGE.relative_to(ROOT)} is not built (npm run build in web/)"
    if not CHROMIUM.exists():
        return f"{CHROMIUM} is not installed"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "python playwright is not installed"
    return None


@contextlib.contextmanager
def serve(directory: Path) -> Iterator[str]:
    handler = functools.partial(_QuietHandler, directory=str(directory))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:
        pass


def run_browser(results: Results, frames: int, timeout_s: float = 120.0) -> None:
    reason = why_not()
    if reason:
        results.skip("forward", WHAT, reason)
        return
    from playwright.sync_api import Error, sync_playwright

    try:
        with serve(DIST) as base, sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
            try:
                page = browser.new_page()
                page.goto(f"{base}/harness/prt.html", timeout=timeout_s * 1e3)
                hook = page.evaluate(
                    "(names) => names.find(n => typeof n.split('.').reduce("
                    "(o, k) => o && o[k], window) === 'function') || null", list(HOOKS))
                if hook is None:
                    results.skip("forward", WHAT, "the PRT harness page has no timing hook "
                                 f"(window.{HOOKS[0]}(n) resolving to per-frame ms)")
                    return
                ms = page.evaluate(f"(n) => window.{hook}(n)", frames)
                info = page.evaluate("() => { const c = document.createElement('canvas')"
                                     ".getContext('webgl2'); const e = c && c.getExtension("
                                     "'WEBGL_debug_renderer_info'); return e ? c.getParameter("
                                     "e.UNMASKED_RENDERER_WEBGL) : 'unknown'; }")
            finally:
                browser.close()
    except Error as exc:
        results.skip("forward", WHAT, f"Chromium failed: {str(exc).splitlines()[0]}")
        return
    seconds = [float(x) / 1e3 for x in ms][1:]  # the first frame compiles the shaders
    if not seconds:
        results.skip("forward", WHAT, "the timing hook returned no frames")
        return
    results.add("forward", WHAT, seconds,
                notes=f"{1 / med(seconds):.1f} frames/s; via window.{hook}; renderer {info}")
