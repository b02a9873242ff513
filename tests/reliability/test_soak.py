"""Soak: a scripted session of 2,000 strokes, edits, undos, redos and rotations against a
real `envpaint serve` (a Lambertian ball of 2,562 vertices, or with ENVPAINT_SOAK_SCENE=bunny
the bundled bunny without ground, 29k vertices; 162 lights). The server's resident memory
stays flat after a warm-up, and the final design equals both the client's model of what it
asked for and a fresh solve of the final project's strokes.

ENVPAINT_SOAK_OPS (default 2000) sets the length; ENVPAINT_SOAK_REPORT names a JSON file
for the figures.
"""

from __future__ import annotations

import asyncio
import dataclasses
import json
import os
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

import aiohttp
import numpy as np
import psutil
import pytest

from envpaint.project import load_project
from envpaint.workflow import design_from_project, example_project_path
from tests.server.client import Client
from tests.server.conftest import EYE, SURFACE, start_process
from tests.tolerance import close

from .conftest import ball_project, ball_stroke

OPS = int(os.environ.get("ENVPAINT_SOAK_OPS", "2000"))
BUNNY = os.environ.get("ENVPAINT_SOAK_SCENE", "ball") == "bunny"
WARM_UP = OPS // 5
MEMORY_BOUND = 64 * 2**20  # growth of the server's RSS after the warm-up
MAX_STROKES = 40  # a design of a few dozen strokes, as an artist's is
HISTORY_LIMIT = 200  # envpaint.document.HISTORY_LIMIT


def _small_project(folder: Path) -> Path:
    if not BUNNY:
        return ball_project(folder, "soak.json")
    doc = json.loads(example_project_path().read_text())
    doc["scene"]["objects"][0]["material"] = {"type": "lambert", "albedo": [0.8, 0.8, 0.8]}
    doc["scene"]["ground"] = None
    doc["strokes"] = []
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "soak.json"
    path.write_text(json.dumps(doc))
    return path


@dataclass(frozen=True)
class Doc:
    """The design as the client expects it: strokes (id -> what was painted) and rotation."""

    strokes: tuple[tuple[str, tuple], ...] = ()
    rotation: tuple[float, float, float] = (0.0, 0.0, 0.0)


def _painted(s: dict, rotation) -> tuple:
    return (s["brush"], tuple(s["color"]), tuple(map(tuple, s["points"])), float(s["radius"]),
            tuple(s["eye"]), tuple(rotation), s.get("hidden", False))


@dataclass
class Model:
    """A shared undo history of Docs, as docs/server.md defines it."""

    history: list[Doc] = field(default_factory=lambda: [Doc()])
    pos: int = 0
    counts: dict[str, int] = field(default_factory=dict)

    @property
    def doc(self) -> Doc:
        return self.history[self.pos]

    def commit(self, doc: Doc) -> None:
        self.history = [*self.history[: self.pos + 1], doc][-HISTORY_LIMIT:]
        self.pos = len(self.history) - 1

    def message(self, rng: np.random.Generator) -> dict:
        strokes = dict(self.doc.strokes)
        ids = list(strokes)
        r = rng.uniform()
        if r < 0.12 and self.pos > 0:
            return {"type": "undo"}
        if r < 0.3 and self.pos < len(self.history) - 1:  # redo is possible after undos only
            return {"type": "redo"}
        if r < 0.28:
            return {"type": "rotation.set", "rotation": [float(a) for a in
                                                         rng.uniform(-0.6, 0.6, 3)]}
        if ids and (r < 0.40 or len(ids) >= MAX_STROKES):
            return {"type": "stroke.remove", "id": ids[rng.integers(len(ids))]}
        if ids and r < 0.55:
            changes: dict = {"color": [float(c) for c in rng.uniform(0.05, 1.0, 3)]}
            if rng.uniform() < 0.3:
                changes["radius"] = float(rng.uniform(0.04, 0.15))
            return {"type": "stroke.update", "id": ids[rng.integers(len(ids))],
                    "changes": changes}
        if not BUNNY:
            return {"type": "stroke.add", "stroke": ball_stroke(rng, points=1)}
        point = np.array(SURFACE[rng.integers(len(SURFACE))]) + rng.normal(0, 0.01, 3)
        return {"type": "stroke.add", "stroke": {
            "brush": "diffuse", "color": [float(c) for c in rng.uniform(0.05, 1.0, 3)],
            "points": [[float(v) for v in point]], "radius": float(rng.uniform(0.04, 0.15)),
            "eye": EYE}}

    def acked(self, msg: dict, ack: dict) -> None:
        kind = msg["type"]
        self.counts[kind] = self.counts.get(kind, 0) + 1
        doc = self.doc
        strokes = dict(doc.strokes)
        if kind == "undo":
            self.pos -= 1
            return
        if kind == "redo":
            self.pos += 1
            return
        if kind == "rotation.set":
            self.commit(dataclasses.replace(doc, rotation=tuple(msg["rotation"])))
            return
        if kind == "stroke.add":
            strokes[ack["id"]] = _painted(msg["stroke"], doc.rotation)
        elif kind == "stroke.remove":
            del strokes[msg["id"]]
        else:
            old = list(strokes[msg["id"]])
            old[1] = tuple(msg["changes"]["color"])
            old[3] = msg["changes"].get("radius", old[3])
            strokes[msg["id"]] = tuple(old)
        self.commit(dataclasses.replace(doc, strokes=tuple(strokes.items())))


