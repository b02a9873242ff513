"""Mitsuba 3 as an independent reference renderer for envpaint's forward render.

docs/solver.md, "How we know it is right": render the same meshes, materials and exported
environment map with Mitsuba's ``direct`` integrator (direct light with visibility, like
envpaint's transfer) and read its radiance at chosen vertices by tracing rays from the eye side.

- ``mitsuba_scene`` builds a loaded ``mi.Scene`` from an envpaint ``Scene`` and a lat-long
  raster (H, W, 3) in envpaint's export layout. Each object is a ``mi.Mesh`` made from our
  world-space vertices, faces and per-vertex normals, so Mitsuba shades with our normals.
- ``probe_rays`` gives, per vertex, a ray from just outside the surface (on the line to the
  eye) towards a point slightly inside an incident face, at barycentrics (0.98, 0.01, 0.01):
  rays aimed exactly at a vertex slip through the crack between triangles.
- ``trace_radiance`` averages many ``integrator.sample`` calls per ray in wavefronts (llvm
  variant) with a stratified sampler, and returns the standard error of each mean.

Import this module only after ``import mitsuba`` succeeded (the tests use importorskip).
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import mitsuba as mi
import numpy as np
from numpy.typing import NDArray

from envpaint.materials.brdf import GGX, Lambert, Material
from envpaint.scene import Scene, SceneObject

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

#: variants tried in order; llvm runs rays in wavefronts, scalar one ray at a time (slow)
VARIANTS = ("llvm_ad_rgb", "scalar_rgb")


def set_variant() -> str:
    """Select the first available Mitsuba variant of ``VARIANTS`` and return its name."""
    for name in VARIANTS:
        if name in mi.variants():
            try:
                mi.set_variant(name)
                return name
            except (ImportError, RuntimeError):  # e.g. libLLVM missing
                continue
    raise RuntimeError(f"none of the Mitsuba variants {VARIANTS} is available")


def is_vectorised() -> bool:
    return mi.variant() is not None and not mi.variant().startswith("scalar")


# -- materials -----------------------------------------------------------------------------
def mitsuba_bsdf(material: Material) -> dict:
    """The Mitsuba BSDF dict that equals an envpaint material exactly.

    - ``Lambert(albedo)`` is ``diffuse`` with the same RGB reflectance.
    - ``GGX(kind="metal", specular=(1, 1, 1))`` is ``roughconductor`` with the GGX
      distribution, the same ``alpha``, and ``material: 'none'`` (a perfect conductor, F = 1,
      which is what Schlick's Fresnel gives for F0 = 1). Mitsuba's microfacet shadowing is
      the separable Smith G1(wi) G1(wo), as in envpaint.

    - ``RoughPlastic`` and ``Principled`` (materials/plastic.py) are Mitsuba's ``roughplastic``
      and ``principled`` with the same parameters.

    Anything else has no exact Mitsuba counterpart (Schlick Fresnel with F0 < 1, envpaint's
    linear coat over a Lambertian base) and raises ValueError.
    """
    from envpaint.materials.plastic import Principled, RoughPlastic

    rgb = lambda c: {"type": "rgb", "value": [float(x) for x in c]}  # noqa: E731
    if isinstance(material, RoughPlastic):
        return {"type": "roughplastic", "distribution": "ggx", "alpha": material.alpha,
                "int_ior": material.int_ior, "ext_ior": material.ext_ior,
                "diffuse_reflectance": rgb(material.diffuse_reflectance),
                "specular_reflectance": rgb(material.specular_reflectance),
                "nonlinear": material.nonlinear}
    if isinstance(material, Principled):
        return {"type": "principled", "base_color": rgb(material.base_color),
                "metallic": material.metallic, "roughness": material.roughness,
                "specular": material.specular}
    if isinstance(material, Lambert) or type(material) is Material:
        return {"type": "diffuse",
                "reflectance": {"type": "rgb", "value": [float(a) for a in material.albedo]}}
    if isinstance(material, GGX) and material.kind == "metal":
        if not np.allclose(material.f0, 1.0):
            raise ValueError(f"no exact Mitsuba counterpart for a GGX metal with F0 = "
                             f"{tuple(material.f0)} (Schlick); only F0 = 1 is supported")
        return {"type": "roughconductor", "distribution": "ggx", "alpha": float(material.alpha),
                "material": "none"}
    raise ValueError(f"no exact Mitsuba counterpart for {material!r}")


# -- geometry ------------------------------------------------------------------------------
def mitsuba_mesh(obj: SceneObject) -> mi.Mesh:
    """A ``mi.Mesh`` with obj's world-space vertices, faces, per-vertex normals and BSDF."""
    props = mi.Properties()
    props["bsdf"] = mi.load_dict(mitsuba_bsdf(obj.material))
    mesh = mi.Mesh(obj.name, vertex_count=len(obj.vertices), face_count=len(obj.faces),
                   props=props, has_vertex_normals=True, has_vertex_texcoords=False)
    params = mi.traverse(mesh)

    def buffer(key: str, values: NDArray, dtype: type) -> None:
        # the buffers' own types: mi.Float in llvm, a dynamic array in scalar variants
        params[key] = type(params[key])(np.ascontiguousarray(values, dtype).ravel())

    buffer("vertex_positions", obj.vertices, np.float32)
    buffer("faces", obj.faces, np.uint32)
    # Updating positions and normals together keeps ours: Mitsuba recomputes vertex normals
    # only when the positions change without them.
    buffer("vertex_normals", obj.normals, np.float32)
    params.update()
    return mesh


def mesh_normals(mesh: mi.Mesh) -> F64:
    """The per-vertex normals (N, 3) a Mitsuba mesh shades with."""
    return np.array(mi.traverse(mesh)["vertex_normals"], dtype=np.float64).reshape(-1, 3)


def envmap_emitter(image: NDArray[np.floating]) -> dict:
    """The ``envmap`` emitter dict of a lat-long raster (H, W, 3), linear RGB."""
    img = np.ascontiguousarray(image, dtype=np.float32)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"expected an (H, W, 3) raster, got {img.shape}")
    return {"type": "envmap", "bitmap": mi.Bitmap(img)}


