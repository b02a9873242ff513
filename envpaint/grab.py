"""The rotate tool on a design: the environment rotation that carries the light seen at the
grabbed surface point to the cursor's (maths/grab.py has the maths and the reasoning)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from envpaint.maths.grab import grab_direction, grab_rotation
from envpaint.transfer import SceneTransfer

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class Grab:
    """A drag of the rotate tool from vertex ``start`` to any cursor vertex."""

    transfer: SceneTransfer
    start: int
    eye: F64
    angles: F64  # the rotation when the drag began
    specular_share: float  # of the grabbed colour: 1 for a pure reflection, 0 for diffuse

    @classmethod
    def begin(cls, transfer: SceneTransfer, lighting: F64, angles: F64, start: int,
              eye: F64) -> Grab:
        """lighting: the displayed lights (n, 3) at the drag's start, rotated by ``angles``."""
        diffuse, glossy = transfer.radiance_parts(lighting, eye, np.array([start]))
        total = float(np.sum(diffuse) + np.sum(glossy))
        share = float(np.sum(glossy)) / total if total > 0 else 0.0
        return cls(transfer, int(start), np.asarray(eye, np.float64),
                   np.asarray(angles, np.float64).copy(), share)

    def direction(self, vertex: int) -> F64:
        scene = self.transfer.scene
        return grab_direction(scene.vertices[vertex], scene.normals[vertex], self.eye,
                              self.specular_share)

    def to(self, vertex: int) -> F64:
        """The rotation (Euler angles) that brings the grabbed light to ``vertex``."""
        return grab_rotation(self.angles, self.direction(self.start), self.direction(vertex))
