"""Paint two strokes on a ball and export the environment map that lights it that way.

    python examples/paint_and_export.py [OUT_DIR]

Writes OUT_DIR (default: envpaint-example) /env.exr and env.hdr, the solved lights as a
lat-long map for Blender, Mitsuba or three.js (mitsuba preset, +Y up), and preview.png, the
ball under them. The precompute is cached (~/.cache/envpaint, or $ENVPAINT_CACHE).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import trimesh

from envpaint.design import Design
from envpaint.export import save_environment
from envpaint.io.images import save_image
from envpaint.materials.brdf import Lambert
from envpaint.render.camera import Camera, render_image
from envpaint.scene import Scene, SceneObject, ground_plane
from envpaint.strokes import Stroke

CENTRE, RADIUS = np.array([0.0, 0.5, 0.0]), 0.5
EYE = np.array([0.0, 1.2, 3.2])  # the painter's eye; also the camera's default eye


def ball_scene() -> Scene:
    """A grey ball of radius 0.5 resting on a 4 x 4 grey ground."""
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=RADIUS)
    mesh.apply_translation(CENTRE)
    ball = SceneObject.from_mesh("ball", mesh, Lambert((0.8, 0.8, 0.8)))
    ground = ground_plane([ball], size=4.0, resolution=41, material=Lambert((0.8, 0.8, 0.8)))
    return Scene((ball, ground))


def on_ball(direction: tuple[float, float, float]) -> np.ndarray:
    """The point of the ball's surface in a direction from its centre."""
    d = np.asarray(direction, dtype=np.float64)
    return CENTRE + RADIUS * d / np.linalg.norm(d)


def preview(design: Design, width: int = 320, height: int = 240) -> np.ndarray:
    """The camera's view (linear RGB), the lights themselves as the background."""
    camera = Camera(eye=tuple(EYE), width=width, height=height)
    colour = design.radiance(EYE)
    return render_image(camera, design.caster, design.scene.faces, colour,
                        lambda dirs: design.basis.radiance(design.lighting, dirs))


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    design = Design(ball_scene(), samples=128)  # precomputes, or reads the cache
    key, fill = on_ball((-0.6, 0.7, 0.5)), on_ball((0.7, 0.1, 0.6))
    # a warm key on the upper left, a dim cool fill on the right: linear RGB
    design.add_stroke(Stroke("key", "diffuse", np.array([1.0, 0.6, 0.3]), key[None], 0.15, EYE))
    design.add_stroke(Stroke("fill", "diffuse", np.array([0.1, 0.15, 0.3]), fill[None], 0.15,
                             EYE))
    for point, name in ((key, "key"), (fill, "fill")):
        got = design.colour_at(design.nearest_vertex(point), EYE)
        print(f"{name}: painted {design.strokes[name].color}, lit {np.round(got, 3)}")
    for name in ("env.exr", "env.hdr"):
        print(f"environment map: {save_environment(out / name, design.environment(1024))}")
    save_image(out / "preview.png", preview(design))
    print(f"preview: {out / 'preview.png'}")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "envpaint-example"))