def emitter_radiance(emitter: mi.Emitter, dirs: F64) -> F64:
    """Radiance (m, 3) an emitter shows in world directions (m, 3): ``eval`` at wi = -d."""
    dirs = np.asarray(dirs, dtype=np.float64).reshape(-1, 3)
    if not is_vectorised():
        si = mi.SurfaceInteraction3f()
        out = []
        for d in dirs:
            si.wi = mi.Vector3f(*map(float, -d))
            out.append(np.array(emitter.eval(si), dtype=np.float64).ravel())
        return np.array(out)
    si = dr.zeros(mi.SurfaceInteraction3f, len(dirs))
    si.wi = mi.Vector3f(np.ascontiguousarray(-dirs.T, dtype=np.float32))
    return np.array(mi.Color3f(emitter.eval(si)), dtype=np.float64).T


def direct_integrator(*, emitter_samples: int = 4, bsdf_samples: int = 4) -> mi.Integrator:
    """Mitsuba's ``direct`` integrator: one bounce of direct light, with MIS."""
    return mi.load_dict({"type": "direct", "emitter_samples": emitter_samples,
                         "bsdf_samples": bsdf_samples})


def scene_dict(scene: Scene, image: NDArray[np.floating]) -> dict:
    """The ``mi.load_dict`` description of an envpaint scene lit by a lat-long raster."""
    out: dict = {"type": "scene"}
    for k, obj in enumerate(scene.objects):
        out[f"object{k}_{obj.name}"] = mitsuba_mesh(obj)
    out["environment"] = envmap_emitter(image)
    return out


def mitsuba_scene(scene: Scene, image: NDArray[np.floating]) -> mi.Scene:
    return mi.load_dict(scene_dict(scene, image))


# -- probe rays ----------------------------------------------------------------------------
@dataclass(frozen=True)
class ProbeRays:
    """One ray per vertex: origins, unit directions (m, 3) float64, world space.

    targets (m, 3) are the aimed-at points inside a face incident to each vertex, faces (m,)
    that face's global index, and offset the distance from origin to target.
    """

    origins: F64
    directions: F64
    targets: F64
    faces: I64
    offset: float


def incident_faces(scene: Scene, ids: I64, eye: F64) -> I64:
    """For each vertex, the incident face (global index) that faces ``eye`` the most."""
    faces, verts = scene.faces, scene.vertices
    fn = np.cross(verts[faces[:, 1]] - verts[faces[:, 0]], verts[faces[:, 2]] - verts[faces[:, 0]])
    fn /= np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-30)
    centres = verts[faces].mean(axis=1)
    to_eye = np.asarray(eye, dtype=np.float64) - centres
    facing = np.sum(fn * to_eye, axis=1) / np.linalg.norm(to_eye, axis=1)
    flat_f = np.repeat(np.arange(len(faces)), 3)
    flat_v = faces.ravel()
    order = np.lexsort((-facing[flat_f], flat_v))  # by vertex, best-facing first
    flat_v, flat_f = flat_v[order], flat_f[order]
    first = np.searchsorted(flat_v, ids)
    if np.any(first >= len(flat_v)) or np.any(flat_v[np.minimum(first, len(flat_v) - 1)] != ids):
        raise ValueError("some vertices belong to no face")
    return flat_f[first]


