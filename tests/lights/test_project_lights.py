"""lighting.lights in the project file: written back as read, left out when empty (older
projects save as before), and a bad entry one line naming the file and lights[i].field."""

from __future__ import annotations

import json

import pytest

from envpaint.errors import ProjectError
from envpaint.project import LightSpec, Project, dump_project, parse_project
from envpaint.workflow import example_project_path

KEY = {"id": "key", "name": "Key", "hidden": False, "shape": "strip",
       "centre": [0.0, 0.6, 0.8], "size": 0.4, "aspect": 0.2, "rotation": 0.3,
       "softness": 0.05, "colour": [1.0, 0.9, 0.8], "intensity": 20.0}


def _doc(*lights: dict) -> dict:
    doc = json.loads(example_project_path().read_text())
    doc["lighting"]["lights"] = list(lights)
    return doc


def test_lights_round_trip_and_an_old_project_saves_as_before() -> None:
    p = parse_project(json.dumps(_doc(KEY, {"id": "rim", "centre": [0, 0, -1],
                                            "shape": "strip"})), "p.json")
    assert p.lighting.lights[0] == LightSpec(**{**KEY, "centre": (0.0, 0.6, 0.8),
                                                "colour": (1.0, 0.9, 0.8)})
    assert p.lighting.lights[1].aspect == 0.15  # a strip's own default
    again = json.loads(dump_project(p))["lighting"]["lights"]
    assert again[0] == KEY and parse_project(dump_project(p), "p.json") == p
    old = example_project_path().read_text()
    assert "lights" not in json.loads(dump_project(parse_project(old, "old.json")))["lighting"]
    assert parse_project(old, "old.json").lighting.lights == ()
    assert Project.default().lighting.lights == ()


BAD = {
    "size": ({**KEY, "size": 4.0}, "lighting.lights[1].size: must be in"),
    "centre": ({**KEY, "centre": [0, 0, 0]}, "lighting.lights[1].centre: must be a non-zero"),
    "softness": ({**KEY, "softness": 2.0}, "lighting.lights[1].softness: an edge of 2"),
    "field": ({**KEY, "power": 1}, "lighting.lights[1].power: unknown field"),
    "shape": ({**KEY, "shape": "star"}, "lighting.lights[1].shape: "),
    "duplicate": ({**KEY, "id": "a"}, "lighting.lights[1].id: duplicate id \"a\""),
}


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_light_is_one_line_naming_its_field(case: str) -> None:
    light, message = BAD[case]
    with pytest.raises(ProjectError) as info:
        parse_project(json.dumps(_doc({"id": "a", "centre": [1, 0, 0]}, light)), "look.json")
    text = str(info.value)
    assert text.startswith(f"look.json: {message}"), text
    assert "\n" not in text


def test_a_matched_light_round_trips_and_a_fixed_one_writes_no_match() -> None:
    from envpaint.workflow import light_to_spec, placed_from_spec

    p = parse_project(json.dumps(_doc({**KEY, "match": True}, {**KEY, "id": "fill"})),
                      "p.json")
    matched, fixed = p.lighting.lights
    assert matched.match is True and fixed.match is None
    assert placed_from_spec(matched).match and not placed_from_spec(fixed).match
    assert light_to_spec("key", placed_from_spec(matched)) == matched
    again = json.loads(dump_project(p))["lighting"]["lights"]
    assert again[0] == {**KEY, "match": True} and again[1] == {**KEY, "id": "fill"}
