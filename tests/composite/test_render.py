"""The differential composite on the default bunny scene under a warm key light."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from envpaint.composite.output import write_composite
from envpaint.composite.render import band_rays, plate_camera, render_composite
from envpaint.design import Design
from envpaint.io.exr import load_exr
from envpaint.materials.brdf import GGX, Lambert
from envpaint.precompute.diffuse import visibility_and_transfer
from envpaint.project import CompositeSpec
from envpaint.render.camera import Camera, render_image
from envpaint.scene import Scene, SceneObject, ground_plane
from tests.composite.conftest import gradient_plate, key_lights, small_camera
from tests.tolerance import close, exact

CAMERA = small_camera()


@pytest.fixture(scope="module")
def plate():
    return gradient_plate(CAMERA.width, CAMERA.height)


@pytest.fixture(scope="module")
def result(key_design, plate):
    return render_composite(key_design, CAMERA, plate, antialias=1)


@pytest.fixture(scope="module")
def hits(key_design):
    """The camera's own centre rays, cast here: primID, u, v per pixel."""
    origins, dirs = CAMERA.rays()
    return key_design.caster.first_hit(origins, dirs)


def _classes(design, hits):
    """Per pixel: on the object; on ground the object shadows (some vertex of the triangle
    has a blocked direction); neither."""
    scene = design.scene
    prim = hits["primID"]
    found = prim >= 0
    ground_face = np.array([o.ground for o in scene.objects])[scene.face_object]
    on_ground = found & ground_face[np.maximum(prim, 0)]
    blocked = np.unpackbits(design.transfer.blocked, axis=1).any(axis=1)
    shadowed = on_ground & blocked[scene.faces[np.maximum(prim, 0)]].any(axis=1)
    shape = (CAMERA.height, CAMERA.width)
    return ((found & ~on_ground).reshape(shape), shadowed.reshape(shape),
            (on_ground & ~shadowed).reshape(shape))


def test_outside_object_and_shadow_is_the_plate_bit_for_bit(key_design, result, plate, hits,
                                                             tmp_path):
    on_object, shadowed, clear_ground = _classes(key_design, hits)
    outside = ~on_object & ~shadowed
    assert outside.mean() > 0.25  # the sky above the ground's far edge, at least
    path = tmp_path / "composite.exr"
    write_composite([path], result.image)
    stored = load_exr(path)
    assert np.array_equal(stored.view(np.uint32), result.image.view(np.uint32))
    assert np.array_equal(stored[outside].view(np.uint32), plate[outside].view(np.uint32))
    assert np.array_equal(result.plate_exact, outside)
    # and inside the shadow the photo is changed, visibly
    assert (np.abs(stored[shadowed] - plate[shadowed]) > 1e-3 * plate[shadowed]).mean() > 0.5
    # unshadowed ground, where it is in view, is the plate too (ratio exactly 1)
    assert np.array_equal(stored[clear_ground], plate[clear_ground])


def test_plate_kept_where_the_object_blocks_nothing(cache):
    """A small ball on a wide ground: far from it, no direction is blocked, and there the
    ground is the plate, bit for bit, while near it the photo is darkened."""
    ball = trimesh.creation.icosphere(subdivisions=2, radius=0.3)
    ball.apply_translation([0, 0.3, 0])
    obj = SceneObject.from_mesh("ball", ball, Lambert((0.8, 0.8, 0.8)))
    scene = Scene((obj, ground_plane([obj], size=16.0, resolution=41,
                                     material=Lambert((0.8, 0.8, 0.8)))))
    design = Design(scene, cache=cache)
    design.set_prior(key_lights(design.basis))
    cam = Camera(eye=(0.0, 3.0, 6.0), target=(0.0, 0.0, 0.0), fov_y=70.0, width=160,
                 height=120)
    plate = gradient_plate(cam.width, cam.height)
    out = render_composite(design, cam, plate, antialias=2)
    prim = design.caster.first_hit(*cam.rays())["primID"]
    blocked = np.unpackbits(design.transfer.blocked, axis=1).any(axis=1)
    ground = (prim >= 0) & (scene.face_object[np.maximum(prim, 0)] == 1)
    clear = ground & ~blocked[scene.faces[np.maximum(prim, 0)]].any(axis=1)
    clear = clear.reshape(cam.height, cam.width) & out.plate_exact
    assert clear.sum() > 500
    assert np.array_equal(out.image[clear], plate[clear])
    assert np.array_equal(out.image[out.plate_exact], plate[out.plate_exact])
    assert (out.image[out.shadow] < plate[out.shadow]).any()


