"""Compositing in the real page: load a photo as the plate, pick colours from it, paint with
them, export the composite and check it against the engine; bad photos change nothing.

One server and one page for the whole module (each test builds on the one before: SwiftShader
takes seconds per glossy pass, so the page is loaded once).
"""

from __future__ import annotations

import base64
import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from scipy import ndimage

from envpaint.composite.plate import load_plate, pick_colour
from envpaint.io.exr import parse_exr
from envpaint.io.images import to_srgb8
from tests.tolerance import close

from .conftest import (
    coeffs,
    drag,
    open_designer,
    radiance,
    screen,
    state,
    surface_point,
    wait_revision_above,
)
from .test_painting import _covered
from .ui import (
    canvas_box,
    choose_tool,
    drop_file,
    export_composite,
    load_plate_file,
    message_text,
    pick_on_plate,
    wait_view_current,
)
from .ui import testid as sel

pytestmark = pytest.mark.slow  # a few minutes of SwiftShader

W, H = 480, 320
RADIUS = 2  # the Photo panel's default pick radius
# plate pixels to pick: an orange card (upper left), the brown ground, the blue sky
ORANGE, GROUND, SKY = (50, 60), (240, 290), (420, 40)
# where each is painted, as the paper does: the orange on a side facing right, the ground's
# colour under the belly (normal down), the sky's on the back (normal up); the strokes are
# aimed at these world points
AIMS = [(0.3, 0.2, 0.1), (-0.3, 0.2, 0.1), (-0.1, 0.6, 0.1)]


def _plate_pixels(seed: int = 5) -> np.ndarray:
    """A 480 x 320 sRGB photo: a blue sky over a brown ground, an orange card and a green
    patch, with fine noise everywhere so that a pick one pixel off gives another colour."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:H, 0:W].astype(np.float64)
    sky = y < H * 0.45
    blue = np.stack([110 + 30 * y / H + 10 * x / W, 160 + 20 * y / H, 225 - 15 * x / W], -1)
    brown = np.stack([120 + 40 * (y / H), 95 + 25 * (y / H), 70 + 10 * x / W], -1)
    img = np.where(sky[..., None], blue, brown)
    img[30:95, 20:85] = (235, 140, 55)
    img[225:280, 400:465] = (95, 165, 70)  # a green patch
    img += rng.uniform(-14, 14, img.shape)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def _png(pixels: np.ndarray, mode: str = "RGB") -> bytes:
    out = io.BytesIO()
    Image.fromarray(pixels, mode).save(out, format="PNG")
    return out.getvalue()


def _huge_header_png() -> bytes:
    """A PNG whose IHDR claims 100000 x 100000 pixels (valid CRC), followed by a tiny body."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = struct.pack(">I", zlib.crc32(kind + data))
        return struct.pack(">I", len(data)) + kind + data + crc

    ihdr = struct.pack(">IIBBBBB", 100_000, 100_000, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr)
            + chunk(b"IDAT", zlib.compress(b"\x00" * 64)) + chunk(b"IEND", b""))


@pytest.fixture(scope="module")
def plate_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("photos") / "street.png"
    path.write_bytes(_png(_plate_pixels()))
    return path


@pytest.fixture(scope="module")
def page(browser, server):
    """The module's one page (the conftest's page fixture opens one per test)."""
    p = open_designer(browser, server.url)
    yield p
    p.close()


def _srgb_hex(linear) -> str:
    c = np.clip(np.asarray(linear, np.float64), 0, 1)
    srgb = np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)
    return "#" + "".join(f"{round(v * 255):02x}" for v in srgb)


def _project_pixel(cam: dict, point, box: dict) -> tuple[float, float]:
    """Client position of a world point through the state's matched camera (pinhole, +Y up)."""
    eye, target = np.array(cam["eye"]), np.array(cam["target"])
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    d = np.asarray(point, np.float64) - eye
    half = np.tan(np.radians(cam["fov_y"]) / 2)
    ndc_x = (d @ right) / ((d @ forward) * half * (box["width"] / box["height"]))
    ndc_y = (d @ up) / ((d @ forward) * half)
    return box["x"] + (ndc_x + 1) / 2 * box["width"], box["y"] + (1 - ndc_y) / 2 * box["height"]


