"""Crash safety: a real server is SIGKILLed at random moments while a client edits as
fast as the acks come (saves are slowed down, so that most kills land inside one). After
every restart the project parses and holds exactly the acknowledged design, give or take
the one change that was in flight.

ENVPAINT_CRASH_KILLS (default 20) sets the number of kills, ENVPAINT_CRASH_SAVE_DELAY the
seconds each save waits before its rename (default 0.08; 0: saves at full speed);
ENVPAINT_CRASH_REPORT names a JSON file for the figures. The first server is
`envpaint serve` itself; the others are forked from a warm launcher (forkserver.py), so
that a restart takes a fraction of a second.
"""

from __future__ import annotations

import asyncio
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import aiohttp
import numpy as np

from envpaint.io.history import history_folder
from envpaint.project import list_versions, load_project
from tests.server.client import Client
from tests.server.conftest import start_process

from .conftest import ball_project, ball_stroke

KILLS = int(os.environ.get("ENVPAINT_CRASH_KILLS", "20"))
SAVE_DELAY_S = float(os.environ.get("ENVPAINT_CRASH_SAVE_DELAY", "0.08"))
HERE = Path(__file__).resolve().parent


def _key(s: dict) -> tuple:
    """What must survive of a stroke: everything the user painted."""
    return (s["brush"], tuple(s["color"]), tuple(map(tuple, s["points"])), s["radius"],
            tuple(s["eye"]), s.get("hidden", False))


def _on_disk(path: Path) -> dict[str, tuple]:
    project = load_project(path)  # raises if the file is not a complete, valid project
    return {s.id: (s.brush, s.color, s.points, s.radius, s.eye, s.hidden)
            for s in project.strokes}


@dataclass
class Model:
    """The design as the client knows it from acks, and the change in flight."""

    strokes: dict[str, tuple] = field(default_factory=dict)
    pending: dict | None = None
    acked: int = 0

    def next_message(self, rng: np.random.Generator) -> dict:
        ids = sorted(self.strokes)
        r = rng.uniform()
        if ids and r < 0.1:
            msg = {"type": "stroke.remove", "id": str(rng.choice(ids))}
        elif ids and r < 0.2:
            msg = {"type": "stroke.update", "id": str(rng.choice(ids)),
                   "changes": {"color": [float(c) for c in rng.uniform(0.05, 1, 3)]}}
        else:
            msg = {"type": "stroke.add", "stroke": ball_stroke(rng)}
        self.pending = msg
        return msg

    def applied(self, msg: dict, new_id: str | None = None) -> dict[str, tuple]:
        out = dict(self.strokes)
        if msg["type"] == "stroke.add":
            out[new_id or "?"] = _key(msg["stroke"])
        elif msg["type"] == "stroke.remove":
            del out[msg["id"]]
        else:
            old = out[msg["id"]]
            out[msg["id"]] = (old[0], tuple(msg["changes"]["color"]), *old[2:])
        return out

    def ack(self, reply: dict) -> None:
        assert self.pending is not None
        self.strokes = self.applied(self.pending, reply.get("id"))
        self.pending = None
        self.acked += 1

    def reconcile(self, disk: dict[str, tuple]) -> int:
        """Check the file against the acked design; adopt the in-flight change if it made
        it to disk. Returns the number of acknowledged strokes lost or altered."""
        if disk == self.strokes:
            self.pending = None
            return 0
        if self.pending is not None:
            if self.pending["type"] == "stroke.add":
                extra = set(disk) - set(self.strokes)
                if len(extra) == 1 and {k: v for k, v in disk.items() if k not in extra} \
                        == self.strokes and disk[next(iter(extra))] == _key(
                            self.pending["stroke"]):
                    self.strokes, self.pending = disk, None
                    return 0
            elif disk == self.applied(self.pending):
                self.strokes, self.pending = disk, None
                return 0
        lost = sum(1 for k, v in self.strokes.items() if disk.get(k) != v)
        self.strokes, self.pending = disk, None
        return max(lost, 1)


async def _edit_until_killed(base: str, token: str, model: Model, rng: np.random.Generator,
                             kill_after: float, pid: int) -> None:
    async with aiohttp.ClientSession() as http:
        c = await Client.connect(http, base, token)
        await c.hello()
        asyncio.get_running_loop().call_later(kill_after, os.kill, pid, signal.SIGKILL)
        try:
            while True:
                seq = await c.send(model.next_message(rng))
                got = await c.until(lambda m, seq=seq: m.get("seq") == seq
                                    and m["type"] in ("ack", "error"), timeout=60)
                assert got[-1]["type"] == "ack", got[-1]
                model.ack(got[-1])
        except (ConnectionError, aiohttp.ClientError):
            return  # the kill


def _wait_dead(pid: int, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.01)
    raise TimeoutError(f"server {pid} did not die")


