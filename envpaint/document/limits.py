"""What a scene will cost before it is precomputed, and whether this machine can afford it.

Time comes from ray and packing rates measured once per process on a small sphere
(``measured_rates``); memory from D's size, n·N·4 bytes, plus the viewport's copies of it
and the geometry (the constants below were measured on a 164k-vertex sphere at 162 and
642 lights, peak resident memory, and rounded up). A scene that needs more memory than the
machine has free is refused; one that takes long or most of the free memory needs the
user's confirmation first (the protocol's ``confirm`` message, docs/protocol.md).
"""

from __future__ import annotations

import struct
import threading
import time
from dataclasses import dataclass
from typing import Any

#: bytes per vertex and light: D in float32 (4), the scene frame's half floats and their
#: encoded copy (4), the cache write's slack (2)
PER_VERTEX_LIGHT = 10
#: bytes per vertex (mesh loading, normals, ray casting, kd-tree) and per face (BVH)
PER_VERTEX = 1500
PER_FACE = 500
#: the precompute's working set (ray chunks) and the interpreter's own
FIXED = 150 * 2**20
#: above these the user confirms first
CONFIRM_SECONDS = 60.0
CONFIRM_MEMORY = 0.5  # of the free memory
#: above this share of the free memory the scene is refused
REFUSE_MEMORY = 0.9
#: about half the 2K directions of a vertex lie above its horizon and cast a ray
RAYS_PER_SAMPLE = 1.0
#: scenes with fewer rays than this take seconds at any rate, and cached scenes cast none:
#: for those nothing is measured and these (slow) rates stand in
SMALL_RAYS = 2e6
SLOW_RATES = (10e-6, 0.5e-6)


def available_memory() -> int:
    """Bytes of memory this machine has free now (psutil's ``available``)."""
    import psutil

    return int(psutil.virtual_memory().available)


@dataclass(frozen=True)
class Estimate:
    """A scene's precompute: ``seconds`` and peak ``bytes`` against ``available``."""

    vertices: int
    faces: int
    lights: int
    samples: int
    seconds: float
    bytes: int
    available: int
    cached: bool = False

    @property
    def verdict(self) -> str:
        """"refuse" (does not fit), "confirm" (long or large: ask first) or "ok"."""
        if self.bytes > REFUSE_MEMORY * self.available:
            return "refuse"
        if self.seconds > CONFIRM_SECONDS or self.bytes > CONFIRM_MEMORY * self.available:
            return "confirm"
        return "ok"

    def message(self) -> str:
        what = (f"a scene of {self.vertices:,} vertices at {self.lights} lights needs about "
                f"{_size(self.bytes)} of memory")
        when = ("; its transfer is cached" if self.cached
                else f" and {_duration(self.seconds)} to precompute")
        free = f"; this machine has {_size(self.available)} free"
        if self.verdict == "refuse":
            return (what + when + free + ": refused (use fewer vertices or lights, or close "
                    "other programs)")
        if self.verdict == "confirm":
            return what + when + free + ": confirm to go ahead"
        return what + when + free

    def as_json(self) -> dict[str, Any]:
        return {"vertices": self.vertices, "faces": self.faces, "lights": self.lights,
                "samples": self.samples, "seconds": round(self.seconds, 1),
                "bytes": self.bytes, "available": self.available, "cached": self.cached,
                "verdict": self.verdict}


def scene_bytes(vertices: int, faces: int, lights: int) -> int:
    return int(PER_VERTEX_LIGHT * vertices * lights + PER_VERTEX * vertices
               + PER_FACE * faces + FIXED)


def estimate(vertices: int, faces: int, lights: int, samples: int, *, cached: bool = False,
             available: int | None = None) -> Estimate:
    """The estimate for a scene of that size (``cached``: its transfer is in the cache, so
    only loading and packing remain)."""
    rays = 0 if cached else vertices * samples * RAYS_PER_SAMPLE
    # a cached scene is only loaded and packed: rated like the same scene uncached, less
    # its rays (slow rates for it could rate it above an uncached one)
    quick = rays <= SMALL_RAYS and vertices * lights <= SMALL_RAYS
    per_ray, per_entry = SLOW_RATES if quick else measured_rates(lights, samples)
    seconds = rays * per_ray + vertices * lights * per_entry
    memory = scene_bytes(vertices, faces, lights)
    if cached:
        memory -= 2 * vertices * lights  # no cache write
    return Estimate(vertices, faces, lights, samples, seconds, memory,
                    available_memory() if available is None else available, cached)


_RATES: dict[tuple[int, int], tuple[float, float]] = {}
_RATES_LOCK = threading.Lock()


def measured_rates(lights: int, samples: int) -> tuple[float, float]:
    """(seconds per ray of the whole precompute, seconds per vertex and light of the scene
    frame), measured on a 2,562-vertex sphere the first time they are needed (~1 s)."""
    key = (lights, samples)
    with _RATES_LOCK:
        if key not in _RATES:
            _RATES[key] = _measure(lights, samples)
        return _RATES[key]


def _measure(lights: int, samples: int) -> tuple[float, float]:
    import trimesh

    from envpaint.design import Design
    from envpaint.materials.brdf import Lambert
    from envpaint.maths.srbf import SRBFBasis
    from envpaint.precompute.diffuse import visibility_and_transfer
    from envpaint.scene import Scene, SceneObject
    from envpaint.transfer import SceneTransfer
    from envpaint.viewport.payload import scene_payload

    sphere = trimesh.creation.icosphere(subdivisions=4)
    scene = Scene((SceneObject.from_mesh("calibration", sphere, Lambert((0.5, 0.5, 0.5))),))
    basis = SRBFBasis.icosahedral(lights)
    t0 = time.perf_counter()
    diffuse, blocked = visibility_and_transfer(scene, basis, samples=samples, chunk=1024)
    t1 = time.perf_counter()
    transfer = SceneTransfer(scene, basis, diffuse, [None], blocked=blocked, samples=samples)
    scene_payload(Design(scene, transfer=transfer, samples=samples))
    t2 = time.perf_counter()
    rays = scene.n_vertices * samples * RAYS_PER_SAMPLE
    return (t1 - t0) / rays, (t2 - t1) / (scene.n_vertices * lights)


def header_counts(data: bytes, ending: str) -> tuple[int, int] | None:
    """(vertices, faces) declared by a PLY header or a binary STL, without decoding the
    mesh; None for other files (they are counted after loading)."""
    if ending == ".ply" and data.startswith(b"ply"):
        end = data.find(b"end_header", 0, 65536)
        if end < 0:
            return None
        counts = {}
        for line in data[:end].decode("ascii", "replace").splitlines():
            words = line.split()
            if len(words) == 3 and words[0] == "element" and words[2].isdigit():
                counts[words[1]] = int(words[2])
        if "vertex" in counts:
            return counts["vertex"], counts.get("face", 0)
    if ending == ".stl" and len(data) >= 84 and not data[:5].lower().startswith(b"solid"):
        (triangles,) = struct.unpack_from("<I", data, 80)
        if 84 + 50 * triangles == len(data):
            return max(triangles // 2, 3), triangles  # welded: about half as many vertices
    return None


def _size(n: int) -> str:
    return f"{n / 1e9:.1f} GB" if n >= 1e9 else f"{n / 1e6:.0f} MB"


def _duration(s: float) -> str:
    if s < 90:
        return f"{max(s, 1):.0f} s"
    if s < 5400:
        return f"{s / 60:.0f} min"
    return f"{s / 3600:.1f} h"


__all__ = ["Estimate", "available_memory", "estimate", "header_counts", "measured_rates",
           "scene_bytes"]