# ------------------------------------------------------------------------------- tests

_MASKS: dict[str, np.ndarray] = {}  # the engine composite's pixel masks (test c) for test d


def test_a_photo_becomes_the_plate_with_its_aspect_and_matched_camera(page, server, plate_file):
    assert page.locator(sel("composite-export")).is_disabled()  # nothing to export yet
    revision = page.evaluate("window.envpaint.revision")
    load_plate_file(page, plate_file)
    wait_revision_above(page, revision)
    page.wait_for_function("window.envpaint.state.composite !== null")
    page.locator(sel("plate-thumbnail")).wait_for(state="visible")
    comp = state(page)["composite"]
    assert (comp["width"], comp["height"]) == (W, H)
    assert comp["settings"]["plate"].endswith("street.png")
    stored = server.project.parent / comp["settings"]["plate"]
    assert stored.read_bytes() == plate_file.read_bytes()
    assert page.locator(sel("backdrop")).input_value() == "photo"

    # the canvas takes the plate's aspect, within a pixel
    page.wait_for_function("a => { const r = document.querySelector('[data-testid="
                           "viewport-canvas]').getBoundingClientRect();"
                           " return Math.abs(r.width / a - r.height) <= 1; }", arg=W / H)
    box = canvas_box(page)
    assert abs(box["width"] * H / W - box["height"]) <= 1, box

    # the view is the state's matched camera: eye, target, and where world points land
    cam = comp["camera"]
    assert np.allclose(page.evaluate("window.envpaint.cameraEye()"), cam["eye"], atol=1e-5)
    assert np.allclose(page.evaluate("window.envpaint.cameraTarget()"), cam["target"], atol=1e-5)
    for p in [(0.0, 0.45, 0.1), (1.5, 0.0, -1.0), (-2.0, 0.0, 1.0), (0.3, 1.0, 0.0)]:
        assert np.allclose(screen(page, p), _project_pixel(cam, p, box), atol=1.0), p

    # the panel shows the matched camera's field of view
    fov = float(page.locator(sel("plate-fov")).input_value())
    assert fov == pytest.approx(cam["fov_y"], abs=0.01)


def test_b_picked_colours_paint_the_bunny_towards_them(page, server, plate_file):
    plate = load_plate(plate_file)
    picks, pixels = [], []
    for px, py in (ORANGE, GROUND):  # on the Photo panel's thumbnail
        pixel, colour = pick_on_plate(page, "plate-thumbnail", px, py, W, H)
        pixels.append(pixel)
        picks.append(colour)
    # the eyedropper on the backdrop: the sky above the bunny
    choose_tool(page, "eyedropper")
    pixel, colour = pick_on_plate(page, "viewport-canvas", *SKY, W, H)
    pixels.append(pixel)
    picks.append(colour)

    for (px, py), colour in zip(pixels, picks, strict=True):
        expected = pick_colour(plate, px, py, RADIUS)
        assert np.allclose(colour, expected, rtol=0, atol=1e-7), ((px, py), colour, expected)
    assert page.locator(sel("colour-hex")).input_value() == _srgb_hex(picks[-1])
    assert len({tuple(np.round(c, 3)) for c in picks}) == 3

    # three strokes, one per picked colour
    choose_tool(page, "diffuse")
    shading_before = radiance(page)
    for aim, colour in zip(AIMS, picks, strict=True):
        page.locator(sel("colour-hex")).fill(_srgb_hex(colour))
        page.locator(sel("colour-hex")).press("Enter")
        point = surface_point(page, server.project, aim)
        x, y = screen(page, point)
        revision = page.evaluate("window.envpaint.revision")
        drag(page, [(x + dx, y) for dx in np.linspace(-20, 20, 6)])
        wait_revision_above(page, revision)
    page.wait_for_function("window.envpaint.state.strokes.length === 3")
    wait_view_current(page)
    shading_after = radiance(page)

    # the measure: per stroke, the relative error of the covered vertices' weighted mean
    # radiance to the stroke's colour; averaged over the three strokes, before and after
    errors = []
    for spec in state(page)["strokes"]:
        ids, w = _covered(server, spec)
        assert len(ids) > 10
        target = np.array(spec["color"])
        means = [(w[:, None] * r[ids]).sum(0) / w.sum() for r in (shading_before, shading_after)]
        errors.append([np.linalg.norm(m - target) / np.linalg.norm(target) for m in means])
    before_err, after_err = np.mean(errors, axis=0)
    print(f"picked-colour strokes: mean relative error {before_err:.3f} -> {after_err:.3f}")
    # colours picked off another scene's photo need not agree with one lighting of the bunny:
    # each moves well towards its colour, and one still missed says why (issue 12). Measured
    # per stroke 0.67 -> 0.25, 0.53 -> 0.39, 0.45 -> 0.27 with the per-stroke solve.
    assert all(after < 0.8 * before for before, after in errors), errors
    assert after_err < 0.6 * before_err, errors
    for spec in state(page)["strokes"]:
        report = spec["attainment"]
        if report["status"] == "missed":
            assert report["conflicts"] or report["limits"] or report["advice"], report


