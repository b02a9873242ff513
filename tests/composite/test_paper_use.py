"""The paper's use (section 5.1, Fig. 10): paint the bunny with colours picked from the photo
until it sits in the photo's light.

The "photo" is rendered: the ground with a grey ball on it (a light probe, as a real plate
might hold), lit by a warm key from the left and a dim blue sky, the sky behind. The artist
picks four colours off the ball with the eyedropper, where its normal points at the key, to
the right, up and at the camera, and paints each on the bunny where the bunny's normal points
the same way. After the solve:

- the painted vertices are nearer the picked colours (mean relative RGB error);
- the composite's bunny is nearer the bunny rendered in the photo's own light (the truth,
  which the solve never sees), and takes on the photo's warm tint.

The starting environment is the photo's sky colour, picked at the top of the plate.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from envpaint.composite.plate import pick_colour
from envpaint.composite.render import render_composite
from envpaint.design import Design, constant_prior
from envpaint.materials.brdf import Lambert
from envpaint.precompute.diffuse import RAY_OFFSET
from envpaint.render.camera import Camera, render_image
from envpaint.scene import Scene, SceneObject
from envpaint.strokes import Stroke
from tests.composite.conftest import KEY, key_lights

CAMERA = Camera(width=320, height=240)
EYE = np.asarray(CAMERA.eye)
BALL_CENTRE, BALL_RADIUS = np.array([-1.1, 0.0, -0.5]), 0.35
DIRECTIONS = {"key": KEY, "right": [0.7, 0.1, 0.7], "top": [0.0, 1.0, 0.2],
              "front": [0.2, 0.2, 0.96]}


def _unit(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v)


def _pixel(point):
    """(column, row) of a world point in CAMERA, pixel (i, j) centred at (i, j)."""
    right, up, forward = CAMERA.basis()
    rel = point - EYE
    t = np.tan(np.radians(CAMERA.fov_y) / 2)
    x = rel @ right / (rel @ forward) / (t * CAMERA.width / CAMERA.height)
    y = rel @ up / (rel @ forward) / t
    return (x + 1) / 2 * CAMERA.width - 0.5, (1 - y) / 2 * CAMERA.height - 0.5


@pytest.fixture(scope="module")
def photo(lambert_transfer, cache):
    """The plate, and the ball's centre: rendered under the true lights, with no bunny."""
    ground = next(o for o in lambert_transfer.scene.objects if o.ground)
    centre = BALL_CENTRE + np.array([0, ground.vertices[0, 1] + BALL_RADIUS, 0])
    ball = trimesh.creation.icosphere(subdivisions=4, radius=BALL_RADIUS)
    ball.apply_translation(centre)
    scene = Scene((SceneObject.from_mesh("probe", ball, Lambert((0.8, 0.8, 0.8))), ground))
    design = Design(scene, cache=cache)
    truth = key_lights(design.basis)
    plate = render_image(CAMERA, design.caster, scene.faces,
                         design.transfer.radiance(truth, EYE),
                         background=lambda d: design.basis.radiance(truth, d))
    return plate.astype(np.float32), centre, truth


def _strokes(design, plate, centre):
    """One stroke per direction: the colour picked off the ball, painted on the bunny."""
    scene = design.scene
    bunny = np.arange(scene.offsets[0], scene.offsets[1])
    p, n = scene.vertices[bunny], scene.normals[bunny]
    towards_eye = EYE - p
    towards_eye /= np.linalg.norm(towards_eye, axis=1, keepdims=True)
    seen = ~design.caster.occluded(p + RAY_OFFSET * scene.extent * n, towards_eye)
    strokes = []
    for name, d in DIRECTIONS.items():
        d = _unit(d)
        x, y = _pixel(centre + BALL_RADIUS * d)
        colour = pick_colour(plate, x, y, radius=1.5)
        score = np.where(seen & (np.sum(n * towards_eye, axis=1) > 0.2), n @ d, -np.inf)
        point = p[int(np.argmax(score))]
        strokes.append(Stroke(name, "diffuse", colour, [point], 0.06, EYE))
    return strokes


def _stroke_error(design, strokes):
    errors = []
    for s in strokes:
        ids, _ = design.constraints(s)
        colour = design.radiance(EYE, ids)
        errors.extend(np.linalg.norm(colour - s.color, axis=1) / np.linalg.norm(s.color))
    return float(np.mean(errors))


def _pixel_error(image, truth, mask):
    """Mean RGB distance to the truth over the mean truth (dark pixels do not dominate)."""
    a, b = image[mask].astype(np.float64), truth[mask]
    return float(np.linalg.norm(a - b, axis=1).mean() / np.linalg.norm(b, axis=1).mean())


def _tint(image, mask):
    """Red over blue of the object's pixels: 1 under grey light, above 1 when warm."""
    return float(image[mask][:, 0].mean() / image[mask][:, 2].mean())


def test_painting_with_colours_picked_from_the_photo(lambert_transfer, photo):
    plate, centre, truth = photo
    design = Design(lambert_transfer.scene, transfer=lambert_transfer)
    sky = pick_colour(plate, CAMERA.width / 2, 10, radius=8)  # the photo's sky, up top
    design.set_prior(constant_prior(design.basis, tuple(sky)))
    strokes = _strokes(design, plate, centre)
    picked = np.array([s.color for s in strokes])
    assert picked[0, 0] > 1.5 * picked[0, 2]  # the key side of the ball is warm
    # its right side, away from the key, is much cooler: blue sky, plus the warm ground's
    # bounce (red over blue 1.36 there with 3 bounces, 1.84 on the key side)
    tint = picked[:, 0] / picked[:, 2]
    assert tint[1] < 0.8 * tint[0]

    before = render_composite(design, CAMERA, plate)
    error_before = _stroke_error(design, strokes)
    for s in strokes:
        design.add_stroke(s)
    after = render_composite(design, CAMERA, plate)
    error_after = _stroke_error(design, strokes)

    real = render_image(CAMERA, design.caster, design.scene.faces,
                        design.transfer.radiance(truth, EYE))
    inside = (before.object == 1) & (after.object == 1)
    truth_before = _pixel_error(before.image, real, inside)
    truth_after = _pixel_error(after.image, real, inside)
    tint = [_tint(x, inside) for x in (before.image, after.image, real)]
    print(f"\nstrokes' mean relative error {error_before:.3f} -> {error_after:.3f}; "
          f"bunny pixels vs the bunny in the photo's light {truth_before:.3f} -> "
          f"{truth_after:.3f}; bunny red/blue {tint[0]:.2f} -> {tint[1]:.2f} "
          f"(in the photo's light {tint[2]:.2f})")
    assert error_after < 0.4 * error_before and error_after < 0.3
    assert truth_after < 0.6 * truth_before
    assert abs(tint[1] - tint[2]) < 0.25 * abs(tint[0] - tint[2])
    # the shadow follows the solved light: deeper after, and on the side away from the key
    shade_before = (before.image / plate)[before.shadow & (before.object == 0)].min()
    shade_after = (after.image / plate)[after.shadow & (after.object == 0)].min()
    assert shade_after < shade_before

