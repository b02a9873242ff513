"""The session over a real WebSocket (in-process server on the bundled default scene):
message order, autosave, previews, undo, rotate drags, several clients."""

from __future__ import annotations

import dataclasses
import json
import statistics
import time

import numpy as np
import pytest

from envpaint.document import Document
from envpaint.project import load_project
from envpaint.strokes import Stroke
from envpaint.workflow import design_from_project, stroke_from_spec
from tests.tolerance import close, exact

from .conftest import EYE, SURFACE, new_project, run, served, stroke


@pytest.fixture(scope="module")
def editor(tmp_path_factory) -> Document:
    return Document.open(new_project(tmp_path_factory.mktemp("session")))


def _coeffs(lighting) -> np.ndarray:
    return lighting["_arrays"]["coeffs"]


def _reference(editor: Document, extra: Stroke | None = None, without: str | None = None):
    """The engine's own solve of the saved project (plus or minus a stroke)."""
    project = load_project(editor.path)
    design = design_from_project(dataclasses.replace(
        project, strokes=tuple(s for s in project.strokes if s.id != without)))
    if extra is not None:
        design.add_stroke(extra)
    return design


def test_hello_gets_scene_state_lighting_matching_the_engine(editor, dist):
    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client(hello=False)
            t0 = time.perf_counter()
            scene, state, lighting = await c.hello()
            print(f"\nhello -> scene frame: {scene['_bytes'] / 2**20:.1f} MiB in "
                  f"{(scene['_t'] - t0) * 1e3:.0f} ms; lighting after "
                  f"{(lighting['_t'] - t0) * 1e3:.0f} ms")
            return scene, state, lighting

    scene, state, lighting = run(go())
    d = editor.design
    positions = scene["_arrays"]["positions"]
    exact(positions, d.scene.vertices.astype(np.float32))
    assert scene["scene"]["basis"] == d.basis.size and scene["scene"]["ground"] is True
    assert [s["id"] for s in state["strokes"]] == [s.id for s in editor.project.strokes]
    assert state["project"]["name"] == "design" and state["revision"] == editor.revision
    exact(_coeffs(lighting), d.lighting.astype(np.float32))
    env = lighting["_arrays"]["env"]
    assert env.shape == (128, 256, 3)
    close(env, d.environment(256, 128), rtol=1e-5, atol=1e-6)
    assert lighting["preview"] is False


def test_an_added_stroke_is_saved_before_its_ack_and_reaches_every_client(editor, dist):
    async def go():
        async with served(editor, dist) as srv:
            a, b = await srv.client(), await srv.client()
            before = json.loads(editor.path.read_text())["strokes"]
            seq = await a.send({"type": "stroke.add", "stroke": stroke((0.9, 0.3, 0.1))})
            got = await a.until(lambda m: m["type"] == "ack" and m["seq"] == seq)
            on_disk = json.loads(editor.path.read_text())["strokes"]  # read at the ack
            ack = got[-1]
            rest = await a.until(lambda m: m["type"] == "lighting" and m["seq"] == seq)
            other = await b.until(lambda m: m["type"] == "lighting" and not m.get("partial"))
            return before, on_disk, ack, got + rest, other

    before, on_disk, ack, mine, other = run(go())
    assert len(on_disk) == len(before) + 1 and on_disk[-1]["id"] == ack["id"]
    # the lights first (coefficients only, before the save), then ack, state, the full frame
    assert [m["type"] for m in mine][-4:] == ["lighting", "ack", "state", "lighting"]
    early, state, lighting = mine[-4], mine[-2], mine[-1]
    assert early["partial"] is True and "env" not in early["_arrays"]
    assert early["seq"] == lighting["seq"] and early["revision"] == ack["revision"]
    exact(_coeffs(early), _coeffs(lighting))
    assert state["strokes"][-1]["id"] == ack["id"] and state["revision"] == ack["revision"]
    assert state["canUndo"] is True and lighting["preview"] is False
    assert "partial" not in lighting and lighting["_arrays"]["env"].shape == (128, 256, 3)
    assert [m["type"] for m in other] == ["lighting", "state", "lighting"]
    assert other[-1]["seq"] == -1 and other[1]["revision"] == ack["revision"]
    exact(_coeffs(other[-1]), _coeffs(lighting))
    reference = _reference(editor)
    close(_coeffs(lighting), reference.lighting, rtol=1e-5, atol=1e-7)


