"""The Blender add-on for real: Blender as a Python module (PyPI's bpy, in its own venv from
locks/blender.txt, made here if missing) installs the add-on's zip as an extension, starts a
real ``envpaint serve``, sends a scene, paints a stroke through the protocol and gets the map
into its World (blender_scenario.py). Then Cycles' render of that World must match envpaint's
own view of the design within 2 % on the object's pixels.

Slow; runs in CI (./run test). A Blender that cannot be installed skips outside CI only:
tests/require.py fails a skip whose reason names Blender under ENVPAINT_REQUIRE_REFERENCE=1.
"""

from __future__ import annotations

import importlib.util
import inspect
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from envpaint.design import Design
from envpaint.io.exr import load_exr
from envpaint.project import load_project
from envpaint.render.camera import Camera
from envpaint.render.preview import render_project
from envpaint.workflow import design_from_project, example_project_path

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
BLENDER = ROOT / "integrations" / "blender"
SCENARIO = Path(__file__).with_name("blender_scenario.py")
TOLERANCE = 0.02  # relative mean absolute error on object pixels


def _module(name: str):
    spec = importlib.util.spec_from_file_location(name, BLENDER / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(BLENDER))
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(BLENDER))
    return module


@pytest.fixture(scope="module")
def bpy_python() -> Path:
    try:
        return _module("bpy_venv").ensure()
    except (SystemExit, subprocess.CalledProcessError, OSError) as exc:
        pytest.skip(f"blender (the bpy module) is not installed and could not be: {exc}")


def _project(folder: Path) -> Path:
    """A design with no strokes on a small sphere: a quick first precompute."""
    (folder / "meshes").mkdir(parents=True)
    trimesh.creation.icosphere(2).export(folder / "meshes" / "seed.ply")
    data = json.loads(example_project_path().read_text())
    data["scene"] = {"objects": [{"name": "seed", "mesh": "meshes/seed.ply",
                                  "material": {"type": "lambert", "albedo": [0.8] * 3}}]}
    data["strokes"] = []
    data.pop("composite", None)
    path = folder / "design.json"
    path.write_text(json.dumps(data))
    return path


def _bounces() -> int:
    """envpaint's interreflected bounces (0: direct light only), for Cycles' max bounces."""
    parameter = inspect.signature(Design).parameters.get("bounces")
    return 0 if parameter is None else int(parameter.default)


@pytest.fixture(scope="module")
def scenario(bpy_python, tmp_path_factory) -> dict:
    tmp = tmp_path_factory.mktemp("blender")
    addon = _module("build_extension").build(tmp / "addon")
    project = _project(tmp / "project")
    out = tmp / "out"
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env.update(BLENDER_USER_RESOURCES=str(tmp / "blender-user"),
               ENVPAINT_TEST_BOUNCES=str(_bounces()), ENVPAINT_HOME=str(tmp / "home"),
               TMPDIR=str(tmp))
    envpaint = shutil.which("envpaint", path=str(Path(sys.executable).parent)) or "envpaint"
    done = subprocess.run([str(bpy_python), str(SCENARIO), str(addon), envpaint, str(project),
                           str(out)], env=env, cwd=tmp, capture_output=True, text=True,
                          timeout=1200)
    log = (done.stdout + done.stderr)[-6000:]
    assert done.returncode == 0, log
    report = json.loads((out / "report.json").read_text())
    report.update(out=out, project=project, log=log)
    return report


def _steps(report: dict) -> dict[str, dict]:
    return {s["step"]: s for s in report["steps"]}


def test_the_world_follows_each_solve_within_a_second(scenario):
    timings = [s["timing"] for s in scenario["steps"] if s["step"] in ("painted", "recoloured")]
    assert len(timings) == 3
    for t in timings:
        print(f"\nsolve -> World: {(t['world_at'] - t['solved_at']) * 1000:.0f} ms (map fetched "
              f"{(t['fetched_at'] - t['solved_at']) * 1000:.0f} ms, World "
              f"{(t['world_at'] - t['fetched_at']) * 1000:.0f} ms)", end="")
    # the median of three solves, so that one stall of this shared machine is not a failure
    assert np.median([t["world_at"] - t["solved_at"] for t in timings]) < 1.0


def _eroded(mask: np.ndarray) -> np.ndarray:
    """The mask less its border pixels (silhouettes are sampled differently)."""
    inner = mask.copy()
    inner[1:] &= mask[:-1]
    inner[:-1] &= mask[1:]
    inner[:, 1:] &= mask[:, :-1]
    inner[:, :-1] &= mask[:, 1:]
    return inner


