"""The "composite" settings: parsing, checks, its JSON Schema, reading them from a project."""

from __future__ import annotations

import json

import jsonschema
import pytest

from envpaint.composite.spec import composite_settings, load_composite_project
from envpaint.errors import ProjectError
from envpaint.project import CompositeSpec, composite_from_json, composite_to_json, project_schema
from envpaint.workflow import example_project_path

FULL = {"plate": "photos/street.jpg", "fov_y": 35.5, "tilt": 8.0, "eye": [0, 1.5, 4],
        "target": [0, 0.4, 0], "shadow_catcher": False, "antialias": 3}


def test_round_trip():
    spec = composite_from_json(FULL)
    assert spec == CompositeSpec("photos/street.jpg", 35.5, 8.0, None, (0.0, 1.5, 4.0),
                                 (0.0, 0.4, 0.0), False, 3)
    assert composite_from_json(composite_to_json(spec)) == spec
    assert composite_to_json(CompositeSpec("a.png")) == {"plate": "a.png",
                                                         "shadow_catcher": True, "antialias": 2}
    assert composite_from_json({"plate": "a.png", "antialias": 2.0}).antialias == 2


BAD = {
    "not an object": ([], "composite: must be an object"),
    "no plate": ({"fov_y": 40}, "composite.plate: required"),
    "empty plate": ({"plate": ""}, "composite.plate"),
    "backslash": ({"plate": "a\\b.png"}, "composite.plate"),
    "unknown key": ({"plate": "a.png", "fov": 40}, "composite.fov: unknown field"),
    "fov zero": ({"plate": "a.png", "fov_y": 0}, "composite.fov_y: must be > 0 .got 0."),
    "fov negative": ({"plate": "a.png", "fov_y": -10}, "composite.fov_y"),
    "fov 180": ({"plate": "a.png", "fov_y": 180}, "composite.fov_y"),
    "fov huge": ({"plate": "a.png", "fov_y": 1e9}, "composite.fov_y"),
    "fov text": ({"plate": "a.png", "fov_y": "wide"}, "composite.fov_y: must be a number"),
    "fov bool": ({"plate": "a.png", "fov_y": True}, "composite.fov_y: must be a number"),
    "fov NaN": ({"plate": "a.png", "fov_y": float("nan")}, "composite.fov_y: must be a finite"),
    "tilt 90": ({"plate": "a.png", "tilt": 90}, "composite.tilt"),
    "tilt and horizon": ({"plate": "a.png", "tilt": 5, "horizon": 0.4}, "not both"),
    "eye short": ({"plate": "a.png", "eye": [0, 1]}, "composite.eye: must have exactly 3 items"),
    "eye is target": ({"plate": "a.png", "eye": [0, 1, 2], "target": [0, 1, 2]},
                      "composite.target: must differ"),
    "catcher text": ({"plate": "a.png", "shadow_catcher": "yes"}, "composite.shadow_catcher"),
    "antialias 0": ({"plate": "a.png", "antialias": 0}, "composite.antialias"),
    "antialias 2.5": ({"plate": "a.png", "antialias": 2.5}, "composite.antialias"),
}


@pytest.mark.parametrize("doc, message", BAD.values(), ids=BAD.keys())
def test_bad_settings_name_the_field(doc, message):
    with pytest.raises(ProjectError, match=message) as err:
        composite_from_json(doc, "p.json")
    assert str(err.value).startswith("p.json: ") and "\n" not in str(err.value)


def test_schema_agrees_with_the_checks():
    """Every setting the checks accept the schema accepts; what the schema can say
    (types, ranges, unknown keys, a missing plate) it refuses too."""
    composite_schema = project_schema()["$defs"]["composite"]  # the one definition
    validator = jsonschema.Draft202012Validator(composite_schema)
    assert validator.is_valid(FULL)
    assert validator.is_valid({"plate": "a.png", "horizon": 0.3})
    beyond_schema = {"backslash", "tilt and horizon", "eye is target", "fov NaN"}
    for name, (doc, _) in BAD.items():
        if name not in beyond_schema:
            assert not validator.is_valid(doc), name


def _project(tmp_path, composite):
    doc = json.loads(example_project_path().read_text())
    if composite is not None:
        doc["composite"] = composite
    path = tmp_path / "design.json"
    path.write_text(json.dumps(doc))
    return path


def test_load_composite_project(tmp_path):
    path = _project(tmp_path, {"plate": "plate.jpg", "horizon": 0.4})
    project, spec = load_composite_project(path)
    assert spec == CompositeSpec("plate.jpg", horizon=0.4)
    assert project.path == path and len(project.strokes) > 0
    assert composite_settings(path) == spec


def test_load_refuses_a_project_without_settings_or_with_bad_ones(tmp_path):
    with pytest.raises(ProjectError, match=r'composite: missing: add a "composite"'):
        load_composite_project(_project(tmp_path, None))
    with pytest.raises(ProjectError, match=r"composite.fov_y"):
        load_composite_project(_project(tmp_path, {"plate": "p.png", "fov_y": 0}))
    bad_json = tmp_path / "broken.json"
    bad_json.write_text('{"format": "envpaint-project", "version": 1, ')
    with pytest.raises(ProjectError, match=r"broken.json: not JSON"):
        load_composite_project(bad_json)
    dup = tmp_path / "dup.json"
    dup.write_text('{"format": "envpaint-project", "version": 1, "composite": {"plate": "a"},'
                   ' "composite": {"plate": "b"}}')
    with pytest.raises(ProjectError, match=r"duplicate key"):
        load_composite_project(dup)
    doc = json.loads(example_project_path().read_text())
    doc["camera"]["fov_y"] = -1
    doc["composite"] = {"plate": "p.png"}
    other = tmp_path / "other.json"
    other.write_text(json.dumps(doc))
    with pytest.raises(ProjectError, match=r"camera.fov_y"):  # the project's own checks
        load_composite_project(other)
