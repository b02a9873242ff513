"""Data for the viewport's PRT shader (web/src/prt): geometry and transfer, packed for WebGL2.

``scene_payload`` gives the 'scene' frame's JSON meta and binary arrays; docs/viewport.md
describes the layout and the shading.
"""

from __future__ import annotations

import numpy as np

from envpaint.design import Design


def scene_payload(design: Design) -> tuple[dict, dict[str, np.ndarray]]:
    """(meta, arrays) for the 'scene' frame: meta is JSON-able, arrays C-contiguous numpy."""
    scene = design.scene
    objects = []
    face_start = 0
    for k, obj in enumerate(scene.objects):
        objects.append({
            "name": obj.name,
            "vertexOffset": int(scene.offsets[k]),
            "vertexCount": len(obj.vertices),
            "faceOffset": face_start,
            "faceCount": len(obj.faces),
            "glossy": bool(obj.material.glossy),
            "ground": bool(obj.ground),
        })
        face_start += len(obj.faces)
    arrays = {
        "positions": np.ascontiguousarray(scene.vertices, dtype=np.float32),
        "normals": np.ascontiguousarray(scene.normals, dtype=np.float32),
        "indices": np.ascontiguousarray(scene.faces, dtype=np.uint32),
    }
    meta = {"version": 1, "vertices": scene.n_vertices, "faces": len(scene.faces),
            "objects": objects}
    return meta, arrays


def lighting_arrays(design: Design) -> dict[str, np.ndarray]:
    """Arrays for a 'lighting' frame beyond coeffs/env that the shader needs."""
    return {}
