"""Binary frames: the layout of docs/protocol.md, read back byte by byte."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest

from envpaint.server.frames import FrameError, decode_frame, encode_frame
from tests.tolerance import exact


def _arrays(rng):
    return {
        "positions": rng.standard_normal((5, 3)).astype(np.float32),
        "indices": rng.integers(0, 2**32 - 1, (3, 3), dtype=np.uint32),
        "ids": rng.integers(-1000, 1000, 7, dtype=np.int32),
        "half": rng.integers(0, 65535, (2, 3), dtype=np.uint16),
        "bits": rng.integers(0, 255, 13, dtype=np.uint8),  # 13 bytes: forces padding
    }


def test_layout_matches_the_protocol_byte_for_byte():
    rng = np.random.default_rng(1)
    arrays = _arrays(rng)
    data = encode_frame({"type": "scene", "revision": 3}, arrays)
    (size,) = struct.unpack_from("<I", data, 0)
    header = json.loads(data[4 : 4 + size].decode("utf-8"))
    assert header["type"] == "scene" and header["revision"] == 3
    first = min(info["offset"] for info in header["arrays"].values())
    assert first % 8 == 0 and first >= 4 + size
    assert data[4 + size : first] == bytes(first - 4 - size)  # zero padding
    for name, a in arrays.items():
        info = header["arrays"][name]
        assert info["dtype"] == a.dtype.name and info["shape"] == list(a.shape)
        assert info["offset"] % 8 == 0
        raw = data[info["offset"] : info["offset"] + a.nbytes]
        assert raw == a.astype(a.dtype.newbyteorder("<")).tobytes(order="C")
    assert len(data) % 8 == 0


def test_round_trip_and_big_endian_input():
    rng = np.random.default_rng(2)
    arrays = _arrays(rng)
    arrays["big"] = np.arange(6, dtype=">u4").reshape(2, 3)
    arrays["strided"] = np.arange(20, dtype=np.float32).reshape(4, 5)[:, ::2]
    header, back = decode_frame(encode_frame({"type": "lighting", "seq": 7}, arrays))
    assert header["seq"] == 7
    for name, a in arrays.items():
        assert back[name].shape == a.shape
        exact(back[name], a)
    assert back["big"].dtype.byteorder in "<="


def test_empty_arrays_and_no_arrays():
    header, back = decode_frame(encode_frame({"type": "x"}, {}))
    assert header == {"type": "x", "arrays": {}} and back == {}
    _, back = decode_frame(encode_frame({"type": "x"}, {"e": np.zeros((0, 3), np.float32)}))
    assert back["e"].shape == (0, 3)


def test_unsupported_arrays_and_broken_frames_are_refused():
    with pytest.raises(FrameError, match="float64"):
        encode_frame({"type": "x"}, {"a": np.zeros(3)})
    good = encode_frame({"type": "x"}, {"a": np.ones(4, np.float32)})
    with pytest.raises(FrameError):
        decode_frame(good[:2])
    with pytest.raises(FrameError):
        decode_frame(good[:-4])  # the array runs past the end
    with pytest.raises(FrameError):
        decode_frame(struct.pack("<I", 10**6) + good[4:])
