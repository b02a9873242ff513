"""Every material type of the project format loads through the workflow and renders."""
# EYE looks at the bunny's centre; the unit sphere at the origin is in view too.

import dataclasses

import numpy as np
import pytest
import trimesh

from envpaint.errors import InputError
from envpaint.materials.brdf import GGX
from envpaint.materials.merl import save_merl, tabulate
from envpaint.precompute.cache import ArrayCache
from envpaint.project import MaterialSpec, ObjectSpec, Project, save_project
from envpaint.workflow import design_from_project
from tests.conftest import EYE
from tests.materials.test_gltf import sphere_glb

SPECS = {
    "lambert": MaterialSpec.lambert(),
    "ggx": MaterialSpec.ggx_metal(0.3, (0.9, 0.6, 0.3)),
    "phong": MaterialSpec.phong((0.3, 0.3, 0.3), 40.0),
    "blinn-phong": MaterialSpec.blinn_phong((0.3, 0.3, 0.3), 80.0),
    "ward": MaterialSpec.ward((0.3, 0.3, 0.3), 0.2),
    "roughplastic": MaterialSpec.roughplastic(0.3),
    "principled": MaterialSpec.principled((0.8, 0.4, 0.2), metallic=0.5, roughness=0.4),
    "preset": MaterialSpec.preset("gold-paint"),
    "merl": MaterialSpec.merl("ggx.binary"),
}


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    path = tmp_path_factory.mktemp("project")
    save_merl(path / "ggx.binary", tabulate(GGX(alpha=0.3, kind="metal")))
    sphere_glb(path / "ball.glb")
    trimesh.creation.icosphere(subdivisions=3).export(path / "ball.obj")
    return path


def _project(folder, obj: ObjectSpec):
    base = Project.default()
    scene = dataclasses.replace(base.scene, objects=(obj,), ground=None)
    project = dataclasses.replace(base, scene=scene)
    path = folder / f"{obj.material.type}.json"
    save_project(path, project)
    from envpaint.project import load_project

    return load_project(path)


@pytest.mark.parametrize("kind", list(SPECS))
def test_material_type_renders(folder, kind, tmp_path_factory):
    # a small sphere keeps the render cheap; the material's tables cost the same on any mesh
    project = _project(folder, ObjectSpec("ball", "ball.obj", SPECS[kind]))
    design = design_from_project(project, cache=ArrayCache(tmp_path_factory.getbasetemp() / "c"))
    r = design.radiance(EYE)
    assert np.isfinite(r).all() and r.min() >= 0 and r.max() > 0.01, kind


def test_gltf_type_uses_the_files_materials(folder, tmp_path_factory):
    project = _project(folder, ObjectSpec("ball", "ball.glb", MaterialSpec.gltf()))
    design = design_from_project(project, cache=ArrayCache(tmp_path_factory.getbasetemp() / "c"))
    assert type(design.scene.objects[0].material).__name__ == "GltfPBR"
    assert np.isfinite(design.radiance(EYE)).all()


def test_a_missing_merl_file_is_a_clear_error(folder, tmp_path_factory):
    project = _project(folder, ObjectSpec("bunny", "builtin:bunny", MaterialSpec.merl("no.binary")))
    with pytest.raises(InputError, match=r"no\.binary"):
        design_from_project(project, cache=ArrayCache(tmp_path_factory.getbasetemp() / "c"))
