"""Embree (embreex) ray queries over a scene's triangles, threaded to fill the cores.

One embreex call runs on one thread and releases the GIL, so a thread pool over chunks of
rays scales with the cores.
"""

from __future__ import annotations

import itertools
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh
from numpy.typing import NDArray

from envpaint.cores import default_threads

F32 = NDArray[np.float32]


class RayCaster:
    """vertices (N, 3), faces (F, 3): the triangles every query runs against."""

    def __init__(self, vertices: NDArray, faces: NDArray, *, threads: int | None = None) -> None:
        self._scene = rtcore_scene.EmbreeScene()
        TriangleMesh(self._scene, np.ascontiguousarray(vertices[faces], dtype=np.float32))
        self.threads = threads or default_threads()
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None

    def occluded(self, origins: NDArray, directions: NDArray) -> NDArray[np.bool_]:
        """True where the ray (origin, unit direction) hits any triangle: (m,) bool."""
        return self._run(origins, directions, "OCCLUDED") == 0  # embreex: 0 hit, -1 miss

    def first_hit(self, origins: NDArray, directions: NDArray) -> dict[str, NDArray]:
        """Nearest hits: primID (-1 where none), u, v barycentrics and the distance tfar."""
        o, d = _as_rays(origins, directions)
        return self._scene.run(o, d, output=True)

    def _run(self, origins: NDArray, directions: NDArray, query: str) -> NDArray[np.int32]:
        o, d = _as_rays(origins, directions)
        n = len(o)
        if self._pool is None or n < 65536:
            return self._scene.run(o, d, query=query)
        bounds = np.linspace(0, n, 4 * self.threads + 1).astype(int)
        parts = self._pool.map(
            lambda ab: self._scene.run(o[ab[0] : ab[1]], d[ab[0] : ab[1]], query=query),
            itertools.pairwise(bounds),
        )
        return np.concatenate(list(parts))


def _as_rays(origins: NDArray, directions: NDArray) -> tuple[F32, F32]:
    return (np.ascontiguousarray(origins, dtype=np.float32),
            np.ascontiguousarray(directions, dtype=np.float32))
