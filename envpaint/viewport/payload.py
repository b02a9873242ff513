"""Data for the viewport's PRT shader (web/src/prt): geometry and transfer, packed for WebGL2.

``scene_payload(design)`` gives the 'scene' frame's ``gpu`` meta and its binary arrays; the
layout and the shading are described in docs/viewport.md, and ``shader_model.py`` is a
numpy model of exactly what the shader computes from them. Arrays (N vertices, n lights,
2K quadrature directions):

    positions (N, 3) f32, normals (N, 3) f32, indices (F, 3) u32     the whole scene
    albedo (N, 3) f32            Lambertian albedo (the BRDF is albedo / pi)
    lobeColours (N, 4, 3) f32    each glossy component's RGB mix (zero when unused)
    levelWeights (N, 4) f32      roughness-level weights (1, 0, 0, 0) unless per vertex
    blockRange (N, 2) u32        start and count of the vertex's run in ``blocked``
    blocked (rows, 4096) u32     blocked rays of glossy vertices: face << blockedBits | k,
                                 k indexing ``directions``, face the triangle the ray hit
                                 (0 without interreflection: meta ``bounce`` false)
    diffuse (rows, W, 4) u16     D as half floats, 4 lights a texel (docs/viewport.md)
    centres (n, 3) f32, directions (2K, 3) f32
    glossy.K, brdf.K             per glossy object K: the volumes of tables.py
    shadowed (N,) u8             1 on a ground vertex the object blocks some direction of
    groundUnoccluded (n,) f32    the flat ground's transfer row with nothing above it

Meta ``ground`` is null, or {"normal", "object"} when the viewport can catch shadows (one
flat Lambertian ground object); the shadow catcher's maths is in shader_model.py.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from envpaint.composite.shadow import unoccluded_transfer
from envpaint.design import Design
from envpaint.errors import InputError
from envpaint.materials.brdf import Material
from envpaint.materials.tables import GlossyTable
from envpaint.precompute.bounce import record_pairs
from envpaint.precompute.diffuse import RAY_OFFSET
from envpaint.viewport.brdf import object_brdf
from envpaint.viewport.tables import BRDF_BINS, MAX_COMPONENTS, brdf_volume, glossy_atlas

#: texels per row of the data textures (WebGL2 guarantees 2048; every desktop has 4096+)
ROW = 4096
#: width of the per-vertex diffuse radiance target the shader fills on a lighting change
DIFFUSE_WIDTH = 2048
VERSION = 3


def scene_payload(design: Design) -> tuple[dict, dict[str, np.ndarray]]:
    """(meta, arrays) for the 'scene' frame: meta is JSON-able, arrays C-contiguous numpy."""
    scene, transfer = design.scene, design.transfer
    n_vertices, n_lights = scene.n_vertices, design.basis.size
    albedo = np.zeros((n_vertices, 3), np.float32)
    colours = np.zeros((n_vertices, MAX_COMPONENTS, 3), np.float32)
    weights = np.zeros((n_vertices, 4), np.float32)
    arrays: dict[str, np.ndarray] = {}
    diffuse, diffuse_meta = _pack_diffuse(transfer.diffuse)
    blocked, ranges, bits = _pack_blocked(design)
    objects = []
    face_start = 0
    for k, obj in enumerate(scene.objects):
        lo, hi = int(scene.offsets[k]), int(scene.offsets[k + 1])
        entry = {"name": obj.name, "vertexOffset": lo, "vertexCount": hi - lo,
                 "faceOffset": face_start, "faceCount": len(obj.faces),
                 "glossy": bool(obj.material.glossy), "ground": bool(obj.ground)}
        face_start += len(obj.faces)
        if len(obj.material.lobe_colours) > MAX_COMPONENTS:
            raise InputError(f"material of {obj.name!r} has {len(obj.material.lobe_colours)} "
                             f"glossy components; the viewport shades at most {MAX_COMPONENTS}")
        a, c = _vertex_colours(obj.material, hi - lo)
        albedo[lo:hi] = a
        colours[lo:hi, : c.shape[1]] = c
        if obj.material.glossy:
            materials, w = _levels(obj.material, hi - lo)
            weights[lo:hi, : w.shape[1]] = w
            table = transfer.tables[k]
            tables = [table] if isinstance(table, GlossyTable) else list(table or [])
            atlas, levels = glossy_atlas(tables)
            arrays[f"glossy.{k}"] = atlas
            brdf = object_brdf(materials)
            if brdf["type"] in ("table", "tableNearest"):
                arrays[f"brdf.{k}"] = brdf_volume(materials)
                brdf.update({"array": f"brdf.{k}", "bins": list(BRDF_BINS)})
            entry.update({"components": len(obj.material.lobe_colours), "levels": levels,
                          "glossyArray": f"glossy.{k}", "glossyShape": list(atlas.shape[:3]),
                          "brdf": brdf,
                          "maxBlocked": int(ranges[lo:hi, 1].max(initial=0))})
        objects.append(entry)
    arrays.update({
        "positions": np.ascontiguousarray(scene.vertices, dtype=np.float32),
        "normals": np.ascontiguousarray(scene.normals, dtype=np.float32),
        "indices": np.ascontiguousarray(scene.faces, dtype=np.uint32),
        "albedo": albedo, "lobeColours": colours, "levelWeights": weights,
        "blockRange": ranges, "blocked": blocked, "diffuse": diffuse,
        "centres": np.ascontiguousarray(design.basis.centres, dtype=np.float32),
        "directions": np.ascontiguousarray(transfer.directions, dtype=np.float32),
    })
    ground, arrays["shadowed"], arrays["groundUnoccluded"] = ground_arrays(design)
    meta = {"version": VERSION, "vertices": n_vertices, "faces": len(scene.faces),
            "lights": n_lights, "sharpness": float(design.basis.sharpness),
            "directions": len(transfer.directions), "diffuse": diffuse_meta,
            "diffuseWidth": DIFFUSE_WIDTH, "blockedWidth": ROW, "blockedBits": bits,
            "bounce": transfer.hits is not None,
            "rayOffset": float(np.float32(RAY_OFFSET * scene.extent)),
            "objects": objects, "ground": ground}
    return meta, arrays


def ground_arrays(design: Design) -> tuple[dict | None, NDArray[np.uint8], NDArray[np.float32]]:
    """The shadow catcher's data: meta ``ground``, ``shadowed`` (N,) and ``groundUnoccluded``
    (n,). The row is C(n . xi_j) rounded to half floats as D is, so that on a ground vertex
    nothing shadows the shader's D row and this row are the same numbers (ratio 1)."""
    scene, transfer = design.scene, design.transfer
    shadowed = np.zeros(scene.n_vertices, np.uint8)
    row = np.zeros(design.basis.size, np.float32)
    k = _flat_ground(design)
    if k is None:
        return None, shadowed, row
    lo, hi = int(scene.offsets[k]), int(scene.offsets[k + 1])
    bits = np.unpackbits(transfer.blocked[lo:hi], axis=1, count=len(transfer.directions))
    shadowed[lo:hi] = bits.any(axis=1)
    normal = np.asarray(scene.objects[k].normals[0], np.float64)
    row[:] = unoccluded_transfer(design.basis, normal[None])[0].astype(np.float16)
    return {"normal": [float(v) for v in normal], "object": k}, shadowed, row


