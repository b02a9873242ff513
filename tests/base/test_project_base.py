"""Issue 14 through the project file: an HDRI prior is the design's base, kept at full detail.

A project whose lighting.prior is an EXR beside it (PriorSpec.hdri; no bounces, which the
export does not depend on), saved and loaded as a user does, becomes a design with
workflow.design_from_project; unpainted, its export at the file's own size and layout is the
file (tests/base/test_round_trip.py's gates), under the project's rotation too, and again
after the design is saved back and re-opened. Before the
base layer the prior was the file's 162-lobe projection: relative L1 2.79, the sun at 0.8 %.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from envpaint.io.envmap import preset_directions, sample_preset
from envpaint.maths.rotation import euler_matrix
from envpaint.project import load_project, save_project
from envpaint.project.model import GroundSpec, LightingSpec, PriorSpec, Project, SceneSpec
from envpaint.workflow import design_from_project, project_with_design
from tests.base import maps
from tests.base.test_round_trip import ANGLES, check

WIDTH, HEIGHT = 1024, 512


def sunset_project(folder: Path, preset: str, rotation: tuple[float, float, float]) -> Path:
    maps.write(folder / "sunset.exr", "sunset", WIDTH, HEIGHT, preset)
    scene = SceneSpec(SceneSpec.default().objects, GroundSpec(resolution=11))
    lighting = LightingSpec(samples=64, bounces=0, rotation=rotation,
                            prior=PriorSpec.hdri("sunset.exr", preset))
    save_project(folder / "sunset.json", Project(scene=scene, lighting=lighting))
    return folder / "sunset.json"


@pytest.mark.parametrize("preset", ["mitsuba", "blender"])
def test_hdri_prior_exports_as_the_file(tmp_path: Path, cache, preset: str) -> None:
    project = load_project(sunset_project(tmp_path, preset, (0.0, 0.0, 0.0)))
    design = design_from_project(project, cache=cache)
    assert design.base is not None and design.base.image.shape == (HEIGHT, WIDTH, 3)
    check("sunset", design.environment(WIDTH, HEIGHT, preset=preset),
          maps.image("sunset", WIDTH, HEIGHT, preset), preset)


def test_rotated_hdri_prior_survives_a_save_and_reopen(tmp_path: Path, cache) -> None:
    preset, rotation = "mitsuba", euler_matrix(ANGLES)
    project = load_project(sunset_project(tmp_path, preset, tuple(ANGLES)))
    design = design_from_project(project, cache=cache)
    img = maps.image("sunset", WIDTH, HEIGHT, preset)
    expected = sample_preset(img, preset, preset_directions(preset, WIDTH, HEIGHT) @ rotation)
    check("sunset", design.environment(WIDTH, HEIGHT, preset=preset),
          expected.astype(np.float32), preset, rotation)
    save_project(tmp_path / "again.json", project_with_design(project, design))
    again = design_from_project(load_project(tmp_path / "again.json"), cache=cache)
    check("sunset", again.environment(WIDTH, HEIGHT, preset=preset),
          expected.astype(np.float32), preset, rotation)
