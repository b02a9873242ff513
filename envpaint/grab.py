"""The rotate tool on a design: the environment rotation that carries the light seen at the
grabbed surface point to the cursor's (maths/grab.py has the maths and the reasoning)."""

from __future__ import annotations

from collections.abc import Callable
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
#: the blends of mirror and normal a colour-keeping drag chooses from
SHARES = (0.0, 0.25, 0.5, 0.75, 1.0)


@dataclass(frozen=True)
class Grab:
    """A drag of the rotate tool from vertex ``start`` to any cursor vertex."""

    transfer: SceneTransfer
    start: int
    eye: F64
    angles: F64  # the rotation when the drag began
    specular_share: float  # of the grabbed colour: 1 for a pure reflection, 0 for diffuse
    _tree: cKDTree = field(repr=False, compare=False)
    #: colour_at(vertex, angles) -> RGB, when the drag should also keep the cursor's colour
    colour_at: Callable[[int, F64], F64] | None = field(default=None, repr=False,
                                                        compare=False)

    @classmethod
    def begin(cls, transfer: SceneTransfer, lighting: F64, angles: F64, start: int,
              eye: F64, colour_at: Callable[[int, F64], F64] | None = None) -> Grab:
        """lighting: the displayed lights (n, 3) at the drag's start, rotated by ``angles``.

        With ``colour_at``, ``to`` chooses among the blends of the two grab directions the
        one whose rotation leaves the cursor's colour closest to the grabbed one (section
        4.3's aim, over rotations with no roll); a material whose diffuse base is one of its
        glossy components has no radiance split that tells the two apart."""
        diffuse, glossy = transfer.radiance_parts(lighting, eye, np.array([start]))
        total = float(np.sum(diffuse) + np.sum(glossy))
        share = float(np.sum(glossy)) / total if total > 0 else 0.0
        return cls(transfer, int(start), np.asarray(eye, np.float64),
                   np.asarray(angles, np.float64).copy(), share,
                   cKDTree(transfer.scene.vertices), colour_at)

    def normal(self, vertex: int) -> F64:
        """The mean normal of the same object's vertices within SMOOTHING of ``vertex``."""
        scene = self.transfer.scene
        near = np.asarray(self._tree.query_ball_point(scene.vertices[vertex],
                                                      SMOOTHING * scene.extent), np.int64)
        near = near[scene.vertex_object[near] == scene.vertex_object[vertex]]
        mean = scene.normals[near].sum(axis=0) if len(near) else scene.normals[vertex]
        norm = float(np.linalg.norm(mean))
        return mean / norm if norm > 1e-9 else scene.normals[vertex]

    def direction(self, vertex: int, share: float | None = None) -> F64:
        scene = self.transfer.scene
        return grab_direction(scene.vertices[vertex], self.normal(vertex), self.eye,
                              self.specular_share if share is None else share)

    def to(self, vertex: int) -> F64:
        """The rotation (Euler angles) that brings the grabbed light to ``vertex``."""
        if self.colour_at is None:
            return self._rotation(vertex, self.specular_share)
        target = self.colour_at(self.start, self.angles)
        candidates = [self._rotation(vertex, s) for s in SHARES]
        gaps = [float(np.linalg.norm(self.colour_at(vertex, a) - target)) for a in candidates]
        return candidates[int(np.argmin(gaps))]

    def _rotation(self, vertex: int, share: float) -> F64:
        return grab_rotation(self.angles, self.direction(self.start, share),
                             self.direction(vertex, share))
