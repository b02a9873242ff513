"""`envpaint solve` of a project with a placed light (issue 15): the light is in the file,
so the export carries it, sharply. On the exported map, along the equator across the
light's vertical edge (a meridian: the angle to it is the azimuth), the light's own part
(the export minus the same project's with the light hidden) falls from 90 % to 10 % over
the softness, within 2 pixels (a hard edge is a one-pixel box: read through the pixel
centres, its 90 -> 10 % takes up to 1.6 pixels)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from envpaint.cli import main
from envpaint.io.exr import load_exr
from tests.reliability.conftest import ball_project

WIDTH = 2048
HALF_WIDTH = 0.4  # the light's half-width, radians
INSIDE = 30.0  # its radiance


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("ENVPAINT_CACHE", str(tmp_path_factory.getbasetemp() / "cli-cache"))


def _solve(folder: Path, softness: float, hidden: bool) -> np.ndarray:
    path = ball_project(folder, subdivisions=2)
    doc = json.loads(path.read_text())
    doc["lighting"].update(samples=64, bounces=0, lights=[{
        "id": "key", "name": "Key", "hidden": hidden, "shape": "rectangle",
        "centre": [0.0, 0.0, 1.0], "size": 2 * HALF_WIDTH, "aspect": 0.5,
        "softness": softness, "colour": [1.0, 0.8, 0.6], "intensity": INSIDE}])
    path.write_text(json.dumps(doc))
    out = folder / "env.exr"
    assert main(["--quiet", "solve", str(path), "-o", str(out), "--width", str(WIDTH)]) == 0
    return load_exr(out)


def edge_width(profile: np.ndarray, step: float) -> float:
    """The 90 -> 10 % fall of a profile that falls from its first value to 0, radians."""
    top = profile[0]

    def crossing(level: float) -> float:
        i = int(np.argmax(profile < level * top))  # the first sample below the level
        a, b = profile[i - 1], profile[i]
        return (i - 1 + (a - level * top) / (a - b)) * step

    return crossing(0.1) - crossing(0.9)


@pytest.mark.parametrize("softness", [0.05, 0.0])
def test_solve_exports_the_light_sharply(tmp_path, softness):
    lit = _solve(tmp_path / "lit", softness, hidden=False)
    plain = _solve(tmp_path / "plain", softness, hidden=True)
    own = (lit - plain)[:, :, 0].astype(np.float64)  # red: colour 1 x INSIDE
    step = 2 * math.pi / WIDTH
    row = own[WIDTH // 4]  # just below the equator: (row + 0.5) / H of the way down
    inside = np.flatnonzero(row > 0.999 * INSIDE)  # full strength inside
    centre_col = int(inside.mean())
    assert abs(row[centre_col] - INSIDE) < 1e-3 * INSIDE
    edge = HALF_WIDTH / step  # columns from the centre to the edge
    # from inside the light across its right edge (the map's azimuth grows to the left or
    # right by preset: take the side where the light is)
    right = row[centre_col: centre_col + int(edge * 1.6)]
    left = row[centre_col - int(edge * 1.6): centre_col + 1][::-1]
    for side in (right, left):
        measured = edge_width(side, step)
        print(f"softness {softness:.3f} rad: 90->10 % over {measured:.4f} rad "
              f"({measured / step:.2f} px)")
        assert abs(measured - softness) <= 2 * step, (measured, softness)
    assert np.abs(own[: WIDTH // 8]).max() < 1e-4  # nothing of it far from it
