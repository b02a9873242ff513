"""The fixed layer's glossy part (base/shading.py): the lobes' share cancels through the
transfer's own glossy rows, and a glossy receiver mirrors the diffuse light B puts on the
surfaces around it. A GGX metal sphere over a Lambert ground, under a sun and sky."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from envpaint.base import BaseMap, shading
from envpaint.design import Design
from envpaint.io.envmap import preset_directions
from envpaint.materials import GGX, Lambert
from envpaint.scene import Scene, SceneObject, ground_plane
from envpaint.transfer import SceneTransfer
from tests.base.test_fixed_shading import sun_and_sky

pytestmark = pytest.mark.slow  # ~30 s each: a precompute with hits, 2-4 layer builds
EYE = np.array([0.0, 1.0, 5.0])


def sphere_on_ground() -> Scene:
    ball = trimesh.creation.icosphere(subdivisions=3)
    ball.apply_translation([0.0, 1.3, 0.0])
    sphere = SceneObject.from_mesh("ball", ball, GGX(alpha=0.25, kind="metal"))
    ground = ground_plane([sphere], size=8.0, resolution=21, material=Lambert((0.8, 0.8, 0.8)))
    ground = SceneObject("ground", ground.vertices - [0.0, 0.3, 0.0], ground.faces,
                         ground.normals, ground.material, ground=True)
    return Scene((sphere, ground))


@pytest.fixture(scope="module")
def design() -> Design:
    return Design(sphere_on_ground(), samples=64, bounces=1)


def _rebuilt(d: Design) -> np.ndarray:
    d._fixed.clear()
    return d.radiance(EYE)


def test_unpainted_the_view_does_not_depend_on_the_prior(
        design: Design, monkeypatch: pytest.MonkeyPatch) -> None:
    """Unpainted (L = q) lobes plus layer shade B itself, whatever the lobes hold: the L2
    fit and the fit held under B give the same view. Without the transfer's glossy rows
    of q (shading.THROUGH_TRANSFER off: F_R's own split-sum and peaks) they do not."""
    image, _ = sun_and_sky(1024)
    d = design

    def spread() -> float:
        views = []
        for under in (False, True):
            d.set_base(BaseMap(image, "mitsuba"), under=under)
            views.append(_rebuilt(d))
        return float(np.abs(views[0] - views[1]).max() / np.abs(views[0]).max())

    exact = spread()
    monkeypatch.setattr(shading, "THROUGH_TRANSFER", False)
    before = spread()
    print(f"\n[fixed glossy] prior changes the unpainted view by {exact:.2e} (of the peak); "
          f"{before:.3f} with F_R's own glossy part")
    assert exact < 1e-4
    assert before > 1e-2


def test_the_glossy_bounce_is_the_transfers_for_a_lobe(
        design: Design, monkeypatch: pytest.MonkeyPatch) -> None:
    """B = one lobe G_j's radiance: the layer's glossy bounce (rho_h / pi Ibar_h at the
    blocked directions' hits) equals the transfer's own for light j (rho_h / pi D_hj),
    up to how the two integrate the ground's irradiance (B's 512-wide quadrature and shadow
    rays against the precompute's 128 directions)."""
    d = design
    basis = d.basis
    j = int(np.argmax(basis.centres @ np.array([0.3, 0.8, -0.5])))
    dirs = preset_directions("mitsuba", 1024, 512)
    image = basis.evaluate(dirs.reshape(-1, 3))[:, j].reshape(512, 1024, 1)
    d.set_base(BaseMap(np.repeat(image, 3, axis=2).astype(np.float32), "mitsuba"))
    ids = np.flatnonzero(d.scene.vertex_object == 0)
    with_bounce = _rebuilt(d)[ids]
    monkeypatch.setattr(shading, "GLOSSY_BOUNCE", False)
    layer = with_bounce - _rebuilt(d)[ids]
    t = d.transfer
    direct = SceneTransfer(t.scene, t.basis, t.diffuse_rgb if t.diffuse_rgb is not None
                           else t.diffuse, t.tables, blocked=t.blocked,
                           samples=len(t.directions) // 2)
    light = np.zeros((basis.size, 3))
    light[j] = 1.0
    lobe = t.radiance_parts(light, EYE, ids)[1] - direct.radiance_parts(light, EYE, ids)[1]
    lit = lobe.sum(axis=1) > 0.05 * lobe.sum(axis=1).max()
    ratio = layer[lit].sum() / lobe[lit].sum()
    rel = np.abs(layer[lit] - lobe[lit]).sum() / lobe[lit].sum()
    print(f"\n[fixed glossy] bounce on {lit.sum()} vertices: layer / transfer {ratio:.4f}, "
          f"L1 {100 * rel:.2f} %")
    assert lit.sum() > 20
    assert abs(ratio - 1) < 0.03 and rel < 0.05
