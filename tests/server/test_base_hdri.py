"""Starting from an HDRI in the designer (issue 14): the upload of kind 'environment', the
prior.image edit and its undo, the 'fixed' frames, and the rotate drag that never shades
the fixed layer until its release."""

from __future__ import annotations

import json

import numpy as np
import pytest

from envpaint.design import Design
from envpaint.document import Document
from envpaint.io.exr import encode_exr
from envpaint.maths.rotation import euler_matrix
from envpaint.server import files
from tests.base.maps import image as hdri
from tests.tolerance import close

from .conftest import EYE, SURFACE, new_project, run, served

PRESET = "mitsuba"


@pytest.fixture(scope="module")
def editor(tmp_path_factory) -> Document:
    path = new_project(tmp_path_factory.mktemp("base"))
    doc = json.loads(path.read_text())
    doc["strokes"] = []  # unpainted: the lights are the base's projection, the change is 0
    path.write_text(json.dumps(doc))
    return Document.open(path)


@pytest.fixture(scope="module")
def sunset() -> bytes:
    return encode_exr(hdri("sunset", 256, 128, PRESET))


async def _upload(srv, name: str, body: bytes):
    async with srv.http.post(f"{srv.base}/api/upload",
                             params={"kind": "environment", "name": name}, data=body,
                             headers={"X-Envpaint-Token": srv.token}) as r:
        return r.status, await r.json()


def test_bad_environment_uploads_are_refused_in_one_line(editor, dist, monkeypatch):
    nan = hdri("sunset", 64, 32, PRESET)
    nan[3, 4, 1] = -2.0  # (the EXR writer refuses NaN itself)

    async def go():
        async with served(editor, dist) as srv:
            out = {"png": await _upload(srv, "sky.png", b"\x89PNG"),
                   "nan": await _upload(srv, "nan.exr", encode_exr(nan)),
                   "broken": await _upload(srv, "broken.exr", b"v/1\x01 not an exr")}
            monkeypatch.setattr(files, "ENVIRONMENT_PIXELS", 64 * 32 - 1)
            out["too large"] = await _upload(srv, "big.exr", encode_exr(hdri("sunset", 64)))
            return out

    out = run(go())
    assert out["png"][0] == 415 and ".exr, .hdr" in out["png"][1]["error"]
    assert out["nan"][0] == 400 and out["nan"][1]["error"].startswith("nan.exr: ")
    assert "finite" in out["nan"][1]["error"]
    assert out["broken"][0] == 400 and out["broken"][1]["error"].startswith("broken.exr: ")
    assert out["too large"][0] == 413 and "64x32" in out["too large"][1]["error"]
    for _status, body in out.values():
        assert "\n" not in body["error"] and ".upload-" not in body["error"], body
    environments = editor.folder / "environments"
    assert not environments.exists() or not list(environments.iterdir())


