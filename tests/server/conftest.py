"""Fixtures for the server tests: a stand-in built page, projects, in-process and subprocess
servers. The default scene's precompute is cached in the user's envpaint cache (or
$ENVPAINT_CACHE), shared by every test and worker."""

from __future__ import annotations

import asyncio
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from dataclasses import dataclass
from pathlib import Path

import aiohttp
import pytest

from envpaint.document import Document
from envpaint.server.app import Running, start
from envpaint.workflow import example_project_path

from .client import Client, cookie_jar

ROOT = Path(__file__).resolve().parents[2]
URL = re.compile(r"^http://127\.0\.0\.1:(\d+)/\?token=([A-Za-z0-9_\-]+)$")
EYE = [0.0, 1.2, 3.2]
# points on the bundled bunny seen from the default camera (ray casts from EYE)
ON_BUNNY = [0.0, 0.495, 0.2858]
SURFACE = [[-0.0996, 0.5028, 0.2619], [0.146, 0.5187, 0.2803], [-0.0489, 0.5152, 0.2651],
           [-0.1939, 0.4245, 0.2919], [0.0969, 0.3275, 0.3885], ON_BUNNY]


def stroke(color=(1.0, 0.5, 0.2), point=ON_BUNNY, radius: float = 0.1, brush="diffuse"):
    return {"brush": brush, "color": list(color), "points": [list(point)], "radius": radius,
            "eye": EYE}


@pytest.fixture(scope="session")
def dist(tmp_path_factory) -> Path:
    """A stand-in for web/dist, with a symlink that leads out of it."""
    d = tmp_path_factory.mktemp("dist")
    (d / "index.html").write_text("<!doctype html><title>envpaint test page</title>\n")
    (d / "assets").mkdir()
    (d / "assets" / "app.js").write_text("console.log('envpaint');\n")
    secret = tmp_path_factory.mktemp("outside") / "secret.txt"
    secret.write_text("not for the page\n")
    (d / "assets" / "leak.txt").symlink_to(secret)
    return d


def new_project(folder: Path, name: str = "design.json") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    shutil.copy(example_project_path(), path)
    return path


def run(coro):
    return asyncio.run(coro)


@dataclass
class Served:
    """An in-process server and an HTTP client session with a cookie jar."""

    running: Running
    http: aiohttp.ClientSession

    @property
    def base(self) -> str:
        return f"http://127.0.0.1:{self.running.port}"

    @property
    def token(self) -> str:
        return self.running.access.token

    async def client(self, *, hello: bool = True) -> Client:
        c = await Client.connect(self.http, self.base, self.token)
        if hello:
            await c.hello()
        return c


@asynccontextmanager
async def served(editor: Document, dist: Path, **options) -> AsyncIterator[Served]:
    running = await start(editor, dist, **options)
    http = aiohttp.ClientSession(cookie_jar=cookie_jar())
    try:
        yield Served(running, http)
    finally:
        await http.close()
        await running.stop()


# ----------------------------------------------------------------------------- subprocesses


@dataclass
class ServerProcess:
    process: subprocess.Popen
    port: int
    token: str
    log: Path

    @property
    def base(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def stop(self, sig: int = signal.SIGINT, timeout: float = 30.0) -> int:
        if self.process.poll() is None:
            self.process.send_signal(sig)
            try:
                self.process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        return self.process.returncode


def serve_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "envpaint.cli", "--quiet", "serve", *args, "--no-browser"]


def start_process(args: list[str], *, dist: Path, home: Path, log: Path,
                  env: dict[str, str] | None = None, timeout: float = 300.0) -> ServerProcess:
    """Start `envpaint serve ARGS --no-browser`; returns once the URL line is printed."""
    environ = dict(os.environ, ENVPAINT_WEB_DIST=str(dist), ENVPAINT_HOME=str(home),
                   PYTHONUNBUFFERED="1", **(env or {}))
    with open(log, "ab") as err:
        process = subprocess.Popen(serve_command(*args), stdout=subprocess.PIPE, stderr=err,
                                   env=environ, cwd=ROOT)
    assert process.stdout is not None
    deadline = time.monotonic() + timeout
    line = process.stdout.readline().decode()  # the first line is the URL
    if time.monotonic() > deadline or not (m := URL.match(line.strip())):
        process.kill()
        process.wait()
        raise RuntimeError(f"envpaint serve printed {line!r}, exit {process.returncode}: "
                           + log.read_text()[-2000:])
    return ServerProcess(process, int(m.group(1)), m.group(2), log)


@pytest.fixture(scope="module")
def server_process(tmp_path_factory, dist):
    """One `envpaint serve` subprocess on a copy of the bundled example, per module."""
    folder = tmp_path_factory.mktemp("served")
    project = new_project(folder / "project")
    s = start_process([str(project)], dist=dist, home=folder / "home", log=folder / "log.txt")
    s.project = project  # type: ignore[attr-defined]
    yield s
    s.stop()
