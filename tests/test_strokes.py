"""Strokes: validation and coverage."""

import numpy as np
import pytest

from envpaint.errors import StrokeError
from envpaint.strokes import Stroke
from tests.conftest import EYE

GOOD = dict(id="s", brush="diffuse", color=[1, 1, 1], points=[[0, 0.5, 0.3]], radius=0.1, eye=EYE)


@pytest.mark.parametrize(("field", "value", "words"), [
    ("brush", "airbrush", "unknown brush"),
    ("radius", -1.0, "radius"),
    ("radius", float("nan"), "radius"),
    ("color", [float("nan"), 1, 1], "color"),
    ("color", [-1, 1, 1], "color"),
    ("color", "red", "color"),
    ("points", [], "point"),
    ("points", [[0, float("inf"), 0]], "points"),
    ("eye", [0, 1], "eye"),
    ("strength", 0.0, "strength"),
    ("strength", -1.0, "strength"),
    ("strength", float("inf"), "strength"),
    ("strength", 1e6, "strength"),
    ("strength", "strong", "strength"),
])
def test_bad_strokes_are_refused(field, value, words):
    with pytest.raises(StrokeError, match=words):
        Stroke(**{**GOOD, field: value})


def test_coverage_is_front_facing_visible_and_falls_off(lambert_design):
    d = lambert_design
    bunny = d.scene.objects[0]
    point = bunny.vertices[np.argmin(np.linalg.norm(bunny.vertices - [-0.25, 0.55, 0.33], axis=1))]
    ids, w = d.constraints(Stroke(**{**GOOD, "points": [point], "radius": 0.1}))
    assert len(ids) > 20
    assert (d.scene.vertex_object[ids] == 0).all()  # the ground under it is not painted
    p, n = d.scene.vertices[ids], d.scene.normals[ids]
    assert (np.sum((EYE - p) * n, axis=1) > 0).all()
    dist = np.linalg.norm(p - point, axis=1)
    assert (dist <= 0.1).all() and (w <= 1).all() and (w > 0).all()
    assert w[np.argmin(dist)] > 0.99 and w[np.argmax(dist)] < w[np.argmin(dist)]
    # from behind the bunny, the same point is not visible: nothing is painted
    behind = Stroke(**{**GOOD, "points": [point], "eye": [0.0, 0.5, -3.0]})
    assert len(d.constraints(behind)[0]) == 0


def test_strength_and_lock_round_trip_through_the_project_format(tmp_path):
    import dataclasses
    import json

    from envpaint.errors import ProjectError
    from envpaint.project import Project, dump_project, load_project, parse_project
    from envpaint.workflow import stroke_from_spec, stroke_to_spec

    stroke = Stroke(**{**GOOD, "strength": 2.5, "locked": True})
    project = dataclasses.replace(Project.default(), strokes=(stroke_to_spec(stroke),))
    back = stroke_from_spec(parse_project(dump_project(project)).strokes[0])
    assert (back.strength, back.locked) == (2.5, True)
    doc = json.loads(dump_project(project))
    for key in ("strength", "locked"):
        del doc["strokes"][0][key]
    plain = parse_project(json.dumps(doc)).strokes[0]
    assert (plain.strength, plain.locked) == (1.0, False)
    doc["strokes"][0]["strength"] = 0
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ProjectError, match=r"bad\.json.*strokes\[0\]\.strength") as err:
        load_project(path)
    assert "\n" not in str(err.value)