def test_shadow_ratio_matches_a_hand_computation(key_design, result, plate, hits):
    """At a few shadowed pixels: D . L by hand at the triangle's vertices, with the object
    (the scene's D) and without (a precompute of the ground alone), blended with the ray's
    barycentrics; the plate times their ratio is the composite."""
    scene, lights = key_design.scene, key_design.lighting
    ground_index = next(k for k, o in enumerate(scene.objects) if o.ground)
    alone = Scene((scene.objects[ground_index],))
    d_alone, _ = visibility_and_transfer(alone, key_design.basis, samples=256)
    offset = scene.offsets[ground_index]
    _, shadowed, _ = _classes(key_design, hits)
    flat = shadowed.ravel()
    darkness = (result.image / plate).mean(axis=2).ravel()
    candidates = np.flatnonzero(flat)
    picks = candidates[np.argsort(darkness[candidates])[[0, 5, len(candidates) // 10,
                                                         len(candidates) // 2]]]
    checked = []
    for pixel in picks:
        tri = scene.faces[hits["primID"][pixel]]
        u, v = float(hits["u"][pixel]), float(hits["v"][pixel])
        bary = np.array([1 - u - v, u, v])
        with_object = bary @ (key_design.transfer.diffuse[tri].astype(np.float64) @ lights)
        without = bary @ (d_alone[tri - offset].astype(np.float64) @ lights)
        row, col = divmod(int(pixel), CAMERA.width)
        expected = plate[row, col] * (with_object / without)
        close(result.image[row, col], expected, rtol=2e-6)
        checked.append(with_object / without)
    ratios = np.array(checked)
    assert (ratios[:2] < 0.5).all()  # the darkest pixels really are in a shadow
    # with interreflection (the default bounces) the lit bunny bounces warm light onto the
    # ground beside it, more than it blocks there: the catcher brightens the photo, and the
    # ratio is not clipped at 1 (it was when the transfer held direct light only)
    assert key_design.bounces > 0
    brighter = result.image[shadowed] > plate[shadowed] * (1 + 1e-3)
    assert brighter.any(axis=1).mean() > 0.05, brighter.any(axis=1).mean()


def test_key_light_casts_the_shadow_away_from_the_light(key_design, result, plate, hits):
    """The key is on the left (-x), so the bunny's shadow falls on the ground to its right."""
    _, shadowed, _ = _classes(key_design, hits)
    dark = shadowed & ((result.image / plate).mean(axis=2) < 0.6)
    cols = np.nonzero(dark)[1]
    bunny_cols = np.nonzero(result.object > 0)[1]
    assert len(cols) > 50
    assert np.median(cols) > np.median(bunny_cols)


def test_object_pixels_are_the_forward_render(key_design, result):
    eye = np.asarray(CAMERA.eye)
    forward = render_image(CAMERA, key_design.caster, key_design.scene.faces,
                           key_design.transfer.radiance(key_design.lighting, eye))
    inside = result.object == 1
    assert inside.mean() > 0.05
    close(result.image[inside], forward[inside], rtol=1e-6, atol=1e-7)


def test_band_rays_are_the_camera_rays():
    cam = Camera(width=37, height=23, fov_y=55.0)
    origins, dirs = cam.rays()
    o, d = band_rays(cam, 5, 17)
    assert np.array_equal(d, dirs[5 * 37 : 17 * 37]) and np.array_equal(o, origins[: len(o)])


def test_antialiased_pixels_average_their_rays(key_design, plate):
    """With 2 x 2 rays, a pixel is the mean of the four pixels of the composite rendered at
    twice the size over the plate repeated 2 x 2 (wherever that mean is not the plate)."""
    fine_cam = Camera(CAMERA.eye, CAMERA.target, CAMERA.up, CAMERA.fov_y, CAMERA.width * 2,
                      CAMERA.height * 2)
    big_plate = np.repeat(np.repeat(plate, 2, axis=0), 2, axis=1)
    fine = render_composite(key_design, fine_cam, big_plate, antialias=1)
    coarse = render_composite(key_design, CAMERA, plate, antialias=2)
    mean = fine.image.reshape(CAMERA.height, 2, CAMERA.width, 2, 3).astype(np.float64)
    mean = mean.mean(axis=(1, 3))
    close(coarse.image, mean, rtol=1e-5, atol=1e-7)
    edge = (coarse.object > 0) & (coarse.object < 1)
    assert edge.sum() > 20  # the outline is blended


def test_no_shadow_catcher_draws_the_ground_as_plate(key_design, plate, result):
    out = render_composite(key_design, CAMERA, plate, shadow_catcher=False)
    off = out.object == 0
    assert np.array_equal(out.image[off], plate[off])
    on = out.object == 1
    assert np.array_equal(out.image[on], result.image[on])


def test_tilt_and_horizon_set_the_pitch():
    base = Camera(eye=(0.0, 1.0, 4.0), target=(0.0, 1.0, 0.0))
    level = plate_camera(CompositeSpec("p.png", tilt=0.0), base, 64, 48)
    assert np.allclose(level.basis()[2], [0, 0, -1])
    down = plate_camera(CompositeSpec("p.png", tilt=30.0, fov_y=50.0), base, 64, 48)
    assert np.allclose(down.basis()[2], [0, -0.5, -np.sqrt(3) / 2])
    assert down.fov_y == 50.0 and (down.width, down.height) == (64, 48)
    # horizon at 1/4 of the height from the top: rays through that row are horizontal
    cam = plate_camera(CompositeSpec("p.png", horizon=0.25, fov_y=40.0), base, 64, 400)
    _, dirs = cam.rays()
    row = dirs.reshape(400, 64, 3)[:, 32, 1]
    assert abs(np.interp(0.0, -row, np.arange(400) + 0.5) - 100.0) < 0.5
    # without tilt or horizon, the project's eye -> target
    keep = plate_camera(CompositeSpec("p.png"), Camera(target=(0.0, 0.45, 0.0)), 64, 48)
    assert np.allclose(keep.basis()[2], Camera().basis()[2])


def test_glossy_object_pixels_are_the_forward_render(cache):
    """View-dependent radiance, computed for the visible vertices only, is the same."""
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.5)
    ball.apply_translation([0, 0.5, 0])
    obj = SceneObject.from_mesh("ball", ball, GGX(alpha=0.3))
    scene = Scene((obj, ground_plane([obj], size=4.0, resolution=21,
                                     material=Lambert((0.8, 0.8, 0.8)))))
    design = Design(scene, cache=cache)
    design.set_prior(key_lights(design.basis))
    cam = Camera(width=120, height=90)
    plate = gradient_plate(cam.width, cam.height)
    out = render_composite(design, cam, plate, antialias=1)
    colour = design.transfer.radiance(design.lighting, np.asarray(cam.eye))
    forward = render_image(cam, design.caster, scene.faces, colour)
    inside = out.object == 1
    assert inside.sum() > 300
    close(out.image[inside], forward[inside], rtol=1e-6, atol=1e-7)
    assert np.ptp(forward[inside][:, 0]) > 0.1  # a highlight, not flat colour


def test_the_render_takes_the_plates_size_and_aspect(key_design):
    """A 16:9 plate: the image is its size, the vertical fov is kept, the horizontal widens."""
    spec = CompositeSpec("p.png", fov_y=30.0)
    cam = plate_camera(spec, CAMERA, 160, 90)
    out = render_composite(key_design, cam, gradient_plate(160, 90), antialias=1)
    assert out.image.shape == (90, 160, 3)
    _, dirs = cam.rays()
    dirs = dirs.reshape(90, 160, 3)
    right, up, forward = cam.basis()
    half_x = np.degrees(np.arctan((dirs[45, -1] @ right) / (dirs[45, -1] @ forward)))
    half_y = np.degrees(np.arctan((dirs[0, 80] @ up) / (dirs[0, 80] @ forward)))
    t = np.tan(np.radians(15.0))
    assert np.isclose(half_y, np.degrees(np.arctan(t * 89 / 90)))  # pixel centres
    assert np.isclose(half_x, np.degrees(np.arctan(t * 16 / 9 * 159 / 160)))


def test_vertex_radiance_does_not_depend_on_which_band_asked_first(glossy_transfer):
    """Bands ask for their vertices from several threads in any order; a vertex's value must
    not depend on the batch it was computed in (BLAS rounds batches of other shapes
    differently: 1650 of these 3000 values moved by up to 1.6e-7 before the fixed blocks)."""
    from envpaint.composite.render import _VertexRadiance

    design = Design(glossy_transfer.scene, transfer=glossy_transfer)
    lights = key_lights(design.basis)
    ids = np.arange(0, design.scene.n_vertices, 7)[:3000]
    at_once = _VertexRadiance(design, lights, CAMERA.eye).at(ids)[ids]
    pieces = _VertexRadiance(design, lights, CAMERA.eye)
    for chunk in np.array_split(np.random.default_rng(0).permutation(ids), 97):
        values = pieces.at(chunk)
    exact(values[ids], at_once)
