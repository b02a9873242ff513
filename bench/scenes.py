"""Scenes of a given vertex count: a bunny on the 6 x 6 ground plane, as default_scene() builds.

The bunny is the bundled one (29,394 vertices), coarsened by vertex clustering for small
scenes or Loop-subdivided once more (117,570) for large ones, and the ground's grid fills
the rest of the count. A ground vertex casts only upward rays, most of which miss, so the
notes of each precompute row give the bunny/ground split.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import trimesh

from envpaint.io.mesh import load_mesh
from envpaint.materials.brdf import Lambert, Material
from envpaint.scene import Scene, SceneObject, bunny_path, ground_plane

GREY = Lambert((0.8, 0.8, 0.8))
BUNDLED = 29_394


def cluster_vertices(mesh: trimesh.Trimesh, pitch: float) -> trimesh.Trimesh:
    """Vertex clustering (Rossignac-Borrel): one vertex, the mean, per occupied grid cell of
    side ``pitch``; triangles that collapse are dropped."""
    cell = np.floor(mesh.vertices / pitch).astype(np.int64)
    _, label = np.unique(cell, axis=0, return_inverse=True)
    label = label.ravel()
    count = np.bincount(label)
    verts = np.stack([np.bincount(label, mesh.vertices[:, k]) / count for k in range(3)], 1)
    faces = label[mesh.faces]
    a, b, c = faces.T
    keep = (a != b) & (b != c) & (a != c)
    out = trimesh.Trimesh(verts, faces[keep], process=True)
    out.update_faces(out.unique_faces())
    out.remove_unreferenced_vertices()
    return out


@cache
def bunny_mesh(vertices: int) -> trimesh.Trimesh:
    """The bunny with about ``vertices`` vertices: clustered (below 29,394), the bundled mesh,
    or subdivided once (117,570)."""
    mesh = load_mesh(bunny_path())
    if vertices >= 4 * BUNDLED:
        v, f = trimesh.remesh.subdivide_loop(mesh.vertices, mesh.faces, iterations=1)
        return trimesh.Trimesh(v, f, process=False)
    if vertices >= BUNDLED:
        return mesh
    lo, hi = 1e-3, 0.2  # cell sizes (the bunny is 1 high); fewer vertices for larger cells
    for _ in range(30):
        mid = np.sqrt(lo * hi)
        n = len(cluster_vertices(mesh, mid).vertices)
        if abs(n - vertices) < 0.01 * vertices:
            break
        lo, hi = (mid, hi) if n > vertices else (lo, mid)
    return cluster_vertices(mesh, mid)


def sized_scene(vertices: int, material: Material = GREY) -> Scene:
    """A bunny scene with ``vertices`` vertices in all, within a grid row of the ground.

    10k: a 7.5k clustered bunny; 50k and 100k: the bundled bunny; 200k: the subdivided one.
    """
    if vertices >= 170_000:
        target = 4 * BUNDLED
    elif vertices >= 40_000:
        target = BUNDLED
    else:
        target = int(0.75 * vertices)
    bunny = SceneObject.from_mesh("bunny", bunny_mesh(target), material)
    rest = vertices - len(bunny.vertices)
    if rest < 4:
        raise ValueError(f"no room for a ground in a {vertices}-vertex scene")
    ground = ground_plane([bunny], size=6.0, resolution=round(np.sqrt(rest)), material=GREY)
    return Scene((bunny, ground))


def split(scene: Scene) -> str:
    return " + ".join(f"{len(o.vertices):,} {o.name}" for o in scene.objects)