def test_bad_messages_are_errors_that_change_nothing(editor, dist):
    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            saved, revision = editor.path.read_bytes(), editor.revision
            errors = [
                await c.expect_error("{not json"),
                await c.expect_error({"type": "stroke.add", "stroke": {**stroke(),
                                                                       "brush": "airbrush"}}),
                await c.expect_error({"type": "stroke.add", "stroke": {**stroke(), "radius": -1}}),
                await c.expect_error({"type": "stroke.update", "id": "nope",
                                      "changes": {"color": [1, 1, 1]}}),
                await c.expect_error({"type": "stroke.remove", "id": "nope"}),
                await c.expect_error({"type": "prior.set", "color": [-1, 0, 0]}),
                await c.expect_error({"type": "camera.set", "eye": [0, 1, 2], "target": [0, 1, 2],
                                      "fov_y": 40}),
                await c.expect_error({"type": "rotate.move", "point": [0, 0, 0]}),
            ]
            await c.ws.send_bytes(b"\x00\x01")
            errors.append((await c.until(lambda m: m["type"] == "error"))[-1])
            return saved, revision, errors

    saved, revision, errors = run(go())
    assert editor.path.read_bytes() == saved and editor.revision == revision
    for e in errors:
        assert e["message"] and "\n" not in e["message"] and "Traceback" not in e["message"]
    assert "seq" not in errors[0] and errors[1]["seq"] > 0
    assert "nope" in errors[3]["message"] and "camera" in errors[6]["message"]


def test_previews_are_coalesced_and_never_recorded(editor, dist):
    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            stats = srv.running.session.stats
            committed = editor.design.coefficients.copy()
            seqs = [await c.send({"type": "stroke.preview",
                                  "stroke": stroke((0.1 + 0.04 * k, 0.4, 0.8))})
                    for k in range(20)]
            got = await c.until(lambda m: m["type"] == "lighting" and m["seq"] == seqs[-1])
            _, _, after = await c.hello()
            return seqs, got, stats.previews_solved, committed, after

    seqs, got, solved, committed, after = run(go())
    frames = [m for m in got if m["type"] == "lighting"]
    assert all(m["preview"] for m in frames)
    answered = [m["seq"] for m in frames]
    assert answered == sorted(answered) and set(answered) <= set(seqs)
    assert solved < 20, solved  # superseded previews were dropped unsolved
    # the last preview is the design with that stroke added; nothing was recorded
    last = stroke((0.1 + 0.04 * 19, 0.4, 0.8))
    extra = Stroke("probe", "diffuse", last["color"], last["points"], last["radius"], EYE,
                   editor.design.rotation.copy())
    close(_coeffs(frames[-1]), _reference(editor, extra).lighting, rtol=1e-5, atol=1e-7)
    assert not np.allclose(_coeffs(frames[-1]), committed, rtol=1e-3)  # the stroke mattered
    exact(_coeffs(after), committed.astype(np.float32))
    assert [s.id for s in load_project(editor.path).strokes] == list(editor.design.strokes)


def test_an_edit_drops_a_pending_preview(editor, dist):
    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            first = await c.send({"type": "stroke.preview", "stroke": stroke((0.2, 0.9, 0.2))})
            pending = await c.send({"type": "stroke.preview", "stroke": stroke((0.9, 0.9, 0.2))})
            out = await c.change({"type": "stroke.add", "stroke": stroke((0.3, 0.3, 0.9))})
            return first, pending, c.received + await c.quiet(0.5), out

    first, pending, received, out = run(go())
    answered = {m["seq"] for m in received if m["type"] == "lighting" and m["preview"]}
    assert pending not in answered and answered <= {first}
    assert out["ack"]["id"] in [s["id"] for s in out["state"]["strokes"]]


def test_a_dropped_preview_gives_the_committed_lights_back(editor, dist):
    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            committed = editor.design.coefficients.copy()
            revision = editor.revision
            shown = await c.send({"type": "stroke.preview", "stroke": stroke((0.9, 0.2, 0.2))})
            await c.until(lambda m: m["type"] == "lighting" and m["seq"] == shown)
            await c.send({"type": "stroke.preview", "stroke": stroke((0.2, 0.9, 0.9))})
            drop = await c.send({"type": "preview.drop"})
            got = await c.until(lambda m: m["type"] == "lighting" and m["seq"] == drop)
            got += await c.quiet(0.5)
            return committed, revision, drop, got, editor.previewing

    committed, revision, drop, got, previewing = run(go())
    frames = [m for m in got if m["type"] == "lighting"]
    # the pending preview may have been solved before the drop arrived, but no preview
    # frame comes after the drop's, which holds the committed lights
    assert frames[-1]["seq"] == drop and frames[-1]["preview"] is False
    exact(_coeffs(frames[-1]), committed.astype(np.float32))
    assert any(m["type"] == "ack" and m["seq"] == drop for m in got)
    assert editor.revision == revision and not previewing
    assert not any(m["type"] == "state" for m in got)  # not an edit