def _flat_ground(design: Design) -> int | None:
    """The index of the scene's one ground object if it is a flat Lambertian plane of one
    albedo (what the viewport's shadow catcher needs), else None."""
    ground = [k for k, o in enumerate(design.scene.objects) if o.ground]
    if len(ground) != 1:
        return None
    obj = design.scene.objects[ground[0]]
    if obj.material.glossy or obj.material.vertex_colours() is not None:
        return None
    normals = np.asarray(obj.normals)
    heights = np.asarray(obj.vertices) @ normals[0]
    flat = np.ptp(heights) <= 1e-9 * max(1.0, float(np.abs(heights).max()))
    return ground[0] if bool(np.all(normals == normals[0])) and flat else None


def lighting_arrays(design: Design) -> dict[str, np.ndarray]:
    """Arrays for a 'lighting' frame beyond coeffs/env: none, the shader derives the rest."""
    return {}


def _vertex_colours(material: Material, count: int) -> tuple[NDArray, NDArray]:
    per_vertex = material.vertex_colours()
    if per_vertex is not None:
        return per_vertex
    return np.asarray(material.albedo), np.asarray(material.lobe_colours)[None]


def _levels(material: Material, count: int) -> tuple[list[Material], NDArray]:
    levels = material.levels()
    if levels is None:
        return [material], np.ones((count, 1))
    if len(levels[0]) > 4 or (np.count_nonzero(levels[1], axis=1) > 2).any():
        raise InputError(f"{type(material).__name__} has {len(levels[0])} roughness levels; "
                         "the viewport blends at most 2 of at most 4")
    return levels[0], levels[1]