def test_start_from_an_hdri_drag_it_and_go_back(editor, dist, sunset, monkeypatch):
    """Upload, prior.image: the state names the HDRI, the preview is the HDRI, a 'fixed'
    frame follows. A drag's frames never shade the fixed layer; its release is shaded once
    (its cost printed). Undo the drag, then the HDRI: a constant prior, a null fixed frame."""
    shaded: list[tuple[float, ...]] = []
    original = Design.fixed_at

    def counting(self, angles=None, **kwargs):
        before = set(self._fixed)
        out = original(self, angles, **kwargs)
        shaded.extend(key[0] for key in set(self._fixed) - before)  # the rotations built
        return out

    monkeypatch.setattr(Design, "fixed_at", counting)
    grab, drop = np.array(SURFACE[0]), np.array(SURFACE[1])
    based = []

    async def go():
        async with served(editor, dist) as srv:
            status, answer = await _upload(srv, "Sunset HDRI.exr", sunset)
            assert status == 200, answer
            c = await srv.client(hello=False)
            _, initial, _ = await c.hello()
            bad = await c.expect_error({"type": "prior.image", "path": "../sky.exr",
                                        "preset": PRESET})
            started = await c.change({"type": "prior.image", "path": answer["path"],
                                      "preset": PRESET})
            first = (await c.until(lambda m: m["type"] == "fixed"))[-1]
            based.append(editor.design.base)
            before_drag = list(shaded)
            await c.send({"type": "rotate.start", "point": grab.tolist(), "eye": EYE})
            frames: list[dict] = []
            for t in np.linspace(0.25, 1.0, 4):
                move = await c.send({"type": "rotate.move",
                                     "point": (grab + t * (drop - grab)).tolist()})
                frames += await c.until(lambda m, move=move: m["type"] == "lighting"
                                        and m["preview"] and m["seq"] == move)
            during_drag = list(shaded)
            released = await c.change({"type": "rotate.end"})
            after = (await c.until(lambda m: m["type"] == "fixed"))[-1]
            late = await c.quiet(0.5)
            undo_drag = await c.change({"type": "undo"})
            back = (await c.until(lambda m: m["type"] == "fixed"))[-1]
            undo_base = await c.change({"type": "undo"})
            dropped = (await c.until(lambda m: m["type"] == "fixed"))[-1]
            return (initial, answer, bad, started, first, before_drag, frames, during_drag,
                    released, after, late, undo_drag, back, undo_base, dropped,
                    srv.running.session.stats)

    (initial, answer, bad, started, first, before_drag, frames, during_drag, released, after, late,
     undo_drag, back, undo_base, dropped, stats) = run(go())
    assert answer["path"] == "environments/Sunset_HDRI.exr"
    assert "\n" not in bad["message"] and "sky.exr" in bad["message"]
    # the HDRI is the prior: named in the state, its mean the prior colour, in the preview
    assert started["state"]["priorImage"] == {"path": answer["path"], "preset": PRESET}
    base = based[0]
    assert base is not None and base.source == editor.folder / answer["path"]
    close(started["state"]["prior"], base.mean, rtol=1e-6)
    env = started["lighting"]["_arrays"]["env"]
    close(env, base.reduced(256).raster(256, 128, PRESET), rtol=2e-3, atol=1e-4)
    assert first["rotation"] == [0.0, 0.0, 0.0] and first["fixed"] is not None
    assert first["_arrays"]["fixedDiffuse"].shape == (editor.design.scene.n_vertices, 3)
    # the drag: previews at new rotations, the base turning in the preview, no shading
    frames = [m for m in frames if m["type"] == "lighting"]
    rotations = [tuple(m["rotation"]) for m in frames]
    assert len(set(rotations)) >= 2 and rotations[-1] != (0.0, 0.0, 0.0)
    close(frames[-1]["_arrays"]["env"], base.reduced(256).raster(
        256, 128, PRESET, euler_matrix(np.array(rotations[-1]))), rtol=2e-3, atol=1e-4)
    assert during_drag == before_drag
    # the release: its frames first, then the fixed layer at the committed rotation, once
    committed = released["state"]["rotation"]
    assert released["lighting"]["rotation"] == committed and after["rotation"] == committed
    assert after["fixed"] is not None and after["_t"] > released["lighting"]["_t"]
    assert shaded[len(during_drag):] == [tuple(committed)]
    assert not [m for m in late if m["type"] == "fixed"]
    print(f"\nfixed frames built in {', '.join(f'{ms:.0f}' for ms in stats.fixed_ms)} ms "
          "(the first at the HDRI's start, the second at the release, the third cached)")
    # undo: the rotation (its layer kept), then the HDRI (a constant prior again)
    assert undo_drag["state"]["rotation"] == [0, 0, 0] and back["rotation"] == [0, 0, 0]
    assert undo_base["state"]["priorImage"] is None and dropped["fixed"] is None
    assert editor.design.base is None and editor.project.lighting.prior.type == "constant"
    assert undo_base["state"]["prior"] == initial["prior"] and initial["priorImage"] is None
