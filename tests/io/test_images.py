"""Dispatch on extension, sRGB decoding of PNG/JPEG, display encoding with exposure."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from envpaint.errors import ImageError
from envpaint.io.images import load_image, save_image, srgb_to_linear, to_srgb8


def _srgb_reference(x: float) -> float:
    """IEC 61966-2-1 encoding, written out for one value."""
    return 12.92 * x if x <= 0.0031308 else 1.055 * x ** (1 / 2.4) - 0.055


def test_to_srgb8_known_values() -> None:
    linear = np.array([0.0, 1.0, 0.5, 0.0031308, 0.18, 2.0, -1.0, np.nan, np.inf])
    expected = [0, 255, 188, 10, 118, 255, 0, 0, 255]
    assert to_srgb8(linear).tolist() == expected
    assert expected[2] == round(_srgb_reference(0.5) * 255)
    assert expected[4] == round(_srgb_reference(0.18) * 255)


def test_exposure_is_in_stops() -> None:
    x = np.random.default_rng(0).random((4, 5, 3))
    assert np.array_equal(to_srgb8(x / 4, exposure=2.0), to_srgb8(x))
    assert np.array_equal(to_srgb8(x * 2, exposure=-1.0), to_srgb8(x))


def test_srgb_decoding_inverts_encoding() -> None:
    codes = np.arange(256)
    linear = srgb_to_linear(codes / 255.0)
    assert np.array_equal(to_srgb8(linear), codes)
    assert linear[0] == 0.0 and linear[-1] == pytest.approx(1.0, abs=1e-12)


def test_png_round_trip_keeps_every_8bit_code(tmp_path: Path) -> None:
    img = np.random.default_rng(1).random((6, 9, 3)) ** 2
    save_image(tmp_path / "a.png", img)
    back = load_image(tmp_path / "a.png")
    assert back.dtype == np.float32 and back.shape == img.shape
    assert np.array_equal(to_srgb8(back), to_srgb8(img))


def test_png_applies_exposure_and_hdr_formats_do_not(tmp_path: Path) -> None:
    img = np.full((2, 4, 3), 0.1)
    save_image(tmp_path / "a.png", img, exposure=1.0)
    assert np.array_equal(to_srgb8(load_image(tmp_path / "a.png")), to_srgb8(img * 2))
    save_image(tmp_path / "a.exr", img, exposure=1.0)
    assert np.array_equal(load_image(tmp_path / "a.exr"), img.astype(np.float32))


def test_exr_and_hdr_dispatch(tmp_path: Path) -> None:
    img = np.random.default_rng(2).lognormal(0, 2, (4, 10, 3)).astype(np.float32)
    save_image(tmp_path / "A.EXR", img)
    assert np.array_equal(load_image(tmp_path / "A.EXR"), img)
    save_image(tmp_path / "a.hdr", img)
    back = load_image(tmp_path / "a.hdr")
    assert np.all(np.abs(back - img) <= img.max(axis=-1, keepdims=True) / 256 * 1.000001)


@pytest.mark.parametrize(("mode", "value", "expected"), [
    ("L", 128, srgb_to_linear(128 / 255)),
    ("RGBA", (255, 0, 128, 7), None),
    ("I;16", 32768, srgb_to_linear(32768 / 65535)),
    ("P", 3, None),
])
def test_png_modes_become_linear_rgb(tmp_path: Path, mode: str, value: object,
                                     expected: float | None) -> None:
    im = Image.new(mode, (5, 3), value)  # type: ignore[arg-type]
    if mode == "P":
        im.putpalette([0, 0, 0] * 3 + [255, 128, 0])
    im.save(tmp_path / "m.png")
    img = load_image(tmp_path / "m.png")
    assert img.shape == (3, 5, 3) and img.dtype == np.float32
    if expected is not None:
        assert np.allclose(img, expected, rtol=1e-6)
    elif mode == "RGBA":
        assert np.allclose(img[0, 0], srgb_to_linear(np.array([255, 0, 128]) / 255))
    else:
        assert np.allclose(img[0, 0], srgb_to_linear(np.array([255, 128, 0]) / 255))


def test_jpeg_is_decoded_from_srgb(tmp_path: Path) -> None:
    Image.new("RGB", (16, 8), (200, 100, 50)).save(tmp_path / "a.jpg", quality=95)
    img = load_image(tmp_path / "a.jpg")
    # JPEG is lossy: allow 2 codes of chroma error
    codes = to_srgb8(img[4, 8]).astype(int)
    assert np.all(np.abs(codes - [200, 100, 50]) <= 2)


@pytest.mark.parametrize("name", ["a.tiff", "noext", "a.exr.bak"])
def test_unknown_extensions_are_refused(tmp_path: Path, name: str) -> None:
    with pytest.raises(ImageError, match="unsupported image type"):
        load_image(tmp_path / name)
    with pytest.raises(ImageError, match="unsupported image type"):
        save_image(tmp_path / name, np.ones((2, 2, 3)))
    assert list(tmp_path.iterdir()) == []


def test_jpeg_is_not_a_save_format(tmp_path: Path) -> None:
    with pytest.raises(ImageError, match=r"use \.exr, \.hdr, \.png"):
        save_image(tmp_path / "a.jpg", np.ones((2, 2, 3)))


def test_corrupt_and_missing_files(tmp_path: Path) -> None:
    (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\x00" * 30)
    with pytest.raises(ImageError, match=r"bad\.png: cannot decode image"):
        load_image(tmp_path / "bad.png")
    with pytest.raises(ImageError, match=r"gone\.png: cannot read file"):
        load_image(tmp_path / "gone.png")
    with pytest.raises(ImageError, match=r"gone\.hdr: HDR: cannot read file"):
        load_image(tmp_path / "gone.hdr")


def test_png_writer_refuses_bad_input_and_writes_nothing(tmp_path: Path) -> None:
    with pytest.raises(ImageError, match="NaN or infinite"):
        save_image(tmp_path / "a.png", np.full((2, 2, 3), np.nan))
    with pytest.raises(ImageError, match="RGB image"):
        save_image(tmp_path / "a.png", np.ones((2, 2)))
    assert list(tmp_path.iterdir()) == []


def test_png_write_is_atomic(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    save_image(tmp_path / "a.png", np.zeros((2, 2, 3)))
    before = (tmp_path / "a.png").read_bytes()

    def fail(*_args: object) -> None:
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(ImageError, match="cannot write: Input/output error"):
        save_image(tmp_path / "a.png", np.ones((2, 2, 3)))
    monkeypatch.undo()
    assert [p.name for p in tmp_path.iterdir()] == ["a.png"]
    assert (tmp_path / "a.png").read_bytes() == before
