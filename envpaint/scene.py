"""A scene: one or more triangle meshes, each with a material, and an optional ground plane.

All geometry is in world space (+Y up). The scene concatenates its objects' vertices, so a
vertex has one global index; ``offsets[k]`` is where object k's vertices start.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import trimesh
from numpy.typing import NDArray

from envpaint.io.mesh import load_mesh, validate_mesh
from envpaint.materials.brdf import Lambert, Material

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class SceneObject:
    """vertices, normals : (N, 3) float64 world space; faces : (F, 3) int64 local indices."""

    name: str
    vertices: F64
    faces: I64
    normals: F64
    material: Material
    ground: bool = False

    @classmethod
    def from_mesh(cls, name: str, mesh: trimesh.Trimesh, material: Material,
                  *, ground: bool = False) -> SceneObject:
        normals = np.array(mesh.vertex_normals, dtype=np.float64)
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        return cls(name, np.asarray(mesh.vertices, dtype=np.float64),
                   np.asarray(mesh.faces, dtype=np.int64), normals, material, ground)


@dataclass(frozen=True, eq=False)
class Scene:
    objects: tuple[SceneObject, ...]

    @cached_property
    def offsets(self) -> I64:
        """(k + 1,) start of each object's vertices in the global arrays, then the total."""
        return np.concatenate([[0], np.cumsum([len(o.vertices) for o in self.objects])])

    @cached_property
    def vertices(self) -> F64:
        return np.concatenate([o.vertices for o in self.objects])

    @cached_property
    def normals(self) -> F64:
        return np.concatenate([o.normals for o in self.objects])

    @cached_property
    def faces(self) -> I64:
        """(F, 3) global vertex indices of every triangle."""
        starts = self.offsets[:-1]
        return np.concatenate([o.faces + s for o, s in zip(self.objects, starts, strict=True)])

    @cached_property
    def face_object(self) -> I64:
        """(F,) object index of each triangle."""
        return np.repeat(np.arange(len(self.objects)), [len(o.faces) for o in self.objects])

    @cached_property
    def vertex_object(self) -> I64:
        """(N,) object index of each vertex."""
        return np.repeat(np.arange(len(self.objects)), np.diff(self.offsets))

    @property
    def n_vertices(self) -> int:
        return int(self.offsets[-1])

    @cached_property
    def extent(self) -> float:
        """Diagonal of the bounding box of the non-ground objects (or all, if only ground)."""
        objs = [o for o in self.objects if not o.ground] or list(self.objects)
        v = np.concatenate([o.vertices for o in objs])
        return float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))

    @cached_property
    def geometry_hash(self) -> str:
        """Content hash of everything the visibility transfer depends on."""
        h = hashlib.sha256()
        for a in (self.vertices, self.normals, self.faces):
            h.update(np.ascontiguousarray(a).tobytes())
        return h.hexdigest()


def ground_plane(objects: list[SceneObject], *, size: float, resolution: int,
                 material: Material) -> SceneObject:
    """A square grid (resolution x resolution vertices) at the objects' lowest point, +Y up."""
    v = np.concatenate([o.vertices for o in objects])
    lo, hi = v.min(axis=0), v.max(axis=0)
    cx, cz = (lo[0] + hi[0]) / 2, (lo[2] + hi[2]) / 2
    t = np.linspace(-size / 2, size / 2, resolution)
    gx, gz = np.meshgrid(cx + t, cz + t, indexing="xy")
    verts = np.stack([gx.ravel(), np.full(gx.size, lo[1]), gz.ravel()], axis=1)
    i = np.arange(resolution - 1)
    a = (i[None, :] + resolution * i[:, None]).ravel()  # lower-left corner of each cell
    b, c, d = a + 1, a + resolution, a + resolution + 1
    faces = np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)])  # normal +Y
    normals = np.tile([0.0, 1.0, 0.0], (len(verts), 1))
    return SceneObject("ground", verts, faces.astype(np.int64), normals, material, ground=True)


def bunny_path() -> Path:
    return Path(__file__).parent / "data" / "bunny.ply"


def load_object(name: str, mesh_path: str | Path, material: Material,
                transform: F64 | None = None) -> SceneObject:
    """A scene object from a mesh file (or ``builtin:bunny``), optionally transformed (4x4)."""
    path = bunny_path() if str(mesh_path) == "builtin:bunny" else Path(mesh_path)
    mesh = load_mesh(path)
    if transform is not None:
        mesh = mesh.copy()
        mesh.apply_transform(np.asarray(transform, dtype=np.float64).reshape(4, 4))
        mesh = validate_mesh(mesh, path)
    return SceneObject.from_mesh(name, mesh, material)


def load_gltf_objects(name: str, mesh_path: str | Path,
                      transform: F64 | None = None) -> list[SceneObject]:
    """One scene object per primitive of a GLB/glTF, each with its own per-vertex glTF
    metallic-roughness material (materials/gltf.py)."""
    from envpaint.materials.gltf import load_gltf_meshes

    objects = []
    for part, mesh, material in load_gltf_meshes(mesh_path):
        if transform is not None:
            mesh.apply_transform(np.asarray(transform, dtype=np.float64).reshape(4, 4))
        label = name if part in ("", name) else f"{name}/{part}"
        objects.append(SceneObject.from_mesh(label, validate_gltf(mesh, mesh_path), material))
    return objects


def validate_gltf(mesh: trimesh.Trimesh, source: str | Path) -> trimesh.Trimesh:
    """validate_mesh's checks, but keeping the vertex order the per-vertex material uses."""
    validate_mesh(mesh.copy(), source)  # raises MeshError for empty, NaN or degenerate meshes
    return trimesh.Trimesh(mesh.vertices, mesh.faces[mesh.nondegenerate_faces()], process=False)


def default_scene(material: Material | None = None, *, ground_resolution: int = 101) -> Scene:
    """The bundled bunny (29,394 vertices, unit height) on a 6 x 6 ground plane."""
    bunny = load_object("bunny", "builtin:bunny", material or Lambert((0.8, 0.8, 0.8)))
    ground = ground_plane([bunny], size=6.0, resolution=ground_resolution,
                          material=Lambert((0.8, 0.8, 0.8)))
    return Scene((bunny, ground))
