"""The CLI end to end, and bad input: one line on stderr, exit 2, nothing partial written.

Bad command lines are a table (BAD_ARGS): each is refused before any work (a precompute or
a server start fails the test), with exit 2 and one line that shows no traceback, object
address or bare errno. No test here needs the designer's page: ENVPAINT_WEB_DIST points at
an empty folder, so a test that started a server could not pass by finding web/dist.
"""

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from envpaint.cli import main
from envpaint.io.exr import load_exr, save_exr
from envpaint.workflow import example_project_path
from tests.tolerance import close


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("ENVPAINT_CACHE", str(tmp_path_factory.getbasetemp() / "cli-cache"))
    unbuilt = tmp_path_factory.getbasetemp() / "no-web-dist"
    unbuilt.mkdir(exist_ok=True)
    monkeypatch.setenv("ENVPAINT_WEB_DIST", str(unbuilt))
    monkeypatch.setenv("ENVPAINT_HOME", str(tmp_path_factory.getbasetemp() / "cli-home"))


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


def test_solve_from_a_base_hdri(tmp_path):
    """--base: an unpainted design exports the HDRI itself (in its own layout, Blender's)."""
    from tests.base import maps
    from tests.base.compare import near, peak_ratio, relative_l1

    project = _bad_project(tmp_path, lambda doc: doc.__setitem__("strokes", []))
    expected = maps.write(tmp_path / "sky.exr", "sunset", 512, preset="blender")
    assert main(["--quiet", "solve", str(project), "-o", str(tmp_path / "env.exr"),
                 "--width", "512", "--preset", "blender", "--base", str(tmp_path / "sky.exr"),
                 "--base-preset", "blender"]) == 0
    env = load_exr(tmp_path / "env.exr")
    assert relative_l1(env, expected, "blender") <= 0.02
    sun = near(maps.SUN_DIRECTION, "blender", 512, 256, 2.0)
    assert abs(peak_ratio(env, expected, sun) - 1.0) <= 0.05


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
    a.mkdir()
    b.mkdir()
    assert main(["--quiet", "serve", "x.json", "--no-browser", "--allow-folder", str(a),
                 "--allow-folder", str(b), "--keep-versions", "5", "--port", "65535",
                 "--max-upload-mb", "0.5"]) == 0
    assert seen["target"] == "x.json" and seen["browser"] is False
    assert seen["allow_folders"] == [str(a), str(b)] and seen["keep_versions"] == 5
    assert seen["port"] == 65535 and seen["upload_mb"] == 0.5
    assert main(["--quiet", "serve", "--no-browser"]) == 0
    assert seen["allow_folders"] == [] and seen["keep_versions"] == 20 and seen["port"] == 0


def test_serve_without_the_page_says_how_to_build_it():
    """The page is never needed by these tests; serve without it is one line (issue 17)."""
    r = run("serve", "--no-browser")
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.count("\n") == 1 and "page is not built" in r.stderr, r.stderr


# -- bad command lines ------------------------------------------------------------------

