"""Strokes and the colour constraints they put on vertices.

A stroke covers the vertices within ``radius`` of its surface points that were front-facing
and visible from the paint-time eye, on the objects its points lie on, each weighted by a
smooth falloff w = (1 - (d / r)^2)^2 of the distance d to the nearest stroke point.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from envpaint.errors import StrokeError
from envpaint.maths.solver import BRUSHES, Brush
from envpaint.precompute.diffuse import RAY_OFFSET
from envpaint.precompute.raycast import RayCaster
from envpaint.scene import Scene

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
#: the largest stroke strength (a lock is stronger still: maths/solver.py LOCK)
MAX_STRENGTH = 100.0


def _vector(name: str, value: object, shape: tuple[int, ...]) -> F64:
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise StrokeError(f"stroke {name} must be numbers, got {value!r}") from None
    if a.shape != shape and not (len(shape) == 2 and a.ndim == 2 and a.shape[1] == 3):
        raise StrokeError(f"stroke {name} must have shape {shape}, got {a.shape}")
    if not np.isfinite(a).all():
        raise StrokeError(f"stroke {name} must be finite, got {value!r}")
    return a


@dataclass(frozen=True, eq=False)
class Stroke:
    """A painted stroke. Positions are world space; ``color`` is linear RGB (may exceed 1).

    rotation : Euler angles (radians) of the environment rotation when it was painted.
    strength : how hard the stroke pulls towards its colour (> 0; 1 is the default), whatever
        its size. locked : met wherever the other strokes allow it (docs/solver.md).
    name : the artist's name (None: none given). orphaned : left off the surface by a mesh
        change (envpaint/relocate.py): kept, but not solved until placed again.
    """

    id: str
    brush: Brush
    color: F64
    points: F64
    radius: float
    eye: F64
    rotation: F64 = field(default_factory=lambda: np.zeros(3))
    hidden: bool = False
    strength: float = 1.0
    locked: bool = False
    name: str | None = None
    orphaned: bool = False

    def __post_init__(self) -> None:
        if self.brush not in BRUSHES:
            raise StrokeError(f"unknown brush {self.brush!r} (use 'diffuse' or 'specular')")
        color = _vector("color", self.color, (3,))
        if (color < 0).any():
            raise StrokeError(f"stroke color must be >= 0, got {color.tolist()}")
        points = _vector("points", self.points, (1, 3))
        if len(points) == 0:
            raise StrokeError("a stroke needs at least one point")
        if not (np.isfinite(self.radius) and self.radius > 0):
            raise StrokeError(f"stroke radius must be > 0, got {self.radius}")
        object.__setattr__(self, "color", color)
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "eye", _vector("eye", self.eye, (3,)))
        object.__setattr__(self, "rotation", _vector("rotation", self.rotation, (3,)))
        object.__setattr__(self, "radius", float(self.radius))
        try:
            strength = float(self.strength)
        except (TypeError, ValueError):
            raise StrokeError(f"stroke strength must be a number, got {self.strength!r}") from None
        if not (np.isfinite(strength) and 0 < strength <= MAX_STRENGTH):
            raise StrokeError(f"stroke strength must be > 0 and <= {MAX_STRENGTH:g}, "
                              f"got {self.strength!r}")
        object.__setattr__(self, "strength", strength)
        object.__setattr__(self, "locked", bool(self.locked))
        object.__setattr__(self, "orphaned", bool(self.orphaned))
        if self.name is not None and not (isinstance(self.name, str) and self.name.strip()):
            raise StrokeError(f"a stroke's name must be some text, got {self.name!r}")

    @property
    def solved(self) -> bool:
        """Whether the stroke enters the solve (not hidden, not orphaned)."""
        return not (self.hidden or self.orphaned)


def coverage(stroke: Stroke, scene: Scene, caster: RayCaster, tree: cKDTree
             ) -> tuple[I64, F64]:
    """(vertex ids, falloff weights in (0, 1]) of the vertices a stroke constrains."""
    near = sorted({i for ids in tree.query_ball_point(stroke.points, stroke.radius) for i in ids})
    ids = np.asarray(near, dtype=np.int64)
    if len(ids) == 0:
        return ids, np.zeros(0)
    _, nearest = tree.query(stroke.points)
    objects = np.unique(scene.vertex_object[nearest])
    ids = ids[np.isin(scene.vertex_object[ids], objects)]
    p, n = scene.vertices[ids], scene.normals[ids]
    to_eye = stroke.eye - p
    dist = np.linalg.norm(to_eye, axis=1)
    facing = np.sum(to_eye * n, axis=1) > 0
    ids, p, n, to_eye, dist = ids[facing], p[facing], n[facing], to_eye[facing], dist[facing]
    origins = p + RAY_OFFSET * scene.extent * n
    hit = caster.first_hit(origins, to_eye / dist[:, None])
    visible = (hit["primID"] < 0) | (hit["tfar"] >= dist * (1 - 1e-4))
    ids, p = ids[visible], p[visible]
    d = cKDTree(stroke.points).query(p)[0]
    w = (1.0 - np.minimum(d / stroke.radius, 1.0) ** 2) ** 2
    keep = w > 1e-6
    return ids[keep], w[keep]
