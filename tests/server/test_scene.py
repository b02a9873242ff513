"""scene.set: progress while it precomputes, strokes kept, cancellable, undoable (small
spheres, precomputed into a temporary cache)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import trimesh

from envpaint.document import Document, fit_transform
from envpaint.precompute.cache import ArrayCache
from envpaint.project import (
    GroundSpec,
    MaterialSpec,
    ObjectSpec,
    Project,
    SceneSpec,
    load_project,
    save_project,
)
from tests.tolerance import exact

from .conftest import EYE, run, served

LAMBERT = {"type": "lambert", "albedo": [0.7, 0.7, 0.7]}


def _sphere(subdivisions: int) -> bytes:
    return trimesh.creation.icosphere(subdivisions=subdivisions).export(file_type="ply")


@pytest.fixture(scope="module")
def editor(tmp_path_factory) -> Document:
    folder = tmp_path_factory.mktemp("scene")
    (folder / "ball.ply").write_bytes(_sphere(3))
    (folder / "meshes").mkdir()
    (folder / "meshes" / "huge.ply").write_bytes(_sphere(6))  # 40,962 vertices
    mesh = trimesh.load(folder / "ball.ply")
    scene = SceneSpec((ObjectSpec("ball", "ball.ply", MaterialSpec.lambert((0.7, 0.7, 0.7)),
                                  fit_transform(np.asarray(mesh.vertices))),), None)
    path = folder / "balls.json"
    save_project(path, dataclasses.replace(Project(scene=scene), path=path))
    return Document.open(path, cache=ArrayCache(tmp_path_factory.mktemp("cache")))


def _ball_stroke(colour):
    return {"brush": "diffuse", "color": list(colour), "points": [[0.0, 0.5, 0.5]],
            "radius": 0.2, "eye": EYE}


def test_scene_set_streams_progress_keeps_strokes_and_undoes_exactly(editor, dist):
    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            added = await c.change({"type": "stroke.add", "stroke": _ball_stroke((1, 0.4, 0.2))})
            before = editor.design.coefficients.copy()
            async with srv.http.post(f"{srv.base}/api/upload",
                                     params={"kind": "mesh", "name": "bigger ball.ply"},
                                     data=_sphere(4), headers={"X-Envpaint-Token": srv.token}
                                     ) as r:
                mesh = (await r.json())["path"]
            seq = await c.send({"type": "scene.set", "scene": {"objects": [
                {"name": "ball", "mesh": mesh, "material": LAMBERT}], "ground": False,
                "basis": 162}})
            got = await c.until(lambda m: m["type"] == "lighting" and m["seq"] == seq)
            after = editor.design.coefficients.copy()
            undo = await c.change({"type": "undo"})
            undone = editor.design.coefficients.copy()
            redo = await c.change({"type": "redo"})
            same = await c.send({"type": "scene.set", "scene": redo["state"]["scene"]})
            unchanged = (await c.until(lambda m: m["type"] == "ack" and m["seq"] == same))[-1]
            return (added, before, mesh, got, after, undo, undone, redo,
                    editor.design.coefficients.copy(), unchanged)

    added, before, mesh, got, after, undo, undone, redo, redone, unchanged = run(go())
    kinds = [m["type"] for m in got]
    progress = [m for m in got if m["type"] == "progress"]
    assert kinds.index("ack") > kinds.index("progress")
    assert kinds[kinds.index("ack"):] == ["ack", "scene", "state", "lighting"]
    assert {"scene", "transfer", "strokes"} <= {m["stage"] for m in progress}
    assert progress[-1]["done"] is True
    assert all(0 <= m["fraction"] <= 1 for m in progress)
    scene, state = got[kinds.index("scene")], got[kinds.index("state")]
    assert scene["gpu"]["vertices"] == 2562 and scene["scene"]["objects"][0]["mesh"] == mesh
    assert len(state["scene"]["objects"][0]["transform"]) == 16  # a new mesh is fitted
    assert [s["id"] for s in state["strokes"]] == [added["ack"]["id"]]  # strokes kept
    assert load_project(editor.path).scene.objects[0].mesh == mesh
    assert not np.array_equal(after, before)
    assert "scene" in undo and undo["scene"]["gpu"]["vertices"] == 642
    exact(undone, before)
    exact(redone, after)
    assert redo["scene"]["gpu"]["vertices"] == 2562
    assert unchanged["revision"] == redo["ack"]["revision"]  # the same scene: nothing to do


def test_a_cancelled_precompute_leaves_the_scene_as_it_was(editor, dist):
    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            saved, revision = editor.path.read_bytes(), editor.revision
            seq = await c.send({"type": "scene.set", "scene": {"objects": [
                {"name": "huge", "mesh": "meshes/huge.ply", "material": LAMBERT}],
                "ground": False, "basis": 162}})
            await c.until(lambda m: m["type"] == "progress" and m["stage"] == "transfer")
            await c.send({"type": "precompute.cancel"})
            got = await c.until(lambda m: m.get("seq") == seq and m["type"] in ("error", "ack"))
            still = await c.change({"type": "stroke.add", "stroke": _ball_stroke((0.2, 1, 0.2))})
            return saved, revision, got, still

    saved, revision, got, still = run(go())
    assert got[-1]["type"] == "error" and "cancelled" in got[-1]["message"]
    assert not [m for m in got if m["type"] == "scene"]
    assert still["ack"]["revision"] == revision + 1  # nothing happened in between
    assert still["state"]["scene"]["objects"][0]["mesh"] != "meshes/huge.ply"
    assert saved != editor.path.read_bytes()  # the new stroke, saved into the old scene
    assert load_project(editor.path).scene.objects[0].mesh != "meshes/huge.ply"


def test_ground_and_basis_changes_go_through_the_project_format(editor, dist):
    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            _, state, _ = await c.hello()
            scene = {**state["scene"], "ground": True}
            out = await c.change({"type": "scene.set", "scene": scene})
            bad = await c.expect_error({"type": "scene.set", "scene": {**scene, "objects": [
                {**scene["objects"][0], "material": {"type": "lambert", "albedo": [2, 0, 0]}}]}})
            return out, bad

    out, bad = run(go())
    assert out["state"]["scene"]["ground"] is True
    assert load_project(editor.path).scene.ground == GroundSpec()
    assert any(o["ground"] for o in out["scene"]["gpu"]["objects"])
    assert "albedo" in bad["message"]