P = str(example_project_path())
BAD_ARGS = {  # case: (arguments, what the one line must say); {tmp}: the test's folder,
    # {text}: a text file, {composite}: a small project with a "composite" object
    "no command": ([], "required: COMMAND"),
    "unknown command": (["frobnicate"], "invalid choice: 'frobnicate'"),
    "designer option without serve": (["--no-browser"], "required: COMMAND"),
    "unknown option": (["solve", P, "-o", "{tmp}/e.exr", "--bogus"],
                       "unrecognized arguments: --bogus"),
    "serve --port 99999": (["serve", "--port", "99999"], "--port: 99999 is not from 0 to 65535"),
    "serve --port -1": (["serve", "--port", "-1"], "--port: -1 is not from 0 to 65535"),
    "serve --port x": (["serve", "--port", "http"], "'http' is not a whole number"),
    "serve --max-upload-mb -5": (["serve", "--max-upload-mb", "-5"], "-5 is not more than 0"),
    "serve --max-upload-mb 0": (["serve", "--max-upload-mb", "0"], "0 is not more than 0"),
    "serve --max-upload-mb nan": (["serve", "--max-upload-mb", "nan"], "not a finite number"),
    "serve --keep-versions 0": (["serve", "--keep-versions", "0"], "0 is not from 1 to 1000"),
    "serve --keep-versions 1001": (["serve", "--keep-versions", "1001"], "not from 1 to 1000"),
    "serve --keep-versions many": (["serve", "--keep-versions", "many"], "not a whole number"),
    "serve --host empty": (["serve", "--host", ""], "--host: an empty address"),
    "serve --host bad": (["serve", "--host", "no such host.invalid"], "--host: cannot resolve"),
    "serve --allow-folder missing": (["serve", "--allow-folder", "{tmp}/nowhere"],
                                     "--allow-folder: {tmp}/nowhere: not a folder"),
    "serve --ready-file in a missing folder": (["serve", "--ready-file", "{tmp}/no/url.txt"],
                                               "{tmp}/no/url.txt: cannot write: the folder"),
    "serve --ready-file in /proc": (["serve", "--ready-file", "/proc/self/url.txt"],
                                    "/proc/self/url.txt: cannot write: No such file"),
    "serve --folder under a file": (["serve", "--folder", "{text}/designs"],
                                    "cannot create the folder: {text} is a file"),
    "precompute missing project": (["precompute", "{tmp}/nope.json"], "nope.json: no such file"),
    "solve project is a folder": (["solve", "{tmp}", "-o", "{tmp}/e.exr"], "a folder, not a file"),
    "solve without -o": (["solve", P], "required: -o/--output"),
    "solve -o .jpg": (["solve", P, "-o", "{tmp}/e.jpg"], "must end in .exr or .hdr"),
    "solve --width 0": (["solve", P, "-o", "{tmp}/e.exr", "--width", "0"], "not from 2 to 16384"),
    "solve --width 99999": (["solve", P, "-o", "{tmp}/e.exr", "--width", "99999"], "99999"),
    "solve --width 1.5": (["solve", P, "-o", "{tmp}/e.exr", "--width", "1.5"], "whole number"),
    "solve --preset maya": (["solve", P, "-o", "{tmp}/e.exr", "--preset", "maya"],
                            "invalid choice: 'maya'"),
    "solve --half with .hdr": (["solve", P, "-o", "{tmp}/e.hdr", "--half"],
                               "--half applies to an .exr output only"),
    "solve -o into /proc": (["solve", P, "-o", "/proc/self/env.exr"],
                            "/proc/self/env.exr: cannot write: No such file or directory"),
    "solve -o in a missing folder": (["solve", P, "-o", "{tmp}/no/env.exr"],
                                     "cannot write: the folder {tmp}/no does not exist"),
    "solve -o is a folder": (["solve", P, "-o", "{tmp}/dir.exr"], "a folder is there"),
    "solve --base .png": (["solve", P, "-o", "{tmp}/e.exr", "--base", "{tmp}/t.png"],
                          "--base: {tmp}/t.png: the name must end in .exr or .hdr"),
    "solve --base missing": (["solve", P, "-o", "{tmp}/e.exr", "--base", "{tmp}/none.exr"],
                             "none.exr: EXR: cannot read file: No such file"),
    "solve --base not an EXR": (["solve", P, "-o", "{tmp}/e.exr", "--base", "{tmp}/bad.exr"],
                                "bad.exr: EXR: not an OpenEXR file"),
    "solve --base negative": (["solve", P, "-o", "{tmp}/e.exr", "--base", "{tmp}/neg.exr"],
                              "neg.exr: an environment map needs finite radiance >= 0"),
    "solve --base-preset without --base": (["solve", P, "-o", "{tmp}/e.exr", "--base-preset",
                                            "blender"], "--base-preset blender applies to --base"),
    "solve --base-preset maya": (["solve", P, "-o", "{tmp}/e.exr", "--base", "{tmp}/neg.exr",
                                  "--base-preset", "maya"], "invalid choice: 'maya'"),
    "export --base .hdr missing": (["export", P, "-o", "{tmp}/o", "--base", "{tmp}/none.hdr"],
                                   "none.hdr: "),
    "render --env-preset maya without --env": (["render", P, "-o", "{tmp}/r.png", "--env-preset",
                                                "maya"], "invalid choice: 'maya'"),
    "render --env-preset without --env": (["render", P, "-o", "{tmp}/r.png", "--env-preset",
                                           "blender"], "--env-preset blender applies to --env"),
    "render --env not an image": (["render", P, "-o", "{tmp}/r.png", "--env", "{tmp}/t.png"],
                                  "t.png: cannot decode image: not a PNG or JPEG file"),
    "render --env missing": (["render", P, "-o", "{tmp}/r.png", "--env", "{tmp}/none.exr"],
                             "none.exr: EXR: cannot read file: No such file"),
    "render --env .txt": (["render", P, "-o", "{tmp}/r.png", "--env", "{text}"],
                          "must end in .exr, .hdr, .png, .jpg or .jpeg"),
    "render --exposure with .exr": (["render", P, "-o", "{tmp}/r.exr", "--exposure", "1"],
                                    "--exposure applies to a .png output only"),
    "render --exposure nan": (["render", P, "-o", "{tmp}/r.png", "--exposure", "nan"],
                              "'nan' is not a finite number"),
    "render -o into /proc": (["render", P, "-o", "/proc/self/r.png"], "cannot write"),
    "export without -o": (["export", P], "required: -o/--output"),
    "export -o into /proc": (["export", P, "-o", "/proc/self/out"],
                             "/proc/self/out: cannot create the folder: No such file"),
    "export -o under a file": (["export", P, "-o", "{text}/out"],
                               "cannot create the folder: {text} is a file"),
    "export --formats png": (["export", P, "-o", "{tmp}/o", "--formats", "png"],
                             "invalid choice: 'png'"),
    "export --half without exr": (["export", P, "-o", "{tmp}/o", "--formats", "hdr", "--half"],
                                  "--half applies to the exr format"),
    "export --exposure inf": (["export", P, "-o", "{tmp}/o", "--exposure", "inf"],
                              "'inf' is not a finite number"),
    "demo -o into /proc": (["demo", "-o", "/proc/self/demo"], "cannot create the folder"),
    "demo --width 1": (["demo", "--width", "1"], "1 is not from 2 to 16384"),
    "composite -o .jpg": (["composite", "{composite}", "-o", "{tmp}/c.jpg"],
                          "must end in .png or .exr"),
    "composite --env .png": (["composite", "{composite}", "-o", "{tmp}/c.png", "--env",
                              "{tmp}/e.png"], "must end in .exr or .hdr"),
    "composite --antialias 9": (["composite", "{composite}", "-o", "{tmp}/c.png", "--antialias",
                                 "9"], "9 is not from 1 to 4"),
    "composite --antialias 0": (["composite", "{composite}", "-o", "{tmp}/c.png", "--antialias",
                                 "0"], "0 is not from 1 to 4"),
    "composite --preset without --env": (["composite", "{composite}", "-o", "{tmp}/c.png",
                                          "--preset", "blender"], "--preset applies to --env"),
    "composite --env-width without --env": (["composite", "{composite}", "-o", "{tmp}/c.png",
                                             "--env-width", "64"], "--env-width applies"),
    "composite --env-width 1": (["composite", "{composite}", "-o", "{tmp}/c.png", "--env",
                                 "{tmp}/e.exr", "--env-width", "1"], "1 is not from 2"),
    "composite --exposure without .png": (["composite", "{composite}", "-o", "{tmp}/c.exr",
                                           "--exposure", "1"], "--exposure applies to .png"),
    "composite -o into /proc": (["composite", "{composite}", "-o", "/proc/self/c.png"],
                                "/proc/self/c.png: cannot write: No such file or directory"),
    "composite missing project": (["composite", "{tmp}/nope.json", "-o", "{tmp}/c.png"],
                                  "nope.json: no such file"),
}
LEAKS = re.compile(r"Traceback|0x[0-9a-fA-F]{4,}|\[Errno|<\w+(\.\w+)* object")


