"""The differential composite: the designed object rendered into its photograph.

For each ray through the plate's pixels (``antialias``^2 per pixel, Embree primary rays
against the scene):

- it hits the object: the object's own radiance, per-vertex PRT interpolated barycentrically
  (the forward render of ``envpaint.render.camera``);
- it hits the ground (a shadow catcher): ``plate * with / without``, the ground's radiance
  with the object over its radiance alone, both interpolated from the vertices;
- it hits nothing: the plate.

A pixel all of whose rays see the plate, or ground that the object shadows nowhere (ratio
exactly 1), is the plate pixel itself, copied: outside the object and its shadow the
composite equals the photo bit for bit.
"""

from __future__ import annotations

import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from envpaint.composite.plate import load_plate
from envpaint.composite.shadow import GroundTransfer, ground_transfer, shadow_ratio
from envpaint.design import Design
from envpaint.errors import InputError, ProjectError
from envpaint.precompute.cache import ArrayCache
from envpaint.precompute.pipeline import Progress
from envpaint.project import CompositeSpec, Project, resolve_path
from envpaint.render.camera import Camera

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
RAYS_PER_BAND = 1 << 17


@dataclass(frozen=True, eq=False)
class Composite:
    """image (H, W, 3) float32 linear RGB; object (H, W): share of a pixel's rays on the
    object; shadow (H, W): some ray on ground the object shadows; plate_exact (H, W): the
    pixel is the plate's, copied."""

    image: F32
    object: F32
    shadow: NDArray[np.bool_]
    plate_exact: NDArray[np.bool_]
    camera: Camera


def plate_camera(spec: CompositeSpec, camera: Camera, width: int, height: int) -> Camera:
    """The camera that matches the photo: the project camera's eye, target and fov_y unless
    the settings give them, the pitch from ``tilt`` or ``horizon``, world +Y up, no roll,
    and the plate's resolution."""
    eye = np.array(spec.eye if spec.eye is not None else camera.eye, np.float64)
    target = np.array(spec.target if spec.target is not None else camera.target, np.float64)
    fov_y = float(spec.fov_y if spec.fov_y is not None else camera.fov_y)
    if not 0 < fov_y < 180:
        raise ProjectError(f"composite: fov_y must be between 0 and 180 degrees (got {fov_y:g})")
    view = target - eye
    distance = float(np.linalg.norm(view))
    level = math.hypot(view[0], view[2])
    if not level > 1e-9 * distance:
        raise ProjectError("composite: the camera looks straight up or down, so neither its "
                           "azimuth nor the horizon is defined; move eye or target")
    pitch = pitch_of(spec, fov_y)
    if pitch is not None:
        p = math.radians(pitch)
        forward = np.array([view[0] / level * math.cos(p), -math.sin(p),
                            view[2] / level * math.cos(p)])
        target = eye + distance * forward
    return Camera(_vec3(eye), _vec3(target), (0.0, 1.0, 0.0), fov_y, int(width), int(height))


def pitch_of(spec: CompositeSpec, fov_y: float) -> float | None:
    """Camera pitch in degrees below the horizontal from ``tilt`` or ``horizon``, else None.

    The horizon (the vanishing line of the ground) of a camera pitched down by p lies
    tan(p) / tan(fov_y / 2) half-heights above the image centre."""
    if spec.tilt is not None:
        return spec.tilt
    if spec.horizon is not None:
        half = math.tan(math.radians(fov_y) / 2)
        return math.degrees(math.atan((1 - 2 * spec.horizon) * half))
    return None


