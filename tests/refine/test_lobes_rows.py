"""Fine lobes and the joint system's pieces, against the basis and the coarse solver."""

from __future__ import annotations

import numpy as np

from envpaint.materials.brdf import GGX, Lambert
from envpaint.maths.solver import Contribution, brush_weights
from envpaint.maths.srbf import SRBFBasis, icosahedral_centres, neighbour_sharpness
from envpaint.refine.blocks import weighted_rows
from envpaint.refine.lobes import fine_level, fine_radiance, level_for, refinable
from tests.tolerance import close, exact


def test_fine_level_2562_is_the_basis_of_2562():
    level = fine_level(4)
    close(level.centres, icosahedral_centres(2562), rtol=0, atol=1e-12)
    close(level.sharpness, neighbour_sharpness(icosahedral_centres(2562)), rtol=1e-12)
    assert fine_level(5).sharpness > 3.5 * level.sharpness  # about 4x per level


def test_only_specular_strokes_on_sharp_materials_refine():
    lam = SRBFBasis.icosahedral(162).sharpness
    assert refinable(GGX(alpha=0.1, kind="metal"), "specular", lam)
    assert refinable(GGX(alpha=0.05), "specular", lam)
    assert not refinable(GGX(alpha=0.1, kind="metal"), "diffuse", lam)
    assert not refinable(GGX(alpha=0.3, kind="metal"), "specular", lam)
    assert not refinable(Lambert(), "specular", lam)
    # the level's lobes are no wider than the material's (so its tables resolve the BRDF)
    assert level_for(1.4 * 0.1).level == 4 and level_for(1.4 * 0.02).level == 6


def test_weighted_rows_gram_is_the_coarse_contribution():
    rng = np.random.default_rng(1)
    rows = rng.random((7, 12, 3))
    targets, falloff = rng.random((7, 3)), rng.random(7) + 0.1
    w = brush_weights(rows, np.ones((7, 12), bool), "specular")
    for locked in (False, True):
        part = Contribution.build(rows, targets, falloff, w, "prior", strength=2.5, locked=locked)
        x = weighted_rows(rows, targets, falloff, strength=2.5, locked=locked)
        for c in range(3):
            close(x.rows[..., c].T @ x.rows[..., c], part.hessian[c], rtol=1e-12, atol=1e-14)
            close(x.rows[..., c].T @ x.values[:, c], part.moment[:, c], rtol=1e-12, atol=1e-14)
        if not locked:
            close(x.trace.sum(), part.trace, rtol=1e-12)


def test_fine_radiance_is_the_dense_sum():
    level = fine_level(4)
    rng = np.random.default_rng(2)
    axes = level.centres[rng.choice(len(level.centres), 9, replace=False)]
    coeffs = rng.random((9, 3))
    dirs = rng.normal(size=(500, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    dirs[:9] = axes  # at the peaks
    dense = np.exp(level.sharpness * (dirs @ axes.T - 1.0)) @ coeffs
    close(fine_radiance(dirs, axes, level.sharpness, coeffs, chunk=128), dense,
          rtol=0, atol=1e-12)
    exact(fine_radiance(dirs, axes[:0], level.sharpness, coeffs[:0]), np.zeros((500, 3)))