class Launcher:
    """forkserver.py: one warm process that forks a server per request."""

    def __init__(self, env: dict[str, str], log: Path) -> None:
        self.process = subprocess.Popen(
            [sys.executable, str(HERE / "forkserver.py")], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, env={**env, "ENVPAINT_FORK_LOG": str(log)}, text=True)
        assert self.process.stdout is not None and self.process.stdin is not None
        assert self.process.stdout.readline().strip() == "ready"

    def serve(self, args: list[str]) -> int:
        assert self.process.stdin is not None and self.process.stdout is not None
        self.process.stdin.write(json.dumps(["--quiet", "serve", *args]) + "\n")
        self.process.stdin.flush()
        line = self.process.stdout.readline().split()
        assert line[0] == "pid", line
        return int(line[1])

    def close(self) -> None:
        if self.process.stdin is not None:
            self.process.stdin.close()
        self.process.wait(timeout=30)


def _ready(path: Path, pid: int, timeout: float = 120.0) -> tuple[str, str]:
    deadline = time.monotonic() + timeout
    while not path.exists():
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            raise RuntimeError("the server died before it was ready") from None
        if time.monotonic() > deadline:
            raise TimeoutError("the server did not start")
        time.sleep(0.01)
    url = path.read_text().strip()
    base, token = url.split("/?token=")
    return base, token


def _temporaries(folder: Path) -> set[str]:
    return {p.name for p in folder.glob(".design.json.*.tmp")}


def test_sigkill_during_autosaves_loses_no_acknowledged_stroke(tmp_path, dist):
    project = ball_project(tmp_path / "p")
    env = dict(os.environ, ENVPAINT_WEB_DIST=str(dist), ENVPAINT_HOME=str(tmp_path / "home"),
               ENVPAINT_CACHE=str(tmp_path / "cache"), PYTHONUNBUFFERED="1",
               ENVPAINT_TEST_SAVE_DELAY=str(SAVE_DELAY_S))
    rng = np.random.default_rng(20260513)
    model = Model()
    figures = {"save_delay_s": SAVE_DELAY_S, "kills": 0, "kills_inside_a_save": 0,
               "kills_during_startup": 0, "acknowledged_changes": 0, "strokes_lost": 0,
               "restarts_that_loaded": 0}
    t0 = time.monotonic()

    # the first server: `envpaint serve` itself (it also fills the precompute cache)
    s = start_process([str(project)], dist=dist, home=tmp_path / "home",
                      log=tmp_path / "log.txt", env={k: env[k] for k in (
                          "ENVPAINT_CACHE", "ENVPAINT_TEST_SAVE_DELAY")})
    before = _temporaries(project.parent)
    asyncio.run(_edit_until_killed(s.base, s.token, model, rng, 1.0, s.process.pid))
    s.process.wait(timeout=30)
    assert s.process.returncode == -signal.SIGKILL
    figures["kills"] += 1
    figures["kills_inside_a_save"] += bool(_temporaries(project.parent) - before)
    figures["strokes_lost"] += model.reconcile(_on_disk(project))

    launcher = Launcher(env, tmp_path / "forked.txt")
    ready = tmp_path / "ready.txt"
    try:
        while figures["kills"] < KILLS:
            ready.unlink(missing_ok=True)
            before = _temporaries(project.parent)
            pid = launcher.serve([str(project), "--no-browser", "--ready-file", str(ready)])
            if figures["kills"] % 7 == 3:  # now and then, while it opens the project
                time.sleep(rng.uniform(0.0, 0.3))
                os.kill(pid, signal.SIGKILL)
                figures["kills_during_startup"] += 1
            else:
                base, token = _ready(ready, pid)
                figures["restarts_that_loaded"] += 1
                asyncio.run(_edit_until_killed(base, token, model, rng,
                                               rng.uniform(0.1, 1.0), pid))
            _wait_dead(pid)
            figures["kills"] += 1
            figures["kills_inside_a_save"] += bool(_temporaries(project.parent) - before)
            figures["strokes_lost"] += model.reconcile(_on_disk(project))
    finally:
        launcher.close()

    figures["acknowledged_changes"] = model.acked
    figures["strokes_at_the_end"] = len(model.strokes)
    history = list_versions(project)
    figures["versions_kept"] = len(history.versions)
    figures["seconds"] = round(time.monotonic() - t0, 1)
    print("\ncrash test:", json.dumps(figures))
    if os.environ.get("ENVPAINT_CRASH_REPORT"):
        Path(os.environ["ENVPAINT_CRASH_REPORT"]).write_text(json.dumps(figures, indent=1))

    assert figures["strokes_lost"] == 0
    assert figures["kills"] >= KILLS and figures["acknowledged_changes"] >= 2 * KILLS
    if SAVE_DELAY_S >= 0.05:
        assert figures["kills_inside_a_save"] >= KILLS // 4  # the kills did land inside saves
    # pruned to 20 after each save; a kill between a version and its pruning leaves one more
    assert 1 <= len(history.versions) <= 21
    assert all("unfinished write" in note for note in history.notes), history.notes
    assert history_folder(project).is_dir()