def probe_rays(scene: Scene, ids: I64, eye: F64, *, offset: float = 1e-3,
               bary: float = 0.98) -> ProbeRays:
    """Rays from ``target + offset * (eye - target) / |eye - target|`` towards the target.

    The target is in the eye-facing incident face of each vertex, at barycentrics
    (bary, (1 - bary) / 2, (1 - bary) / 2) with the vertex first.
    """
    ids = np.asarray(ids, dtype=np.int64)
    eye = np.asarray(eye, dtype=np.float64)
    face = incident_faces(scene, ids, eye)
    tri = scene.faces[face]
    others = np.where(tri == ids[:, None], -1, tri)
    others = np.sort(others, axis=1)[:, 1:]  # the two other corners
    verts = scene.vertices
    rest = (1.0 - bary) / 2.0
    targets = bary * verts[ids] + rest * (verts[others[:, 0]] + verts[others[:, 1]])
    to_eye = eye - targets
    to_eye /= np.linalg.norm(to_eye, axis=1, keepdims=True)
    return ProbeRays(targets + offset * to_eye, -to_eye, targets, face, offset)


def _ray(origins: F64, directions: F64) -> mi.RayDifferential3f:
    o = np.ascontiguousarray(origins.T, dtype=np.float32)
    d = np.ascontiguousarray(directions.T, dtype=np.float32)
    return mi.RayDifferential3f(mi.Ray3f(mi.Point3f(o), mi.Vector3f(d)))


def hit_distances(scene: mi.Scene, rays: ProbeRays) -> F64:
    """Distance (m,) from each origin to Mitsuba's first hit (inf where none)."""
    if not is_vectorised():
        out = []
        for o, d in zip(rays.origins, rays.directions, strict=True):
            si = scene.ray_intersect(mi.Ray3f(mi.Point3f(*map(float, o)),
                                              mi.Vector3f(*map(float, d))))
            out.append(float(si.t) if si.is_valid() else np.inf)
        return np.array(out)
    si = scene.ray_intersect(_ray(rays.origins, rays.directions))
    t = np.array(si.t, dtype=np.float64)
    return np.where(np.array(si.is_valid()), t, np.inf)


# -- radiance ------------------------------------------------------------------------------
def trace_radiance(scene: mi.Scene, integrator: mi.Integrator, rays: ProbeRays, *,
                   spp: int = 1024, repeats: int = 2, sampler: str = "multijitter",
                   lanes: int = 1 << 20, seed: int = 0) -> tuple[F64, F64]:
    """Mitsuba's radiance along each probe ray: the mean (m, 3) and its standard error (m, 3).

    Each ray is traced ``repeats`` x ``spp`` times; a trace is one ``integrator.sample``
    (for ``direct``: emitter_samples light samples plus bsdf_samples BSDF samples, MIS).
    Within a repeat the ``spp`` traces of a ray share one stratified sampler sequence, which
    is far less noisy than independent samples for these smooth integrands; the repeats use
    independent seeds, and the standard error comes from their spread.
    """
    if not is_vectorised():
        return _trace_scalar(scene, integrator, rays, spp=spp * repeats, seed=seed)
    m = len(rays.origins)
    per_batch = max(1, lanes // spp)  # rays per wavefront, each with all its spp traces
    means = np.zeros((repeats, m, 3))
    for r in range(repeats):
        for s in range(0, m, per_batch):
            o, d = rays.origins[s : s + per_batch], rays.directions[s : s + per_batch]
            k = len(o)
            smp = mi.load_dict({"type": sampler, "sample_count": spp})
            if smp.sample_count() != spp:  # multijitter wants a square, ldsampler a power of 2
                raise ValueError(f"{sampler} cannot take {spp} samples; try a power of 4")
            smp.set_samples_per_wavefront(spp)
            smp.seed(seed * 7919 + r * 104729 + s, k * spp)  # lanes: ray-major, spp each
            ray = _ray(np.repeat(o, spp, axis=0), np.repeat(d, spp, axis=0))
            spec, _, _ = integrator.sample(scene, smp, ray)
            value = np.array(mi.Color3f(spec), dtype=np.float64)  # (3, k * spp)
            means[r, s : s + k] = value.reshape(3, k, spp).mean(axis=2).T
    mean = means.mean(axis=0)
    if repeats < 2:
        return mean, np.full_like(mean, np.nan)
    return mean, means.std(axis=0, ddof=1) / np.sqrt(repeats)


def _trace_scalar(scene: mi.Scene, integrator: mi.Integrator, rays: ProbeRays, *,
                  spp: int, seed: int) -> tuple[F64, F64]:
    """One ray at a time with independent samples (scalar variants): slow, for fallback."""
    smp = mi.load_dict({"type": "independent"})
    mean = np.zeros((len(rays.origins), 3))
    err = np.zeros_like(mean)
    for k, (o, d) in enumerate(zip(rays.origins, rays.directions, strict=True)):
        smp.seed(seed * 7919 + k)
        ray = mi.RayDifferential3f(mi.Ray3f(mi.Point3f(*map(float, o)),
                                            mi.Vector3f(*map(float, d))))
        vals = np.array([list(integrator.sample(scene, smp, ray)[0]) for _ in range(spp)])
        mean[k] = vals.mean(axis=0)
        err[k] = vals.std(axis=0, ddof=1) / np.sqrt(spp)
    return mean, err
