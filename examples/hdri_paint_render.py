"""Start from an HDRI, paint one change onto the model, and render before and after.

    python examples/hdri_paint_render.py [OUT_DIR]

The script makes its own HDRI first (a blue sky with a low sun, OUT_DIR/sky.hdr, 256 x 128
in the mitsuba layout); give your own .exr/.hdr as a second argument instead. The design
starts as that sky projected onto the lights (the prior); a stroke then asks for a warm
colour on the ball's shadowed side, and the solver finds the lights that give it.
Writes before.png, after.png and env.exr (the painted sky) into OUT_DIR (default:
envpaint-example).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from envpaint.design import Design, project_samples
from envpaint.io.envmap import load_environment, preset_directions
from envpaint.io.images import save_image
from envpaint.strokes import Stroke

sys.path.insert(0, str(Path(__file__).resolve().parent))
from paint_and_export import EYE, ball_scene, on_ball, preview

SUN = np.array([0.8, 0.35, -0.5]) / np.linalg.norm([0.8, 0.35, -0.5])  # behind, to the right


def make_sky(path: Path, width: int = 256) -> Path:
    """A lat-long sky: blue above the horizon, dark ground below, a bright small sun."""
    dirs = preset_directions("mitsuba", width, width // 2)  # (H, W, 3), +Y up
    up = dirs[..., 1:2]
    sky = np.where(up > 0, 0.3 + 0.7 * up, 0.1) * np.array([0.35, 0.55, 1.0])
    sun = 40.0 * np.exp(400.0 * (dirs @ SUN - 1.0))[..., None] * np.array([1.0, 0.9, 0.7])
    save_image(path, (sky + sun).astype(np.float32))
    return path


def main(out: Path, hdri: Path | None = None) -> None:
    out.mkdir(parents=True, exist_ok=True)
    hdri = hdri or make_sky(out / "sky.hdr")
    design = Design(ball_scene(), samples=128)
    dirs, solid_angles, values = load_environment(hdri, "mitsuba")
    design.set_prior(project_samples(design.basis, dirs, solid_angles, values))
    save_image(out / "before.png", preview(design))

    shadowed = on_ball((-0.7, 0.2, 0.6))  # the ball's left, away from the sun
    vertex = design.nearest_vertex(shadowed)
    before = design.colour_at(vertex, EYE)
    warm = np.array([0.9, 0.5, 0.25])
    design.add_stroke(Stroke("warm", "diffuse", warm, shadowed[None], 0.2, EYE))
    after = design.colour_at(vertex, EYE)
    print(f"shadowed side: was {np.round(before, 3)}, painted {warm}, lit {np.round(after, 3)}")
    save_image(out / "after.png", preview(design))
    save_image(out / "env.exr", design.environment(512))
    print(f"wrote {out / 'before.png'}, {out / 'after.png'}, {out / 'env.exr'}")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "envpaint-example"),
         Path(sys.argv[2]) if len(sys.argv) > 2 else None)
