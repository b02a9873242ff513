"""A triangle mesh as a binary glTF 2.0 file (GLB): positions and triangle indices only.

envpaint reads the geometry (and its own materials from scene.set), so one mesh with one
primitive is all it needs. No bpy here.
"""

from __future__ import annotations

import json
import struct

import numpy as np

_FLOAT, _UINT32 = 5126, 5125
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963


def _padded(data: bytes, fill: bytes) -> bytes:
    return data + fill * (-len(data) % 4)


def encode_glb(positions: np.ndarray, triangles: np.ndarray, name: str = "mesh") -> bytes:
    """GLB bytes of ``positions`` (n, 3) and ``triangles`` (m, 3) vertex indices."""
    pos = np.ascontiguousarray(positions, dtype="<f4").reshape(-1, 3)
    tri = np.ascontiguousarray(triangles, dtype="<u4").reshape(-1, 3)
    if len(pos) == 0 or len(tri) == 0:
        raise ValueError(f"{name}: the mesh has no faces")
    pos_bytes, tri_bytes = pos.tobytes(), tri.tobytes()
    binary = _padded(pos_bytes, b"\0") + tri_bytes
    gltf = {
        "asset": {"version": "2.0", "generator": "envpaint Blender link"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": name}],
        "meshes": [{"name": name, "primitives": [{"attributes": {"POSITION": 0}, "indices": 1,
                                                  "mode": 4}]}],
        "buffers": [{"byteLength": len(binary)}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": len(pos_bytes),
             "target": _ARRAY_BUFFER},
            {"buffer": 0, "byteOffset": len(_padded(pos_bytes, b"\0")),
             "byteLength": len(tri_bytes), "target": _ELEMENT_ARRAY_BUFFER},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": _FLOAT, "count": len(pos), "type": "VEC3",
             "min": pos.min(axis=0).tolist(), "max": pos.max(axis=0).tolist()},
            {"bufferView": 1, "componentType": _UINT32, "count": tri.size, "type": "SCALAR"},
        ],
    }
    chunk_json = _padded(json.dumps(gltf, separators=(",", ":")).encode(), b" ")
    chunk_bin = _padded(binary, b"\0")
    total = 12 + 8 + len(chunk_json) + 8 + len(chunk_bin)
    return b"".join([
        struct.pack("<4sII", b"glTF", 2, total),
        struct.pack("<I4s", len(chunk_json), b"JSON"), chunk_json,
        struct.pack("<I4s", len(chunk_bin), b"BIN\0"), chunk_bin,
    ])
