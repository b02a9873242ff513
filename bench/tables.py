"""Glossy table builds, one material of every type (a part of the precompute per material)."""

from __future__ import annotations

from bench.common import Results, times
from envpaint.materials.brdf import GGX, Material
from envpaint.materials.tables import GlossyTable, build_glossy_table
from envpaint.maths.srbf import SRBFBasis


def table_materials() -> list[tuple[str, Material]]:
    from envpaint.materials.analytic import BlinnPhong, Phong, Ward
    from envpaint.materials.gltf import GltfLobe
    from envpaint.materials.merl import MeasuredBRDF, tabulate
    from envpaint.materials.plastic import Principled, RoughPlastic

    metal = GGX(alpha=0.3, kind="metal")
    return [
        ("GGX(0.3, metal)", metal),
        ("GGX(0.3, dielectric)", GGX(alpha=0.3, kind="dielectric")),
        ("Phong(n=50)", Phong((0.5,) * 3, (0.3,) * 3, 50.0)),
        ("BlinnPhong(n=100)", BlinnPhong((0.5,) * 3, (0.3,) * 3, 100.0)),
        ("Ward(0.2)", Ward((0.5,) * 3, (0.3,) * 3, 0.2)),
        ("RoughPlastic(0.3)", RoughPlastic(alpha=0.3)),
        ("Principled(m=0.5, r=0.55)", Principled(metallic=0.5, roughness=0.55)),
        ("glTF lobe (r=0.5)", GltfLobe(roughness=0.5)),
        ("MERL (tabulated GGX 0.3)", MeasuredBRDF(tabulate(metal))),
    ]


def run_tables(results: Results, quick: bool) -> None:
    """build_glossy_table per material at 162 lights (target 5 s), GGX also at 642 and 2562."""
    materials = table_materials()[:1] if quick else table_materials()
    for n in (162,) if quick else (162, 642, 2562):
        basis = SRBFBasis.icosahedral(n)
        for name, material in materials if n == 162 else materials[:1]:
            built: list[GlossyTable] = []
            t = times(lambda m=material, b=basis, out=built: out.append(
                build_glossy_table(m, b.sharpness)), 3)
            table = built[-1]
            results.add("tables", f"build_glossy_table {name}, {n} lights", t,
                        target_s=5.0 if n == 162 else None,
                        notes=f"{len(material.lobe_colours)} components, table "
                              f"{table.nbytes:,} B", data={"lights": n, "material": name})
