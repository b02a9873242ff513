""""Match this colour" over the WebSocket (issue 15): light.update {match} makes a placed
light's colour x intensity what the strokes' solve gives, and the solved light shows in
state.lights, the lighting frame's environment, the 'fixed' frame, the export and the
project file; undo and redo bring each state back exactly."""

from __future__ import annotations

import json

import numpy as np
import OpenEXR
import pytest

from envpaint.document import Document
from envpaint.io.envmap import directions_to_preset_uv
from tests.tolerance import close

from .conftest import EYE, ON_BUNNY, new_project, run, served, stroke


def _pixel(env: np.ndarray, centre: list[float]) -> np.ndarray:
    h, w, _ = env.shape
    u, t = directions_to_preset_uv("mitsuba", np.asarray(centre))
    return env[min(int(t * h), h - 1), int(u * w) % w]


@pytest.fixture
def editor(tmp_path) -> Document:
    path = new_project(tmp_path)
    doc = json.loads(path.read_text())
    doc["strokes"] = []
    path.write_text(json.dumps(doc))
    return Document.open(path)


@pytest.mark.slow
def test_a_matched_light_takes_the_strokes_colour_and_undo_gives_it_back(editor, dist,
                                                                         tmp_path):
    d = editor.design
    normal = d.scene.normals[d.nearest_vertex(np.array(ON_BUNNY))].tolist()

    async def export(srv) -> np.ndarray:
        async with srv.http.get(f"{srv.base}/api/export", params={
                "format": "exr", "width": "512", "preset": "mitsuba"},
                headers={"X-Envpaint-Token": srv.token}) as r:
            assert r.status == 200
            path = tmp_path / "env.exr"
            path.write_bytes(await r.read())
        with OpenEXR.File(str(path)) as f:
            return np.asarray(f.channels()["RGB"].pixels)

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            out = {}
            out["add"] = await c.change({"type": "light.add", "method": "illumination",
                                         "point": ON_BUNNY, "normal": normal, "eye": EYE,
                                         "shape": "disc", "size": 0.8, "intensity": 1.0})
            lid = out["add"]["ack"]["id"]
            out["stroke"] = await c.change({"type": "stroke.add",
                                            "stroke": stroke((2.0, 1.2, 0.6), radius=0.08)})
            out["match"] = await c.change({"type": "light.update", "id": lid, "match": True})
            out["fixed"] = (await c.until(lambda m: m["type"] == "fixed", 120))[-1]
            out["export"] = await export(srv)
            out["file"] = json.loads(editor.path.read_text())["lighting"]["lights"][0]
            out["undo"] = await c.change({"type": "undo"})
            out["redo"] = await c.change({"type": "redo"})
            return out

    out = run(go())
    [before] = out["stroke"]["state"]["lights"]
    [matched] = out["match"]["state"]["lights"]
    assert before["match"] is False and matched["match"] is True
    k0 = np.asarray(before["colour"]) * before["intensity"]
    k = np.asarray(matched["colour"]) * matched["intensity"]
    assert k[0] > 1.5 * k0[0] and k[0] > 1.5 * k[2]  # brighter, and orange as painted
    # the lighting frame's environment and the export draw the solved light on the lobes
    d = editor.design  # redone: the matched state
    lobes = d.basis.radiance(d.change(), np.asarray([matched["centre"]]))[0]
    for env in (out["match"]["lighting"]["_arrays"]["env"], out["export"]):
        close(_pixel(env, matched["centre"]) - lobes, k, rtol=2e-2, atol=0)
    assert out["fixed"]["_t"] > out["match"]["lighting"]["_t"]  # shaded again after it
    assert out["fixed"]["fixed"] is not None
    file = out["file"]  # the project file holds the solved light
    assert file["match"] is True
    close(np.asarray(file["colour"]) * file["intensity"], k, rtol=1e-12, atol=0)
    assert out["undo"]["state"]["lights"] == out["stroke"]["state"]["lights"]
    assert out["redo"]["state"]["lights"] == out["match"]["state"]["lights"]
    [painted] = out["match"]["state"]["strokes"]
    assert painted["attainment"]["status"] == "met", painted["attainment"]
