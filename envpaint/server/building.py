"""Building a document's Design: the checks before a precompute, then the precompute.

- ``check_paths``: every file a project names lies in its folder or an allowed one;
- ``admission``: a scene too large for the machine is refused, a long one needs a confirm;
- ``build_design``: load, admit, precompute (or load from the cache) with progress and
  cancel, then the prior and the strokes.

The editor (envpaint.server.editor) calls these on the session's worker thread.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from envpaint.design import Design, constant_prior, project_samples
from envpaint.errors import EnvpaintError, InputError, ProjectError
from envpaint.maths.solver import SolverSettings
from envpaint.maths.srbf import SRBFBasis
from envpaint.precompute.cache import ArrayCache, cache_key
from envpaint.project import Project, resolve_path
from envpaint.scene import Scene
from envpaint.server import limits
from envpaint.workflow import scene_from_project, stroke_from_spec

F64 = NDArray[np.float64]
Report = Callable[[str, float], None]
"""progress(stage, fraction in [0, 1])"""
Roots = tuple[Path, ...]
"""folders outside the project folder that its files may come from (serve --allow-folder)"""


class Cancelled(EnvpaintError):
    """A precompute stopped by precompute.cancel."""


class NeedsConfirmation(EnvpaintError):
    """A scene whose precompute is long or large: the user confirms it first."""

    def __init__(self, estimate: limits.Estimate) -> None:
        super().__init__(estimate.message())
        self.estimate = estimate



def scene_key(project: Project) -> tuple[Any, ...]:
    """What a Design's transfer depends on: two projects with the same key share one."""
    lit = project.lighting
    return project.scene, lit.basis, lit.samples, lit.solver


def check_paths(project: Project, roots: Roots = ()) -> None:
    """Refuse a project that names a file outside its folder and ``roots`` (ProjectError
    naming the project, the field and the way to allow it)."""
    fields = [(f"scene.objects[{i}].mesh", o.mesh) for i, o in enumerate(project.scene.objects)
              if not o.mesh.startswith("builtin:")]
    fields += [(f"scene.objects[{i}].material.path", o.material.path)
               for i, o in enumerate(project.scene.objects) if o.material.path]
    if project.lighting.prior.path:
        fields.append(("lighting.prior.path", project.lighting.prior.path))
    for where, text in fields:
        try:
            resolve_path(project, text, allowed_roots=roots)
        except ProjectError as exc:
            reason = str(exc).removeprefix(f"{exc.source}: ") if exc.source else str(exc)
            raise ProjectError(f"{where}: {reason}; files must lie inside the project folder "
                               "(or a folder given with envpaint serve --allow-folder)",
                               project.path) from None


def transfer_cached(scene: Scene, lights: int, samples: int, cache: ArrayCache | None) -> bool:
    """Whether the precompute would load this scene's transfer from the cache (the key is
    the one envpaint.precompute.pipeline.precompute uses)."""
    from envpaint.precompute.diffuse import RAY_OFFSET
    from envpaint.precompute.pipeline import TRANSFER_VERSION

    basis = SRBFBasis.icosahedral(lights)
    key = cache_key("diffuse", v=TRANSFER_VERSION, geometry=scene.geometry_hash,
                    centres=basis.centres.round(12).tolist(), sharpness=basis.sharpness,
                    samples=samples, offset=RAY_OFFSET)
    store = cache if cache is not None else ArrayCache()
    return store.path(key).is_file() and store.path(key + "-vis").is_file()


def admission(project: Project, *, confirmed: bool, cache: ArrayCache | None = None
              ) -> Callable[[Scene], None]:
    """A check of a loaded scene before its precompute: refuses one that does not fit in
    memory, and one that is long or large unless ``confirmed`` (NeedsConfirmation)."""
    lit = project.lighting

    def admit(scene: Scene) -> None:
        cached = transfer_cached(scene, lit.basis, lit.samples, cache)
        estimate = limits.estimate(scene.n_vertices, len(scene.faces), lit.basis,
                                   lit.samples, cached=cached)
        if estimate.verdict == "refuse":
            raise InputError(estimate.message(), project.path)
        if estimate.verdict == "confirm" and not confirmed:
            raise NeedsConfirmation(estimate)

    return admit


def prior_coefficients(project: Project, basis: SRBFBasis, roots: Roots = ()) -> F64:
    """The project's prior on the basis (as envpaint.workflow.design_from_project sets it)."""
    prior = project.lighting.prior
    if prior.type == "hdri":
        from envpaint.io.envmap import load_environment

        path = resolve_path(project, prior.path or "", allowed_roots=roots)
        dirs, solid, values = load_environment(path, prior.preset or "mitsuba")
        return project_samples(basis, dirs, solid, values)
    return constant_prior(basis, tuple(prior.color or (0.5, 0.5, 0.5)))  # type: ignore[arg-type]


def build_design(project: Project, *, progress: Report | None = None,
                 cancel: threading.Event | None = None, cache: ArrayCache | None = None,
                 roots: Roots = (), admit: Callable[[Scene], None] | None = None) -> Design:
    """A Design for the project (precompute or cache, prior, strokes), reporting progress
    and stopping with Cancelled when ``cancel`` is set. ``admit`` sees the loaded scene
    before its precompute and may refuse it. As envpaint.workflow.design_from_project,
    but the scene is loaded once, checked, then precomputed."""
    report = progress or (lambda _stage, _fraction: None)

    def check() -> None:
        if cancel is not None and cancel.is_set():
            raise Cancelled("precompute cancelled; the scene is unchanged")

    def on_transfer(done: int, total: int) -> None:
        check()
        report("transfer", done / max(total, 1))

    report("scene", 0.0)
    check_paths(project, roots)
    scene = scene_from_project(project, allowed_roots=roots)
    if admit is not None:
        admit(scene)
    check()
    lit = project.lighting
    settings = SolverSettings(mode=lit.solver.mode, kappa=lit.solver.kappa,  # type: ignore[arg-type]
                              floor=lit.solver.floor)
    design = Design(scene, basis_size=lit.basis, samples=lit.samples, solver=settings,
                    cache=cache if cache is not None else ArrayCache(), progress=on_transfer)
    check()
    design.set_prior(prior_coefficients(project, design.basis, roots))
    design.set_rotation(np.array(lit.rotation))
    for i, spec in enumerate(project.strokes):
        design.add_stroke(stroke_from_spec(spec))
        report("strokes", (i + 1) / len(project.strokes))
        check()
    return design


def project_names(folder: Path) -> list[str]:
    """Names (without .json) of the envpaint projects in a folder."""
    names = []
    for path in sorted(folder.glob("*.json")):
        if path.name.startswith(".") or path.is_symlink() or not path.is_file():
            continue
        try:
            with open(path, "rb") as f:
                head = f.read(512)
        except OSError:
            continue
        if b'"envpaint-project"' in head:
            names.append(path.stem)
    return names