def _pack_diffuse(d: NDArray[np.float32]) -> tuple[NDArray[np.uint16], dict[str, int]]:
    """D as half floats, 4 lights per RGBA texel; a vertex's texels are consecutive in a row:
    vertex v, texel t at (x, y) = ((v % perRow) * texels + t, v // perRow)."""
    n_vertices, n_lights = d.shape
    texels = -(-n_lights // 4)
    per_row = max(1, ROW // texels)
    rows = -(-n_vertices // per_row)
    padded = np.zeros((rows * per_row, texels * 4), np.float16)
    padded[:n_vertices, :n_lights] = d
    packed = padded.reshape(rows, per_row * texels, 4).view(np.uint16)
    return np.ascontiguousarray(packed), {"texels": texels, "perRow": per_row,
                                          "width": per_row * texels, "height": rows}


def _pack_blocked(design: Design) -> tuple[NDArray[np.uint32], NDArray[np.uint32], int]:
    """Each glossy vertex's blocked rays as one run, face << bits | k (directions ascending);
    (start, count) each; bits. The face is the triangle the ray hit (the glossy bounce)."""
    scene, transfer = design.scene, design.transfer
    glossy = np.array([o.material.glossy for o in scene.objects])[scene.vertex_object]
    count = len(transfer.directions)
    bits = max(1, int(count - 1).bit_length())
    if len(scene.faces) >= 1 << (32 - bits):
        raise InputError(f"the scene has {len(scene.faces):,} triangles; the viewport packs at "
                         f"most {(1 << (32 - bits)) - 1:,} with {count} ray directions")
    ids = np.flatnonzero(glossy)
    runs = []
    counts = np.zeros(scene.n_vertices, np.int64)
    for s in range(0, len(ids), 8192):
        part = ids[s : s + 8192]
        if transfer.hits is None:
            flags = np.unpackbits(transfer.blocked[part], axis=1, count=count)
            vi, ki = np.nonzero(flags)  # row-major: each vertex's rays together, ascending
            face = np.zeros(len(ki), np.uint32)
        else:
            vi, ki, records = record_pairs(transfer.blocked, count, part, transfer.hits)
            face = transfer.hits.face[records].astype(np.uint32)
        runs.append((face << np.uint32(bits)) | ki.astype(np.uint32))
        counts[part] = np.bincount(vi, minlength=len(part))
    flat = np.concatenate(runs) if runs else np.zeros(0, np.uint32)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    rows = max(1, -(-len(flat) // ROW))
    blocked = np.zeros(rows * ROW, np.uint32)
    blocked[: len(flat)] = flat
    ranges = np.stack([starts, counts], axis=1).astype(np.uint32)
    return blocked.reshape(rows, ROW), np.ascontiguousarray(ranges), bits
