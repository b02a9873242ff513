"""A pinhole camera and the forward render of per-vertex radiance into an image.

Colour is computed per vertex and interpolated across each triangle, as in the paper
(section 4): a pixel's colour is the barycentric blend of its triangle's vertex colours.
The primary visibility comes from the same Embree scene as the precompute.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from envpaint.precompute.raycast import RayCaster

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class Camera:
    """eye, target, up : world space (3,); fov_y : vertical field of view in degrees."""

    eye: tuple[float, float, float] = (0.0, 1.2, 3.2)
    target: tuple[float, float, float] = (0.0, 0.45, 0.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    fov_y: float = 40.0
    width: int = 960
    height: int = 720

    def basis(self) -> tuple[F64, F64, F64]:
        """(right, true up, forward) unit vectors of the camera frame."""
        forward = np.subtract(self.target, self.eye).astype(np.float64)
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, self.up)
        right /= np.linalg.norm(right)
        return right, np.cross(right, forward), forward

    def rays(self) -> tuple[F64, F64]:
        """Origins and unit directions (H * W, 3), row-major from the top-left pixel centre."""
        right, up, forward = self.basis()
        t = np.tan(np.radians(self.fov_y) / 2)
        aspect = self.width / self.height
        x = ((np.arange(self.width) + 0.5) / self.width * 2 - 1) * t * aspect
        y = (1 - (np.arange(self.height) + 0.5) / self.height * 2) * t
        d = forward + x[None, :, None] * right + y[:, None, None] * up
        d = d.reshape(-1, 3)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        return np.broadcast_to(np.asarray(self.eye, np.float64), d.shape), d


def render_image(camera: Camera, caster: RayCaster, faces: NDArray[np.int64],
                 vertex_colour: F64, background: Callable[[F64], F64] | None = None) -> F64:
    """Linear RGB image (H, W, 3): interpolated ``vertex_colour`` (N, 3) where a ray hits,
    ``background(directions)`` (or black) elsewhere."""
    origins, dirs = camera.rays()
    hit = caster.first_hit(origins, dirs)
    prim = hit["primID"]
    found = prim >= 0
    img = np.zeros((len(dirs), 3))
    tri = faces[prim[found]]
    u = hit["u"][found].astype(np.float64)[:, None]
    v = hit["v"][found].astype(np.float64)[:, None]
    img[found] = (1 - u - v) * vertex_colour[tri[:, 0]] + u * vertex_colour[tri[:, 1]] \
        + v * vertex_colour[tri[:, 2]]
    if background is not None and (~found).any():
        img[~found] = background(dirs[~found])
    return img.reshape(camera.height, camera.width, 3)