@pytest.fixture
def no_work(monkeypatch):
    """A precompute, a composite or a server start fails the test: they come after the
    arguments are checked."""
    import envpaint.composite.render as composite_render
    import envpaint.server.app as app
    import envpaint.workflow as workflow

    def started(*_args, **_kwargs):
        raise AssertionError("work started before the arguments were checked")

    monkeypatch.setattr(workflow, "design_from_project", started)
    monkeypatch.setattr(composite_render, "composite_project", started)
    monkeypatch.setattr(app, "serve", started)


def _fill(arg: str, tmp_path: Path) -> str:
    return arg.format(tmp=tmp_path, text=tmp_path / "notes.txt",
                      composite=tmp_path / "c" / "project.json")


def _inputs(tmp_path: Path) -> None:
    """The files the table's cases name: text files, a folder named .exr, a composite."""
    from PIL import Image

    from tests.composite.conftest import write_small_project

    (tmp_path / "notes.txt").write_text("not an image\n")
    (tmp_path / "t.png").write_text("not an image\n")
    (tmp_path / "dir.exr").mkdir()
    (tmp_path / "bad.exr").write_text("not an exr\n")
    negative = np.ones((8, 16, 3), np.float32)
    negative[2, 3, 0] = -1.0
    save_exr(tmp_path / "neg.exr", negative)
    write_small_project(tmp_path / "c", {"plate": "plate.png"})
    Image.new("RGB", (32, 24), (90, 120, 150)).save(tmp_path / "c" / "plate.png")


