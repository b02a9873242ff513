"""Replacing the mesh never leaves strokes behind silently (issue 12, item 3): strokes near
the new surface move onto it and still count; the others are flagged orphaned in the list,
leave the solve, and go with one click of *Remove all orphaned*, which undo brings back."""

from __future__ import annotations

import json
from importlib import resources

import numpy as np
import trimesh

from envpaint.project import load_project
from envpaint.workflow import scene_from_project

from .conftest import state, surface_point, wait_revision_above
from .test_editing import _paint
from .ui import choose_tool, upload_mesh
from .ui import testid as tid

CUT = 0.55  # the new mesh: the bunny below this height (its head is cut off)
NEAR = {"body": (0.1, 0.25, 0.35), "ground": (0.7, 0.0, 0.6)}
FAR = {"head": (-0.3, 0.8, 0.0), "face": (-0.25, 0.7, 0.1)}


def _lower_bunny(path) -> None:
    """The bundled bunny without its head, plus two specks at its bounding box's corners,
    so the upload's fit (unit size, standing on the origin) keeps it nearly where it was."""
    bunny = trimesh.load(str(resources.files("envpaint.data") / "bunny.ply"), process=False)
    v, f = np.asarray(bunny.vertices), np.asarray(bunny.faces)
    kept = f[(v[f][:, :, 1] < CUT).all(axis=1)]
    lo, hi = v.min(axis=0), v.max(axis=0)
    dx, dz = np.array([1e-3, 0, 0]), np.array([0, 0, 1e-3])
    specks = np.array([lo, lo + dx, lo + dz, hi, hi - dx, hi - dz])
    verts = np.vstack([v, specks])
    faces = np.vstack([kept, len(v) + np.array([[0, 1, 2], [3, 4, 5]])])
    path.write_bytes(trimesh.Trimesh(verts, faces, process=False).export(file_type="ply"))


def _wait_settled(page, revision: int) -> None:
    wait_revision_above(page, revision, timeout=600_000)
    page.wait_for_function("window.envpaint.lightingRevision === window.envpaint.revision",
                           timeout=600_000)


def test_a_new_mesh_moves_near_strokes_and_flags_far_ones(page, server, tmp_path):
    choose_tool(page, "diffuse")
    ids = {}
    for name, aim in {**NEAR, **FAR}.items():
        before = {s["id"] for s in state(page)["strokes"]}
        _paint(page, "#c08050", 1.0, centre=surface_point(page, server.project, aim),
               half_width=6.0)
        ids[name] = ({s["id"] for s in state(page)["strokes"]} - before).pop()
    painted = {s["id"]: np.array(s["points"]) for s in state(page)["strokes"]}
    assert page.locator(tid("remove-orphaned")).is_hidden()

    mesh = tmp_path / "lower-bunny.ply"
    _lower_bunny(mesh)
    revision = page.evaluate("window.envpaint.revision")
    page.locator(tid("mesh-replace")).check()
    upload_mesh(page, mesh)
    confirm = page.locator(tid("confirm-ok"))
    page.wait_for_function(f"window.envpaint.revision > {revision} || "
                           "!!document.querySelector('[data-testid=confirm-dialog]')",
                           timeout=600_000)
    if confirm.count():
        confirm.click()
    _wait_settled(page, revision)

    strokes = {s["id"]: s for s in state(page)["strokes"]}
    assert [m["name"] for m in state(page)["scene"]["objects"]] == ["lower-bunny"]
    orphaned = {sid for sid, s in strokes.items() if s["orphaned"]}
    assert orphaned == {ids["head"], ids["face"]}  # exactly the far ones
    rows = page.locator(tid("stroke-row"))
    flagged = {rows.nth(i).get_attribute("data-stroke-id") for i in range(rows.count())
               if rows.nth(i).locator(tid("stroke-orphaned")).count()}
    assert flagged == orphaned
    saved = load_project(server.project)
    extent = scene_from_project(saved).extent
    for name in NEAR:  # moved onto the new surface, and still solved
        s = strokes[ids[name]]
        shift = np.linalg.norm(np.array(s["points"]) - painted[s["id"]], axis=1).max() \
            if len(s["points"]) == len(painted[s["id"]]) else 0.0
        assert shift <= 0.02 * extent, (name, shift)
        assert s["attainment"]["status"] in ("met", "missed") and s["attainment"]["achieved"]
    assert {s.id for s in saved.strokes if s.orphaned} == orphaned

    button = page.locator(tid("remove-orphaned"))
    assert button.is_visible() and "(2)" in button.inner_text()
    revision = page.evaluate("window.envpaint.revision")
    button.click()
    _wait_settled(page, revision)
    assert {s["id"] for s in state(page)["strokes"]} == {ids["body"], ids["ground"]}
    assert button.is_hidden()

    revision = page.evaluate("window.envpaint.revision")
    page.keyboard.press("Control+z")
    _wait_settled(page, revision)
    back = {s["id"]: s for s in state(page)["strokes"]}
    assert set(back) == set(ids.values())
    assert {sid for sid, s in back.items() if s["orphaned"]} == orphaned
    assert json.loads(server.project.read_text())["strokes"][-1]["orphaned"] is True
