"""The wheel carries the designer's page: built from a clean copy of the repository (its
tracked files only), installed into a fresh virtualenv, ``envpaint serve`` from it serves the
page and answers on the WebSocket, with no source tree and no npm involved.

Slow (npm ci and the page's build, a fresh venv): it runs in CI (./run test). The venv gets
envpaint's dependencies from PyPI, pinned by locks/python.txt; the wheel itself from the
file just built.
"""

from __future__ import annotations

import asyncio
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import venv
import zipfile
from pathlib import Path

import aiohttp
import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
URL = re.compile(r"^http://127\.0\.0\.1:(\d+)/\?token=([A-Za-z0-9_\-]+)$")
PROTOCOL = json.loads((ROOT / "envpaint" / "server" / "protocol.schema.json").read_text())[
    "x-protocol-version"]


def tracked_copy(dest: Path) -> Path:
    """The repository's tracked files as they are in the work tree (no node_modules, no
    web/dist, no build output), copied to ``dest``."""
    listed = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, check=True,
                            capture_output=True).stdout.decode().split("\0")
    for rel in filter(None, listed):
        src = ROOT / rel
        if src.is_file():  # a file deleted in the work tree but not yet in git is skipped
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)
    return dest


def build_wheel(src: Path, out: Path) -> Path:
    """``python -m build`` (the sdist, then the wheel from it), as a user would on a clone;
    without build isolation, so the locked setuptools of this venv builds it."""
    done = subprocess.run([sys.executable, "-m", "build", "--no-isolation", "--outdir",
                           str(out), str(src)], capture_output=True, text=True)
    assert done.returncode == 0, (done.stdout + done.stderr)[-4000:]
    wheels = list(out.glob("envpaint-*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0]


def install(wheel: Path, env_dir: Path) -> Path:
    """A fresh venv holding the wheel and its dependencies from the lock; its envpaint."""
    venv.EnvBuilder(with_pip=True).create(env_dir)
    subprocess.run([str(env_dir / "bin" / "python"), "-m", "pip", "install", "--quiet",
                    "--disable-pip-version-check", "-c", str(ROOT / "locks" / "python.txt"),
                    str(wheel)], check=True)
    return env_dir / "bin" / "envpaint"


async def page_and_socket(port: int, token: str) -> tuple[str, str, dict]:
    """The page, one of its scripts, and the state message answering hello."""
    base = f"http://127.0.0.1:{port}"
    async with aiohttp.ClientSession(cookie_jar=aiohttp.CookieJar(unsafe=True)) as http:
        async with http.get(f"{base}/?token={token}") as r:
            assert r.status == 200, r.status
            html = await r.text()
        script = re.search(r'src="\./(assets/[^"]+\.js)"', html)
        assert script, html[:500]
        async with http.get(f"{base}/{script.group(1)}") as r:
            assert r.status == 200, r.status
            js = await r.text()
        async with http.ws_connect(f"ws://127.0.0.1:{port}/ws?token={token}", origin=base,
                                   max_msg_size=0) as ws:
            await ws.send_str(json.dumps({"type": "hello", "seq": 1, "protocol": PROTOCOL}))
            while True:
                msg = await ws.receive()
                assert msg.type in (aiohttp.WSMsgType.TEXT, aiohttp.WSMsgType.BINARY), msg
                if msg.type == aiohttp.WSMsgType.TEXT:
                    answer = json.loads(msg.data)
                    assert answer["type"] != "error", answer
                    if answer["type"] == "state":
                        return html, js, answer


def test_wheel_serves_the_page_without_a_source_tree(tmp_path):
    if shutil.which("npm") is None:
        pytest.skip("npm is not installed: the wheel's build needs it for the page")
    started = time.monotonic()
    src = tracked_copy(tmp_path / "src")
    wheel = build_wheel(src, tmp_path / "dist")
    names = zipfile.ZipFile(wheel).namelist()
    assert "envpaint/web_dist/index.html" in names
    assert any(re.fullmatch(r"envpaint/web_dist/assets/.+\.js", n) for n in names)
    assert not any(n.startswith(("web/", "tests/")) for n in names)
    built = time.monotonic()

    shutil.rmtree(src)  # nothing of the source tree is left to serve the page from
    envpaint = install(wheel, tmp_path / "venv")
    installed = time.monotonic()
    page = next((tmp_path / "venv" / "lib").glob("python3*/site-packages/envpaint/web_dist"))
    cwd = tmp_path / "elsewhere"
    cwd.mkdir()
    env = {k: v for k, v in os.environ.items()
           if k not in ("ENVPAINT_WEB_DIST", "PYTHONPATH", "VIRTUAL_ENV")}
    env.update(ENVPAINT_HOME=str(tmp_path / "home"), PYTHONUNBUFFERED="1")
    log = tmp_path / "serve.log"
    with open(log, "wb") as err:
        server = subprocess.Popen([str(envpaint), "--quiet", "serve", "--no-browser"],
                                  stdout=subprocess.PIPE, stderr=err, cwd=cwd, env=env)
    try:
        assert server.stdout is not None
        line = server.stdout.readline().decode().strip()
        m = URL.match(line)
        assert m, f"envpaint serve printed {line!r}: {log.read_text()[-2000:]}"
        html, js, state = asyncio.run(asyncio.wait_for(
            page_and_socket(int(m.group(1)), m.group(2)), timeout=120))
        assert html == (page / "index.html").read_text()  # the packaged page
        assert "envpaint" in js and state["project"]["name"] == "untitled"
    finally:
        server.send_signal(signal.SIGTERM)
        code = server.wait(timeout=60)
    assert code == 0, log.read_text()[-2000:]
    print(f"\nwheel: built in {built - started:.0f} s, installed in {installed - built:.0f} s, "
          f"served in {time.monotonic() - installed:.0f} s ({wheel.stat().st_size >> 10} KiB)")
