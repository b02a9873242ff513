"""Radiance RGBE reader and writer: precision, RLE and flat scanlines, every error, fuzzing."""

from __future__ import annotations

import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from envpaint.errors import ImageError
from envpaint.io.hdr import encode_hdr, load_hdr, parse_hdr, save_hdr

HEADER = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n"


def _hdr(resolution: bytes, pixels: bytes, header: bytes = HEADER) -> bytes:
    return header + resolution + b"\n" + pixels


def _decode_rgbe(rgbe: np.ndarray) -> np.ndarray:
    """Radiance's colr_color, written out independently: (m + 0.5) 2^(e - 136), 0 if e = 0."""
    out = np.zeros((*rgbe.shape[:-1], 3))
    for index in np.ndindex(*rgbe.shape[:-1]):
        r, g, b, e = (int(x) for x in rgbe[index])
        if e:
            out[index] = [(m + 0.5) * 2.0 ** (e - 136) for m in (r, g, b)]
    return out


def _hdr_image(height: int, width: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = rng.lognormal(0.0, 3.0, (height, width, 3))
    img[0, 0] = 0.0
    img[-1, -1] = [1e-20, 0.0, 5e5]
    return img


def _check_rgbe_precision(decoded: np.ndarray, original: np.ndarray) -> None:
    """RGBE keeps 8 bits under a shared exponent: |error| <= max channel / 256 per pixel."""
    assert np.isfinite(decoded).all()
    peak = original.max(axis=-1, keepdims=True)
    # 1e-6 relative slack for float32 storage of the decoded value
    assert np.all(np.abs(decoded - original) <= peak / 256.0 * (1 + 1e-6) + 1e-30)


# --- round trips -------------------------------------------------------------------


@pytest.mark.parametrize(("height", "width"), [(5, 40), (3, 8), (2, 7), (1, 1), (2, 300)])
def test_round_trip_within_rgbe_precision(tmp_path: Path, height: int, width: int) -> None:
    img = _hdr_image(height, width, seed=width)
    save_hdr(tmp_path / "a.hdr", img)
    back = load_hdr(tmp_path / "a.hdr")
    assert back.dtype == np.float32 and back.shape == img.shape
    _check_rgbe_precision(back, img)


def test_writer_uses_rle_scanlines_when_the_width_allows() -> None:
    img = np.ones((4, 64, 3))
    data = encode_hdr(img)
    pixels = data[data.index(b"-Y 4 +X 64\n") + 11:]
    assert pixels[:4] == bytes((2, 2, 0, 64))
    assert len(pixels) == 4 * (4 + 4 * 2)  # each channel of a constant row is one run
    assert np.array_equal(parse_hdr(data), np.full((4, 64, 3), 1.0 + 0.5 / 128))


def test_writer_uses_flat_scanlines_below_width_8() -> None:
    data = encode_hdr(np.full((2, 7, 3), 0.25))
    pixels = data[data.index(b"-Y 2 +X 7\n") + 10:]
    assert pixels == bytes((128, 128, 128, 127)) * 14


def test_flat_scanlines_written_by_hand() -> None:
    rng = np.random.default_rng(5)
    rgbe = rng.integers(0, 256, (3, 9, 4), dtype=np.uint8)
    rgbe[0, 0, 3] = 0  # zero exponent means black
    img = parse_hdr(_hdr(b"-Y 3 +X 9", rgbe.tobytes()))
    assert np.array_equal(img, _decode_rgbe(rgbe).astype(np.float32))
    assert np.all(img[0, 0] == 0)


def test_rle_scanline_written_by_hand() -> None:
    channels = [
        bytes((136, 100)),  # R: a run of 8
        bytes((8, *range(1, 9))),  # G: 8 literals
        bytes((133, 7, 3, 9, 10, 11)),  # B: a run of 5, then 3 literals
        bytes((2, 129, 130, 134, 131)),  # E: 2 literals, then a run of 6
    ]
    data = _hdr(b"-Y 1 +X 8", bytes((2, 2, 0, 8)) + b"".join(channels))
    expected = np.zeros((1, 8, 4), np.uint8)
    expected[0, :, 0] = 100
    expected[0, :, 1] = range(1, 9)
    expected[0, :, 2] = [7] * 5 + [9, 10, 11]
    expected[0, :, 3] = [129, 130] + [131] * 6
    assert np.array_equal(parse_hdr(data), _decode_rgbe(expected).astype(np.float32))


def test_rle_and_flat_scanlines_mix_in_one_file() -> None:
    rgbe = np.full((2, 8, 4), 128, np.uint8)
    rle_row = bytes((2, 2, 0, 8)) + bytes((136, 128)) * 4
    data = _hdr(b"-Y 2 +X 8", rle_row + rgbe[1].tobytes())
    assert np.array_equal(parse_hdr(data), _decode_rgbe(rgbe).astype(np.float32))


def test_header_variants_are_accepted() -> None:
    pixels = bytes((128, 128, 128, 129)) * 2
    for header in (b"#?RGBE\n", b"#?RADIANCE\n\n",
                   b"#?RADIANCE\n# comment\nEXPOSURE=2.0\r\nFORMAT=32-bit_rle_rgbe\n\n"):
        assert parse_hdr(_hdr(b"-Y 1 +X 2", pixels, header)).shape == (1, 2, 3)
    # a few writers omit the blank line before the resolution
    assert parse_hdr(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n-Y 1 +X 2\n" + pixels).shape == (1, 2, 3)


# --- Mitsuba as an independent reader and writer ------------------------------------


@pytest.mark.slow
def test_mitsuba_reads_our_files_and_we_read_mitsubas(tmp_path: Path) -> None:
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    img = _hdr_image(6, 40, seed=9).astype(np.float32)
    save_hdr(tmp_path / "ours.hdr", img)
    theirs = np.array(mi.Bitmap(str(tmp_path / "ours.hdr")), dtype=np.float64)
    # Mitsuba may decode without Radiance's +0.5 mantissa offset: allow two quanta
    peak = img.max(axis=-1, keepdims=True)
    assert np.all(np.abs(theirs - img) <= peak / 128.0 + 1e-30)
    mi.Bitmap(img).write(str(tmp_path / "mitsuba.hdr"))
    ours = load_hdr(tmp_path / "mitsuba.hdr")
    assert np.all(np.abs(ours - img) <= peak / 128.0 + 1e-30)


# --- writer errors -----------------------------------------------------------------


@pytest.mark.parametrize(("value", "message"), [
    (-1e-3, "negative values"),
    (np.nan, "NaN or infinite"),
    (np.inf, "NaN or infinite"),
    (2.0**127, "too large for RGBE"),
])
def test_writer_refuses_unrepresentable_values(tmp_path: Path, value: float,
                                                message: str) -> None:
    img = np.ones((3, 10, 3))
    img[1, 2, 0] = value
    with pytest.raises(ImageError, match=message):
        save_hdr(tmp_path / "a.hdr", img)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("shape", [(4, 4), (4, 4, 4), (0, 3, 3), (1, 40000, 3)])
def test_writer_refuses_bad_shapes(tmp_path: Path, shape: tuple[int, ...]) -> None:
    with pytest.raises(ImageError, match="HDR: "):
        save_hdr(tmp_path / "a.hdr", np.ones(shape, np.float32))
    assert list(tmp_path.iterdir()) == []


# --- reader errors -----------------------------------------------------------------

_ROW8 = bytes((2, 2, 0, 8))


@pytest.mark.parametrize(("data", "message"), [
    (b"", r"bad header: expected '#\?RADIANCE'"),
    (b"P6\n8 8\n255\n", r"bad header: expected '#\?RADIANCE'"),
    (b"#?RADIANCE", "truncated: the file ends inside the header"),
    (b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n", "truncated: the file ends inside the header"),
    (b"#?RADIANCE\nFORMAT=32-bit_rle_xyze\n\n-Y 1 +X 1\n\x80\x80\x80\x80",
     "unsupported format '32-bit_rle_xyze'"),
    (b"#?RADIANCE\nFORMAT=16-bit_rgb\n\n-Y 1 +X 1\n\x80\x80\x80\x80", "unknown FORMAT"),
    (_hdr(b"garbage", b""), "bad resolution line: expected '-Y <height> \\+X <width>'"),
    (_hdr(b"-Y 2 +X", b""), "bad resolution line"),
    (_hdr(b"+Y 1 +X 1", b"\x80" * 4), r"unsupported orientation '\+Y 1 \+X 1'"),
    (_hdr(b"-Y 1 -X 1", b"\x80" * 4), "unsupported orientation"),
    (_hdr(b"+X 1 -Y 1", b"\x80" * 4), "unsupported orientation"),
    (_hdr(b"-Y 0 +X 8", b""), "is empty"),
    (_hdr(b"-Y 40000 +X 8", b""), "too large"),
    (_hdr(b"-Y 8 +X 999999999", b""), "too large"),
    (_hdr(b"-Y 2 +X 3", b"\x80" * 20), "truncated: a 3 x 2 image needs at least 24 bytes"),
    (_hdr(b"-Y 1 +X 8", _ROW8 + bytes((136, 1)) * 3 + bytes((5, 1, 2))),
     "truncated: the file ends in scanline 0"),
    (_hdr(b"-Y 1 +X 8", _ROW8 + bytes((8, *range(8))) + bytes((136,))),
     "truncated: the file ends in scanline 0"),
    (_hdr(b"-Y 2 +X 8", _ROW8 + bytes((136, 1)) * 4 + _ROW8 + bytes((8, *range(8)))),
     "truncated: the file ends in scanline 1"),
    (_hdr(b"-Y 2 +X 8", b"\x80" * 36), "truncated: the file ends in scanline 1"),
    (_hdr(b"-Y 1 +X 8", _ROW8 + bytes((4, 1, 2, 3, 4, 133, 9)) + bytes((136, 1)) * 3),
     "bad scanline 0: a run of 5 at pixel 4 overruns the 8-pixel scanline"),
    (_hdr(b"-Y 1 +X 8", _ROW8 + bytes((9,)) + bytes(9) + bytes((136, 1)) * 3),
     "a run of 9 at pixel 0 overruns"),
    (_hdr(b"-Y 1 +X 8", _ROW8 + bytes((0, 1)) + bytes((136, 1)) * 4), "a run of length 0"),
    (_hdr(b"-Y 1 +X 8", bytes((2, 2, 0, 9)) + bytes((136, 1)) * 4),
     "bad scanline 0: its RLE width 9 is not the image width 8"),
    (b"#?RADIANCE" + b"x" * 70000, "bad header: longer than 65536 bytes"),
])
def test_malformed_input_raises_image_error(data: bytes, message: str) -> None:
    with pytest.raises(ImageError, match=message) as info:
        parse_hdr(data, "probe.hdr")
    assert str(info.value).startswith("probe.hdr: HDR: ")


def test_non_bytes_input_is_an_image_error() -> None:
    with pytest.raises(ImageError, match="HDR: expected bytes"):
        parse_hdr("#?RADIANCE")  # type: ignore[arg-type]


def test_missing_file_is_an_image_error(tmp_path: Path) -> None:
    with pytest.raises(ImageError, match=r"none\.hdr: HDR: cannot read file"):
        load_hdr(tmp_path / "none.hdr")


def test_huge_declared_size_is_refused_before_allocating() -> None:
    data = _hdr(b"-Y 32768 +X 32768", _ROW8 * 100)
    tracemalloc.start()
    start = time.perf_counter()
    with pytest.raises(ImageError, match="truncated"):
        parse_hdr(data)
    elapsed = time.perf_counter() - start
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 1 << 20  # the full image would need 4 GiB
    assert elapsed < 1.0


# --- fuzzing -----------------------------------------------------------------------

_SEEDS = [
    encode_hdr(_hdr_image(4, 16, seed=1)),  # RLE, noisy
    encode_hdr(np.ones((3, 9, 3))),  # RLE, constant runs
    encode_hdr(_hdr_image(3, 5, seed=2)),  # flat
]

_edits = st.one_of(
    st.tuples(st.just("truncate"), st.integers(0, 10_000), st.just(b"")),
    st.tuples(st.just("set"), st.integers(0, 10_000), st.binary(min_size=1, max_size=4)),
    st.tuples(st.just("insert"), st.integers(0, 10_000), st.binary(min_size=1, max_size=8)),
    st.tuples(st.just("delete"), st.integers(0, 10_000), st.binary(min_size=1, max_size=8)),
)


def _mutate(data: bytes, edits: list[tuple[str, int, bytes]]) -> bytes:
    buf = bytearray(data)
    for kind, where, payload in edits:
        at = where % (len(buf) + 1)
        if kind == "truncate":
            del buf[at:]
        elif kind == "set":
            buf[at:at + len(payload)] = payload
        elif kind == "insert":
            buf[at:at] = payload
        else:
            del buf[at:at + len(payload)]
    return bytes(buf)


def _parse_or_image_error(data: bytes) -> None:
    try:
        img = parse_hdr(data)
    except ImageError as exc:
        assert str(exc).startswith("HDR: ")
        return
    assert img.dtype == np.float32 and img.ndim == 3 and img.shape[2] == 3
    assert np.isfinite(img).all() and (img >= 0).all()


@settings(max_examples=400, deadline=250, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.sampled_from(_SEEDS), edits=st.lists(_edits, min_size=1, max_size=4))
def test_fuzzed_files_only_raise_image_error(seed: bytes, edits: list) -> None:
    _parse_or_image_error(_mutate(seed, edits))


@settings(max_examples=200, deadline=250)
@given(resolution=st.binary(max_size=24), body=st.binary(max_size=200))
def test_random_resolutions_and_bodies_only_raise_image_error(resolution: bytes,
                                                              body: bytes) -> None:
    _parse_or_image_error(_hdr(resolution, body))
