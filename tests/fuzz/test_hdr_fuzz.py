"""Fuzzed Radiance HDR files: only ImageError, naming the file, ever escapes parse_hdr."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from envpaint.errors import ImageError
from envpaint.io.hdr import encode_hdr, parse_hdr
from tests.fuzz.support import CaseCounter, check_case, edits, fuzz_settings, mutate

SOURCE = "fuzz.hdr"
_rng = np.random.default_rng(7)
SEEDS = [
    encode_hdr(_rng.lognormal(0, 3, (5, 16, 3))),  # RLE scanlines
    encode_hdr(np.full((3, 40, 3), 0.25)),  # long runs
    encode_hdr(_rng.uniform(0, 1, (4, 5, 3))),  # flat scanlines (width < 8)
    b"#?RGBE\nFORMAT=32-bit_rle_rgbe\n\n-Y 2 +X 2\n" + bytes(range(16)),
]


def valid(image: np.ndarray) -> None:
    assert image.dtype == np.float32 and image.ndim == 3 and image.shape[2] == 3
    assert np.isfinite(image).all() and (image >= 0).all()


def parse(data: bytes, cases: CaseCounter) -> None:
    check_case(lambda: parse_hdr(data, SOURCE), ImageError, SOURCE, cases, "hdr", valid=valid)


@fuzz_settings(300)
@given(seed=st.sampled_from(SEEDS), changes=edits)
def test_mutated_files(cases: CaseCounter, seed: bytes, changes: list) -> None:
    parse(mutate(seed, changes), cases)


@fuzz_settings(150)
@given(seed=st.sampled_from(SEEDS), changes=edits)
def test_mutated_headers(cases: CaseCounter, seed: bytes, changes: list) -> None:
    parse(mutate(seed, changes, focus=seed.index(b"\n-Y") + 12), cases)


@fuzz_settings(100)
@given(data=st.binary(max_size=512))
def test_random_bytes(cases: CaseCounter, data: bytes) -> None:
    parse(data, cases)


@fuzz_settings(100)
@given(height=st.integers(-5, 40000) | st.just(10**9 - 1), width=st.integers(-5, 40000),
       body=st.binary(max_size=256), axes=st.sampled_from(["-Y {} +X {}", "+Y {} -X {}",
                                                           "-Y {}  +X {}", "-X {} +Y {}"]))
def test_declared_sizes(cases: CaseCounter, height: int, width: int, body: bytes,
                        axes: str) -> None:
    header = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n" + axes.format(height, width).encode()
    parse(header + b"\n" + body, cases)
