"""The project camera's view of a design: the image ``envpaint render`` writes."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from envpaint.design import Design
from envpaint.project import Project
from envpaint.render.camera import Camera, render_image

F64 = NDArray[np.float64]


def render_project(project: Project, design: Design, *, environment: NDArray | None = None,
                   env_preset: str = "mitsuba", camera: Camera | None = None) -> F64:
    """Linear RGB (H, W, 3) of the design from the project's camera, background = environment.

    environment : optional lat-long image to light with instead of the design's lights; it is
    projected onto the design's basis first, so the render stays per-vertex PRT.
    """
    from envpaint.workflow import camera_from_project

    camera = camera or camera_from_project(project)
    if environment is not None:
        from envpaint.design import project_samples
        from envpaint.io.envmap import environment_samples, sample_preset

        dirs, solid, values = environment_samples(np.asarray(environment), env_preset)
        lights = project_samples(design.basis, dirs, solid, values)
        background = lambda d: sample_preset(environment, env_preset, d)  # noqa: E731
        colour = design.transfer.radiance(lights, np.asarray(camera.eye))
    else:
        background = design.environment_at
        colour = design.radiance(np.asarray(camera.eye))
    return render_image(camera, design.caster, design.scene.faces, colour, background)
