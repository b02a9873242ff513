"""The viewport's shadow catcher data (payload.py: shadowed, groundUnoccluded, meta ground) and
its numpy model (shader_model.shadow_catcher) against the engine's GroundTransfer."""

from __future__ import annotations

import numpy as np
import pytest

from envpaint.composite.shadow import ground_transfer, shadow_ratio
from envpaint.design import Design
from envpaint.project import load_project
from envpaint.scene import Scene
from envpaint.viewport.payload import scene_payload
from envpaint.viewport.shader_model import shadow_catcher
from envpaint.workflow import design_from_project, example_project_path
from tests.tolerance import close, exact


@pytest.fixture(scope="module")
def example():
    design = design_from_project(load_project(example_project_path()))
    return design, *scene_payload(design)


def random_lights(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0.0, 2.0, (n, 3))


def test_ground_meta_and_mask(example):
    design, meta, arrays = example
    ground = ground_transfer(design.transfer)
    k = meta["ground"]["object"]
    assert design.scene.objects[k].ground and meta["objects"][k]["ground"]
    exact(meta["ground"]["normal"], design.scene.objects[k].normals[0])
    expected = np.zeros(design.scene.n_vertices, np.uint8)
    expected[ground.ids] = ground.shadowed
    assert arrays["shadowed"].dtype == np.uint8 and arrays["groundUnoccluded"].dtype == np.float32
    exact(arrays["shadowed"], expected)
    assert arrays["groundUnoccluded"].shape == (design.basis.size,)
    # the row is the engine's 'without' transfer, to half-float precision
    close(arrays["groundUnoccluded"], ground.without_object[0], rtol=1e-3, atol=1e-7)


@pytest.mark.parametrize("seed", [0, 1])
def test_model_matches_engine(example, seed):
    """with, without and their ratio per ground vertex, against GroundTransfer.radiance
    and shadow_ratio: the half-float D and row are all that differ."""
    design, meta, arrays = example
    lights = random_lights(design.basis.size, seed)
    ids, w, wo, ratio = shadow_catcher(meta, arrays, lights)
    ground = ground_transfer(design.transfer)
    exact(ids, ground.ids)
    e_w, e_wo = ground.radiance(lights)
    e_ratio = shadow_ratio(e_w, e_wo)
    assert np.abs(w / e_w - 1).max() < 5e-4
    assert np.abs(wo / e_wo - 1).max() < 5e-4
    err = np.abs(ratio - e_ratio).max()
    assert err < 5e-4, err
    assert (ratio[~ground.shadowed] == 1).all() and (e_ratio[~ground.shadowed] == 1).all()
    assert e_ratio.min() < 0.9  # there is a shadow to compare


def test_flat_ground_only(example):
    """No ground: meta ground null, nothing shadowed."""
    design, _, _ = example
    alone = Scene(tuple(o for o in design.scene.objects if not o.ground))
    d = Design(alone, basis_size=design.basis.size, samples=len(design.transfer.directions) // 2)
    meta, arrays = scene_payload(d)
    assert meta["ground"] is None and not arrays["shadowed"].any()
