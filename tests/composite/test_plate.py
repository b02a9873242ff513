"""Loading the background plate, its limits, and the eyedropper."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest
from PIL import Image

from envpaint.composite.plate import MAX_PIXELS, load_plate, pick_colour, plate_size
from envpaint.errors import ImageError
from envpaint.io.exr import save_exr
from envpaint.io.hdr import save_hdr
from envpaint.io.images import srgb_to_linear
from tests.tolerance import close


def _rgb8(w=40, h=30, seed=0):
    return np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8)


def test_png_and_jpeg_are_linearised_at_their_own_size(tmp_path):
    rgb = _rgb8(48, 20)
    Image.fromarray(rgb).save(tmp_path / "a.png")
    plate = load_plate(tmp_path / "a.png")
    assert plate.shape == (20, 48, 3) and plate.dtype == np.float32
    close(plate, srgb_to_linear(rgb / 255.0), rtol=1e-6)
    smooth = np.repeat(np.linspace(0, 255, 48, dtype=np.uint8)[None, :, None], 20, 0)
    Image.fromarray(np.repeat(smooth, 3, axis=2)).save(tmp_path / "b.jpg", quality=98)
    jpeg = load_plate(tmp_path / "b.jpg")
    assert jpeg.shape == (20, 48, 3)
    close(jpeg[10], srgb_to_linear(smooth[10] / 255.0).repeat(3, 1), rtol=0, atol=0.02)


def test_exr_and_hdr_are_linear(tmp_path):
    hdr = np.random.default_rng(1).random((24, 32, 3)).astype(np.float32) * 5
    save_exr(tmp_path / "a.exr", hdr)
    assert np.array_equal(load_plate(tmp_path / "a.exr"), hdr)
    save_hdr(tmp_path / "a.hdr", hdr)
    error = np.abs(load_plate(tmp_path / "a.hdr") - hdr).max(axis=2)
    assert (error <= hdr.max(axis=2) / 128).all()  # RGBE: 8 bits under a shared exponent
    assert plate_size(tmp_path / "a.hdr") == (32, 24) == plate_size(tmp_path / "a.exr")


def test_alpha_opaque_is_the_same_plate_and_transparent_is_refused(tmp_path):
    rgb = _rgb8()
    Image.fromarray(rgb).save(tmp_path / "rgb.png")
    rgba = np.concatenate([rgb, np.full((*rgb.shape[:2], 1), 255, np.uint8)], axis=2)
    Image.fromarray(rgba).save(tmp_path / "rgba.png")
    assert np.array_equal(load_plate(tmp_path / "rgba.png"), load_plate(tmp_path / "rgb.png"))
    rgba[5:9, 5:9, 3] = 0
    Image.fromarray(rgba).save(tmp_path / "holes.png")
    with pytest.raises(ImageError, match=r"holes.png: plate has transparent pixels \(16 of "
                       r"1200 have"):
        load_plate(tmp_path / "holes.png")
    # a palette image with a transparent colour
    pal = Image.fromarray(rgb).convert("P")
    pal.info["transparency"] = 0
    pal.save(tmp_path / "pal.png", transparency=int(np.asarray(pal)[0, 0]))
    with pytest.raises(ImageError, match=r"transparent"):
        load_plate(tmp_path / "pal.png")


def test_exr_alpha(tmp_path):
    import OpenEXR

    rgb = np.random.default_rng(2).random((20, 24, 3)).astype(np.float32)
    for name, a in (("opaque", 1.0), ("clear", 0.25)):
        pixels = np.concatenate([rgb, np.full((20, 24, 1), a, np.float32)], axis=2)
        header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
        OpenEXR.File(header, {"RGBA": pixels}).write(str(tmp_path / f"{name}.exr"))
    assert np.array_equal(load_plate(tmp_path / "opaque.exr"), rgb)
    with pytest.raises(ImageError, match=r"clear.exr: plate has transparent pixels"):
        load_plate(tmp_path / "clear.exr")


def _png_header_only(path, width, height):
    """A PNG whose header declares a size and whose data is one tiny (wrong) IDAT."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + \
            struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) +
                     chunk(b"IDAT", zlib.compress(b"\0" * 16)) + chunk(b"IEND", b""))


SIZES = {
    "1x1": ((1, 1), "plate is 1x1 pixels: each side must be at least 16"),
    "3x10001": ((3, 10001), "plate is 3x10001 pixels: each side must be at least 16"),
    "sliver": ((16, 1000), "plate is 16x1000 pixels: the aspect ratio must be within 8:1"),
}