def render_composite(design: Design, camera: Camera, plate: NDArray, *,
                     shadow_catcher: bool = True, antialias: int = 1,
                     threads: int | None = None) -> Composite:
    """The composite of ``design`` seen by ``camera`` over ``plate`` (H, W, 3) linear RGB,
    which must be camera.height x camera.width."""
    plate = np.asarray(plate, dtype=np.float32)
    if plate.shape != (camera.height, camera.width, 3):
        raise InputError(f"composite: the plate is {plate.shape[1]}x{plate.shape[0]} but the "
                         f"camera renders {camera.width}x{camera.height}")
    if not (isinstance(antialias, int) and 1 <= antialias <= 16):
        raise InputError(f"composite: antialias must be an integer from 1 to 16 (got "
                         f"{antialias!r})")
    scene = design.scene
    lights = design.lighting
    vertex = _VertexRadiance(design, lights, np.asarray(camera.eye, np.float64))
    ground_face = np.array([o.ground for o in scene.objects])[scene.face_object]
    ground = None
    with_px = without_px = np.zeros((scene.n_vertices, 3))
    shadowed_vertex = np.zeros(scene.n_vertices, bool)
    if shadow_catcher:
        ground = ground_transfer(design.transfer)
        with_px, without_px, shadowed_vertex = _scatter(ground, lights, scene.n_vertices)
        fixed = design.fixed
        if fixed is not None:  # a base HDRI's detail: its sun's shadow is sharp on the ground
            ids, rho = ground.ids, ground.albedo / np.pi
            with_px[ids] += fixed.diffuse[ids]
            without_px[ids] += rho * fixed.unoccluded[ids]
    s = antialias
    fine = Camera(camera.eye, camera.target, camera.up, camera.fov_y, camera.width * s,
                  camera.height * s)
    rows_per_band = max(1, RAYS_PER_BAND // (fine.width * s))
    bands = [(r, min(r + rows_per_band, camera.height))
             for r in range(0, camera.height, rows_per_band)]
    image = np.empty_like(plate)
    coverage = np.zeros(plate.shape[:2], np.float32)
    shadow = np.zeros(plate.shape[:2], bool)
    exact = np.zeros(plate.shape[:2], bool)
    faces = scene.faces

    def band(rows: tuple[int, int]) -> None:
        r0, r1 = rows
        origins, dirs = band_rays(fine, r0 * s, r1 * s)
        hit = design.caster.first_hit(origins, dirs)
        prim = hit["primID"].astype(np.int64)
        u = hit["u"].astype(np.float64)[:, None]
        v = hit["v"].astype(np.float64)[:, None]
        found = prim >= 0
        on_ground = found & ground_face[np.where(found, prim, 0)]
        on_object = found & ~on_ground
        tri = faces[np.where(found, prim, 0)]
        px = np.repeat(np.repeat(plate[r0:r1], s, axis=0), s, axis=1).reshape(-1, 3)
        value = px.astype(np.float64)
        exact_ray = ~on_object
        if on_object.any():
            corners = tri[on_object]
            own = _interpolate(vertex.at(corners), corners, u[on_object], v[on_object])
            value[on_object] = np.maximum(own, 0.0)  # a photo holds no negative light
        shadow_ray = np.zeros(len(prim), bool)
        if shadow_catcher:
            shadow_ray = on_ground & shadowed_vertex[tri].any(axis=1)
            sel = shadow_ray
            ratio = shadow_ratio(_interpolate(with_px, tri[sel], u[sel], v[sel]),
                                 _interpolate(without_px, tri[sel], u[sel], v[sel]))
            value[sel] = value[sel] * ratio
            exact_ray &= ~shadow_ray
        shape = (r1 - r0, s, camera.width, s)
        per_pixel = _pool(value.reshape(*shape, 3), np.add) / (s * s)
        copy = _pool(exact_ray.reshape(shape), np.logical_and)
        image[r0:r1] = np.where(copy[..., None], plate[r0:r1], per_pixel.astype(np.float32))
        coverage[r0:r1] = _pool(on_object.reshape(shape).astype(np.float32), np.add) / (s * s)
        shadow[r0:r1] = _pool(shadow_ray.reshape(shape), np.logical_or)
        exact[r0:r1] = copy

    workers = threads or design.caster.threads or (os.cpu_count() or 1)
    with ThreadPoolExecutor(max(1, workers)) as pool:
        list(pool.map(band, bands))
    return Composite(image, coverage, shadow, exact, camera)


def plate_path(project: Project, spec: CompositeSpec) -> Path:
    """The plate's real path: relative to the project folder, never outside it."""
    try:
        return resolve_path(project, spec.plate)
    except ProjectError as exc:
        text = str(exc)
        if exc.source and text.startswith(exc.source + ": "):
            text = text[len(exc.source) + 2 :]
        raise ProjectError(f"composite.plate: {text}", exc.source) from None


def composite_project(project: Project, spec: CompositeSpec, *, design: Design | None = None,
                      cache: ArrayCache | None = None, progress: Progress | None = None,
                      antialias: int | None = None) -> tuple[Composite, Design]:
    """Load the plate, build (or reuse) the design, match the camera, composite."""
    from envpaint.workflow import camera_from_project, design_from_project

    if spec.shadow_catcher and project.scene.ground is None:
        raise ProjectError("composite.shadow_catcher: the scene has no ground to catch the "
                           "shadow (add scene.ground, or set shadow_catcher to false)",
                           project.path)
    plate = load_plate(plate_path(project, spec))
    if design is None:
        design = design_from_project(project, cache=cache, progress=progress)
    camera = plate_camera(spec, camera_from_project(project), plate.shape[1], plate.shape[0])
    result = render_composite(design, camera, plate, shadow_catcher=spec.shadow_catcher,
                              antialias=antialias or spec.antialias)
    return result, design


def band_rays(camera: Camera, row0: int, row1: int) -> tuple[F64, F64]:
    """Camera.rays() for pixel rows [row0, row1) only, with the same arithmetic."""
    right, up, forward = camera.basis()
    t = np.tan(np.radians(camera.fov_y) / 2)
    aspect = camera.width / camera.height
    x = ((np.arange(camera.width) + 0.5) / camera.width * 2 - 1) * t * aspect
    y = (1 - (np.arange(row0, row1) + 0.5) / camera.height * 2) * t
    d = forward + x[None, :, None] * right + y[:, None, None] * up
    d = d.reshape(-1, 3)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.broadcast_to(np.asarray(camera.eye, np.float64), d.shape), d


class _VertexRadiance:
    """Per-vertex outgoing radiance towards the eye, computed for the vertices the camera
    sees only (glossy transfer costs about 0.3 ms per vertex), once, from any thread.

    A vertex is always computed within the fixed block of ``BLOCK`` ids it belongs to: BLAS
    rounds a product differently for different batch shapes, so a value that depended on
    which band's thread asked first would make two renders of one design differ."""

    BLOCK = 64

    def __init__(self, design: Design, lights: F64, eye: F64) -> None:
        self._transfer, self._lights, self._eye = design.transfer, lights, eye
        self._fixed = design.fixed
        n = design.scene.n_vertices
        self._values = np.zeros((n, 3))
        self._done = np.zeros(n, bool)
        self._lock = threading.Lock()

    def at(self, corners: NDArray[np.int64]) -> F64:
        """The (N, 3) radiance array, filled in at least at ``corners``."""
        with self._lock:
            blocks = np.unique(np.asarray(corners) // self.BLOCK)
            blocks = blocks[~self._done[blocks * self.BLOCK]]
            n = len(self._done)
            for b in blocks.tolist():
                ids = np.arange(b * self.BLOCK, min((b + 1) * self.BLOCK, n))
                self._values[ids] = self._transfer.radiance(self._lights, self._eye, ids)
                if self._fixed is not None:
                    self._values[ids] += self._fixed.radiance(ids, self._eye)
                self._done[ids] = True
        return self._values


def _scatter(ground: GroundTransfer, lights: F64, n_vertices: int
             ) -> tuple[F64, F64, NDArray[np.bool_]]:
    """The ground's per-vertex radiance with and without the object, and its shadow mask,
    on the scene's global vertex ids (zero / False off the ground)."""
    with_object, without = ground.radiance(lights)
    w = np.zeros((n_vertices, 3))
    wo = np.zeros((n_vertices, 3))
    mask = np.zeros(n_vertices, bool)
    w[ground.ids], wo[ground.ids], mask[ground.ids] = with_object, without, ground.shadowed
    return w, wo, mask


def _pool(rays: NDArray, combine: np.ufunc) -> NDArray:
    """Combine the s x s rays of each pixel: (h, s, w, s, ...) -> (h, w, ...)."""
    s = rays.shape[1]
    out = rays[:, 0, :, 0].copy()
    for i in range(s):
        for j in range(s):
            if i or j:
                combine(out, rays[:, i, :, j], out=out)
    return out


def _interpolate(values: F64, tri: NDArray[np.int64], u: F64, v: F64) -> F64:
    """Barycentric blend, as ``render_image`` does it."""
    return (1 - u - v) * values[tri[:, 0]] + u * values[tri[:, 1]] + v * values[tri[:, 2]]


def _vec3(a: NDArray) -> tuple[float, float, float]:
    return float(a[0]), float(a[1]), float(a[2])
