"""OpenEXR reader and writer: exact float32, half precision, channel layouts, errors, atomicity."""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
import OpenEXR
import pytest

from envpaint.errors import ImageError
from envpaint.io.exr import load_exr, parse_exr, save_exr


def _image(height: int = 6, width: int = 10, seed: int = 0) -> np.ndarray:
    """Values over many decades, with zero, a subnormal, a negative and near-max floats."""
    rng = np.random.default_rng(seed)
    img = rng.lognormal(0.0, 6.0, (height, width, 3)).astype(np.float32)
    img[0, 0] = [0.0, np.float32(1e-40), -2.5]
    img[0, 1] = [np.finfo(np.float32).max, np.finfo(np.float32).tiny, 1.0 / 3.0]
    return img


def _exr_bytes(channels: dict[str, np.ndarray]) -> bytes:
    """An EXR written directly with the bindings, independent of our writer."""
    stream = io.BytesIO()
    # the bindings replace the dict's arrays by Channel objects, so give them a copy
    OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION}, dict(channels)).write(stream)
    return stream.getvalue()


def _listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_float32_round_trip_is_bit_exact(tmp_path: Path) -> None:
    img = _image()
    save_exr(tmp_path / "a.exr", img)
    back = load_exr(tmp_path / "a.exr")
    assert back.dtype == np.float32 and back.shape == img.shape
    assert np.array_equal(back.view(np.uint32), img.view(np.uint32))


def test_rows_keep_their_order(tmp_path: Path) -> None:
    img = np.zeros((4, 8, 3), np.float32)
    img[0, :, 0] = 1.0  # top row red
    save_exr(tmp_path / "a.exr", img)
    pixels = OpenEXR.File(str(tmp_path / "a.exr"), separate_channels=True).channels()
    assert pixels["R"].pixels[0].min() == 1.0 and pixels["R"].pixels[1:].max() == 0.0


