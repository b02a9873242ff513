"""Reading a project for compositing: the project and its ``"composite"`` settings.

    "composite": {
      "plate": "photos/street.jpg",     # the background photo, relative to the project folder
      "fov_y": 40.0,                    # vertical field of view of the photo, degrees
      "tilt": 12.0,                     # camera pitch, degrees down (or "horizon": 0.35)
      "eye": [0, 1.2, 3.2], "target": [0, 0.45, 0],
      "shadow_catcher": true,           # the ground darkens the photo where the object shadows it
      "antialias": 2                    # 2 x 2 rays per pixel
    }

Only ``plate`` is required; ``fov_y``, ``eye`` and ``target`` default to the project's camera,
and the render resolution is always the plate's. ``tilt`` and ``horizon`` are two ways of
giving the camera pitch (at most one); without either, the pitch is the one of eye -> target.
The settings are part of the project model (``envpaint.project.CompositeSpec``), parsed and
checked with the rest of the file.
"""

from __future__ import annotations

import os
from pathlib import Path

from envpaint.errors import ProjectError
from envpaint.project import CompositeSpec, Project, load_project


def load_composite_project(path: str | os.PathLike[str]) -> tuple[Project, CompositeSpec]:
    """The project at ``path`` and its composite settings.

    Raises ProjectError if the file is not a valid project or has no ``"composite"``.
    """
    project = load_project(path)
    if project.composite is None:
        raise ProjectError('composite: missing: add a "composite" object with at least '
                           '"plate" (see docs/compositing.md)', Path(path))
    return project, project.composite


def composite_settings(path: str | os.PathLike[str]) -> CompositeSpec | None:
    """The ``"composite"`` settings of a project file (None if it has none)."""
    return load_project(path).composite