def test_a_preview_that_replaces_a_stroke_solves_the_moved_stroke(editor, dist):
    moved_to = SURFACE[2]

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            sid = (await c.change({"type": "stroke.add", "stroke": stroke((1.0, 0.8, 0.3))}))[
                "ack"]["id"]
            committed = editor.design.coefficients.copy()
            seq = await c.send({"type": "stroke.preview", "replaces": sid,
                                "stroke": stroke((1.0, 0.8, 0.3), point=moved_to)})
            frame = (await c.until(lambda m: m["type"] == "lighting" and m["seq"] == seq))[-1]
            _, state, after = await c.hello()
            return sid, committed, frame, state, after

    sid, committed, frame, state, after = run(go())
    spec = next(s for s in load_project(editor.path).strokes if s.id == sid)
    moved = dataclasses.replace(stroke_from_spec(spec), points=np.array([moved_to]))
    close(_coeffs(frame), _reference(editor, moved, without=sid).lighting, rtol=1e-5, atol=1e-7)
    exact(_coeffs(after), committed.astype(np.float32))
    assert next(s for s in state["strokes"] if s["id"] == sid)["points"] == [stroke()["points"][0]]


def test_undo_and_redo_restore_bit_identical_coefficients(editor, dist):
    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            seen = [editor.design.coefficients.copy()]
            frames = []
            sid = None
            first = next(iter(editor.design.strokes))  # re-added at the end by an undo
            for msg in [{"type": "stroke.add", "stroke": stroke((0.2, 0.6, 1.0))},
                        {"type": "stroke.update", "changes": {"color": [1.5, 0.4, 0.1]}},
                        {"type": "prior.set", "color": [0.2, 0.25, 0.3]},
                        {"type": "rotation.set", "rotation": [0.0, 0.7, 0.0]},
                        {"type": "stroke.remove", "id": first},
                        {"type": "stroke.update", "changes": {"hidden": True}}]:
                if msg["type"] == "stroke.update":
                    msg = {**msg, "id": sid}
                out = await c.change(msg)
                sid = out["ack"].get("id", sid)
                seen.append(editor.design.coefficients.copy())
                frames.append(_coeffs(out["lighting"]))
            undone = []
            for _ in range(6):
                out = await c.change({"type": "undo"})
                undone.append((editor.design.coefficients.copy(), out))
            redone = []
            for _ in range(6):
                out = await c.change({"type": "redo"})
                redone.append((editor.design.coefficients.copy(), out))
            extra = await c.expect_error({"type": "redo"})
            return seen, frames, undone, redone, extra, first, sid

    seen, frames, undone, redone, extra, first, sid = run(go())
    for k, (coeffs, _) in enumerate(undone):
        exact(coeffs, seen[5 - k])
    assert undone[-1][1]["state"]["canRedo"] and undone[4][1]["state"]["rotation"] == [0, 0, 0]
    ids = [s["id"] for s in undone[1][1]["state"]["strokes"]]
    assert ids[0] == first and ids[-1] == sid  # the removed stroke is back in its place
    for k, (coeffs, out) in enumerate(redone):
        exact(coeffs, seen[k + 1])
        exact(_coeffs(out["lighting"]), frames[k])
    assert not redone[-1][1]["state"]["canRedo"] and "redo" in extra["message"]
    assert redone[-1][1]["state"]["rotation"] == [0.0, 0.7, 0.0]
    saved = load_project(editor.path)
    assert saved.lighting.rotation == (0.0, 0.7, 0.0) and saved.strokes[-1].hidden


