"""Fuzzed OpenEXR files (mutations of valid ones): only ImageError, naming the file."""

from __future__ import annotations

import io
import struct

import numpy as np
import OpenEXR
from hypothesis import given
from hypothesis import strategies as st

from envpaint.errors import ImageError
from envpaint.io.exr import parse_exr
from tests.fuzz.support import CaseCounter, check_case, edits, fuzz_settings, mutate

SOURCE = "fuzz.exr"
_rng = np.random.default_rng(3)
_RGB = _rng.lognormal(0, 2, (12, 9, 3)).astype(np.float32)


def _write(channels: dict, compression: object = OpenEXR.ZIP_COMPRESSION, **header: object
           ) -> bytes:
    stream = io.BytesIO()
    OpenEXR.File({"compression": compression, **header}, dict(channels)).write(stream)
    return stream.getvalue()


def _tiled() -> bytes:
    tiles = OpenEXR.TileDescription()
    tiles.xSize, tiles.ySize, tiles.mode = 4, 4, OpenEXR.ONE_LEVEL
    return _write({"RGB": _RGB}, type=OpenEXR.tiledimage, tiles=tiles)


def _multipart() -> bytes:
    parts = [OpenEXR.Part({"compression": OpenEXR.ZIP_COMPRESSION}, {"RGB": _RGB}, "a"),
             OpenEXR.Part({"compression": OpenEXR.PIZ_COMPRESSION}, {"Y": _RGB[..., 0]}, "b")]
    stream = io.BytesIO()
    OpenEXR.File(parts).write(stream)
    return stream.getvalue()


SEEDS = [
    *(_write({"RGB": _RGB}, getattr(OpenEXR, f"{c}_COMPRESSION"))
      for c in ("NO", "RLE", "ZIPS", "ZIP", "PIZ", "PXR24", "B44", "DWAA", "HTJ2K32", "ZSTD")),
    _write({"RGB": _RGB.astype(np.float16)}, OpenEXR.B44A_COMPRESSION),
    _write({"RGBA": np.concatenate([_RGB, _RGB[..., :1]], axis=-1)}),
    _write({"Y": _RGB[..., 0]}),
    _write({"Z": _RGB[..., 0]}),  # wrong channel set
    _write({"R": _RGB[..., 0], "G": _RGB[..., 1]}),  # wrong channel set
    _write({"R": _RGB[..., 0].view(np.uint32), "G": _RGB[..., 1].view(np.uint32),
            "B": _RGB[..., 2].view(np.uint32)}),  # UINT pixels
    _tiled(),
    _multipart(),
]
HEADER_ENDS = [seed.index(b"\0\0\0\0\0", 8) + 64 for seed in SEEDS]  # about the header


def valid(image: np.ndarray) -> None:
    assert image.dtype == np.float32 and image.ndim == 3 and image.shape[2] == 3
    assert image.size > 0 and np.isfinite(image).all()


def parse(data: bytes, cases: CaseCounter) -> None:
    check_case(lambda: parse_exr(data, SOURCE), ImageError, SOURCE, cases, "exr", valid=valid)


@fuzz_settings(200)
@given(seed=st.sampled_from(SEEDS), changes=edits)
def test_mutated_files(cases: CaseCounter, seed: bytes, changes: list) -> None:
    parse(mutate(seed, changes), cases)


@fuzz_settings(200)
@given(index=st.integers(0, len(SEEDS) - 1), changes=edits)
def test_mutated_headers(cases: CaseCounter, index: int, changes: list) -> None:
    parse(mutate(SEEDS[index], changes, focus=HEADER_ENDS[index]), cases)


@fuzz_settings(100)
@given(seed=st.sampled_from(SEEDS), length=st.integers(0, 10**6))
def test_truncated_files(cases: CaseCounter, seed: bytes, length: int) -> None:
    parse(seed[: length % (len(seed) + 1)], cases)


_INT32 = st.integers(-(2**31), 2**31 - 1)
_EDGE = st.sampled_from([0, -1, 1, 2**15, 2**16, 32767, 32768, 99999, 2**30, 2**31 - 1,
                         -(2**31)])


@fuzz_settings(150)
@given(seed=st.sampled_from(SEEDS), window=st.tuples(*[_INT32 | _EDGE] * 4))
def test_declared_data_windows(cases: CaseCounter, seed: bytes,
                               window: tuple[int, int, int, int]) -> None:
    """Every dataWindow, including huge and inverted ones, in otherwise valid files."""
    at = seed.index(b"dataWindow\0box2i\0") + len(b"dataWindow\0box2i\0") + 4
    parse(seed[:at] + struct.pack("<4i", *window) + seed[at + 16:], cases)


@fuzz_settings(60)
@given(data=st.binary(max_size=400))
def test_random_bytes_after_the_magic(cases: CaseCounter, data: bytes) -> None:
    parse(b"\x76\x2f\x31\x01" + data, cases)
