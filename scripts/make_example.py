"""Rebuild envpaint/data/example.json: the bunny on its ground with a few painted strokes.

The colours are those one lighting gives (a warm sun low on the left, a blue fill from the
right, a dim sky), rounded to two decimals, so every stroke can be met: the example shows
a warm key, a cool fill, a highlight where the sun is mirrored and the bunny's shadow on
the floor (tests/test_attainment.py checks each is within 15% and that the shadow and the
highlight show). Stroke points are bunny/ground vertices chosen by their normals or taken
from the ground grid, so they lie on the surface.
"""

from dataclasses import replace
from pathlib import Path

import numpy as np

from envpaint.project import MaterialSpec, Project, StrokeSpec, save_project
from envpaint.scene import default_scene

EYE = (0.0, 1.2, 3.2)


def pick(scene, obj: int, normal, near) -> tuple[float, float, float]:
    """The vertex of object ``obj`` facing ``normal`` that is nearest to ``near``."""
    o = scene.objects[obj]
    ok = o.normals @ np.asarray(normal) > 0.85
    v = o.vertices[ok]
    return tuple(float(x) for x in v[np.argmin(np.linalg.norm(v - near, axis=1))])


def main() -> None:
    scene = default_scene()
    strokes = [
        StrokeSpec("warm-key", "diffuse", (0.63, 0.53, 0.46),
                   (pick(scene, 0, (-0.6, 0.6, 0.5), (-0.3, 0.7, 0.3)),), 0.12, EYE),
        StrokeSpec("cool-fill", "diffuse", (0.22, 0.23, 0.29),
                   (pick(scene, 0, (0.7, 0.2, 0.6), (0.35, 0.4, 0.3)),), 0.12, EYE),
        StrokeSpec("highlight", "specular", (0.89, 0.73, 0.58),
                   ((-0.0309, 0.3918, 0.3413),), 0.04, EYE),
        StrokeSpec("shadow", "diffuse", (0.21, 0.19, 0.2),
                   (pick(scene, 1, (0, 1, 0), (0.42, 0.0, 0.3)),), 0.15, EYE),
        StrokeSpec("floor", "diffuse", (0.74, 0.62, 0.53),
                   (pick(scene, 1, (0, 1, 0), (-1.2, 0.0, 1.2)),), 0.3, EYE),
    ]
    project = Project.default()
    objects = (replace(project.scene.objects[0],
                       material=MaterialSpec.ggx_dielectric(0.12, albedo=(0.8, 0.8, 0.8))),)
    project = replace(project, scene=replace(project.scene, objects=objects),
                      strokes=tuple(strokes))
    save_project(Path(__file__).parents[1] / "envpaint" / "data" / "example.json", project)


if __name__ == "__main__":
    main()
