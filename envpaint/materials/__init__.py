"""BRDFs and the tables that turn them into per-vertex light transfer."""

from envpaint.materials.brdf import GGX, Lambert, Material, material_from_spec

__all__ = ["GGX", "Lambert", "Material", "material_from_spec"]
