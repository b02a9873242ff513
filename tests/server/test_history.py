"""Kept versions through the protocol: every autosave keeps the previous file (at most 20),
history.list lists them, history.restore makes one the design again as an undoable change."""

from __future__ import annotations

import json

import numpy as np
import pytest

from envpaint.document import Document
from envpaint.io.history import history_folder
from envpaint.precompute.cache import ArrayCache
from envpaint.project import list_versions, load_project
from tests.reliability.conftest import ball_project, ball_stroke
from tests.tolerance import close

from .conftest import run, served


@pytest.fixture
def editor(tmp_path) -> Document:
    return Document.open(ball_project(tmp_path / "p"), cache=ArrayCache(tmp_path / "cache"),
                       keep_versions=5)


def test_autosaves_keep_versions_that_list_and_restore(editor, dist):
    rng = np.random.default_rng(5)

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            ids = []
            for _ in range(7):
                ids.append((await c.change({"type": "stroke.add",
                                            "stroke": ball_stroke(rng)}))["ack"]["id"])
            seq = await c.send({"type": "history.list"})
            listing = (await c.until(lambda m: m["type"] == "history.listing"))[-1]
            assert listing["seq"] == seq
            two = next(v for v in listing["versions"] if v["strokes"] == 2)
            restored = await c.change({"type": "history.restore", "version": two["number"]})
            on_disk = [s.id for s in load_project(editor.path).strokes]
            undone = await c.change({"type": "undo"})
            missing = await c.expect_error({"type": "history.restore", "version": 999})
            return ids, listing, restored, on_disk, undone, missing

    ids, listing, restored, on_disk, undone, missing = run(go())
    versions = listing["versions"]
    # 7 saves after the first: 5 kept, newest first, each one stroke fewer than the next
    assert [v["strokes"] for v in versions] == [6, 5, 4, 3, 2]
    assert [v["number"] for v in versions] == sorted((v["number"] for v in versions),
                                                     reverse=True)
    assert listing["notes"] == []
    assert [s["id"] for s in restored["state"]["strokes"]] == ids[:2] == on_disk
    assert restored["state"]["canUndo"] and "partial" not in restored["lighting"]
    assert [s["id"] for s in undone["state"]["strokes"]] == ids  # restore is one undo step
    assert "no kept version 999" in missing["message"]
    # the restore's save kept the seven-stroke file as a version, the undo's the restored one
    assert [v.strokes for v in list_versions(editor.path).versions[:2]] == [2, 7]


def test_a_restored_version_gives_the_same_lights_as_when_it_was_saved(editor, dist):
    rng = np.random.default_rng(6)

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            await c.change({"type": "stroke.add", "stroke": ball_stroke(rng)})
            first = await c.change({"type": "rotation.set", "rotation": [0.2, -0.3, 0.0]})
            await c.change({"type": "stroke.add", "stroke": ball_stroke(rng)})
            await c.change({"type": "prior.set", "color": [0.1, 0.2, 0.3]})
            number = list_versions(editor.path).versions[1].number  # as after `first`
            restored = await c.change({"type": "history.restore", "version": number})
            return first, restored

    first, restored = run(go())
    assert restored["state"]["rotation"] == first["state"]["rotation"]
    assert restored["state"]["prior"] == pytest.approx(first["state"]["prior"])
    close(restored["lighting"]["_arrays"]["coeffs"],
          first["lighting"]["_arrays"]["coeffs"], rtol=1e-4, atol=1e-6)


def test_a_broken_or_foreign_version_is_skipped_or_refused(editor, dist, tmp_path):
    rng = np.random.default_rng(7)
    outside = tmp_path / "outside"
    outside.mkdir()

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            for _ in range(2):
                await c.change({"type": "stroke.add", "stroke": ball_stroke(rng)})
            folder = history_folder(editor.path)
            newest = list_versions(editor.path).versions[0]
            doc = json.loads(newest.path.read_text())
            doc["scene"]["objects"][0]["mesh"] = "../outside/ball.ply"
            sneaky = folder / f"20300101T000000.000000Z-{newest.number + 1:06d}.json"
            sneaky.write_text(json.dumps(doc))
            (folder / "20300101T000000.000000Z-999998.json").write_text('{"format": "envp')
            seq = await c.send({"type": "history.list"})
            listing = (await c.until(lambda m: m.get("seq") == seq))[-1]
            before = editor.path.read_bytes(), editor.revision
            refused = await c.expect_error({"type": "history.restore",
                                            "version": newest.number + 1})
            return listing, before, refused

    listing, before, refused = run(go())
    assert len(listing["notes"]) == 1 and "999998" in listing["notes"][0]
    assert "leaves the project folder" in refused["message"]
    assert "scene.objects[0].mesh" in refused["message"]
    assert (editor.path.read_bytes(), editor.revision) == before
