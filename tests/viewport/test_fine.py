"""The refined lights in the view (envpaint/viewport/fine.py): the numpy model of the shader
with the fine lobes against the engine's Design.radiance, on the example (GGX 0.12 bunny,
refinement on) after its specular stroke and a bright dab on its highlight."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from envpaint.project import load_project
from envpaint.strokes import Stroke
from envpaint.viewport.fine import fine_payload
from envpaint.viewport.payload import scene_payload
from envpaint.viewport.shader_model import fine_radiance, shade
from envpaint.workflow import design_from_project, example_project_path
from tests.viewport.test_payload import relative_error

EYE = np.array([0.0, 1.2, 3.2])
ON_BUNNY = np.array([[0.0, 0.495, 0.2858]])


@pytest.fixture(scope="module")
def refined():
    project = load_project(example_project_path())
    project = dataclasses.replace(project, lighting=dataclasses.replace(project.lighting,
                                                                        refine=True))
    design = design_from_project(project)
    design.add_stroke(Stroke("dab", "specular", np.array([6.0, 5.5, 5.0]), ON_BUNNY, 0.04,
                             EYE))
    assert design.fine is not None and len(design.fine.fine) > 0
    meta, arrays = scene_payload(design)
    return design, meta, arrays, *fine_payload(design)


def _highlight(engine, coarse, lit):
    """The lit vertices where the fine lobes add more than a fifth of the engine's radiance."""
    share = (engine - coarse).max(axis=1) / np.maximum(engine.max(axis=1), 1e-30)
    return np.flatnonzero((share > 0.2) & lit)


@pytest.mark.slow  # the example's fine table: 16-22 s on an empty cache
def test_the_view_with_fine_lobes_is_the_engine_at_a_refined_highlight(refined):
    design, meta, arrays, fine_meta, fine = refined
    ids = np.flatnonzero(design.scene.vertex_object == 0)[::3]
    engine = design.radiance(EYE, ids)
    coarse = shade(meta, arrays, design.lighting, EYE, ids)
    view = coarse + fine_radiance(meta, arrays, fine_meta, fine, EYE, ids)
    err, lit = relative_error(view, engine)
    without, _ = relative_error(coarse, engine)
    spot = _highlight(engine, coarse, lit)
    assert len(spot) >= 10
    print(f"{len(design.fine.fine)} fine lobes, {len(spot)} highlight vertices: view vs "
          f"engine max {err[spot].max():.2e}, mean {err[spot].mean():.2e}; without the fine "
          f"lobes max {without[spot].max():.3f}; all bunny vertices max {err.max():.2e}")
    assert err.max() < 2e-3, err.max()
    assert without[spot].min() > 0.1  # the gate: the view without them is far off


@pytest.mark.slow
def test_the_fine_diffuse_is_the_rows_diffuse_part(refined):
    """fineDiffuse on the ground (no glossy part) is the engine's fine rows times l_f."""
    design, _, _, _, fine = refined
    ground = np.flatnonzero(design.scene.vertex_object == 1)[::7]
    axes, _, coeffs = design.fine_lobes()
    rows = design.refinement.transfer.rows(ground, EYE, axes)
    engine = np.einsum("mec,ec->mc", rows, coeffs)
    got = fine["fineDiffuse"][ground].astype(np.float64)
    assert np.abs(got - engine).max() <= 1e-6 * max(float(np.abs(engine).max()), 1e-12)
