"""From a project file to a live Design and back: the glue the CLI and the server share."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from envpaint.design import Design, constant_prior, project_samples
from envpaint.errors import ProjectError
from envpaint.materials.brdf import Lambert
from envpaint.materials.specs import material_from_spec
from envpaint.maths.solver import SolverSettings
from envpaint.precompute.cache import ArrayCache
from envpaint.precompute.pipeline import Progress
from envpaint.project import Project, StrokeSpec, resolve_path
from envpaint.render.camera import Camera
from envpaint.scene import Scene, ground_plane, load_gltf_objects, load_object
from envpaint.strokes import Stroke


def example_project_path() -> Path:
    return Path(__file__).parent / "data" / "example.json"


def scene_from_project(project: Project, *, allowed_roots: Iterable[Path] = ()) -> Scene:
    def resolve(relative: str) -> Path:
        return resolve_path(project, relative, allowed_roots=allowed_roots)

    objects = []
    for spec in project.scene.objects:
        mesh = spec.mesh if spec.mesh == "builtin:bunny" else str(resolve(spec.mesh))
        transform = None if spec.transform is None else np.array(spec.transform)
        if spec.material.type == "gltf":
            objects.extend(load_gltf_objects(spec.name, mesh, transform))
        else:
            material = material_from_spec(spec.material, resolve)
            objects.append(load_object(spec.name, mesh, material, transform))
    if not objects:
        raise ProjectError("scene.objects: a scene needs at least one object", project.path)
    g = project.scene.ground
    if g is not None:
        objects.append(ground_plane(objects, size=g.size, resolution=g.resolution,
                                    material=Lambert(tuple(g.albedo))))  # type: ignore[arg-type]
    return Scene(tuple(objects))


def camera_from_project(project: Project) -> Camera:
    c = project.camera
    return Camera(tuple(c.eye), tuple(c.target), tuple(c.up), c.fov_y, c.width, c.height)  # type: ignore[arg-type]


def stroke_from_spec(spec: StrokeSpec) -> Stroke:
    return Stroke(spec.id, spec.brush, np.array(spec.color), np.array(spec.points),  # type: ignore[arg-type]
                  spec.radius, np.array(spec.eye), np.array(spec.rotation), spec.hidden)


def _vec3(a: np.ndarray) -> tuple[float, float, float]:
    return float(a[0]), float(a[1]), float(a[2])


def stroke_to_spec(stroke: Stroke) -> StrokeSpec:
    return StrokeSpec(stroke.id, stroke.brush, _vec3(stroke.color),
                      tuple(_vec3(p) for p in stroke.points), stroke.radius, _vec3(stroke.eye),
                      _vec3(stroke.rotation), stroke.hidden)


def design_from_project(project: Project, *, cache: ArrayCache | None = None,
                        progress: Progress | None = None,
                        allowed_roots: Iterable[Path] = ()) -> Design:
    """Load the scene, precompute (or reuse the cache), set the prior, replay the strokes."""
    lit = project.lighting
    settings = SolverSettings(mode=lit.solver.mode, kappa=lit.solver.kappa,  # type: ignore[arg-type]
                              floor=lit.solver.floor)
    design = Design(scene_from_project(project, allowed_roots=allowed_roots),
                    basis_size=lit.basis, samples=lit.samples, solver=settings,
                    cache=cache if cache is not None else ArrayCache(), progress=progress)
    prior = lit.prior
    if prior.type == "hdri":
        from envpaint.io.envmap import load_environment

        path = resolve_path(project, prior.path or "", allowed_roots=allowed_roots)
        dirs, solid, values = load_environment(path, prior.preset or "mitsuba")
        design.set_prior(project_samples(design.basis, dirs, solid, values))
    else:
        design.set_prior(constant_prior(design.basis, tuple(prior.color or (0.5, 0.5, 0.5))))  # type: ignore[arg-type]
    for spec in project.strokes:
        design.add_stroke(stroke_from_spec(spec))
    design.set_rotation(np.array(lit.rotation))
    return design


def project_with_design(project: Project, design: Design) -> Project:
    """The project updated with the design's strokes and rotation."""
    lighting = dataclasses.replace(project.lighting,
                                   rotation=_vec3(design.rotation))
    strokes = tuple(stroke_to_spec(s) for s in design.strokes.values())
    return dataclasses.replace(project, lighting=lighting, strokes=strokes)
