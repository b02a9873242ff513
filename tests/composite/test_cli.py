"""``envpaint composite`` end to end, and bad input: exit 2, one line naming the file and
the problem, and no output file written (partial or whole)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from envpaint.composite.cli import main
from envpaint.io.exr import load_exr
from envpaint.io.images import load_image, to_srgb8
from tests.composite.conftest import gradient_plate, write_small_project
from tests.composite.test_plate import _png_header_only

W, H = 96, 72


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("ENVPAINT_CACHE", str(tmp_path_factory.getbasetemp() / "cli-cache"))


@pytest.fixture
def project(tmp_path) -> Path:
    return write_small_project(tmp_path / "proj", {"plate": "plate.png", "tilt": 10.0,
                                                   "antialias": 1},
                               plate=gradient_plate(W, H))


def test_composite_png_exr_and_environment(project, capsys):
    folder = project.parent
    rc = main(["--quiet", str(project), "-o", str(folder / "out.png"), "-o",
               str(folder / "out.exr"), "--env", str(folder / "env.exr"), "--env-width", "64"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "composite (96x72" in out and "environment map (64x32" in out
    linear = load_exr(folder / "out.exr")
    assert linear.shape == (H, W, 3)
    png = np.asarray(Image.open(folder / "out.png"))
    assert png.shape == (H, W, 3) and png.dtype == np.uint8
    assert np.array_equal(png, to_srgb8(linear))
    # the PNG plate survives the round trip: outside the ball and its shadow, same bytes
    plate8 = np.asarray(Image.open(folder / "plate.png"))
    same = (png == plate8).all(axis=2)
    assert 0.3 < same.mean() < 0.98  # the sky is untouched, the ball and shadow are not
    assert load_exr(folder / "env.exr").shape == (32, 64, 3)


def test_opaque_alpha_plate_gives_the_same_composite(project):
    folder = project.parent
    assert main(["--quiet", str(project), "-o", str(folder / "a.exr")]) == 0
    rgb = np.asarray(Image.open(folder / "plate.png"))
    rgba = np.concatenate([rgb, np.full((H, W, 1), 255, np.uint8)], axis=2)
    Image.fromarray(rgba).save(folder / "plate.png")
    assert main(["--quiet", str(project), "-o", str(folder / "b.exr")]) == 0
    assert np.array_equal(load_image(folder / "a.exr"), load_image(folder / "b.exr"))


def test_exit_codes_from_a_real_process(project):
    folder = project.parent
    cmd = [sys.executable, "-m", "envpaint.composite.cli", "--quiet", str(project)]
    ok = subprocess.run([*cmd, "-o", str(folder / "ok.png")], capture_output=True, text=True,
                        timeout=300)
    assert ok.returncode == 0, ok.stderr
    bad = subprocess.run([*cmd, "-o", str(folder / "ok.jpg")], capture_output=True, text=True,
                         timeout=300)
    assert bad.returncode == 2
    assert bad.stderr.count("\n") == 1 and "ok.jpg" in bad.stderr and "Traceback" not in \
        bad.stderr


def _settings(**changes):
    def edit(project: Path) -> None:
        doc = json.loads(project.read_text())
        doc["composite"].update(changes)
        project.write_text(json.dumps(doc))
    return edit


def _plate_bytes(data: bytes, name: str = "plate.png"):
    def edit(project: Path) -> None:
        (project.parent / name).write_bytes(data)
        if name != "plate.png":
            _settings(plate=name)(project)
    return edit


def _plate_image(size, mode="RGB", alpha_hole=False):
    def edit(project: Path) -> None:
        im = Image.new(mode, size, (120, 90, 60, 255) if mode == "RGBA" else (120, 90, 60))
        if alpha_hole:
            im.putpixel((3, 3), (0, 0, 0, 0))
        im.save(project.parent / "plate.png")
    return edit


def _bomb(project: Path) -> None:
    _png_header_only(project.parent / "plate.png", 60_000, 40_000)


def _outside(project: Path) -> None:
    Image.new("RGB", (64, 48)).save(project.parent.parent / "outside.png")
    _settings(plate="../outside.png")(project)


def _symlink(project: Path) -> None:
    Image.new("RGB", (64, 48)).save(project.parent.parent / "secret.png")
    os.symlink(project.parent.parent / "secret.png", project.parent / "link.png")
    _settings(plate="link.png")(project)


def _no_composite(project: Path) -> None:
    doc = json.loads(project.read_text())
    del doc["composite"]
    project.write_text(json.dumps(doc))


def _no_ground(project: Path) -> None:
    doc = json.loads(project.read_text())
    doc["scene"]["ground"] = None
    project.write_text(json.dumps(doc))


BAD = {  # name: (edit, extra CLI args, what the message must name, what it must say)
    "corrupt plate": (_plate_bytes(b"\x89PNG\r\n\x1a\n broken"), [], "plate.png", "decode"),
    "huge plate": (_bomb, [], "plate.png", "the limit is 40 Mpx"),
    "transparent plate": (_plate_image((64, 48), "RGBA", True), [], "plate.png",
                          "transparent pixels (1 of 3072"),
    "1x1 plate": (_plate_image((1, 1)), [], "plate.png", "1x1 pixels"),
    "3x10001 plate": (_plate_image((3, 10001)), [], "plate.png", "3x10001 pixels"),
    "zero-size plate": (_plate_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 0 +X 0\n",
                                     "empty.hdr"), [], "empty.hdr", "0x0 pixels"),
    "missing plate": (_settings(plate="nope.png"), [], "nope.png", "cannot read"),
    "plate outside the folder": (_outside, [], "project.json", "leaves the project folder"),
    "absolute plate": (_settings(plate="/etc/passwd.png"), [], "project.json",
                       "absolute paths are refused"),
    "symlinked plate": (_symlink, [], "project.json", "leaves the project folder"),
    "fov 0": (_settings(fov_y=0), [], "project.json", "composite.fov_y"),
    "fov 200": (_settings(fov_y=200), [], "project.json", "composite.fov_y"),
    "fov text": (_settings(fov_y="wide"), [], "project.json", "composite.fov_y"),
    "no settings": (_no_composite, [], "project.json", 'add a "composite"'),
    "no ground": (_no_ground, [], "project.json",
                  "composite.shadow_catcher: the scene has no ground"),
    "output type": (None, ["-o", "{}/out.jpg"], "out.jpg", "must end in .png or .exr"),
    "output folder": (None, ["-o", "{}/missing/out.png"], "out.png", "folder does not exist"),
    "output is the plate": (None, ["-o", "{}/plate.png"], "plate.png", "refusing to overwrite"),
    "env type": (None, ["-o", "{}/ok.png", "--env", "{}/env.png"], "env.png", ".exr or .hdr"),
    "antialias": (None, ["-o", "{}/ok.png", "--antialias", "9"], "", "--antialias"),
}


@pytest.mark.parametrize("case", BAD.values(), ids=BAD.keys())
def test_bad_input(project, capsys, case):
    edit, extra, names, says = case
    folder = project.parent
    if edit is not None:
        edit(project)
    args = [a.format(folder) for a in extra] or ["-o", str(folder / "out.png"), "--env",
                                                 str(folder / "env.exr")]
    before = {p: p.read_bytes() for p in folder.iterdir() if p.is_file()}
    try:
        rc = main(["--quiet", str(project), *args])
    except SystemExit as exc:  # refused while parsing the command line
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2
    assert re.match(r"envpaint( composite)?: error: ", err) and err.count("\n") == 1, err
    assert names in err and says in err, err
    after = {p: p.read_bytes() for p in folder.iterdir() if p.is_file()}
    assert after == before  # nothing written, nothing overwritten, no temporary file left


