"""Placed lights in the designer (issue 15): light.add, light.update, light.preset,
light.remove and their undo over the WebSocket; state.lights as they show, the environment
preview drawing them, and a 'fixed' frame after every change of them."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from envpaint.document import Document
from envpaint.io.envmap import directions_to_preset_uv
from envpaint.server.protocol import _def_validator, parse_client_message
from tests.tolerance import close

from .conftest import EYE, ON_BUNNY, new_project, run, served


@pytest.fixture(scope="module")
def editor(tmp_path_factory) -> Document:
    path = new_project(tmp_path_factory.mktemp("lights"))
    doc = json.loads(path.read_text())
    doc["strokes"] = doc["strokes"][:1]
    path.write_text(json.dumps(doc))
    return Document.open(path)


def _pixel(env: np.ndarray, centre: list[float]) -> np.ndarray:
    h, w, _ = env.shape
    u, t = directions_to_preset_uv("mitsuba", np.asarray(centre))
    return env[min(int(t * h), h - 1), int(u * w) % w]


def test_place_move_preset_undo_and_remove(editor, dist):
    d = editor.design
    normal = d.scene.normals[d.nearest_vertex(np.array(ON_BUNNY))].tolist()

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            out = {}
            out["bad"] = await c.expect_error({"type": "light.add", "method": "reflection",
                                               "point": ON_BUNNY, "normal": normal,
                                               "eye": EYE, "size": 4.0})
            out["unknown"] = await c.expect_error({"type": "light.update", "id": "l9",
                                                   "intensity": 2.0})
            out["add"] = await c.change({"type": "light.add", "method": "reflection",
                                         "point": ON_BUNNY, "normal": normal, "eye": EYE,
                                         "shape": "strip", "size": 0.6, "intensity": 40.0})
            out["add.fixed"] = (await c.until(lambda m: m["type"] == "fixed", 60))[-1]
            out["move"] = await c.change({"type": "light.update", "id": out["add"]["ack"]["id"],
                                          "centre": [0.0, 0.6, 0.8], "softness": 0.05})
            out["move.fixed"] = (await c.until(lambda m: m["type"] == "fixed", 60))[-1]
            out["preset"] = await c.change({"type": "light.preset", "name": "three-point",
                                            "eye": EYE, "target": [0.0, 0.45, 0.0]})
            out["undo"] = await c.change({"type": "undo"})
            out["remove"] = await c.change({"type": "light.remove",
                                            "id": out["add"]["ack"]["id"]})
            out["remove.fixed"] = (await c.until(lambda m: m["type"] == "fixed", 60))[-1]
            return out

    out = run(go())
    assert "size" in out["bad"]["message"] and "\n" not in out["bad"]["message"]
    assert "no light with id 'l9'" in out["unknown"]["message"]
    lid = out["add"]["ack"]["id"]
    [light] = out["add"]["state"]["lights"]
    assert light["id"] == lid and light["name"] == "Light 1" and light["shape"] == "strip"
    view = np.array(EYE) - ON_BUNNY
    view /= np.linalg.norm(view)
    n = np.array(normal)
    assert np.degrees(np.arccos(np.clip(np.dot(light["centre"], 2 * (n @ view) * n - view),
                                        -1, 1))) < 1e-6
    env = out["add"]["lighting"]["_arrays"]["env"]
    assert _pixel(env, light["centre"]).min() > 35.0  # the preview draws it (40 inside)
    fixed = out["add.fixed"]
    assert fixed["fixed"] is not None and fixed["_t"] > out["add"]["lighting"]["_t"]
    moved = out["move"]["state"]["lights"][0]
    assert np.allclose(moved["centre"], [0.0, 0.6, 0.8]) and moved["softness"] == 0.05
    assert _pixel(out["move"]["lighting"]["_arrays"]["env"], moved["centre"]).min() > 35.0
    assert out["move.fixed"]["fixed"] is not None
    ids = out["preset"]["ack"]["ids"]
    assert [x["id"] for x in out["preset"]["state"]["lights"]] == [lid, *ids] and len(ids) == 3
    assert [x["name"] for x in out["preset"]["state"]["lights"][1:]] == ["Key", "Fill", "Rim"]
    assert out["undo"]["state"]["lights"] == out["move"]["state"]["lights"]
    assert out["remove"]["state"]["lights"] == []
    assert out["remove.fixed"]["fixed"] is None  # no base, no lights: no fixed layer
    assert editor.project.lighting.lights == ()


PROTOCOL_DOC = Path(__file__).resolve().parents[2] / "docs" / "protocol.md"
SEQ = 100  # the blocks' seq, past the client's hello
FENCE = re.compile(r"^```json (message|answer|state\.lights)\n(.*?)^```$", re.M | re.S)


def _doc_blocks() -> list[tuple[str, dict]]:
    """The (kind, JSON) blocks of docs/protocol.md's placed-lights section, in order."""
    text = PROTOCOL_DOC.read_text(encoding="utf-8")
    start = text.index("## Placed lights")
    section = text[start:text.index("\n## ", start + 1)]
    return [(m.group(1), json.loads(m.group(2))) for m in FENCE.finditer(section)]


