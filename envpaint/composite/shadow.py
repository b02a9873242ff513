"""The shadow catcher: the ground's light transfer with the object and without it.

Differential rendering (Debevec 1998) darkens the photo's ground by the ratio of what the
ground receives with the synthetic object to what it receives without it:

    composite = plate * (D_with . L) / (D_without . L)          (per colour channel)

- ``D_with`` is the scene's precomputed diffuse transfer on the ground's vertices: the
  object's occlusion is in it, and with interreflection (``lighting.bounces``) the light the
  object bounces onto the ground too (``SceneTransfer.diffuse``).
- ``D_without`` is the ground alone. A flat ground has nothing above it, so its transfer is
  the unoccluded closed form C(n . xi_j) (``materials.tables.clamped_cosine``), the very
  term the precompute starts from before it subtracts what is blocked. A ground that is not
  flat is precomputed on its own instead.

Both sides are the full transport: the ground alone has nothing to bounce light off, so
its bounced transfer is its direct one. A vertex next to a lit object can receive more
than it loses (colour bleeding), and then the catcher brightens the photo there: the
ratio is the radiance with over without, not clipped at 1.

Where the object blocks no direction of a vertex (``SceneTransfer.blocked`` has no bit
set; a bounce only comes in along a blocked ray), the two transfers are the same thing;
the vertex's radiance with the object is then set to its radiance without it, so the ratio
there is exactly 1 and the photo is untouched bit for bit. The shadow's strength comes from
the solved lights L alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from envpaint.errors import InputError
from envpaint.materials.tables import clamped_cosine
from envpaint.maths.srbf import SRBFBasis
from envpaint.scene import Scene
from envpaint.transfer import SceneTransfer

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class GroundTransfer:
    """ids (m,): global ground vertex ids; with_object, without_object (m, n) float32;
    shadowed (m,): True where the object blocks some direction; albedo (3,) linear."""

    ids: I64
    with_object: F32
    without_object: F32
    shadowed: NDArray[np.bool_]
    albedo: F64

    def radiance(self, lights: F64) -> tuple[F64, F64]:
        """Outgoing radiance (m, 3) of the ground vertices under ``lights`` (n, 3), with the
        object and without it; equal (the same floats) where nothing is shadowed."""
        with_object = _lambert_radiance(self.with_object, lights, self.albedo)
        without = _lambert_radiance(self.without_object, lights, self.albedo)
        with_object[~self.shadowed] = without[~self.shadowed]
        return with_object, without


def ground_transfer(transfer: SceneTransfer) -> GroundTransfer:
    """The ground's two transfers, from a scene's precomputed transfer."""
    scene = transfer.scene
    ground = [k for k, o in enumerate(scene.objects) if o.ground]
    if not ground:
        raise InputError("composite: the scene has no ground to catch the shadow (add "
                         "scene.ground, or set composite.shadow_catcher to false)")
    albedos = []
    for k in ground:
        material = scene.objects[k].material
        if material.glossy or material.vertex_colours() is not None:
            raise InputError(f"composite: the ground {scene.objects[k].name!r} must be "
                             "Lambertian with one albedo to catch shadows")
        albedos.append(np.asarray(material.albedo, np.float64))
    if any(not np.array_equal(a, albedos[0]) for a in albedos):
        raise InputError("composite: every ground object must have the same albedo")
    ids = np.concatenate([np.arange(scene.offsets[k], scene.offsets[k + 1]) for k in ground])
    k_dirs = len(transfer.directions)
    shadowed = np.asarray(
        np.unpackbits(transfer.blocked[ids], axis=1, count=k_dirs).any(axis=1), dtype=bool)
    with_object = np.array(transfer.diffuse[ids], dtype=np.float32)
    without = ground_alone(transfer, ground)
    with_object[~shadowed] = without[~shadowed]  # the same transfer: no direction is blocked
    return GroundTransfer(ids.astype(np.int64), with_object, without, shadowed, albedos[0])


def ground_alone(transfer: SceneTransfer, ground: list[int]) -> F32:
    """D (m, n) float32 of the ground objects with nothing else in the scene."""
    scene = transfer.scene
    normals = np.concatenate([scene.objects[k].normals for k in ground])
    if np.all(normals == normals[0]) and _flat(scene, ground, normals[0]):
        return unoccluded_transfer(transfer.basis, normals)
    from envpaint.precompute.diffuse import diffuse_transfer

    alone = Scene(tuple(scene.objects[k] for k in ground))
    return diffuse_transfer(alone, transfer.basis, samples=len(transfer.directions) // 2)


def unoccluded_transfer(basis: SRBFBasis, normals: F64) -> F32:
    """C(n . xi_j) (m, n) float32: the diffuse transfer of a vertex that nothing occludes,
    computed as the precompute computes it before subtracting what is blocked."""
    exact = clamped_cosine(basis.sharpness, np.asarray(normals) @ basis.centres.T)
    return np.maximum(exact, 0.0).astype(np.float32)


def shadow_ratio(with_object: F64, without: F64) -> F64:
    """with / without, at least 0; 1 where the ground receives no light at all.

    Above 1 where the object bounces more light onto the ground than it blocks (D_with
    holds the interreflection); below 0, which negative lights of the paper's
    unconstrained solve could give, is clipped: a photo holds no negative light."""
    lit = without > 0
    ratio = np.ones_like(without)
    np.divide(with_object, without, out=ratio, where=lit)
    return np.maximum(ratio, 0.0, out=ratio)


def _lambert_radiance(d: F32, lights: F64, albedo: F64) -> F64:
    return (d.astype(np.float64) @ np.asarray(lights, np.float64)) * (albedo / np.pi)


def _flat(scene: Scene, ground: list[int], normal: F64) -> bool:
    points = np.concatenate([scene.objects[k].vertices for k in ground])
    heights = points @ normal
    return bool(np.ptp(heights) <= 1e-9 * max(1.0, float(np.abs(heights).max())))
