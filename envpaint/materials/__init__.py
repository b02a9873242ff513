"""BRDFs and the tables that turn them into per-vertex light transfer.

brdf.py (the Material interface, Lambert, GGX), analytic.py (Phong, Blinn-Phong, Ward),
plastic.py (Mitsuba's roughplastic and principled), merl.py (measured), gltf.py
(metallic-roughness, per vertex), presets.py (named looks), specs.py (project specs),
tables.py (the unoccluded lobe integrals).
"""

from envpaint.materials.brdf import GGX, Lambert, Material
from envpaint.materials.specs import material_from_spec

__all__ = ["GGX", "Lambert", "Material", "material_from_spec"]
