"""Named materials that stand in for the paper's measured MERL BRDFs.

Parameters and sources: docs/materials.md. F0 values are linear RGB, from the table of
metal reflectances in Real-Time Rendering (Akenine-Moller, Haines & Hoffman, 3rd ed.,
Table 7.3; 4th ed., Table 9.2). ``alpha`` is GGX roughness as in Mitsuba 3.
"""

from __future__ import annotations

from envpaint.errors import InputError
from envpaint.materials.brdf import GGX, Material

PRESETS: dict[str, Material] = {
    # pink/red plastic: a Lambertian base under a glossy ior-1.5 coat (F0 = 0.04)
    "plastic": GGX((0.6, 0.1, 0.1), alpha=0.15, kind="dielectric", ior=1.5),
    # iron / steel, F0 (0.56, 0.57, 0.58), a broad highlight
    "rough-metal": GGX(alpha=0.45, kind="metal", specular=(0.56, 0.57, 0.58)),
    # MERL gold-metallic-paint: a gold metal lobe, F0 of gold (1.0, 0.71, 0.29); see the docs
    # for why not a clear coat over a gold base
    "gold-paint": GGX(alpha=0.25, kind="metal", specular=(1.0, 0.71, 0.29)),
    # MERL alum-bronze: a yellow-brown (golden) metal, between gold and copper, moderately
    # glossy
    "aluminium-bronze": GGX(alpha=0.2, kind="metal", specular=(0.82, 0.66, 0.45)),
}


def preset(name: str) -> Material:
    """The preset material called ``name`` (see PRESETS)."""
    try:
        return PRESETS[name]
    except KeyError:
        raise InputError(f"unknown material preset {name!r}; "
                         f"choose one of {', '.join(sorted(PRESETS))}") from None
