"""Triangle meshes through trimesh: OBJ, PLY, STL, glTF/GLB, OFF.

``parse_mesh(bytes, file_type)`` is the loader and ``load_mesh(path)`` a thin wrapper.
Both return one welded triangle mesh (scenes are concatenated) or raise MeshError.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import trimesh

from envpaint.errors import MeshError
from envpaint.filetypes import MESH

MESH_TYPES = tuple(ending.lstrip(".") for ending in MESH.endings)  # obj, ply, ..., off
MAX_MESH_BYTES = 512 * 1024 * 1024


def parse_mesh(data: bytes, file_type: str, source: str | Path | None = None) -> trimesh.Trimesh:
    """A validated triangle mesh from file contents. ``file_type`` is the extension."""
    file_type = file_type.lower().lstrip(".")
    if file_type not in MESH_TYPES:
        raise MeshError(f"unsupported mesh type '.{file_type}' (use {', '.join(MESH_TYPES)})",
                        source)
    if not data:
        raise MeshError("the file is empty", source)
    if len(data) > MAX_MESH_BYTES:
        raise MeshError(f"the file is {len(data) / 2**20:.0f} MiB, over the "
                        f"{MAX_MESH_BYTES >> 20} MiB limit", source)
    try:
        loaded = trimesh.load(io.BytesIO(data), file_type=file_type, force="mesh", process=False)
    except MeshError:
        raise
    except Exception as exc:  # trimesh raises many kinds; all mean "cannot read this file"
        raise MeshError(f"cannot read {file_type.upper()} data: {_one_line(exc)}",
                        source) from None
    return validate_mesh(loaded, source)


def load_mesh(path: str | Path) -> trimesh.Trimesh:
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_MESH_BYTES:
            raise MeshError(f"the file is {size / 2**20:.0f} MiB, over the {MAX_MESH_BYTES >> 20} "
                            "MiB limit", path)
        data = path.read_bytes()
    except OSError as exc:
        raise MeshError(f"cannot open: {exc.strerror or exc}", path) from None
    return parse_mesh(data, path.suffix, path)


def validate_mesh(mesh: object, source: str | Path | None = None) -> trimesh.Trimesh:
    """Check a loaded mesh: triangles, finite vertices, faces in range, non-zero area."""
    if not isinstance(mesh, trimesh.Trimesh):
        raise MeshError("the file holds no triangle mesh", source)
    try:
        v = np.asarray(mesh.vertices, dtype=np.float64)
        f = np.asarray(mesh.faces)
    except (TypeError, ValueError) as exc:
        raise MeshError(f"unusable vertex or face data ({_one_line(exc)})", source) from None
    if len(v) == 0 or len(f) == 0:
        raise MeshError("the mesh is empty (no vertices or no faces)", source)
    if v.ndim != 2 or v.shape[1] != 3:
        raise MeshError(f"vertices must be 3D points (got shape {v.shape})", source)
    if f.ndim != 2 or f.shape[1] != 3 or f.dtype.kind not in "iu":
        raise MeshError("the mesh has no triangle faces", source)
    if not np.isfinite(v).all():
        raise MeshError(f"{int((~np.isfinite(v)).any(axis=1).sum())} vertices are NaN or "
                        "infinite", source)
    if f.min() < 0 or f.max() >= len(v):
        raise MeshError("a face refers to a vertex that does not exist", source)
    try:
        mesh = trimesh.Trimesh(v, f, process=True, validate=True)
        area = float(mesh.area)
    except Exception as exc:  # trimesh's clean-up can fail on odd data in many ways
        raise MeshError(f"cannot process the mesh ({_one_line(exc)})", source) from None
    if len(mesh.faces) == 0 or not area > 0:
        raise MeshError("every face of the mesh is degenerate (zero area)", source)
    return mesh


def _one_line(exc: BaseException, limit: int = 200) -> str:
    """An exception's text on one short line, for a message shown to the user."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= limit else text[: limit - 1] + "…"