@pytest.mark.slow
def test_the_protocol_docs_light_session_runs_and_a_rename_undoes(tmp_path, dist):
    """docs/protocol.md's light blocks, sent in order to a fresh design: each message is
    valid and applied, each answer shown is the one the server gives, the state.lights
    shown is the first light's; then a rename and its undo."""
    blocks = _doc_blocks()
    assert [k for k, _ in blocks].count("message") >= 5, blocks
    kinds = {m["type"] for k, m in blocks if k == "message"}
    assert kinds == {"light.add", "light.update", "light.remove", "light.preset"}
    assert any("name" in m for k, m in blocks if k == "message")  # the rename is documented
    for kind, msg in blocks:  # the messages as the server's own check reads them
        if kind == "message":
            parse_client_message(json.dumps(msg))
    shown_state = next(m for k, m in blocks if k == "state.lights")
    errors = list(_def_validator("LightState").iter_errors(shown_state))
    assert not errors, errors[0].message
    path = new_project(tmp_path)
    doc = json.loads(path.read_text())
    doc["strokes"] = doc["strokes"][:1]
    path.write_text(json.dumps(doc))
    editor = Document.open(path)

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            answers: list[tuple[dict, dict]] = []
            last: dict[str, dict] = {}
            for kind, msg in blocks:
                if kind == "message":
                    last = await c.change({**msg, "seq": msg["seq"] + SEQ})
                    assert "error" not in last, (msg, last.get("error"))
                elif kind == "answer":
                    ack = {k: v for k, v in last["ack"].items() if not k.startswith("_")}
                    answers.append((msg, {**ack, "seq": ack["seq"] - SEQ}))
            lights = last["state"]["lights"]
            c.seq = 2 * SEQ
            renamed = await c.change({"type": "light.update", "id": "l1", "name": "Rim strip"})
            undone = await c.change({"type": "undo"})
            return answers, lights, renamed["state"]["lights"], undone["state"]["lights"]

    answers, lights, renamed, undone = run(go())
    for shown, got in answers:
        assert got == shown
    first = lights[0]
    assert set(first) == set(shown_state) and first["id"] == shown_state["id"]
    for k, v in shown_state.items():
        if isinstance(v, (list, float)):
            close(first[k], v, rtol=0, atol=1e-8, err_msg=k)
        else:
            assert first[k] == v, k
    assert [lt["id"] for lt in lights] == ["l1", "l2", "l4"]  # l3 removed
    assert renamed[0]["name"] == "Rim strip" and renamed[1:] == lights[1:]
    assert undone == lights and undone[0]["name"] == "Key softbox"
    assert editor.project.lighting.lights[0].name == "Key softbox"
