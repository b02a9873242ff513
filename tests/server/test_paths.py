"""No file outside the project folder (or a folder the user named) is ever read through a
project: project files whose mesh, BRDF or prior path leads outside are refused when they
are opened, at startup, by project.open and by undo; --allow-folder lets one folder in."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess

import pytest

from envpaint.document import Document
from envpaint.errors import ProjectError
from envpaint.precompute.cache import ArrayCache
from envpaint.project import load_project, save_project
from envpaint.server.app import allowed_folders, remove_stale_temporaries
from tests.reliability.conftest import ball_project

from .conftest import run, serve_command, served


@pytest.fixture
def layout(tmp_path):
    """project/ (a ball project) and outside/ (a mesh, a MERL stand-in, an image)."""
    project = ball_project(tmp_path / "project")
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "ball.ply").write_bytes((project.parent / "ball.ply").read_bytes())
    (outside / "sky.hdr").write_bytes(b"#?RADIANCE\n")
    (project.parent / "link.ply").symlink_to(outside / "ball.ply")
    return project, outside


def _variant(project, name: str, edit) -> str:
    doc = json.loads(project.read_text())
    edit(doc)
    (project.parent / f"{name}.json").write_text(json.dumps(doc))
    return name


def _mesh(path):
    return lambda d: d["scene"]["objects"][0].__setitem__("mesh", path)


def _prior(path):
    return lambda d: d["lighting"].__setitem__("prior", {"type": "hdri", "path": path,
                                                          "preset": "mitsuba"})


def _merl(path):
    return lambda d: d["scene"]["objects"][0].__setitem__("material",
                                                          {"type": "merl", "path": path})


def test_projects_naming_files_outside_their_folder_are_refused_at_load(layout, tmp_path):
    project, outside = layout
    cases = {
        "dotdot": (_mesh("../outside/ball.ply"), "scene.objects[0].mesh"),
        "absolute": (_mesh(str(outside / "ball.ply")), "scene.objects[0].mesh"),
        "symlink": (_mesh("link.ply"), "scene.objects[0].mesh"),
        "prior": (_prior("../outside/sky.hdr"), "lighting.prior.path"),
        "brdf": (_merl(str(outside / "x.binary")), "scene.objects[0].material.path"),
    }
    for name, (edit, field) in cases.items():
        path = project.parent / f"{_variant(project, name, edit)}.json"
        with pytest.raises(ProjectError) as caught:
            Document.open(path, cache=ArrayCache(tmp_path / "cache"))
        message = str(caught.value)
        assert field in message and "--allow-folder" in message, (name, message)
        assert len(message.splitlines()) == 1 and str(path) in message


def test_an_allowed_folder_lets_its_files_in_and_no_other(layout, tmp_path):
    project, outside = layout
    path = project.parent / f"{_variant(project, 'dotdot', _mesh('../outside/ball.ply'))}.json"
    editor = Document.open(path, cache=ArrayCache(tmp_path / "cache"), roots=(outside,))
    assert editor.design.scene.n_vertices == 2562
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    with pytest.raises(ProjectError, match="leaves the project folder"):
        Document.open(path, cache=ArrayCache(tmp_path / "cache"), roots=(elsewhere,))
    os.environ["ENVPAINT_ALLOW_FOLDERS"] = str(outside)
    try:
        assert allowed_folders([str(elsewhere)]) == (elsewhere.resolve(), outside.resolve())
    finally:
        del os.environ["ENVPAINT_ALLOW_FOLDERS"]


def test_project_open_refuses_a_project_that_leads_outside(layout, tmp_path, dist):
    project, _ = layout
    name = _variant(project, "sneaky", _mesh("../outside/ball.ply"))
    editor = Document.open(project, cache=ArrayCache(tmp_path / "cache"))

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            return await c.expect_error({"type": "project.open", "name": name})

    error = run(go())
    assert "scene.objects[0].mesh" in error["message"] and "leaves" in error["message"]
    assert editor.path == project


def test_serve_refuses_such_a_project_in_one_line(layout, tmp_path, dist):
    project, _ = layout
    name = _variant(project, "sneaky", _mesh("../outside/ball.ply"))
    result = subprocess.run(serve_command(str(project.parent / f"{name}.json")),
                            capture_output=True, text=True, timeout=300,
                            env=dict(os.environ, ENVPAINT_WEB_DIST=str(dist),
                                     ENVPAINT_CACHE=str(tmp_path / "cache")))
    assert result.returncode == 2 and result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "scene.objects[0].mesh" in lines[0]
    assert "Traceback" not in result.stderr


def test_stale_save_temporaries_are_removed(tmp_path):
    project = ball_project(tmp_path / "p")
    old = project.parent / f".{project.name}.abc123.tmp"
    new = project.parent / f".{project.name}.def456.tmp"
    other = project.parent / ".other.json.abc.tmp"
    for f in (old, new, other):
        f.write_text("{")
    os.utime(old, (0, 0))
    os.utime(other, (0, 0))
    assert remove_stale_temporaries(project) == 1
    assert not old.exists() and new.exists() and other.exists()
    save_project(project, dataclasses.replace(load_project(project), path=project))
