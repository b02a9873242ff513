"""Several pages on one design (docs/server.md, "Several pages"): every edit is applied in
arrival order; each page sees the others' strokes; an edit of a stroke another page
deleted is an error that changes nothing; undo is one history shared by all pages; twenty
pages at once all get every change and the server stays responsive."""

from __future__ import annotations

import asyncio
import statistics
import time

import numpy as np
import pytest

from envpaint.document import Document
from envpaint.precompute.cache import ArrayCache
from envpaint.project import load_project
from tests.reliability.conftest import ball_project, ball_stroke

from .conftest import run, served


@pytest.fixture(scope="module")
def editor(tmp_path_factory) -> Document:
    return Document.open(ball_project(tmp_path_factory.mktemp("tabs")),
                       cache=ArrayCache(tmp_path_factory.mktemp("cache")))


def _ids(state) -> list[str]:
    return [s["id"] for s in state["strokes"]]


async def _last_state(client, revision: int):
    got = await client.until(lambda m: m["type"] == "state" and m["revision"] >= revision,
                             timeout=60)
    return got[-1]


def test_two_tabs_painting_at_once_see_each_others_strokes_and_lose_none(editor, dist):
    rng = np.random.default_rng(1)

    async def go():
        async with served(editor, dist) as srv:
            a, b = await srv.client(), await srv.client()
            start = editor.revision
            # both tabs send five strokes each without waiting for anything
            seqs = {a: [], b: []}
            for _ in range(5):
                for tab in (a, b):
                    seqs[tab].append(await tab.send({"type": "stroke.add",
                                                     "stroke": ball_stroke(rng)}))
            acks = {}
            for tab in (a, b):
                for seq in seqs[tab]:
                    got = await tab.until(lambda m, seq=seq: m.get("seq") == seq
                                          and m["type"] in ("ack", "error"))
                    acks[(id(tab), seq)] = got[-1]
            final = start + 10
            return acks, await _last_state(a, final), await _last_state(b, final)

    acks, seen_by_a, seen_by_b = run(go())
    assert all(m["type"] == "ack" for m in acks.values())
    added = {m["id"] for m in acks.values()}
    assert len(added) == 10 and sorted(m["revision"] for m in acks.values()) == \
        list(range(seen_by_a["revision"] - 9, seen_by_a["revision"] + 1))
    assert _ids(seen_by_a) == _ids(seen_by_b) and added <= set(_ids(seen_by_a))
    assert added <= {s.id for s in load_project(editor.path).strokes}


def test_an_edit_of_a_stroke_another_tab_deleted_is_an_error_naming_it(editor, dist):
    rng = np.random.default_rng(2)

    async def go():
        async with served(editor, dist) as srv:
            a, b = await srv.client(), await srv.client()
            sid = (await a.change({"type": "stroke.add", "stroke": ball_stroke(rng)}))["ack"]["id"]
            await b.change({"type": "stroke.remove", "id": sid})
            saved, revision = editor.path.read_bytes(), editor.revision
            update = await a.expect_error({"type": "stroke.update", "id": sid,
                                           "changes": {"color": [1.0, 0.0, 0.0]}})
            remove = await a.expect_error({"type": "stroke.remove", "id": sid})
            preview = await a.expect_error({"type": "stroke.preview", "replaces": sid,
                                            "stroke": ball_stroke(rng)})
            quiet = await b.quiet(0.5)  # the other tab hears nothing of it
            return sid, saved, revision, update, remove, preview, quiet

    sid, saved, revision, update, remove, preview, quiet = run(go())
    for error in (update, remove, preview):
        assert sid in error["message"] and "no stroke" in error["message"]
    assert editor.revision == revision and editor.path.read_bytes() == saved
    assert not [m for m in quiet if m["type"] in ("state", "lighting")]


def test_undo_is_one_history_shared_by_every_tab(editor, dist):
    rng = np.random.default_rng(3)

    async def go():
        async with served(editor, dist) as srv:
            a, b = await srv.client(), await srv.client()
            add = {"type": "stroke.add"}
            mine = (await a.change({**add, "stroke": ball_stroke(rng)}))["ack"]["id"]
            theirs = (await b.change({**add, "stroke": ball_stroke(rng)}))["ack"]["id"]
            undone = await a.change({"type": "undo"})  # a's undo takes back b's stroke
            seen_by_b = await _last_state(b, undone["ack"]["revision"])
            redone = await b.change({"type": "redo"})  # and b's redo brings it back
            return mine, theirs, undone["state"], seen_by_b, redone["state"]

    mine, theirs, undone, seen_by_b, redone = run(go())
    assert mine in _ids(undone) and theirs not in _ids(undone)
    assert _ids(seen_by_b) == _ids(undone) and seen_by_b["canRedo"] is True
    assert _ids(redone)[-2:] == [mine, theirs] and redone["canRedo"] is False


def test_twenty_tabs_all_get_every_change_and_the_server_stays_responsive(editor, dist):
    rng = np.random.default_rng(4)

    async def round_trips(tab, n=10) -> tuple[list[float], dict]:
        times, out = [], {}
        for _ in range(n):
            t0 = time.perf_counter()
            out = await tab.change({"type": "stroke.add", "stroke": ball_stroke(rng)})
            times.append(time.perf_counter() - t0)
        return times, out

    async def go():
        async with served(editor, dist) as srv:
            first = await srv.client()
            alone, _ = await round_trips(first)
            others = await asyncio.gather(*(srv.client() for _ in range(19)))
            crowded, last = await round_trips(first)
            revision = last["ack"]["revision"]
            heard = [last["state"], *await asyncio.gather(
                *(_last_state(t, revision) for t in others))]
            frames = [last["lighting"], *await asyncio.gather(
                *(t.until(lambda m: m["type"] == "lighting" and m["revision"] == revision
                          and not m.get("partial"), timeout=60) for t in others))]
            t0 = time.perf_counter()
            await others[-1].hello()  # a page that joins now is answered at once
            hello = time.perf_counter() - t0
            return alone, crowded, heard, frames, hello, len(srv.running.session.clients)

    alone, crowded, heard, frames, hello, clients = run(go())
    print(f"\nstroke.add round trip: alone median {statistics.median(alone) * 1e3:.0f} ms, "
          f"with 20 tabs {statistics.median(crowded) * 1e3:.0f} ms; hello with 20 tabs "
          f"{hello * 1e3:.0f} ms")
    assert clients == 20 and len(heard) == 20 and len(frames) == 20
    assert len({tuple(_ids(s)) for s in heard}) == 1
    assert statistics.median(crowded) < 3 * statistics.median(alone) + 0.5
    assert hello < 5.0
