"""A project's material spec (envpaint.project.MaterialSpec) to a Material, for every type.

``resolve`` turns a project-relative path (a MERL file) into a checked absolute one; the
``gltf`` type has no Material of its own: its objects come with the file's materials
(scene.load_gltf_objects).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from envpaint.errors import InputError
from envpaint.materials.brdf import GGX, Lambert, Material

RGB = tuple[float, float, float]


def _rgb(value: Any, default: RGB) -> RGB:
    c = tuple(float(x) for x in (value if value is not None else default))
    return c[0], c[1], c[2]


def material_from_spec(spec: Any, resolve: Callable[[str], Path] | None = None) -> Material:
    """The Material a spec describes. Raises InputError for bad values or unknown types."""
    from envpaint.materials.analytic import BlinnPhong, Phong, Ward
    from envpaint.materials.merl import MeasuredBRDF
    from envpaint.materials.plastic import Principled, RoughPlastic
    from envpaint.materials.presets import preset

    kind = getattr(spec, "type", None)
    albedo = _rgb(getattr(spec, "albedo", None), (0.8, 0.8, 0.8))
    if any(not (0.0 <= a <= 1.0) for a in albedo):
        raise InputError(f"material albedo must be in [0, 1], got {albedo}")
    if kind == "lambert":
        return Lambert(albedo)
    if kind == "ggx":
        return GGX(albedo, alpha=float(spec.alpha), kind=spec.kind or "dielectric",
                   ior=float(spec.ior or 1.5), specular=_rgb(spec.f0, (1.0, 1.0, 1.0)))
    if kind in ("phong", "blinn-phong"):
        model = Phong if kind == "phong" else BlinnPhong
        return model(albedo, specular=_rgb(spec.specular, (0.2,) * 3),
                     exponent=float(spec.exponent))
    if kind == "ward":
        return Ward(albedo, specular=_rgb(spec.specular, (0.2,) * 3),
                    alpha=float(spec.alpha))
    if kind == "roughplastic":
        return RoughPlastic(diffuse_reflectance=albedo, alpha=float(spec.alpha),
                            int_ior=float(spec.ior or 1.49))
    if kind == "principled":
        return Principled(base_color=albedo, metallic=float(spec.metallic),
                          roughness=float(spec.roughness), specular=float(spec.specular))
    if kind == "preset":
        return preset(str(spec.name))
    if kind == "merl":
        if resolve is None:
            raise InputError("a MERL material needs its project folder to find its file")
        return MeasuredBRDF.from_file(resolve(str(spec.path)))
    if kind == "gltf":
        raise InputError("a gltf material comes with its mesh file (load_gltf_objects)")
    raise InputError(f"unknown material type {kind!r}")