@pytest.mark.parametrize("case", list(BAD_ARGS))
def test_bad_arguments(case, tmp_path, capsys, no_work):
    args, says = BAD_ARGS[case]
    _inputs(tmp_path)
    before = sorted(tmp_path.rglob("*"))
    try:
        code = main(["--quiet", *(_fill(a, tmp_path) for a in args)])
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert re.match(r"envpaint( \w+)?: error: ", err), err
    assert not LEAKS.search(err), err
    assert _fill(says, tmp_path) in err, err
    assert sorted(tmp_path.rglob("*")) == before  # nothing written, not even a folder


@pytest.mark.parametrize("args", [["serve", "--no-browser", "--port", "99999"],
                                  ["render", P, "-o", "{tmp}/r.png", "--env", "{tmp}/t.png"],
                                  ["export", P, "-o", "/proc/self/out", "--width", "64"]])
def test_bad_arguments_in_a_real_process(args, tmp_path):
    """The issue's cases as a user meets them: one line, exit 2, no traceback."""
    (tmp_path / "t.png").write_text("not an image\n")
    r = run(*(a.format(tmp=tmp_path) for a in args))
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert not LEAKS.search(r.stderr), r.stderr


# -- help --------------------------------------------------------------------------------

def _parsers():
    from envpaint.cli import build_parser

    top = build_parser()
    (sub,) = [a for a in top._actions if isinstance(a, argparse._SubParsersAction)]
    return top, sub


def test_every_command_and_option_has_help_without_markup():
    top, sub = _parsers()
    commands = {a.dest: a.help for a in sub._choices_actions}
    assert set(commands) == set(sub.choices) >= {"precompute", "solve", "render", "export",
                                                "demo", "serve", "composite"}
    for name, parser in [("envpaint", top), *sub.choices.items()]:
        assert parser.description, f"{name} has no description"
        assert name == "envpaint" or commands[name], f"{name} has no help line"
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                continue
            assert action.help and action.help.strip(), f"{name} {action.dest}: no help"
        text = parser.format_help()
        assert "`" not in text, f"{name} --help shows markup: {text}"
    assert "./run bench" in top.format_help() and "not envpaint commands" in top.format_help()


def test_help_from_a_real_process():
    for cmd in ([], ["demo"], ["serve"], ["composite"]):
        r = run(*cmd, "--help")
        assert r.returncode == 0 and "`" not in r.stdout and r.stdout.startswith("usage:")
