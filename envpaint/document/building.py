"""Building a document's Design in the designer: the checks before a precompute, then the
engine's one builder (envpaint.workflow.design_from_project) with progress and cancel.

- ``check_paths`` (envpaint.project.paths): every file a project names lies in its folder
  or an allowed one;
- ``admission``: a scene too large for the machine is refused, a long one needs a confirm;
- ``build_design``: check the paths, then build, reporting progress and stopping with
  Cancelled when asked.

The document calls these on the session's worker thread.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from envpaint.design import Design
from envpaint.document import limits
from envpaint.errors import EnvpaintError, InputError
from envpaint.maths.srbf import SRBFBasis
from envpaint.precompute.cache import ArrayCache
from envpaint.project import Project, check_paths
from envpaint.scene import Scene
from envpaint.workflow import Report, design_from_project, prior_coefficients, scene_key

F64 = NDArray[np.float64]
Roots = tuple[Path, ...]
"""folders outside the project folder that its files may come from (serve --allow-folder)"""


class Cancelled(EnvpaintError):
    """A precompute stopped by precompute.cancel."""


class NeedsConfirmation(EnvpaintError):
    """A scene whose precompute is long or large: the user confirms it first."""

    def __init__(self, estimate: limits.Estimate) -> None:
        super().__init__(estimate.message())
        self.estimate = estimate


def transfer_cached(scene: Scene, lights: int, samples: int, cache: ArrayCache | None) -> bool:
    """Whether the precompute would load this scene's transfer from the cache (the key is
    the one envpaint.precompute.pipeline.precompute uses)."""
    from envpaint.precompute.pipeline import TRANSFER_PARTS, transfer_key

    key = transfer_key(scene, SRBFBasis.icosahedral(lights), samples)
    store = cache if cache is not None else ArrayCache()
    return all(store.path(key + part).is_file() for part in TRANSFER_PARTS)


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


def build_design(project: Project, *, progress: Report | None = None,
                 cancel: threading.Event | None = None, cache: ArrayCache | None = None,
                 roots: Roots = (), admit: Callable[[Scene], None] | None = None) -> Design:
    """A Design for the project (envpaint.workflow.design_from_project) once its paths are
    checked, reporting progress and stopping with Cancelled when ``cancel`` is set.
    ``admit`` sees the loaded scene before its precompute and may refuse it."""

    def report(stage: str, fraction: float) -> None:
        if cancel is not None and cancel.is_set():
            raise Cancelled("precompute cancelled; the scene is unchanged")
        if progress is not None:
            progress(stage, fraction)

    check_paths(project, roots)
    return design_from_project(project, cache=cache, report=report, allowed_roots=roots,
                               admit=admit, wait_for_tables=False)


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


__all__ = [
    "Cancelled", "NeedsConfirmation", "Report", "Roots", "admission", "build_design",
    "check_paths", "prior_coefficients", "project_names", "scene_key", "transfer_cached",
]