def test_half_round_trip_is_half_precision(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    img = rng.uniform(-100.0, 60000.0, (5, 7, 3)).astype(np.float32)
    save_exr(tmp_path / "h.exr", img, half=True)
    stored = OpenEXR.File(str(tmp_path / "h.exr"), separate_channels=True).channels()
    assert {ch.pixels.dtype for ch in stored.values()} == {np.dtype(np.float16)}
    back = load_exr(tmp_path / "h.exr")
    assert back.dtype == np.float32
    assert np.array_equal(back, img.astype(np.float16).astype(np.float32))
    # half has an 11-bit significand: relative rounding error at most 2^-11
    assert np.all(np.abs(back - img) <= np.abs(img) * 2.0**-11 + 2.0**-24)


def test_half_refuses_values_it_cannot_hold(tmp_path: Path) -> None:
    img = np.full((2, 3, 3), 70000.0, np.float32)
    with pytest.raises(ImageError, match="half-float range"):
        save_exr(tmp_path / "h.exr", img, half=True)
    assert _listing(tmp_path) == []


def test_rgba_input_drops_alpha() -> None:
    rgba = np.random.default_rng(2).random((4, 5, 4)).astype(np.float32)
    assert np.array_equal(parse_exr(_exr_bytes({"RGBA": rgba})), rgba[..., :3])


def test_separate_half_channels_are_read_as_float32() -> None:
    rng = np.random.default_rng(3)
    planes = {c: rng.random((3, 4)).astype(np.float16) for c in "BGR"}
    img = parse_exr(_exr_bytes(planes))
    assert img.dtype == np.float32
    for k, c in enumerate("RGB"):
        assert np.array_equal(img[..., k], planes[c].astype(np.float32))


def test_luminance_only_input_becomes_grey_rgb() -> None:
    y = np.random.default_rng(4).random((3, 6)).astype(np.float32)
    img = parse_exr(_exr_bytes({"Y": y}))
    assert img.shape == (3, 6, 3)
    for k in range(3):
        assert np.array_equal(img[..., k], y)


def _valid() -> bytes:
    return _exr_bytes({"RGB": _image(32, 48)})


@pytest.mark.parametrize(("data", "message"), [
    (b"", "not an OpenEXR file"),
    (b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n", "not an OpenEXR file"),
    (b"\x76\x2f\x31\x01" + b"\x00" * 40, "unsupported file version 0"),
    (_valid()[:20], "truncated: the file ends inside the header"),
    (_valid()[: len(_valid()) // 2], "corrupt or truncated"),
    (_valid()[:-1], "corrupt or truncated"),
    (_exr_bytes({"Z": np.ones((2, 2), np.float32)}), r"unsupported channels \['Z'\]"),
    (_exr_bytes({"R": np.ones((2, 2), np.float32), "G": np.ones((2, 2), np.float32)}),
     "unsupported channels"),
    (_exr_bytes({c: np.ones((2, 2), np.uint32) for c in "RGB"}), "uint32 pixels"),
    (_exr_bytes({"RGB": np.full((2, 2, 3), np.nan, np.float32)}), "4 pixels hold NaN or infinite"),
    (_exr_bytes({"Y": np.array([[1.0, np.inf]], np.float32)}), "1 pixels hold NaN or infinite"),
])
def test_malformed_input_raises_image_error(data: bytes, message: str) -> None:
    with pytest.raises(ImageError, match=message) as info:
        parse_exr(data, "probe.exr")
    assert str(info.value).startswith("probe.exr: EXR: ")


def test_non_bytes_input_is_an_image_error() -> None:
    with pytest.raises(ImageError, match="expected bytes"):
        parse_exr("not bytes")  # type: ignore[arg-type]


def test_load_names_the_file(tmp_path: Path) -> None:
    with pytest.raises(ImageError, match=r"missing\.exr: EXR: cannot read file"):
        load_exr(tmp_path / "missing.exr")
    (tmp_path / "bad.exr").write_bytes(b"garbage")
    with pytest.raises(ImageError, match=r"bad\.exr: EXR: not an OpenEXR file"):
        load_exr(tmp_path / "bad.exr")


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_writer_refuses_non_finite_and_writes_nothing(tmp_path: Path, bad: float) -> None:
    img = _image()
    img[2, 3, 1] = bad
    with pytest.raises(ImageError, match="1 NaN or infinite"):
        save_exr(tmp_path / "a.exr", img)
    assert _listing(tmp_path) == []


@pytest.mark.parametrize("shape", [(4, 4), (4, 4, 4), (0, 4, 3), (4, 4, 3, 1)])
def test_writer_refuses_non_rgb_shapes(tmp_path: Path, shape: tuple[int, ...]) -> None:
    with pytest.raises(ImageError, match="RGB image"):
        save_exr(tmp_path / "a.exr", np.ones(shape, np.float32))
    assert _listing(tmp_path) == []


@pytest.mark.parametrize("broken", ["fsync", "replace", "chmod"])
def test_failed_write_keeps_the_old_file_and_leaves_no_temporary(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, broken: str) -> None:
    target = tmp_path / "env.exr"
    save_exr(target, _image(seed=1))
    before = target.read_bytes()

    def fail(*_args: object, **_kwargs: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, broken, fail)
    with pytest.raises(ImageError, match=r"env\.exr: cannot write: No space left on device"):
        save_exr(target, _image(seed=2))
    monkeypatch.undo()
    assert _listing(tmp_path) == ["env.exr"]
    assert target.read_bytes() == before


def test_interrupted_write_leaves_no_temporary(tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    def interrupt(_fd: int) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "fsync", interrupt)
    with pytest.raises(KeyboardInterrupt):
        save_exr(tmp_path / "env.exr", _image())
    monkeypatch.undo()
    assert _listing(tmp_path) == []


def test_write_into_a_missing_folder_is_an_image_error(tmp_path: Path) -> None:
    with pytest.raises(ImageError, match="cannot write"):
        save_exr(tmp_path / "no" / "such" / "env.exr", _image())