def test_c_the_exported_composite_is_the_engines(page, server, plate_file, tmp_path):
    from envpaint.composite.render import composite_project
    from envpaint.composite.spec import load_composite_project
    from envpaint.export import environment_image

    wait_view_current(page)
    target = export_composite(page, tmp_path, fmt="zip")
    with zipfile.ZipFile(target) as z:
        names = sorted(z.namelist())
        stem = server.project.stem
        assert names == sorted(f"{stem}-{n}" for n in ("composite.png", "composite.exr",
                                                        "environment.exr"))
        png = np.asarray(Image.open(io.BytesIO(z.read(f"{stem}-composite.png"))).convert("RGB"))
        exr = parse_exr(z.read(f"{stem}-composite.exr"))
        env = parse_exr(z.read(f"{stem}-environment.exr"))
    assert png.shape == (H, W, 3) and exr.shape == (H, W, 3)

    # the engine's composite of the autosaved project. The server's live design and this
    # re-solve of the saved project sum the same float64 terms in orders that may differ
    # (threaded BLAS, incremental stroke sums), so a computed pixel may differ by rounding:
    # float32 output, ~1e-7 relative, bounded here at 1e-5; an 8-bit value may then flip by
    # one code where it sits on a rounding edge (at most 0.1 % of them). A wrong light, view
    # or exposure moves pixels by percents.
    project, spec = load_composite_project(server.project)
    result, design = composite_project(project, spec)
    _MASKS.update(object=result.object >= 1.0, shadow=result.shadow & (result.object == 0))
    close(exr, result.image, rtol=1e-5, atol=1e-7)
    codes = np.abs(png.astype(np.int16) - to_srgb8(result.image).astype(np.int16))
    assert codes.max() <= 1 and (codes > 0).mean() <= 1e-3, (codes.max(), (codes > 0).mean())
    # outside the object and its shadow: the plate itself
    plate = load_plate(plate_file)
    exact = result.plate_exact
    assert exact.mean() > 0.3, exact.mean()
    assert np.array_equal(exr[exact], plate[exact])
    assert result.object.mean() > 0.02 and result.shadow.mean() > 0.01
    # the environment that lit it
    assert env.shape == (1024, 2048, 3)
    reference = environment_image(design.basis, design.lighting, 2048, preset="mitsuba")
    assert np.allclose(env, reference, rtol=1e-5, atol=1e-6)


