"""Binary WebSocket frames (docs/protocol.md, "Frames"): a JSON header, then aligned arrays.

    u32 little-endian   H, the byte length of the header
    H bytes             UTF-8 JSON header: the message, with
                        "arrays": {name: {dtype, shape, offset}}
    zero padding        to a multiple of 8
    array bytes         each at its offset (from the frame's start, 8-aligned), little-endian,
                        C order
"""

from __future__ import annotations

import json
import struct
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

DTYPES = ("float32", "uint32", "int32", "uint16", "uint8")
ALIGN = 8


class FrameError(ValueError):
    """A frame that cannot be encoded (unsupported array) or decoded (malformed bytes)."""


def _aligned(n: int) -> int:
    return -(-n // ALIGN) * ALIGN


def _header_bytes(message: Mapping[str, Any], layout: dict[str, dict[str, Any]]) -> bytes:
    head = dict(message)
    head["arrays"] = layout
    return json.dumps(head, separators=(",", ":"), allow_nan=False).encode("utf-8")


def encode_frame(message: Mapping[str, Any], arrays: Mapping[str, NDArray[Any]]) -> bytes:
    """One binary frame: ``message`` (JSON-able, without "arrays") and its named arrays."""
    blobs: list[tuple[str, np.ndarray]] = []
    for name, array in arrays.items():
        a = np.asarray(array)
        if a.dtype.name not in DTYPES:
            raise FrameError(f"array {name!r}: dtype {a.dtype} is not one of {', '.join(DTYPES)}")
        blobs.append((name, np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<"))))
    # The offsets are absolute, so the header's length depends on them and they on it:
    # recompute until the length is stable (at most a few rounds, as digits only grow).
    size = 0
    layout: dict[str, dict[str, Any]] = {}
    while True:
        layout, offset = {}, _aligned(4 + size)
        for name, a in blobs:
            layout[name] = {"dtype": a.dtype.name, "shape": list(a.shape), "offset": offset}
            offset = _aligned(offset + a.nbytes)
        header = _header_bytes(message, layout)
        if len(header) == size:
            break
        size = len(header)
    out = bytearray(offset)
    out[0:4] = struct.pack("<I", size)
    out[4 : 4 + size] = header
    for name, a in blobs:
        start = int(layout[name]["offset"])
        out[start : start + a.nbytes] = a.tobytes()
    return bytes(out)


def decode_frame(data: bytes) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
    """(header, arrays) of a binary frame; the header keeps its "arrays" layout."""
    if len(data) < 4:
        raise FrameError("frame shorter than its length prefix")
    (size,) = struct.unpack_from("<I", data, 0)
    if 4 + size > len(data):
        raise FrameError(f"header length {size} runs past the frame ({len(data)} bytes)")
    try:
        header = json.loads(bytes(data[4 : 4 + size]).decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FrameError(f"header is not UTF-8 JSON: {exc}") from None
    arrays: dict[str, NDArray[Any]] = {}
    for name, info in header.get("arrays", {}).items():
        dtype = np.dtype(info["dtype"]).newbyteorder("<")
        shape, offset = info["shape"], info["offset"]
        count = int(np.prod(shape, dtype=np.int64))
        if offset % ALIGN or offset < 4 + size or offset + count * dtype.itemsize > len(data):
            raise FrameError(f"array {name!r}: bad offset {offset} for {count} values")
        arrays[name] = np.frombuffer(data, dtype=dtype, count=count, offset=offset).reshape(shape)
    return header, arrays
