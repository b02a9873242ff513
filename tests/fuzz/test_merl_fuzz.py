"""Fuzzed MERL measured-BRDF files: only BRDFError, naming the file, ever escapes.

The files are 35 MB, so the cases edit one buffer in place (and undo the edit after)
instead of copying it: the parser takes a memoryview of it.
"""

from __future__ import annotations

import contextlib
import struct
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from envpaint.materials.merl import (
    FILE_BYTES,
    HEADER_BYTES,
    SHAPE,
    BRDFError,
    encode_merl,
    parse_merl,
)
from tests.fuzz.support import CaseCounter, check_case, fuzz_settings

SOURCE = "fuzz.binary"
N_VALUES = 3 * 90 * 90 * 180


@pytest.fixture(scope="module")
def buffer() -> bytearray:
    """A valid file, then 64 spare zero bytes."""
    rng = np.random.default_rng(5)
    return bytearray(encode_merl(rng.uniform(0.0, 3.0, SHAPE)) + bytes(64))


@contextlib.contextmanager
def edited(buf: bytearray, edits: list[tuple[int, bytes]]) -> Iterator[None]:
    saved = [(at, bytes(buf[at:at + len(new)])) for at, new in edits]
    try:
        for at, new in edits:
            buf[at:at + len(new)] = new
        yield
    finally:
        for at, old in reversed(saved):
            buf[at:at + len(old)] = old


def valid(table: np.ndarray) -> None:
    assert table.shape == SHAPE and table.dtype == np.float32
    assert np.isfinite(table).all() and (table >= 0).all()


def parse(data: bytes | memoryview, cases: CaseCounter) -> None:
    check_case(lambda: parse_merl(data, SOURCE), BRDFError, SOURCE, cases, "merl", valid=valid)


_SPECIAL = st.sampled_from([float("nan"), float("inf"), -float("inf"), 1e308, -1e308, 4e38,
                            3.4e38, -0.0, 5e-324, -1.0])


@fuzz_settings(25)
@given(samples=st.lists(st.tuples(st.integers(0, N_VALUES - 1), _SPECIAL),
                        min_size=1, max_size=4))
def test_special_samples(cases: CaseCounter, buffer: bytearray,
                         samples: list[tuple[int, float]]) -> None:
    """NaN, infinities, float32 overflow and negative ("no data") samples anywhere."""
    edits = [(HEADER_BYTES + 8 * i, struct.pack("<d", v)) for i, v in samples]
    with edited(buffer, edits):
        parse(memoryview(buffer)[:FILE_BYTES], cases)


@fuzz_settings(25)
@given(edits=st.lists(st.tuples(st.integers(0, FILE_BYTES - 1), st.binary(min_size=1,
                                                                          max_size=8)),
                      min_size=1, max_size=6))
def test_overwritten_bytes(cases: CaseCounter, buffer: bytearray,
                           edits: list[tuple[int, bytes]]) -> None:
    edits = [(at, new[: FILE_BYTES - at]) for at, new in edits]
    with edited(buffer, edits):
        parse(memoryview(buffer)[:FILE_BYTES], cases)


_DIM = st.integers(-(2**31), 2**31 - 1) | st.sampled_from([90, 180, 0, -90])


@fuzz_settings(120)
@given(dims=st.tuples(_DIM, _DIM, _DIM) | st.just((90, 90, 180)),
       length=st.integers(0, FILE_BYTES + 64) | st.sampled_from(
           [FILE_BYTES - 1, FILE_BYTES + 1, FILE_BYTES - 8, 12, 11, 0]))
def test_headers_and_lengths(cases: CaseCounter, buffer: bytearray,
                             dims: tuple[int, int, int], length: int) -> None:
    with edited(buffer, [(0, struct.pack("<3i", *dims))]):
        parse(memoryview(buffer)[:length], cases)


@fuzz_settings(100)
@given(data=st.binary(max_size=256))
def test_random_bytes(cases: CaseCounter, data: bytes) -> None:
    parse(data, cases)


def test_odd_buffers_are_brdf_errors(cases: CaseCounter) -> None:
    """Buffers of other item sizes and layouts (the parser takes any bytes-like)."""
    for data in (memoryview(np.zeros((4, 3)))[::2], memoryview(np.zeros(7, np.int32)),
                 np.zeros(5, np.float64), bytearray(b"\x5a" * 12)):
        check_case(lambda d=data: parse_merl(d, SOURCE), BRDFError, SOURCE, cases, "merl")
