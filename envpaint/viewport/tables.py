"""3D textures for the viewport's glossy shading: the unoccluded lobe integrals and the BRDF.

Both are RGBA float32 volumes (depth, height, width, 4) with a material's glossy components
in the channels (at most four), read with hardware trilinear filtering at texel centres:

- ``glossy_atlas``: the engine's ``GlossyTable`` values, index (i_o, i_xi, i_phi) at texel
  (x = i_phi, y = i_xi, z = i_o), one box per roughness level stacked along z. The shader
  clamps index coordinates to a level's own box, as ``map_coordinates(mode="nearest")``.
- ``brdf_volume``: f_p(w_i, w_o) (without cos) on the MERL half/difference grid (see
  materials/merl.py): x = phi_d folded into [0, pi) (wraps), y = theta_d, z = theta_h with
  the sqrt mapping, one box per level. A measured BRDF is its own table; any other material
  is sampled from ``glossy_parts`` at the bin centres, lifting directions below the horizon
  to elevation 1e-3 as merl.tabulate does, so filtering near grazing blends no zeros.
"""

from __future__ import annotations

import json

import numpy as np
from numpy.typing import NDArray

from envpaint.errors import InputError
from envpaint.materials.brdf import Material
from envpaint.materials.merl import MeasuredBRDF, std_coords
from envpaint.materials.tables import GlossyTable

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]

#: RGBA: at most four glossy components per material
MAX_COMPONENTS = 4
#: (theta_h, theta_d, phi_d) bins of a sampled BRDF volume
BRDF_BINS = (90, 90, 180)
_HORIZON = np.sin(1e-3)
_brdf_cache: dict[str, F32] = {}


def glossy_atlas(tables: list[GlossyTable]) -> tuple[F32, list[dict[str, float]]]:
    """The levels' tables in one volume, and per level its size, theta_max and z offset."""
    comps = len(tables[0].values)
    height = max(t.shape[1] for t in tables)
    width = max(t.shape[2] for t in tables)
    depth = sum(t.shape[0] for t in tables)
    out = np.zeros((depth, height, width, 4), np.float32)
    levels, z = [], 0
    for t in tables:
        n_o, n_xi, n_phi = t.shape
        out[z : z + n_o, :n_xi, :n_phi, :comps] = np.moveaxis(t.values, 0, -1)
        levels.append({"nO": n_o, "nXi": n_xi, "nPhi": n_phi,
                       "thetaMax": float(t.theta_max), "z": z})
        z += n_o
    return out, levels


def brdf_volume(materials: list[Material]) -> F32:
    """The levels' BRDF components f_p, (levels * 90, 90, 180, 4) float32."""
    return np.concatenate([brdf_bins(m) for m in materials], axis=0)


def brdf_bins(material: Material) -> F32:
    """One material's f_p at the bin centres, (90, 90, 180, 4) float32 (cached by key)."""
    key = json.dumps(material.key(), sort_keys=True, default=str)
    if key not in _brdf_cache:
        if len(_brdf_cache) >= 8:
            _brdf_cache.pop(next(iter(_brdf_cache)))
        _brdf_cache[key] = _tabulate(material)
    return _brdf_cache[key]


def _tabulate(material: Material) -> F32:
    comps = len(material.lobe_colours)
    if comps > MAX_COMPONENTS:
        raise InputError(f"material {type(material).__name__} has {comps} glossy components; "
                         f"the viewport shades at most {MAX_COMPONENTS}")
    n_h, n_d, n_p = BRDF_BINS
    out = np.zeros((n_h, n_d, n_p, 4), np.float32)
    if isinstance(material, MeasuredBRDF):
        out[..., :3] = np.moveaxis(material.table, 0, -1)
        return out
    u = (np.arange(n_h) + 0.5) / n_h
    theta_h = np.asarray(u * u * (np.pi / 2), np.float64)
    theta_d = np.asarray((np.arange(n_d) + 0.5) * (np.pi / 2 / n_d), np.float64)
    phi_d = np.asarray((np.arange(n_p) + 0.5) * (np.pi / n_p), np.float64)
    for i, th in enumerate(theta_h):
        wi, wo = std_coords(th, theta_d[:, None], phi_d[None, :])  # (n_d, n_p, 3)
        wi, wo = _lift(wi), _lift(wo)
        value = material.glossy_parts(wi, wo) / wi[..., 2:3]
        out[i, ..., :comps] = value
    if not np.isfinite(out).all():
        raise InputError(f"material {type(material).__name__} gives non-finite BRDF values")
    return out


def _lift(w: F64) -> F64:
    """Directions below elevation 1e-3 moved up to it, keeping their azimuth."""
    low = w[..., 2] < _HORIZON
    if not low.any():
        return w
    w = w.copy()
    rho = np.hypot(w[low, 0], w[low, 1])
    scale = np.sqrt(1.0 - _HORIZON**2) / np.maximum(rho, 1e-300)
    w[low, 0] *= scale
    w[low, 1] *= scale
    w[low, 2] = _HORIZON
    return w
