"""The viewport shader's description of a material's glossy components (web/src/prt/brdf.glsl).

Each engine material type has a GLSL twin of its ``glossy_parts``, written from the same
formulas and fed the parameters below, so the blocked glossy integrals, which the engine
clamps per light and which cancel against the unoccluded ones in occluded places, are
computed from the same numbers. A measured BRDF sends its table; a material type the shader
does not know is sampled on the MERL grid instead (tables.brdf_bins), less exactly.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from envpaint.materials.analytic import BlinnPhong, Phong, Ward, blinn_phong_normalisation
from envpaint.materials.brdf import GGX, Material
from envpaint.materials.gltf import GltfLobe
from envpaint.materials.merl import MeasuredBRDF
from envpaint.materials.plastic import TRANSMITTANCE_RES, Principled, RoughPlastic

#: shader ids (PRT_BRDF in brdf.glsl)
BRDF_IDS = {"ggx": 1, "phong": 2, "blinnPhong": 3, "ward": 4, "roughPlastic": 5,
            "principled": 6, "gltf": 7, "table": 8, "tableNearest": 9}


def brdf_spec(material: Material) -> tuple[str, list[float], np.ndarray | None]:
    """(type, four parameters, extra table or None) of one level's glossy components."""
    if isinstance(material, GGX):
        dielectric = material.kind == "dielectric"
        return "ggx", [material.alpha, float(dielectric), float(material.f0[0]), 0.0], None
    if isinstance(material, GltfLobe):
        return "gltf", [max(material.roughness**2, 1e-3), 0.0, 0.0, 0.0], None
    if isinstance(material, Phong):
        return "phong", [float(material.exponent), 0.0, 0.0, 0.0], None
    if isinstance(material, BlinnPhong):
        n = float(material.exponent)
        c = blinn_phong_normalisation(n, material.normalisation)
        return "blinnPhong", [n, float(c), 0.0, 0.0], None
    if isinstance(material, Ward):
        return "ward", [float(material.alpha), 0.0, 0.0, 0.0], None
    if isinstance(material, RoughPlastic):
        grid = np.linspace(0.0, 1.0, TRANSMITTANCE_RES)  # Mitsuba's table, at its cosines
        transmittance = material.external_transmittance(grid)
        return "roughPlastic", [material.alpha, material.eta, 0.0, 0.0], transmittance
    if isinstance(material, Principled):
        return "principled", [material.alpha, material.roughness, material.metallic,
                              float(material.eta)], None
    if isinstance(material, MeasuredBRDF):
        kind = "tableNearest" if material.interpolation == "nearest" else "table"
        return kind, [0.0, 0.0, 0.0, 0.0], None
    return "table", [0.0, 0.0, 0.0, 0.0], None


def object_brdf(materials: list[Material]) -> dict[str, Any]:
    """The meta of an object's levels: one type for all, parameters per level."""
    specs = [brdf_spec(m) for m in materials]
    kinds = {s[0] for s in specs}
    if len(kinds) != 1:
        raise ValueError(f"roughness levels of mixed BRDF types {sorted(kinds)}")
    kind = specs[0][0]
    meta: dict[str, Any] = {"type": kind, "id": BRDF_IDS[kind],
                            "params": [s[1] for s in specs]}
    if specs[0][2] is not None:
        meta["transmittance"] = [float(x) for x in specs[0][2]]
    return meta
