"""The rotate tool on a design: the environment rotation that carries the light seen at the
grabbed surface point to the cursor's (maths/grab.py has the maths and the reasoning)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from envpaint.maths.grab import grab_direction, grab_rotation
from envpaint.transfer import SceneTransfer

F64 = NDArray[np.float64]

#: the surface's normal at a grabbed point is the mean over this fraction of the scene's size:
#: a vertex normal alone varies by tens of degrees across a few pixels of a detailed mesh
SMOOTHING = 0.02


@dataclass(frozen=True)
class Grab:
    """A drag of the rotate tool from vertex ``start`` to any cursor vertex."""

    transfer: SceneTransfer
    start: int
    eye: F64
    angles: F64  # the rotation when the drag began
    specular_share: float  # of the grabbed colour: 1 for a pure reflection, 0 for diffuse
    _tree: cKDTree = field(repr=False, compare=False)

    @classmethod
    def begin(cls, transfer: SceneTransfer, lighting: F64, angles: F64, start: int,
              eye: F64) -> Grab:
        """lighting: the displayed lights (n, 3) at the drag's start, rotated by ``angles``."""
        diffuse, glossy = transfer.radiance_parts(lighting, eye, np.array([start]))
        total = float(np.sum(diffuse) + np.sum(glossy))
        share = float(np.sum(glossy)) / total if total > 0 else 0.0
        return cls(transfer, int(start), np.asarray(eye, np.float64),
                   np.asarray(angles, np.float64).copy(), share,
                   cKDTree(transfer.scene.vertices))

    def normal(self, vertex: int) -> F64:
        """The mean normal of the same object's vertices within SMOOTHING of ``vertex``."""
        scene = self.transfer.scene
        near = np.asarray(self._tree.query_ball_point(scene.vertices[vertex],
                                                      SMOOTHING * scene.extent), np.int64)
        near = near[scene.vertex_object[near] == scene.vertex_object[vertex]]
        mean = scene.normals[near].sum(axis=0) if len(near) else scene.normals[vertex]
        norm = float(np.linalg.norm(mean))
        return mean / norm if norm > 1e-9 else scene.normals[vertex]

    def direction(self, vertex: int) -> F64:
        scene = self.transfer.scene
        return grab_direction(scene.vertices[vertex], self.normal(vertex), self.eye,
                              self.specular_share)

    def to(self, vertex: int) -> F64:
        """The rotation (Euler angles) that brings the grabbed light to ``vertex``."""
        return grab_rotation(self.angles, self.direction(self.start), self.direction(vertex))
