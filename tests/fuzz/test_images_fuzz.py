"""Fuzzed PNG and JPEG files (through Pillow): only ImageError, naming the file."""

from __future__ import annotations

import io
import struct
import zlib

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from PIL import Image

from envpaint.errors import ImageError
from envpaint.io.images import parse_image
from tests.fuzz.support import CaseCounter, check_case, edits, fuzz_settings, mutate

SOURCE = "fuzz-image"
_rng = np.random.default_rng(11)


def _save(image: Image.Image, fmt: str, **options: object) -> bytes:
    stream = io.BytesIO()
    image.save(stream, format=fmt, **options)
    return stream.getvalue()


_RGB = Image.fromarray(_rng.integers(0, 256, (12, 16, 3), dtype=np.uint8))
PNGS = [_save(_RGB, "PNG"), _save(_RGB.convert("RGBA"), "PNG"), _save(_RGB.convert("L"), "PNG"),
        _save(_RGB.convert("P"), "PNG"), _save(_RGB.convert("1"), "PNG"),
        _save(Image.fromarray(_rng.integers(0, 65535, (6, 7), dtype=np.uint16)), "PNG"),
        _save(_RGB, "PNG", optimize=True)]
JPEGS = [_save(_RGB, "JPEG", quality=90), _save(_RGB.convert("L"), "JPEG"),
         _save(_RGB, "JPEG", progressive=True), _save(_RGB.convert("CMYK"), "JPEG")]
SEEDS = [("png", s) for s in PNGS] + [("jpg", s) for s in JPEGS]


def valid(image: np.ndarray) -> None:
    assert image.dtype == np.float32 and image.ndim == 3 and image.shape[2] == 3
    assert np.isfinite(image).all() and (image >= 0).all() and (image <= 1).all()


def parse(data: bytes, kind: str, cases: CaseCounter) -> None:
    check_case(lambda: parse_image(data, kind, SOURCE), ImageError, SOURCE, cases,
               f"image {kind}", valid=valid)


@fuzz_settings(250)
@given(seed=st.sampled_from(SEEDS), changes=edits)
def test_mutated_files(cases: CaseCounter, seed: tuple[str, bytes], changes: list) -> None:
    kind, data = seed
    parse(mutate(data, changes), kind, cases)


@fuzz_settings(150)
@given(seed=st.sampled_from(SEEDS), changes=edits)
def test_mutated_headers(cases: CaseCounter, seed: tuple[str, bytes], changes: list) -> None:
    kind, data = seed
    parse(mutate(data, changes, focus=64), kind, cases)


def png_with_size(seed: bytes, width: int, height: int) -> bytes:
    """``seed`` with its IHDR size replaced and the chunk's CRC made right again."""
    ihdr = bytearray(seed[12:29])  # type, then 13 bytes of data
    struct.pack_into(">II", ihdr, 4, width, height)
    return seed[:12] + bytes(ihdr) + struct.pack(">I", zlib.crc32(ihdr)) + seed[33:]


def jpeg_with_size(seed: bytes, width: int, height: int) -> bytes:
    at = max(seed.find(marker) for marker in (b"\xff\xc0", b"\xff\xc2"))
    return seed[:at + 5] + struct.pack(">HH", height, width) + seed[at + 9:]


_SIDES = st.integers(0, 2**16 - 1) | st.sampled_from([0, 1, 8192, 8193, 65535])


@fuzz_settings(100)
@given(seed=st.sampled_from(SEEDS), width=_SIDES | st.integers(0, 2**32 - 1),
       height=_SIDES | st.integers(0, 2**32 - 1))
def test_declared_sizes(cases: CaseCounter, seed: tuple[str, bytes], width: int,
                        height: int) -> None:
    kind, data = seed
    if kind == "png":
        parse(png_with_size(data, width, height), kind, cases)
    else:
        parse(jpeg_with_size(data, width & 0xFFFF, height & 0xFFFF), kind, cases)


@fuzz_settings(60)
@given(kind=st.sampled_from(["png", "jpg", "jpeg"]), data=st.binary(max_size=300))
def test_random_bytes(cases: CaseCounter, kind: str, data: bytes) -> None:
    parse(data, kind, cases)


def test_other_formats_behind_a_png_name_are_refused(cases: CaseCounter) -> None:
    for fmt in ("GIF", "BMP", "TIFF", "WEBP", "PPM", "ICO"):
        data = _save(_RGB, fmt)
        result = check_case(lambda d=data: parse_image(d, "png", SOURCE), ImageError, SOURCE,
                            cases, "image png")
        assert isinstance(result, ImageError) and "cannot decode image" in str(result)