def _from_state(state: dict) -> Doc:
    return Doc(tuple((s["id"], _painted(s, s["rotation"])) for s in state["strokes"]),
               tuple(state["rotation"]))


async def _session(base: str, token: str, pid: int, rng: np.random.Generator):
    server = psutil.Process(pid)
    model = Model()
    rss: list[tuple[int, int]] = []
    last_lighting = None
    async with aiohttp.ClientSession() as http:
        c = await Client.connect(http, base, token)
        await c.hello()
        for k in range(OPS):
            if k % 25 == 0:
                rss.append((k, server.memory_info().rss))
            msg = model.message(rng)
            out = await c.change(msg)
            assert "ack" in out, (msg, out.get("error"))
            model.acked(msg, out["ack"])
            state = out["state"]
            assert state["canUndo"] == (model.pos > 0), k
            assert state["canRedo"] == (model.pos < len(model.history) - 1), k
            if k % 100 == 0:
                assert _from_state(state) == model.doc, f"the design drifted at step {k}"
            last_lighting = out["lighting"]
            c.received.clear()
        rss.append((OPS, server.memory_info().rss))
        _, final_state, final_lighting = await c.hello()
        await c.close()
    assert final_lighting["revision"] == last_lighting["revision"]
    return model, rss, final_state, final_lighting


@pytest.mark.slow
def test_a_long_session_keeps_memory_flat_and_replays_to_the_same_design(tmp_path, dist):
    project = _small_project(tmp_path / "p")
    s = start_process([str(project)], dist=dist, home=tmp_path / "home",
                      log=tmp_path / "log.txt",
                      env=None if BUNNY else {"ENVPAINT_CACHE": str(tmp_path / "cache")})
    t0 = time.monotonic()
    try:
        model, rss, state, lighting = asyncio.run(
            _session(s.base, s.token, s.process.pid, np.random.default_rng(2000)))
    finally:
        s.stop(signal.SIGINT)
    seconds = time.monotonic() - t0

    after_warm_up = [r for k, r in rss if k >= WARM_UP]
    growth = max(after_warm_up) - after_warm_up[0]
    saved = load_project(project)
    fresh = design_from_project(saved)
    served = lighting["_arrays"]["coeffs"]
    difference = float(np.abs(served - fresh.lighting).max() / np.abs(fresh.lighting).max())
    figures = {"scene": "bunny" if BUNNY else "ball", "operations": OPS,
               "by_type": model.counts, "seconds": round(seconds, 1),
               "strokes_at_the_end": len(saved.strokes),
               "rss_start_mb": round(rss[0][1] / 2**20, 1),
               "rss_after_warm_up_mb": round(after_warm_up[0] / 2**20, 1),
               "rss_peak_mb": round(max(r for _, r in rss) / 2**20, 1),
               "rss_growth_after_warm_up_mb": round(growth / 2**20, 1),
               "replay_max_relative_difference": difference}
    print("\nsoak:", json.dumps(figures))
    if os.environ.get("ENVPAINT_SOAK_REPORT"):
        Path(os.environ["ENVPAINT_SOAK_REPORT"]).write_text(json.dumps(figures, indent=1))

    # what the client asked for is what the server holds, in memory and on disk
    assert _from_state(state) == model.doc
    assert tuple((p.id, (p.brush, p.color, p.points, p.radius, p.eye, p.rotation, p.hidden))
                 for p in saved.strokes) == model.doc.strokes
    assert tuple(saved.lighting.rotation) == model.doc.rotation
    # a fresh solve of the saved strokes gives the served lights (float32 frames)
    close(served, fresh.lighting, rtol=1e-4, atol=1e-5 * float(np.abs(fresh.lighting).max()))
    assert growth <= MEMORY_BOUND, figures
    assert min(model.counts.get(k, 0) for k in ("stroke.add", "stroke.update", "stroke.remove",
                                                "undo", "redo", "rotation.set")) >= OPS // 50