@pytest.mark.parametrize("size, message", SIZES.values(), ids=SIZES.keys())
def test_odd_sizes_are_refused(tmp_path, size, message):
    Image.new("RGB", size, (10, 20, 30)).save(tmp_path / "odd.png")
    with pytest.raises(ImageError, match=rf"odd.png: {message}"):
        load_plate(tmp_path / "odd.png")


def test_zero_size_is_refused(tmp_path):
    (tmp_path / "zero.hdr").write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 0 +X 0\n")
    with pytest.raises(ImageError, match=r"zero.hdr: plate is 0x0 pixels: the image is empty"):
        load_plate(tmp_path / "zero.hdr")
    _png_header_only(tmp_path / "zero.png", 0, 0)
    with pytest.raises(ImageError, match=r"zero.png"):
        load_plate(tmp_path / "zero.png")


def test_huge_images_are_refused_before_decoding(tmp_path):
    _png_header_only(tmp_path / "bomb.png", 100_000, 100_000)  # 10 gigapixels, 100 bytes
    with pytest.raises(ImageError, match=r"bomb.png: plate is too large|bomb.png: plate is "
                       "100000x100000"):
        load_plate(tmp_path / "bomb.png")
    side = int(np.sqrt(MAX_PIXELS)) + 16
    _png_header_only(tmp_path / "big.png", side, side)
    with pytest.raises(ImageError, match=rf"big.png: plate is {side}x{side} pixels .* the limit "
                       "is 40 Mpx"):
        load_plate(tmp_path / "big.png")
    (tmp_path / "big.hdr").write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n"
                                       b"-Y 30000 +X 30000\n" + b"\0" * 64)
    with pytest.raises(ImageError, match=r"big.hdr: plate is 30000x30000"):
        load_plate(tmp_path / "big.hdr")


CORRUPT = {
    "garbage.png": b"not an image at all",
    "truncated.png": None,  # filled in below
    "garbage.jpg": b"\xff\xd8\xff\xe0 broken",
    "garbage.exr": b"\x76\x2f\x31\x01" + b"\x02" * 40,
    "garbage.hdr": b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 20 +X 20\n\x02\x02",
    "plate.gif": b"GIF89a",
}


@pytest.mark.parametrize("name", CORRUPT)
def test_corrupt_files_name_the_file(tmp_path, name):
    path = tmp_path / name
    data = CORRUPT[name]
    if data is None:
        Image.fromarray(_rgb8(64, 64)).save(path)
        data = path.read_bytes()[:200]
    path.write_bytes(data)
    with pytest.raises(ImageError) as err:
        load_plate(path)
    assert str(err.value).startswith(str(path)) and "\n" not in str(err.value)


def test_missing_file(tmp_path):
    for name in ("none.png", "none.exr", "none.hdr"):
        with pytest.raises(ImageError, match=rf"{name}: .*cannot read file"):
            load_plate(tmp_path / name)


def test_eyedropper_averages_a_disc_clamped_to_the_image():
    plate = np.zeros((10, 12, 3), np.float32)
    plate[..., 0] = np.arange(12)[None, :]  # red = column
    plate[..., 1] = np.arange(10)[:, None]  # green = row
    plate[..., 2] = 1.0
    assert np.allclose(pick_colour(plate, 5, 4, 0), [5, 4, 1])
    assert np.allclose(pick_colour(plate, 5.3, 4.2, 0.2), [5, 4, 1])  # the pixel under it
    # radius 1: the pixel and its 4 neighbours, symmetric, so the mean is the centre
    assert np.allclose(pick_colour(plate, 5, 4, 1.0), [5, 4, 1])
    # radius 1.5 with a hot pixel at a diagonal: 9 pixels
    hot = plate.copy()
    hot[5, 6, 2] = 10.0
    assert np.isclose(pick_colour(hot, 5, 4, 1.5)[2], (8 + 10) / 9)
    # at the corner the disc is clipped: pixels (0,0), (1,0), (0,1), (1,1) at radius 1.5
    assert np.allclose(pick_colour(plate, 0, 0, 1.5), [0.5, 0.5, 1])
    # outside the image: clamped to the nearest pixel
    assert np.allclose(pick_colour(plate, -40, 100, 0), [0, 9, 1])
    assert np.allclose(pick_colour(plate, 5, 4, 1e9), plate.reshape(-1, 3).mean(axis=0))
    with pytest.raises(ImageError, match=r"eyedropper"):
        pick_colour(plate, float("nan"), 1, 1)
    with pytest.raises(ImageError, match=r"eyedropper"):
        pick_colour(plate, 1, 1, -1)
