"""A malicious page in the same browser cannot drive the designer, and bad files lose nothing."""

from __future__ import annotations

import http.server
import threading
from pathlib import Path

import numpy as np
import pytest

from .conftest import coeffs, drag, screen, state
from .ui import choose_tool, message_text, set_colour, upload_mesh


@pytest.fixture
def foreign_origin(tmp_path):
    """Another local web site (a different port is a different origin)."""
    (tmp_path / "index.html").write_text("<!doctype html><title>elsewhere</title>")
    handler = lambda *a: http.server.SimpleHTTPRequestHandler(*a, directory=str(tmp_path))  # noqa: E731
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}/"
    httpd.shutdown()


def test_a_foreign_page_cannot_open_the_websocket_even_with_the_token(browser, server,
                                                                      foreign_origin):
    page = browser.new_page()
    page.goto(foreign_origin)
    outcome = page.evaluate("""url => new Promise(done => {
        const ws = new WebSocket(url);
        ws.onopen = () => done("open");
        ws.onerror = () => done("refused");
        setTimeout(() => done("timeout"), 10000);
    })""", f"ws://127.0.0.1:{server.port}/ws?token={server.token}")
    page.close()
    assert outcome == "refused"


def test_a_foreign_page_cannot_upload_or_export(browser, server, foreign_origin):
    meshes = server.project.parent / "meshes"
    before = set(meshes.iterdir()) if meshes.exists() else set()
    page = browser.new_page()
    page.goto(server.url)  # the browser now holds the designer's cookie
    page.goto(foreign_origin)
    results = page.evaluate("""base => Promise.all([
        fetch(base + "/api/upload?kind=mesh&name=evil.obj",
              {method: "POST", body: "v 0 0 0\\nv 1 0 0\\nv 0 1 0\\nf 1 2 3\\n",
               credentials: "include", mode: "no-cors"}).then(r => r.type, e => "blocked"),
        fetch(base + "/api/export?format=exr&width=64", {credentials: "include"})
              .then(r => r.status, e => "blocked"),
    ])""", server.origin)
    page.close()
    assert results[1] == "blocked"  # no CORS: a foreign page can never read a response
    after = set(meshes.iterdir()) if meshes.exists() else set()
    assert after == before  # the upload was refused: nothing was stored
    assert not any("evil" in p.name for p in server.project.parent.rglob("*"))


def test_a_broken_mesh_shows_a_message_and_keeps_the_design(page, tmp_path: Path):
    choose_tool(page, "diffuse")
    set_colour(page, "#80ff80", intensity=1.0)
    x, y = screen(page, (0.0, 0.45, 0.1))
    n = len(state(page)["strokes"])
    drag(page, [(x - 20, y), (x + 20, y)])
    page.wait_for_function(f"window.envpaint.state.strokes.length === {n + 1}")
    page.wait_for_function("window.envpaint.lightingRevision === window.envpaint.revision")
    strokes, lights = state(page)["strokes"], coeffs(page)

    broken = tmp_path / "broken.ply"
    broken.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                       b"end_header\n1\n")
    upload_mesh(page, broken)
    page.wait_for_function(
        "document.querySelector('[data-testid=message]')?.textContent.length > 0")
    text = message_text(page)
    assert "broken.ply" in text
    assert "Traceback" not in text
    assert state(page)["strokes"] == strokes
    assert np.array_equal(coeffs(page), lights)
