"""Embree (embreex) ray queries over a scene's triangles, threaded to fill the cores.

One embreex call runs on one thread and releases the GIL, so a thread pool over chunks of
rays scales with the cores.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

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
        # indexed (shared corners): embreex fills Embree's buffers element by element in
        # Python, and this is half the elements of a triangle soup (the same BVH and hits)
        TriangleMesh(self._scene, np.ascontiguousarray(vertices, dtype=np.float32),
                     np.ascontiguousarray(faces, dtype=np.int32))
        self.threads = threads or default_threads()
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None

    def occluded(self, origins: NDArray, directions: NDArray) -> NDArray[np.bool_]:
        """True where the ray (origin, unit direction) hits any triangle: (m,) bool."""
        o, d = _as_rays(origins, directions)
        hit = self._split(len(o), lambda a, b: self._scene.run(o[a:b], d[a:b], query="OCCLUDED"))
        return np.concatenate(hit) == 0  # embreex: 0 hit, -1 miss

    def first_hit(self, origins: NDArray, directions: NDArray) -> dict[str, NDArray]:
        """Nearest hits: primID (-1 where none), u, v barycentrics and the distance tfar.
        The hit point is (1 - u - v) p0 + u p1 + v p2 of triangle primID's corners."""
        o, d = _as_rays(origins, directions)
        parts = self._split(len(o), lambda a, b: self._scene.run(o[a:b], d[a:b], output=True))
        return {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}

    def _split(self, n: int, query: Callable[[int, int], Any]) -> list[Any]:
        """``query(a, b)`` over rays [a, b), in parallel pieces when there are many rays."""
        if self._pool is None or n < 65536:
            return [query(0, n)]
        bounds = np.linspace(0, n, 4 * self.threads + 1).astype(int)
        return list(self._pool.map(lambda ab: query(*ab), itertools.pairwise(bounds)))


def _as_rays(origins: NDArray, directions: NDArray) -> tuple[F32, F32]:
    """float32 (r, 3) arrays; strided views (rows of four floats) go to Embree uncopied."""
    return np.asarray(origins, dtype=np.float32), np.asarray(directions, dtype=np.float32)
