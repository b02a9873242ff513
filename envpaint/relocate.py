"""Strokes after the mesh changes: moved onto the new surface where it is close, else orphaned.

When an artist replaces or edits the mesh, each stroke point moves to the nearest point of
the new surface if that is within ``tolerance`` of the scene's size (its bounding-box
diagonal, Scene.extent); points farther away are dropped. A stroke with no point left is
*orphaned*: it keeps its old points, stays in the list, flagged, and does not enter the solve
until it is placed again or removed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import trimesh.triangles
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from envpaint.scene import Scene
from envpaint.strokes import Stroke

F64 = NDArray[np.float64]

#: how far (relative to the scene's size) a stroke point may be from the new surface
TOLERANCE = 0.02
#: nearest vertices whose faces are searched for a point's closest surface point
CANDIDATES = 8


@dataclass(frozen=True)
class Relocation:
    """The strokes on the new surface (in the original order) and the ids left orphaned."""

    strokes: list[Stroke]
    orphaned: list[str]
    moved: dict[str, float]  # id -> the farthest any of its points moved


class SurfaceProjector:
    """Closest points on a scene's triangles: the faces around the nearest vertices."""

    def __init__(self, scene: Scene) -> None:
        self.vertices, self.faces = scene.vertices, scene.faces
        self._tree = cKDTree(self.vertices)
        corner_face = np.repeat(np.arange(len(self.faces)), 3)
        order = np.argsort(self.faces.ravel(), kind="stable")
        self._by_vertex = corner_face[order]  # faces grouped by corner vertex
        self._start = np.searchsorted(self.faces.ravel()[order], np.arange(len(self.vertices) + 1))

    def closest(self, points: F64) -> tuple[F64, F64]:
        """(closest surface points (m, 3), their distances (m,))."""
        points = np.asarray(points, np.float64).reshape(-1, 3)
        k = min(CANDIDATES, len(self.vertices))
        _, near = self._tree.query(points, k=k)
        near = np.asarray(near).reshape(len(points), k)
        best = np.empty_like(points)
        dist = np.full(len(points), np.inf)
        for i, vertices in enumerate(near):
            faces = np.unique(np.concatenate(
                [self._by_vertex[self._start[v]:self._start[v + 1]] for v in vertices]))
            if len(faces) == 0:  # a vertex no face uses: the vertex itself
                best[i], dist[i] = self.vertices[vertices[0]], np.linalg.norm(
                    self.vertices[vertices[0]] - points[i])
                continue
            tri = self.vertices[self.faces[faces]]
            on = trimesh.triangles.closest_point(tri, np.repeat(points[i : i + 1], len(faces), 0))
            d = np.linalg.norm(on - points[i], axis=1)
            j = int(np.argmin(d))
            best[i], dist[i] = on[j], d[j]
        return best, dist


def relocate(strokes: Iterable[Stroke], scene: Scene, *, tolerance: float = TOLERANCE
             ) -> Relocation:
    """Each stroke moved onto ``scene``'s surface, or orphaned (see the module's text)."""
    projector = SurfaceProjector(scene)
    limit = tolerance * scene.extent
    out: list[Stroke] = []
    orphaned: list[str] = []
    moved: dict[str, float] = {}
    for stroke in strokes:
        on, dist = projector.closest(stroke.points)
        keep = dist <= limit
        if not keep.any():
            orphaned.append(stroke.id)
            out.append(stroke)
            continue
        out.append(dataclasses.replace(stroke, points=on[keep]))
        moved[stroke.id] = float(dist[keep].max())
    return Relocation(out, orphaned, moved)
