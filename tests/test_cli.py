"""The CLI end to end, and bad input: one line on stderr, exit 2, nothing partial written."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from envpaint.cli import main
from envpaint.io.exr import load_exr
from envpaint.workflow import example_project_path
from tests.tolerance import close


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("ENVPAINT_CACHE", str(tmp_path_factory.getbasetemp() / "cli-cache"))


def run(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "envpaint.cli", "--quiet", *map(str, args)],
                          capture_output=True, text=True, timeout=300)


def test_solve_render_export(tmp_path):
    project = example_project_path()
    assert main(["--quiet", "solve", str(project), "-o", str(tmp_path / "env.exr"),
                 "--width", "256"]) == 0
    env = load_exr(tmp_path / "env.exr")
    assert env.shape == (128, 256, 3) and np.isfinite(env).all() and env.min() >= 0
    assert main(["--quiet", "render", str(project), "-o", str(tmp_path / "view.png")]) == 0
    assert (tmp_path / "view.png").stat().st_size > 1000
    assert main(["--quiet", "export", str(project), "-o", str(tmp_path / "out"),
                 "--width", "128", "--preset", "blender"]) == 0
    assert {p.name for p in (tmp_path / "out").iterdir()} == {"env.exr", "env.hdr",
                                                               "preview.png"}


def _bad_project(tmp_path, edit) -> Path:
    doc = json.loads(example_project_path().read_text())
    edit(doc)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    return path


def _set_stroke(key, value):
    return lambda doc: doc["strokes"][0].__setitem__(key, value)


BAD = {
    "missing file": (lambda tmp: tmp / "nope.json", "nope.json"),
    "wrong JSON type": (lambda tmp: _bad_project(tmp, _set_stroke("radius", "big")), "radius"),
    "unknown brush": (lambda tmp: _bad_project(tmp, _set_stroke("brush", "airbrush")), "brush"),
    "negative radius": (lambda tmp: _bad_project(tmp, _set_stroke("radius", -1)), "radius"),
    "NaN colour": (lambda tmp: _nan_colour(tmp), "color"),
}


def _nan_colour(tmp_path) -> Path:
    """json.dumps cannot write NaN into a file by accident, so write it by hand."""
    path = _bad_project(tmp_path, _set_stroke("color", [1, 2, 3]))
    path.write_text(path.read_text().replace("[1, 2, 3]", "[NaN, 2, 3]"))
    return path


@pytest.mark.parametrize("case", list(BAD))
def test_bad_project_input(tmp_path, case):
    make, field = BAD[case]
    path = make(tmp_path)
    out = tmp_path / "env.exr"
    r = run("solve", path, "-o", out)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert field in lines[0], lines[0]
    assert not out.exists()


@pytest.mark.parametrize("content", [b"", b"solid x\nendsolid x\n", None])
def test_bad_mesh_input(tmp_path, content):
    """An empty file, an empty mesh and NaN vertices each get a one-line error."""
    mesh = tmp_path / "m.obj" if content is None else tmp_path / "m.stl"
    if content is None:
        mesh.write_text("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n")
    else:
        mesh.write_bytes(content)
    path = _bad_project(tmp_path, lambda doc: doc["scene"]["objects"][0].__setitem__(
        "mesh", mesh.name))
    r = run("solve", path, "-o", tmp_path / "env.exr")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "m." in r.stderr
    assert not (tmp_path / "env.exr").exists()


def test_truncated_hdr_prior(tmp_path):
    from envpaint.io.hdr import save_hdr

    hdr = tmp_path / "sky.hdr"
    save_hdr(hdr, np.ones((32, 64, 3), np.float32))
    hdr.write_bytes(hdr.read_bytes()[:200])
    path = _bad_project(tmp_path, lambda doc: doc["lighting"].__setitem__(
        "prior", {"type": "hdri", "path": "sky.hdr", "preset": "mitsuba"}))
    r = run("solve", path, "-o", tmp_path / "env.exr")
    assert r.returncode == 2 and "sky.hdr" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not (tmp_path / "env.exr").exists()


def test_bad_output_suffix(tmp_path):
    r = run("solve", example_project_path(), "-o", tmp_path / "env.jpg")
    assert r.returncode == 2 and ".exr" in r.stderr
    assert not (tmp_path / "env.jpg").exists()


def test_help():
    for cmd in ("precompute", "solve", "render", "export", "demo"):
        assert run(cmd, "--help").returncode == 0


def test_design_saves_back_into_its_project(tmp_path):
    """project -> design -> edited -> project file -> design gives the same lights."""
    from envpaint.precompute.cache import ArrayCache
    from envpaint.project import load_project, save_project
    from envpaint.workflow import design_from_project, project_with_design

    cache = ArrayCache(tmp_path / "c")
    project = load_project(example_project_path())
    design = design_from_project(project, cache=cache)
    design.update_stroke("warm-key", color=np.array([0.9, 0.3, 0.1]))
    design.set_rotation(np.array([0.0, 0.4, 0.0]))
    save_project(tmp_path / "p.json", project_with_design(project, design))
    again = design_from_project(load_project(tmp_path / "p.json"), cache=cache)
    close(again.rotation, design.rotation, rtol=1e-7)
    close(again.lighting, design.lighting, rtol=1e-9, atol=1e-12)


def test_serve_passes_allowed_folders_and_versions(tmp_path, monkeypatch):
    import envpaint.server.app as app

    seen = {}
    monkeypatch.setattr(app, "serve", lambda target, **kw: seen.update(kw, target=target) or 0)
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["--quiet", "serve", "x.json", "--no-browser", "--allow-folder", str(a),
                 "--allow-folder", str(b), "--keep-versions", "5"]) == 0
    assert seen["target"] == "x.json" and seen["browser"] is False
    assert seen["allow_folders"] == [str(a), str(b)] and seen["keep_versions"] == 5
    assert main(["--quiet", "serve", "--no-browser"]) == 0
    assert seen["allow_folders"] == [] and seen["keep_versions"] == 20


@pytest.mark.parametrize("value", ["0", "-3", "1001", "many"])
def test_serve_refuses_bad_version_counts(value):
    result = run("serve", "--no-browser", "--keep-versions", value)
    assert result.returncode == 2
    assert "--keep-versions" in result.stderr and "Traceback" not in result.stderr


def test_serve_refuses_a_missing_allowed_folder(tmp_path):
    result = run("serve", "--no-browser", "--allow-folder", tmp_path / "nowhere")
    assert result.returncode == 2 and "--allow-folder: not a folder" in result.stderr
    assert "Traceback" not in result.stderr
