"""Design-level refinement (issue 14, "sharp where the material is sharp"): specular dabs on a
GGX alpha 0.1 metal bunny painted from a sharp light's highlight.

The light: a Gaussian lobe of sharpness 900 (2 degrees) whose mirror point is on the visible
bunny, over a grey ambient; targets rendered by an independent path (tests/refine/exact.py)
plus the ambient through the coarse transfer (the prior of both designs). Dabs of about one
vertex paint every third highlight vertex; the others in the highlight are held out.
"""

from __future__ import annotations

import numpy as np
import pytest

from envpaint.design import Design, constant_prior
from envpaint.io.envmap import preset_directions
from envpaint.materials.brdf import GGX
from envpaint.refine.lobes import mirror_directions
from envpaint.scene import default_scene
from envpaint.strokes import Stroke
from tests.refine.exact import light_radiance, rel_rmse
from tests.tolerance import exact

EYE = np.array([0.0, 1.2, 3.2])
LIGHT = 900.0
COLOUR = np.array([[40.0, 40.0, 40.0]])


@pytest.fixture(scope="module")
def painted(cache):
    scene = default_scene(GGX(alpha=0.1, kind="metal", specular=(1.0, 1.0, 1.0)))
    on = Design(scene, cache=cache, bounces=0, refine=True)
    off = Design(scene, transfer=on.transfer, refine=False)
    prior = constant_prior(on.basis, (0.3, 0.3, 0.3))
    on.set_prior(prior)
    off.set_prior(prior)
    bunny = np.flatnonzero(scene.vertex_object == 0)
    p, n = scene.vertices[bunny], scene.normals[bunny]
    to_eye = EYE - p
    dist = np.linalg.norm(to_eye, axis=1)
    hit = on.caster.first_hit(p + 1e-4 * scene.extent * n, to_eye / dist[:, None])
    seen = ((np.sum(to_eye * n, 1) > 0.5 * dist)
            & ((hit["primID"] < 0) | (hit["tfar"] >= dist * 0.9999)))
    visible = bunny[seen]
    mirrors = mirror_directions(scene, visible, EYE)
    axis = mirrors[int(np.argmax(mirrors[:, 1]))][None]  # the highest-looking mirror
    light = light_radiance(scene, on.caster, visible, EYE, axis, LIGHT, COLOUR)
    spot = visible[light[:, 0] > 0.2 * light[:, 0].max()]
    target = on.transfer.radiance(prior, EYE, spot) + light_radiance(
        scene, on.caster, spot, EYE, axis, LIGHT, COLOUR)
    covered = np.zeros(scene.n_vertices, bool)
    for k, v in enumerate(spot[::3]):
        s = Stroke(f"dab{k}", "specular", target[3 * k], scene.vertices[v][None], 1e-3, EYE)
        ids, _ = on.constraints(s)
        if len(ids) == 0:
            continue
        covered[ids] = True
        on.add_stroke(s)
        off.add_stroke(s)
    held = spot[~covered[spot]]
    return on, off, held, target[~covered[spot]], axis[0]


@pytest.mark.slow
def test_refined_design_meets_the_highlight_twice_as_well(painted):
    on, off, held, target, _ = painted
    assert on.fine is not None and off.fine is None and len(held) >= 20
    e_on = rel_rmse(on.radiance(EYE, held), target)
    e_off = rel_rmse(off.radiance(EYE, held), target)
    print(f"held-out relative RMSE over {len(held)} highlight vertices: 162 {e_off:.4f}, "
          f"162 + refinement {e_on:.4f} ({len(on.fine.fine)} fine lobes)")
    assert e_on <= 0.5 * e_off, (e_off, e_on)


@pytest.mark.slow
def test_export_carries_a_lobe_as_narrow_as_the_fine_level(painted):
    """The half-maximum radius of the exported highlight's peak: a fine lobe's is
    acos(1 - ln 2 / lam_f) = 4.3 degrees, a coarse lobe's 17 degrees."""
    on, off, _, _, _ = painted
    assert on.fine is not None
    width = 2048

    def half_radius(design: Design) -> float:
        image = design.environment(width)
        dirs = preset_directions("mitsuba", width, width // 2)
        peak = np.unravel_index(np.argmax(image[..., 0]), image.shape[:2])
        angle = np.arccos(np.clip(dirs @ dirs[peak], -1.0, 1.0))
        near = angle < np.radians(40)
        return float(np.degrees(angle[near & (image[..., 0] >= 0.5 * image[peak][0])].max()))

    fine_half = float(np.degrees(np.arccos(1.0 - np.log(2.0) / on.fine.sharpness)))
    ours, plain = half_radius(on), half_radius(off)
    print(f"exported peak's half-maximum radius: refined {ours:.2f} deg (a fine lobe "
          f"{fine_half:.2f}), plain {plain:.2f} deg")
    assert ours <= 1.5 * fine_half < plain, (ours, fine_half, plain)


@pytest.mark.slow
def test_removing_the_strokes_removes_the_fine_lobes(painted):
    """Removing (as undo does) every specular stroke leaves no refined light, and the
    export is the plain design's exactly."""
    on, off, _, _, _ = painted
    for stroke_id in list(on.strokes):
        on.remove_stroke(stroke_id)
        off.remove_stroke(stroke_id)
    assert on.fine is None and len(on.refinement.active) == 0
    exact(on.coefficients, off.coefficients)
    exact(on.environment(256), off.environment(256))


@pytest.mark.parametrize("refine", [False, True])
def test_the_projects_lighting_refine_reaches_the_design(monkeypatch, cache, refine):
    """Off by default (the designer's view shows the coarse lobes only), on when the project
    (or --refine) asks: the example's GGX 0.12 bunny is sharper than the basis."""
    import dataclasses

    from envpaint import design as design_module
    from envpaint.project import load_project
    from envpaint.workflow import design_from_project, example_project_path

    asked: list[bool] = []
    monkeypatch.setattr(design_module, "refinement_for", lambda d, c: asked.append(True))
    project = load_project(example_project_path())
    assert project.lighting.refine is False
    lighting = dataclasses.replace(project.lighting, refine=refine)
    design_from_project(dataclasses.replace(project, lighting=lighting, strokes=()), cache=cache)
    assert asked == ([True] if refine else [])