def test_a_rotate_drag_streams_previews_and_commits_one_undo_step(editor, dist):
    grab, drop = np.array(SURFACE[0]), np.array(SURFACE[1])

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            await c.change({"type": "rotation.set", "rotation": [0, 0, 0]})
            await c.send({"type": "rotate.start", "point": grab.tolist(), "eye": EYE})
            streamed = []
            for t in np.linspace(0.25, 1.0, 4):  # each move's preview before the next move
                move = await c.send({"type": "rotate.move",
                                     "point": (grab + t * (drop - grab)).tolist()})
                streamed += await c.until(lambda m, move=move: m["type"] == "lighting"
                                          and m["preview"] and m["seq"] == move)
            out = await c.change({"type": "rotate.end"})
            saved = load_project(editor.path).lighting.rotation
            undo = await c.change({"type": "undo"})
            return streamed, out, saved, undo

    streamed, out, saved, undo = run(go())
    rotations = [m["rotation"] for m in streamed if m["type"] == "lighting"]
    assert len(rotations) >= 2 and rotations[0] != rotations[-1]
    committed = out["state"]["rotation"]
    assert np.abs(committed).max() > 1e-3 and out["lighting"]["preview"] is False
    assert out["lighting"]["rotation"] == committed
    # where the drag lands is the Document's and the grab's to show (the light carried with
    # no roll: tests/document/test_rotate_drag.py, tests/test_grab.py, tests/e2e/test_rotate.py);
    # here: it streams previews, commits once, saves, and one undo takes it all back
    assert saved == tuple(committed)
    assert undo["state"]["rotation"] == [0, 0, 0]  # one step undoes the whole drag


def test_camera_is_saved_but_is_not_an_undo_step(editor, dist):
    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            await c.change({"type": "prior.set", "color": [0.4, 0.4, 0.4]})
            cam = await c.change({"type": "camera.set", "eye": [1.0, 1.5, 3.0],
                                  "target": [0.0, 0.4, 0.0], "fov_y": 35}, lights=False)
            undo = await c.change({"type": "undo"})
            return cam, undo

    cam, undo = run(go())
    assert cam["state"]["camera"] == {"eye": [1.0, 1.5, 3.0], "target": [0.0, 0.4, 0.0],
                                      "fov_y": 35.0}
    assert undo["state"]["camera"] == cam["state"]["camera"]  # undo took back the prior only
    assert undo["state"]["prior"] != [0.4, 0.4, 0.4]
    assert load_project(editor.path).camera.eye == (1.0, 1.5, 3.0)


def test_save_as_list_and_open(editor, dist):
    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            original = editor.path
            saved = await c.change({"type": "project.save", "name": "variant"}, lights=False)
            added = await c.change({"type": "stroke.add", "stroke": stroke((0.1, 1.0, 0.1))})
            design_file = original.read_bytes()
            await c.change({"type": "undo"})  # saved into variant.json, not design.json
            undone_ids = [s.id for s in load_project(original.parent / "variant.json").strokes]
            assert original.read_bytes() == design_file and editor.path.name == "variant.json"
            assert added["ack"]["id"] not in undone_ids
            await c.change({"type": "redo"})
            seq = await c.send({"type": "project.list"})
            listing = (await c.until(lambda m: m["type"] == "project.listing"))[-1]
            taken = await c.expect_error({"type": "project.save", "name": "design"})
            missing = await c.expect_error({"type": "project.open", "name": "nothing"})
            opened = await c.change({"type": "project.open", "name": "design"})
            scenes = [m for m in c.received if m["type"] == "scene"]
            return original, saved, added, seq, listing, taken, missing, opened, scenes

    original, saved, added, seq, listing, taken, missing, opened, scenes = run(go())
    assert saved["state"]["project"]["name"] == "variant"
    variant = original.parent / "variant.json"
    assert added["ack"]["id"] in [s.id for s in load_project(variant).strokes]
    assert added["ack"]["id"] not in [s.id for s in load_project(original).strokes]
    assert listing["seq"] == seq and {"design", "variant"} <= set(listing["projects"])
    assert "already exists" in taken["message"] and "nothing" in missing["message"]
    assert opened["state"]["project"]["name"] == "design" and editor.path == original
    assert [s["id"] for s in opened["state"]["strokes"]] == [
        s.id for s in load_project(original).strokes]
    assert len(scenes) == 2 and not opened["state"]["canUndo"]


def test_stroke_add_to_lighting_time(editor, dist):
    """Measured: stroke.add received -> its lighting frame queued, on the default scene."""

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            client_side = []
            for k in range(20):
                t0 = time.perf_counter()
                out = await c.change({"type": "stroke.add", "stroke": stroke(
                    (0.5 + 0.02 * k, 0.5, 0.5), point=SURFACE[k % len(SURFACE)])})
                client_side.append(out["lighting"]["_t"] - t0)
            return srv.running.session.stats.timings["stroke.add"], client_side

    server_side, client_side = run(go())
    print(f"\nstroke.add -> lighting: server median {statistics.median(server_side) * 1e3:.0f} ms"
          f", client round trip median {statistics.median(client_side) * 1e3:.0f} ms "
          f"(n={len(server_side)})")
    assert len(server_side) == 20 and statistics.median(server_side) < 5.0
