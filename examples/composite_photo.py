"""Put a ball into a photo: pick colours from the photo, paint them, composite.

    python examples/composite_photo.py [OUT_DIR]

The "photo" is made here (OUT_DIR/plate.png: a sky over a warm ground, 480 x 320); use
your own by writing its name into the project's "composite" settings. The script writes a
project, OUT_DIR/design.json, with the ball on a shadow-catching ground, paints the ball's
top with the sky's colour and its underside with the ground's (picked from the photo, as
the designer's eyedropper does), and writes composite.png (8-bit sRGB), composite.exr
(linear) and env.exr, the environment map that lights the ball. Default OUT_DIR:
envpaint-example.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import trimesh

from envpaint.composite.plate import load_plate, pick_colour
from envpaint.composite.render import composite_project
from envpaint.composite.spec import load_composite_project
from envpaint.io.images import save_image

EYE = [0.0, 1.2, 3.2]


def make_photo(path: Path, width: int = 480, height: int = 320) -> Path:
    """A plate: a blue sky fading to white at the horizon, a warm ground below it."""
    row = np.linspace(0.0, 1.0, height)[:, None, None]
    sky = (1 - row / 0.45) * np.array([0.25, 0.45, 0.9]) + row / 0.45 * np.array([0.9, 0.9, 0.95])
    ground = np.array([0.55, 0.4, 0.25]) * (0.6 + 0.4 * row)
    image = np.where(row < 0.45, sky, ground) * np.ones((1, width, 1))
    save_image(path, image.astype(np.float32))
    return path


def write_project(folder: Path, sky: np.ndarray, ground: np.ndarray) -> Path:
    """design.json: a ball on a ground, two strokes, the photo as the plate."""
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.5)
    ball.apply_translation([0.0, 0.5, 0.0])
    ball.export(folder / "ball.ply")

    def stroke(name: str, colour: np.ndarray, point: list[float]) -> dict:
        return {"id": name, "brush": "diffuse", "color": colour.round(4).tolist(),
                "points": [point], "radius": 0.25, "eye": EYE}

    doc = {
        "format": "envpaint-project", "version": 1,
        "scene": {"objects": [{"name": "ball", "mesh": "ball.ply"}],
                  "ground": {"size": 4.0, "resolution": 41, "albedo": [0.8, 0.8, 0.8]}},
        "camera": {"eye": EYE, "target": [0.0, 0.45, 0.0], "fov_y": 40.0},
        "lighting": {"samples": 128},
        "strokes": [stroke("sky", sky, [0.0, 1.0, 0.05]),  # the ball's top
                    stroke("ground", ground, [0.0, 0.12, 0.33])],  # low on its front
        "composite": {"plate": "plate.png", "tilt": 10.0, "antialias": 1},
    }
    path = folder / "design.json"
    path.write_text(json.dumps(doc, indent=1))
    return path


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    photo = load_plate(make_photo(out / "plate.png"))
    sky, ground = pick_colour(photo, x=240, y=30, radius=3), pick_colour(photo, x=240, y=300)
    print(f"picked: sky {sky.round(3)}, ground {ground.round(3)}")

    project, spec = load_composite_project(write_project(out, sky, ground))
    result, design = composite_project(project, spec)
    save_image(out / "composite.png", result.image)
    save_image(out / "composite.exr", result.image)
    save_image(out / "env.exr", design.environment(512))
    print(f"composite {result.image.shape[1]}x{result.image.shape[0]}: "
          f"{result.object.mean():.1%} ball, {result.shadow.mean():.1%} shadow -> "
          f"{out / 'composite.png'}")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "envpaint-example"))
