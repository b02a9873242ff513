"""From a project file to a live Design and back: the glue the CLI, the composite and the
designer's documents share.

:func:`design_from_project` is the one builder of a Design from a project: load the scene,
let a caller look at it (``admit``), precompute or load the transfer from the cache, set
the prior and the rotation, add the placed lights, replay the strokes. :func:`scene_key`
says which projects can share a Design's transfer; :func:`project_with_design` writes a
Design back.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from envpaint.base.image import BaseMap
from envpaint.base.layer import base_projection
from envpaint.design import Design, constant_prior
from envpaint.errors import ProjectError
from envpaint.lights.placed import PlacedLight
from envpaint.materials.brdf import Lambert
from envpaint.materials.specs import material_from_spec
from envpaint.maths.solver import SolverSettings
from envpaint.maths.srbf import SRBFBasis
from envpaint.precompute.cache import ArrayCache
from envpaint.precompute.pipeline import Progress
from envpaint.project import LightSpec, Project, StrokeSpec, resolve_path
from envpaint.project.checks import light_of
from envpaint.render.camera import Camera
from envpaint.scene import Scene, ground_plane, load_gltf_objects, load_object
from envpaint.strokes import Stroke

Report = Callable[[str, float], None]
"""``report(stage, fraction in [0, 1])``, stage "scene", "transfer" or "strokes"; it may raise
to stop the build (the designer's cancel)."""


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
                  spec.radius, np.array(spec.eye), np.array(spec.rotation), spec.hidden,
                  spec.strength, spec.locked, spec.name, spec.orphaned)


def _vec3(a: np.ndarray) -> tuple[float, float, float]:
    return float(a[0]), float(a[1]), float(a[2])


def stroke_to_spec(stroke: Stroke) -> StrokeSpec:
    return StrokeSpec(stroke.id, stroke.brush, _vec3(stroke.color),
                      tuple(_vec3(p) for p in stroke.points), stroke.radius, _vec3(stroke.eye),
                      _vec3(stroke.rotation), stroke.hidden, stroke.strength, stroke.locked,
                      stroke.name, stroke.orphaned)


def placed_from_spec(spec: LightSpec) -> PlacedLight:
    """A project's light entry as the design holds it (environment frame)."""
    return PlacedLight(light_of(spec, spec.id), spec.name or "", spec.hidden,
                       bool(spec.match))


def light_to_spec(light_id: str, placed: PlacedLight) -> LightSpec:
    light = placed.light
    return LightSpec(light_id, placed.name or None, placed.hidden, light.shape,
                     light.centre, light.size, light.aspect, light.rotation, light.softness,
                     light.colour, light.intensity,
                     placed.match or None)


def scene_key(project: Project) -> tuple[Any, ...]:
    """What a Design's transfer depends on: two projects with the same key share one."""
    lit = project.lighting
    return project.scene, lit.basis, lit.samples, lit.bounces, lit.solver


def prior_coefficients(project: Project, basis: SRBFBasis,
                       allowed_roots: Iterable[Path] = ()) -> NDArray[np.float64]:
    """The project's prior (a constant colour, or an HDRI projected) on ``basis``: (n, 3)."""
    prior = project.lighting.prior
    base = base_map(project, allowed_roots)
    if base is not None:
        return base_projection(base, basis)
    return constant_prior(basis, tuple(prior.color or (0.5, 0.5, 0.5)))  # type: ignore[arg-type]


def base_map(project: Project, allowed_roots: Iterable[Path] = ()) -> BaseMap | None:
    """The project's HDRI prior at full resolution (None for a constant colour)."""
    prior = project.lighting.prior
    if prior.type != "hdri":
        return None
    path = resolve_path(project, prior.path or "", allowed_roots=allowed_roots)
    return BaseMap.load(path, prior.preset or "mitsuba")


def design_from_project(project: Project, *, cache: ArrayCache | None = None,
                        progress: Progress | None = None, report: Report | None = None,
                        allowed_roots: Iterable[Path] = (),
                        admit: Callable[[Scene], None] | None = None,
                        wait_for_tables: bool = True) -> Design:
    """Load the scene, precompute (or reuse the cache), set the prior, replay the strokes.
    ``wait_for_tables`` False: the replay does not wait for a fine glossy table being built
    (Design.wait_for_tables; the designer's).

    ``progress(done, total)`` counts the precompute's vertices (a terminal bar);
    ``report(stage, fraction)`` follows the stages, and may raise to stop the build;
    ``admit`` sees the loaded scene before its precompute and may refuse it (raise).
    """
    roots = tuple(allowed_roots)
    stage = report or (lambda _stage, _fraction: None)

    def on_transfer(done: int, total: int) -> None:
        stage("transfer", done / max(total, 1))
        if progress is not None:
            progress(done, total)

    stage("scene", 0.0)
    scene = scene_from_project(project, allowed_roots=roots)
    if admit is not None:
        admit(scene)
    stage("scene", 1.0)
    lit = project.lighting
    settings = SolverSettings(mode=lit.solver.mode, kappa=lit.solver.kappa,  # type: ignore[arg-type]
                              floor=lit.solver.floor)
    design = Design(scene, basis_size=lit.basis, samples=lit.samples, solver=settings,
                    cache=cache if cache is not None else ArrayCache(), progress=on_transfer,
                    bounces=lit.bounces, refine=lit.refine)
    design.wait_for_tables = wait_for_tables
    stage("transfer", 1.0)
    base = base_map(project, roots)
    if base is None:
        design.set_prior(prior_coefficients(project, design.basis, roots))
    else:
        design.set_base(base)
    design.set_rotation(np.array(lit.rotation))
    for light in lit.lights:  # fixed in the solve: before the strokes that solve around them
        placed = placed_from_spec(light)
        design.add_light(light.id, placed.light, name=placed.name, hidden=placed.hidden,
                         match=placed.match)
    for i, spec in enumerate(project.strokes):
        design.add_stroke(stroke_from_spec(spec))
        stage("strokes", (i + 1) / len(project.strokes))
    keep_matched(design, project)
    return design


def keep_matched(design: Design, project: Project) -> None:
    """Give the design's matched lights the radiance ``project`` holds for them, without a
    re-solve: a load, an undo or a dropped preview shows them exactly as saved (each solve
    starts from the radiance before it, so a replay of the strokes lands within about 1e-3
    of it, docs/solver.md)."""
    for spec in project.lighting.lights:
        placed = design.lights.get(spec.id)
        if placed is not None and placed.match and bool(spec.match):
            design.lights[spec.id] = placed_from_spec(spec)


def project_with_design(project: Project, design: Design) -> Project:
    """The project updated with the design's strokes, placed lights and rotation."""
    lights = tuple(light_to_spec(i, p) for i, p in design.lights.items())
    lighting = dataclasses.replace(project.lighting, rotation=_vec3(design.rotation),
                                   lights=lights)
    strokes = tuple(stroke_to_spec(s) for s in design.strokes.values())
    return dataclasses.replace(project, lighting=lighting, strokes=strokes)