def test_cycles_render_of_the_linked_world_matches_envpaint(scenario):
    project = load_project(scenario["project"].with_name("painted-snapshot.json"))
    assert [o.name for o in project.scene.objects] == ["Sphere"]
    assert len(project.strokes) == 1
    cycles = load_exr(scenario["out"] / "cycles.exr")
    height, width = cycles.shape[:2]
    cam = project.camera
    camera = Camera(tuple(cam.eye), tuple(cam.target), tuple(cam.up), cam.fov_y, width, height)
    design = design_from_project(project)
    ours = render_project(project, design, camera=camera)
    origins, dirs = camera.rays()
    hit = (design.caster.first_hit(origins, dirs)["primID"] >= 0).reshape(height, width)
    covered = cycles.sum(axis=2) > 0  # film_transparent: the background is black
    overlap = (hit & covered).sum() / (hit | covered).sum()
    inner = _eroded(hit)
    error = np.abs(cycles[inner] - ours[inner]).sum() / ours[inner].sum()
    per_pixel = np.abs(cycles[inner] - ours[inner]).sum(axis=1) / ours[inner].sum(axis=1)
    print(f"\nobject pixels {int(inner.sum())} of {width}x{height} (silhouette overlap "
          f"{overlap:.3f}); Cycles vs envpaint: mean {100 * error:.2f} %, per pixel median "
          f"{100 * np.median(per_pixel):.2f} %, p95 {100 * np.percentile(per_pixel, 95):.2f} %; "
          f"mean colour Cycles {cycles[inner].mean(axis=0).round(4).tolist()} envpaint "
          f"{ours[inner].mean(axis=0).round(4).tolist()}; red across the object (p5-p95) "
          f"{np.percentile(ours[inner][:, 0], 5):.3f}-{np.percentile(ours[inner][:, 0], 95):.3f}; "
          f"bounces {_bounces()}")
    assert inner.sum() > 500
    assert overlap > 0.97
    assert error < TOLERANCE


def test_what_is_sent(scenario):
    steps = _steps(scenario)
    sent = steps["sent"]["state"]
    (sphere,) = sent["scene"]["objects"]
    assert sphere["material"] == {"type": "lambert", "albedo": pytest.approx([0.7, 0.5, 0.3])}
    assert sent["camera"]["fov_y"] == pytest.approx(steps["scene built"]["fov_y"])
    assert sent["composite"]["settings"]["plate"].startswith("plates/")
    principled, note = scenario["materials"]["principled"]
    assert principled == {"type": "principled", "albedo": pytest.approx([0.9, 0.6, 0.2]),
                          "metallic": 1.0, "roughness": pytest.approx(0.3),
                          "specular": pytest.approx(0.5)} and note is None
    lambert, note = scenario["materials"]["emission"]
    assert lambert == {"type": "lambert", "albedo": pytest.approx([0.2, 0.4, 0.8])}
    assert "Emission" in note


def test_sending_again_after_a_move_keeps_the_strokes(scenario):
    steps = _steps(scenario)
    before, after = steps["sent"]["state"], steps["moved"]["state"]
    moved = np.reshape(after["scene"]["objects"][0]["transform"], (4, 4))
    was = np.reshape(before["scene"]["objects"][0]["transform"], (4, 4))
    assert moved[:3, 3] - was[:3, 3] == pytest.approx([0.25, 0.0, 0.0])  # Blender +X is +X
    assert len(after["strokes"]) == 1 and steps["moved"]["same_mesh"]
    assert after["scene"]["objects"][0]["mesh"] == before["scene"]["objects"][0]["mesh"]


def test_a_server_that_goes_away_leaves_blender_working(scenario):
    steps = _steps(scenario)
    assert "went away" in steps["server gone"]["status"]
    assert steps["server gone"]["world"] == steps["first map"]["path"]  # the last map stays
    assert Path(steps["server gone"]["world"]).is_file()
    assert steps["sent to a new server"]["result"] == ["FINISHED"]
    assert steps["disconnected"]["exit_code"] == 0  # the started server stopped cleanly
    assert "disconnected" in steps["disconnected"]["status"]


def test_importing_a_project_lights_the_world_with_its_map(scenario):
    imported = load_exr(_steps(scenario)["imported"]["world"])
    live = load_exr(scenario["out"] / "moved-map.exr")  # the same design, through the link
    assert imported.shape == live.shape
    assert np.abs(imported - live).mean() / live.mean() < 1e-3
