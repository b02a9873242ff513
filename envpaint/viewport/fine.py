"""The refined lights for the viewport (envpaint/refine; docs/viewport.md "Fine lobes").

A refined design's fine lobes (Design.fine_lobes: world axes a_f at the design's rotation,
one sharpness, coefficients l_f) add to every vertex what Design.radiance adds, the rows of
refine/rows.py FineTransfer times l_f:

    fine(x, w_o) = fineDiffuse[x]
                 + sum_f [n.a_f > HORIZON] V_f(x) sum_p colour_p sum_t w_t B^f_tp(w_o; n, a_f) m_fp
    fineDiffuse[x] = albedo_x / pi sum_f [n.a_f > HORIZON] C(n.a_f; lam_f) V_f(x) l_f

V_f(x) is the precompute's blocked bit of direction ``fineNearest[f]`` (the one nearest a_f)
at x, which the view reads from the vertex's blocked run; B^f the material's glossy table
at the fine sharpness (the ``fineGlossy.K`` atlas, levels t weighted as the coarse tables);
m_fp 1 where a_f is within the object's ``reachCos`` of the mirror direction of w_o (and
cos_o > 0), else 1 only for a broad component (``broad``, where also n.a_f > 0). The
diffuse part is view-independent and sent per vertex, computed by the engine itself.

``fine_payload(design)`` gives (meta, arrays) for a lighting frame, (None, {}) without fine
lights; envpaint/viewport/shader_model.py ``fine_radiance`` models the shader from them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from envpaint.design import Design
from envpaint.materials.tables import GlossyTable
from envpaint.refine.rows import HORIZON
from envpaint.viewport.tables import glossy_atlas

Arrays = dict[str, NDArray[Any]]


def fine_payload(design: Design) -> tuple[dict[str, Any] | None, Arrays]:
    """(meta, arrays) of the design's fine lights as shown (None, {} without any)."""
    fine = design.fine_lobes()
    refinement = design.refinement
    if fine is None or refinement is None or refinement.transfer is None:
        return None, {}
    axes, sharpness, coeffs = fine
    transfer = refinement.transfer
    nearest = cKDTree(design.transfer.directions).query(axes)[1]
    arrays: Arrays = {
        "fineAxes": np.ascontiguousarray(axes, np.float32),
        "fineCoeffs": np.ascontiguousarray(coeffs, np.float32),
        "fineNearest": np.ascontiguousarray(nearest, np.uint32),
        "fineDiffuse": transfer.diffuse_radiance(axes, coeffs).astype(np.float32),
    }
    objects: list[dict[str, Any] | None] = []
    for k, obj in enumerate(design.scene.objects):
        if not obj.material.glossy:
            objects.append(None)
            continue
        table = transfer.table(obj.material)
        tables = [table] if isinstance(table, GlossyTable) else list(table or [])
        atlas, levels = glossy_atlas(tables)
        arrays[f"fineGlossy.{k}"] = atlas
        broad = transfer.broad(obj.material)
        objects.append({"glossyArray": f"fineGlossy.{k}", "glossyShape": list(atlas.shape[:3]),
                        "levels": levels,
                        "reachCos": float(np.cos(min(transfer.glossy_reach(obj.material),
                                                     np.pi))),
                        "broad": [bool(b) for b in broad] + [False] * (4 - len(broad))})
    meta = {"count": len(axes), "sharpness": float(sharpness), "horizon": HORIZON,
            "objects": objects}
    return meta, arrays