def test_d_the_viewport_in_plate_mode_agrees_with_the_exported_png(page, tmp_path):
    # lock the camera (also hides the horizon handle), then read the drawing buffer itself
    page.locator(sel("plate-lock")).check()
    page.wait_for_function("window.envpaint.cameraLocked() === true")
    wait_view_current(page)
    target = export_composite(page, tmp_path, fmt="png")
    if shot := os.environ.get("ENVPAINT_COMPOSITE_SCREENSHOT"):  # docs/designer-composite.png
        page.screenshot(path=shot)
    exported = np.asarray(Image.open(target).convert("RGB"), np.float64)
    assert exported.shape == (H, W, 3)
    frame = page.evaluate("window.envpaint.readPixels()")
    rgba = np.frombuffer(base64.b64decode(frame["rgba"]), np.uint8)
    shown = Image.fromarray(rgba.reshape(frame["height"], frame["width"], 4)[..., :3])
    assert abs(frame["width"] * H / W - frame["height"]) <= 1, frame["width"]
    view = np.asarray(shown.resize((W, H), Image.Resampling.BOX), np.float64)
    diff = np.abs(view - exported)
    mad = diff.mean()
    # inside the object and the shadow (away from their edges): the shading itself
    inner = {k: ndimage.binary_erosion(m, iterations=2) for k, m in _MASKS.items()}
    parts = {k: diff[m].mean() for k, m in inner.items()}
    print(f"viewport ({frame['width']} x {frame['height']}) vs exported composite: mean |sRGB "
          f"difference| {mad:.2f} / 255, 99th percentile {np.quantile(diff.max(-1), 0.99):.0f};"
          f" object {parts['object']:.2f} ({inner['object'].sum()} px), shadow"
          f" {parts['shadow']:.2f} ({inner['shadow'].sum()} px)")
    assert mad < 4.5, mad  # 3.1 measured (SwiftShader, a 914 x 609 canvas)
    assert inner["object"].sum() > 2000 and inner["shadow"].sum() > 2000
    assert parts["object"] < 1.5 and parts["shadow"] < 4.5, parts  # 0.60 and 3.16 measured
    page.locator(sel("plate-lock")).uncheck()


def test_e_bad_photos_get_a_message_and_change_nothing(page, server, plate_file):
    good = state(page)
    lights = coeffs(page)
    box = canvas_box(page)
    noise = np.random.default_rng(1).integers(0, 256, 3000, dtype=np.uint8)
    corrupt = b"\x89PNG\r\n\x1a\n" + bytes(noise)
    clear = np.dstack([_plate_pixels(), np.full((H, W), 255, np.uint8)])
    clear[100:140, 200:260, 3] = 0
    for name, payload in [("corrupt.png", corrupt), ("huge.png", _huge_header_png()),
                          ("transparent.png", _png(clear, "RGBA"))]:
        # dismiss the last message (a DOM click: it may be hiding itself right now)
        page.evaluate("document.querySelector('[data-testid=message-dismiss]')?.click()")
        page.locator(sel("plate-file")).set_input_files(
            files=[{"name": name, "mimeType": "image/png", "buffer": payload}])
        page.wait_for_function("n => document.querySelector('[data-testid=message]')"
                               ".textContent.includes(n)", arg=name)
        print(f"{name}: {message_text(page)}")
        page.wait_for_timeout(500)  # nothing may follow
        now = state(page)
        assert now["strokes"] == good["strokes"], name
        assert now["composite"] == good["composite"], name
        assert np.array_equal(coeffs(page), lights), name
        assert page.locator(sel("plate-thumbnail")).is_visible()
        assert page.locator(sel("backdrop")).input_value() == "photo"
        assert canvas_box(page) == box
    assert not list((server.project.parent / "plates").glob("corrupt*"))


