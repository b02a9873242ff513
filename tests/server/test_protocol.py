"""Client messages are checked against the schema before anything happens."""

from __future__ import annotations

import json

import pytest

from envpaint.server.protocol import ProtocolError, client_types, parse_client_message, schema

from .conftest import stroke


def test_every_client_message_of_the_schema_is_known():
    defs = schema()["$defs"]
    names = [r["$ref"].rsplit("/", 1)[1] for r in defs["ClientMessage"]["oneOf"]]
    assert set(client_types()) == {defs[n]["properties"]["type"]["const"] for n in names}
    assert "stroke.add" in client_types() and "rotate.move" in client_types()


def test_valid_messages_pass():
    msg = {"type": "stroke.add", "seq": 3, "stroke": stroke()}
    assert parse_client_message(json.dumps(msg)) == msg
    assert parse_client_message('{"type": "hello", "seq": 0}')["type"] == "hello"


@pytest.mark.parametrize("text, words", [
    ("not json", "not JSON"),
    ("[1, 2]", "JSON object"),
    ('{"type": "hello"}', "seq"),
    ('{"type": "teleport", "seq": 1}', "unknown message type"),
    ('{"type": "hello", "seq": 1, "extra": 1}', "extra"),
    ('{"type": "hello", "seq": -1}', "minimum"),
    ('{"type": "rotation.set", "seq": 1, "rotation": [NaN, 0, 0]}', "not a JSON number"),
    ('{"type": "rotation.set", "seq": 1, "rotation": [0, 0]}', "rotation"),
    ('{"type": "project.save", "seq": 1, "name": "../evil"}', "name"),
    ('{"type": "project.open", "seq": 1, "name": "/etc/passwd"}', "name"),
])
def test_invalid_messages_give_one_line_errors(text, words):
    with pytest.raises(ProtocolError) as info:
        parse_client_message(text)
    message = str(info.value)
    assert words in message and "\n" not in message and len(message) < 400


def test_errors_echo_a_usable_seq():
    bad = {"type": "stroke.add", "seq": 12, "stroke": {**stroke(), "brush": "airbrush"}}
    with pytest.raises(ProtocolError) as info:
        parse_client_message(json.dumps(bad))
    assert info.value.seq == 12 and "stroke.brush" in str(info.value)
    with pytest.raises(ProtocolError) as info:
        parse_client_message('{"type": "nope", "seq": true}')
    assert info.value.seq is None


def test_a_huge_stroke_is_refused_by_the_schema():
    big = {**stroke(), "points": [[0.0, 0.0, 0.0]] * 5000}
    with pytest.raises(ProtocolError, match=r"stroke\.points"):
        parse_client_message(json.dumps({"type": "stroke.preview", "seq": 1, "stroke": big}))



def _project_bases() -> list[int]:
    from importlib.resources import files

    doc = json.loads((files("envpaint") / "schema" / "project.schema.json").read_text())
    return doc["$defs"]["lighting"]["properties"]["basis"]["enum"]


@pytest.mark.parametrize("basis", [*_project_bases(), 163])
def test_scene_set_takes_every_basis_a_project_may_have(basis):
    scene = {"objects": [{"name": "bunny", "mesh": "builtin:bunny",
                          "material": {"type": "lambert"}}], "ground": True, "basis": basis}
    text = json.dumps({"type": "scene.set", "seq": 1, "scene": scene})
    if basis in _project_bases():
        assert parse_client_message(text)["scene"]["basis"] == basis
    else:
        with pytest.raises(ProtocolError, match="basis"):
            parse_client_message(text)


def test_the_one_table_handles_every_client_message_in_a_lane_of_the_schema():
    from envpaint.server.handlers import HANDLERS
    from envpaint.server.protocol import LANES, lanes

    assert set(HANDLERS) == set(client_types()) == set(lanes())
    assert {lane.lane for lane in lanes().values()} == set(LANES)
    # what the lanes say, as the session schedules it (docs/server.md, The session)
    assert lanes()["stroke.preview"].lane == "preview" and lanes()["rotate.move"].lane == "drag"
    assert lanes()["plate.pick"].lane == "read" and lanes()["hello"].lane == "now"
    kept = {k for k, v in lanes().items() if v.lane == "edit" and not v.changes_lights}
    assert kept == {"camera.set", "project.save", "composite.set", "rotate.start",
                    "preview.drop", "view.set", "history.keep"}
    assert {k for k, v in lanes().items() if v.precomputes} == {
        "scene.set", "project.open", "history.restore", "project.example"}


def test_a_page_of_another_protocol_version_is_told_to_reload(tmp_path, dist):
    from envpaint.document import Document
    from envpaint.server.protocol import protocol_version

    from .conftest import new_project, run, served

    doc = Document.open(new_project(tmp_path / "p"))

    async def go():
        async with served(doc, dist) as srv:
            answers = []
            for hello in ({"type": "hello", "seq": 1, "protocol": protocol_version() + 1},
                          {"type": "hello", "seq": 1}):
                c = await srv.client(hello=False)
                await c.ws.send_str(json.dumps(hello))
                answers.append(await c.until(lambda m: m["type"] == "error"))
                answers[-1] += await c.quiet(0.5)
            good = await srv.client()  # hello() checks its welcome
            return answers, len(srv.running.session.clients), good

    answers, greeted, _ = run(go())
    for got in answers:
        assert [m["type"] for m in got] == ["welcome", "error"]
        assert got[0]["protocol"] == protocol_version()
        assert "reload the page" in got[1]["message"] and got[1]["seq"] == 1
    assert "speaks no protocol version" in answers[1][1]["message"]
    assert greeted == 1  # only the page that speaks this version