def test_f_the_controls_edit_the_settings_a_reload_shows_the_plate_and_remove_drops_it(
        page, server):
    strokes = state(page)["strokes"]

    # the horizon handle sits on the matched camera's horizon; dragging it sets the tilt
    handle, box = page.locator(sel("horizon-handle")), canvas_box(page)
    handle.wait_for(state="visible")
    cam = state(page)["composite"]["camera"]
    d = np.subtract(cam["target"], cam["eye"])
    half = np.tan(np.radians(cam["fov_y"]) / 2)
    row = 0.5 - np.tan(np.arctan2(-d[1], np.hypot(d[0], d[2]))) / (2 * half)
    assert page.evaluate("window.envpaint.horizonRow()") == pytest.approx(row, abs=1e-6)
    line = handle.bounding_box()
    assert abs(line["y"] + line["height"] / 2 - (box["y"] + row * box["height"])) <= 1.5
    x = box["x"] + 0.7 * box["width"]
    revision = page.evaluate("window.envpaint.revision")
    drag(page, [(x, line["y"] + line["height"] / 2), (x, box["y"] + 0.40 * box["height"])])
    wait_revision_above(page, revision)
    tilt = state(page)["composite"]["settings"]["tilt"]
    px = 1 / box["height"]  # a CSS pixel of the drag, as a fraction of the canvas
    lo, hi = (np.degrees(np.arctan((1 - 2 * f) * half)) for f in (0.40 + px, 0.40 - px))
    assert lo <= tilt <= hi, (tilt, lo, hi)
    assert state(page)["strokes"] == strokes

    def settle(testid: str, value: str, check: str) -> None:
        revision = page.evaluate("window.envpaint.revision")
        field = page.locator(sel(testid))
        field.fill(value)
        field.press("Enter")
        wait_revision_above(page, revision)
        page.wait_for_function(f"(c => {check})(window.envpaint.state.composite)")

    settle("plate-fov", "30", "c.settings.fov_y === 30 && c.camera.fov_y === 30")
    page.wait_for_function("Math.abs(window.envpaint.camera().fov_y - 30) < 1e-6")
    settle("plate-tilt", "12", "c.settings.tilt === 12 && c.settings.horizon === undefined")
    cam = state(page)["composite"]["camera"]
    d = np.subtract(cam["target"], cam["eye"])
    assert np.degrees(np.arctan2(-d[1], np.hypot(d[0], d[2]))) == pytest.approx(12, abs=1e-6)
    page.wait_for_function("t => Math.hypot(...window.envpaint.cameraTarget()"
                           ".map((v, k) => v - t[k])) < 1e-5", arg=cam["target"])
    revision = page.evaluate("window.envpaint.revision")
    page.locator(sel("plate-shadow")).uncheck()
    wait_revision_above(page, revision)
    page.wait_for_function("(c => c.settings.shadow_catcher === false && !c.shadowCatcher)"
                           "(window.envpaint.state.composite)")
    assert state(page)["strokes"] == strokes  # composite.set is no design change

    # a reload fetches the plate again and shows it through the matched camera
    page.reload()
    page.wait_for_function("window.envpaint && window.envpaint.ready === true", timeout=180_000)
    page.locator(sel("plate-thumbnail")).wait_for(state="visible")
    page.wait_for_function("window.envpaint.plateMode()")
    assert page.locator(sel("backdrop")).input_value() == "photo"
    assert float(page.locator(sel("plate-tilt")).input_value()) == pytest.approx(12, abs=0.01)
    assert not page.locator(sel("plate-shadow")).is_checked()

    # a photo dropped on the page becomes the plate; the view takes its aspect
    square = _plate_pixels()[:, 80:400]
    revision = page.evaluate("window.envpaint.revision")
    drop_file(page, "square.png", _png(square), "image/png")
    wait_revision_above(page, revision)
    page.wait_for_function("(c => c.settings.plate.endsWith('square.png') && c.width === 320"
                           " && c.height === 320)(window.envpaint.state.composite)")
    page.wait_for_function("(r => Math.abs(r.width - r.height) <= 1)(window.envpaint.canvasRect())")
    # the panel's caption follows once the new plate's image has loaded
    page.wait_for_function("document.querySelector('[data-testid=plate-info]')"
                           ".textContent.endsWith('320 × 320')")
    _, colour = pick_on_plate(page, "plate-thumbnail", 100, 200, 320, 320)
    stored = server.project.parent / state(page)["composite"]["settings"]["plate"]
    assert np.allclose(colour, pick_colour(load_plate(stored), 100, 200, RADIUS), rtol=0, atol=1e-7)

    revision = page.evaluate("window.envpaint.revision")
    page.locator(sel("plate-remove")).click()
    wait_revision_above(page, revision)
    page.wait_for_function("window.envpaint.state.composite === null"
                           " && !window.envpaint.plateMode()")
    assert page.locator(sel("plate-thumbnail")).is_hidden()
    assert page.locator(sel("composite-export")).is_disabled()
    assert page.locator(sel("backdrop")).input_value() == "env"
    assert "composite" not in json.loads(server.project.read_text())
    assert state(page)["strokes"] == strokes
    # the Versions panel lists the kept versions these autosaves made
    page.wait_for_function("document.querySelectorAll('[data-testid=version-row]').length >= 5")
