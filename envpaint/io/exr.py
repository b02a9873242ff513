"""OpenEXR images through the official bindings (``OpenEXR.File``, openexr 3.x).

``parse_exr(bytes)`` is the loader and ``load_exr(path)`` a thin wrapper; ``save_exr``
writes atomically. Images are (H, W, 3) float32 linear RGB with row 0 at the top of the
data window. The reader takes R, G, B (A is dropped) or Y (grey, copied to R, G, B), as
HALF or FLOAT. The writer uses lossless ZIP compression, so float32 round-trips exactly
and ``half=True`` round-trips to half precision.

Errors are :class:`~envpaint.errors.ImageError` with messages that start with ``EXR:``.
Before the bindings see a file, :func:`_check_headers` reads its headers (every part's)
and refuses deep data, sizes over :data:`MAX_SIDE` / :data:`MAX_PIXELS`, more decoded
bytes than :data:`MAX_DECODED_BYTES` (the bindings allocate every channel of every part
before they read a pixel), far more than the file could hold, or a file too short for
its chunk table: a few hostile bytes cannot make the reader allocate gigabytes.
"""

from __future__ import annotations

import io
import math
import os
import struct
from pathlib import Path

import numpy as np
import OpenEXR
from numpy.typing import ArrayLike, NDArray

from envpaint.errors import ImageError
from envpaint.io.hdr import write_atomic

MAGIC = b"\x76\x2f\x31\x01"
HALF_MAX = 65504.0
_FLOAT_TYPES = (np.float16, np.float32)
MAX_SIDE = 32768
"""Largest width or height the reader accepts (as the HDR reader)."""
MAX_PIXELS = 16384 * 8192
"""Most pixels the reader accepts in one part."""
MAX_DECODED_BYTES = 2 * 2**30
"""Most bytes of decoded channels (every channel of every part) the reader accepts."""
MAX_RATIO = 16384
"""Above 16 MiB decoded, a file must hold at least one byte per MAX_RATIO decoded bytes
(flat images compress up to about 7000:1 with DWAB, 2000:1 with DWAA or HTJ2K)."""
_RATIO_FREE_BYTES = 16 * 2**20
_TILED, _LONG_NAMES, _DEEP, _MULTIPART = 0x200, 0x400, 0x800, 0x1000
_LINES_PER_CHUNK = {0: 1, 1: 1, 2: 1, 3: 16, 4: 32, 5: 16, 6: 32, 7: 32, 8: 32, 9: 256,
                    10: 256, 11: 32}  # by compression; others: at most 256
_MIN_CHUNK_BYTES = 16  # an offset-table entry and a chunk's smallest header

Source = str | Path | None


def parse_exr(data: bytes, source: Source = None) -> NDArray[np.float32]:
    """Decode an OpenEXR file (first part). Returns (H, W, 3) float32 linear RGB."""
    if not isinstance(data, bytes | bytearray | memoryview):
        raise ImageError(f"EXR: expected bytes, got {type(data).__name__}", source)
    data = bytes(data)
    if not data.startswith(MAGIC):
        raise ImageError("EXR: not an OpenEXR file (bad magic number)", source)
    _check_headers(data, source)
    try:
        exr = OpenEXR.File(io.BytesIO(data), separate_channels=True)
        channels = {name: ch.pixels for name, ch in exr.channels().items()}
    except Exception as exc:  # the bindings raise RuntimeError, ValueError, ...
        raise ImageError(f"EXR: corrupt or truncated file ({exc})", source) from None
    return _to_rgb(channels, source)


def load_exr(path: str | os.PathLike[str]) -> NDArray[np.float32]:
    """Read an ``.exr`` file: (H, W, 3) float32 linear RGB, row 0 = top."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ImageError(f"EXR: cannot read file: {exc.strerror or exc}", path) from None
    return parse_exr(data, path)


def encode_exr(image: ArrayLike, *, half: bool = False, source: Source = None) -> bytes:
    """The bytes of a ZIP-compressed RGB ``.exr`` file for (H, W, 3) linear RGB."""
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] != 3 or 0 in img.shape:
        raise ImageError(f"EXR: expected a non-empty (H, W, 3) RGB image, got shape "
                         f"{img.shape}", source)
    if not (np.issubdtype(img.dtype, np.floating) or np.issubdtype(img.dtype, np.integer)):
        raise ImageError(f"EXR: expected real pixel values, got dtype {img.dtype}", source)
    bad = ~np.isfinite(img)
    if bad.any():
        raise ImageError(f"EXR: cannot write {int(bad.sum())} NaN or infinite values", source)
    if half:
        peak = float(np.abs(img).max())
        if peak > HALF_MAX:
            raise ImageError(f"EXR: value {peak:g} exceeds the half-float range "
                             f"({HALF_MAX:g}); write with half=False", source)
    pixels = np.ascontiguousarray(img, dtype=np.float16 if half else np.float32)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    if OpenEXR.global_thread_count() == 0:  # compress the line blocks on every core
        OpenEXR.set_global_thread_count(len(os.sched_getaffinity(0)) if hasattr(
            os, "sched_getaffinity") else os.cpu_count() or 1)
    try:
        stream = io.BytesIO()
        OpenEXR.File(header, {"RGB": pixels}).write(stream)
    except Exception as exc:  # the bindings raise RuntimeError, ValueError, ...
        raise ImageError(f"EXR: cannot encode the image ({exc})", source) from None
    return stream.getvalue()


def save_exr(path: str | os.PathLike[str], image: ArrayLike, *, half: bool = False) -> None:
    """Write (H, W, 3) linear RGB as a ZIP-compressed ``.exr`` (FLOAT, or HALF if ``half``).

    NaN and infinite values are refused. The write is atomic: the data go to a temporary
    file in the same folder, which is fsynced and renamed; on any error ``path`` is untouched.
    """
    write_atomic(path, encode_exr(image, half=half, source=Path(path)))


def _to_rgb(channels: dict[str, NDArray[np.generic]], source: Source) -> NDArray[np.float32]:
    labels: tuple[str, ...]
    if {"R", "G", "B"} <= channels.keys():
        labels = ("R", "G", "B")
    elif "Y" in channels:
        labels = ("Y",)
    else:
        raise ImageError(f"EXR: unsupported channels {sorted(channels)}: need R, G, B "
                         "(A optional) or Y", source)
    planes = [channels[name] for name in labels]
    for name, plane in zip(labels, planes, strict=True):
        if plane.dtype not in _FLOAT_TYPES:
            raise ImageError(f"EXR: channel {name} holds {plane.dtype} pixels; expected "
                             "HALF or FLOAT", source)
        if plane.ndim != 2 or plane.shape != planes[0].shape:
            raise ImageError(f"EXR: channel {name} has shape {plane.shape}; channels must "
                             "be full resolution (no subsampling)", source)
    rgb = np.stack(planes * (3 // len(planes)), axis=-1).astype(np.float32)
    if rgb.size == 0:
        raise ImageError("EXR: the image is empty", source)
    bad = ~np.isfinite(rgb).all(axis=-1)
    if bad.any():
        raise ImageError(f"EXR: {int(bad.sum())} pixels hold NaN or infinite values",
                         source)
    return rgb


# --- header checks, before the bindings allocate ------------------------------------------


class _Header:
    """The attributes of one part that size its pixels."""

    def __init__(self) -> None:
        self.window: tuple[int, int, int, int] | None = None
        self.channels: list[tuple[str, int, int, int]] = []  # name, type, x/y sampling
        self.tiles: tuple[int, int] | None = None
        self.chunks: int | None = None
        self.kind = b""  # the "type" attribute (multi-part files): scanlineimage, ...
        self.compression = -1


def _check_headers(data: bytes, source: Source) -> None:
    """Refuse, before decoding, a file whose headers declare more than we will allocate."""
    if len(data) < 8:
        raise ImageError("EXR: truncated: the file ends inside the header", source)
    flags = struct.unpack_from("<I", data, 4)[0]
    if flags & 0xFF != 2:
        raise ImageError(f"EXR: unsupported file version {flags & 0xFF} (expected 2)", source)
    if flags & _DEEP:
        raise ImageError("EXR: deep data is not supported (only flat images)", source)
    pos, headers = 8, []
    while True:
        header, pos = _read_header(data, pos, source)
        headers.append(header)
        if not flags & _MULTIPART or data[pos:pos + 1] == b"\0":
            break
    decoded, chunks = 0, 0
    for header in headers:
        if header.kind.startswith(b"deep"):
            raise ImageError("EXR: deep data is not supported (only flat images)", source)
        if header.window is None or not header.channels:
            raise ImageError("EXR: bad header: no dataWindow or no channels", source)
        x0, y0, x1, y1 = header.window
        width, height = x1 - x0 + 1, y1 - y0 + 1
        if width < 1 or height < 1:
            raise ImageError(f"EXR: bad header: the data window is empty ({width} x {height})",
                             source)
        if width > MAX_SIDE or height > MAX_SIDE or width * height > MAX_PIXELS:
            raise ImageError(f"EXR: image too large: {width} x {height} (at most {MAX_SIDE} "
                             f"per side and {MAX_PIXELS:,} pixels)", source)
        for name, kind, xs, ys in header.channels:
            if xs < 1 or ys < 1:
                raise ImageError(f"EXR: bad header: channel {name!r} has sampling {xs} x {ys}",
                                 source)
            decoded += -(-width // xs) * -(-height // ys) * (2 if kind == 1 else 4)
        if header.chunks is not None:
            chunks += max(header.chunks, 1)
        elif header.tiles is not None and (header.kind == b"tiledimage" or (
                flags & _TILED and not flags & _MULTIPART)):
            tx, ty = header.tiles
            chunks += -(-width // max(tx, 1)) * -(-height // max(ty, 1))
        else:
            chunks += math.ceil(height / _LINES_PER_CHUNK.get(header.compression, 256))
    if decoded > MAX_DECODED_BYTES:
        raise ImageError(f"EXR: image too large: {decoded / 2**20:,.0f} MiB of channels "
                         f"(at most {MAX_DECODED_BYTES >> 20:,} MiB)", source)
    if decoded > _RATIO_FREE_BYTES and decoded > MAX_RATIO * len(data):
        raise ImageError(f"EXR: corrupt file: {len(data):,} bytes cannot hold "
                         f"{decoded / 2**20:,.0f} MiB of pixels", source)
    if len(data) - pos < _MIN_CHUNK_BYTES * chunks:
        raise ImageError(f"EXR: truncated: the header declares {chunks:,} chunks, the file "
                         f"has {max(len(data) - pos, 0):,} bytes after the header", source)


def _read_header(data: bytes, pos: int, source: Source) -> tuple[_Header, int]:
    """One header's attributes from ``pos``; returns it and the offset after its end byte."""
    header = _Header()
    while True:
        name, pos = _read_name(data, pos, source)
        if not name:
            return header, pos
        kind, pos = _read_name(data, pos, source)
        if pos + 4 > len(data):
            raise ImageError("EXR: truncated: the file ends inside the header", source)
        size = struct.unpack_from("<i", data, pos)[0]
        pos += 4
        if size < 0 or pos + size > len(data):
            raise ImageError(f"EXR: bad header: attribute {_text(name)} has size {size}",
                             source)
        value = data[pos:pos + size]
        pos += size
        if name == b"dataWindow" and kind == b"box2i" and size == 16:
            header.window = struct.unpack("<4i", value)
        elif name == b"channels" and kind == b"chlist":
            header.channels = _channels(value, source)
        elif name == b"tiles" and kind == b"tiledesc" and size == 9:
            header.tiles = struct.unpack_from("<2I", value)
        elif name == b"chunkCount" and kind == b"int" and size == 4:
            header.chunks = struct.unpack("<i", value)[0]
        elif name == b"compression" and kind == b"compression" and size == 1:
            header.compression = value[0]
        elif name == b"type" and kind == b"string":
            header.kind = value.rstrip(b"\0")


def _read_name(data: bytes, pos: int, source: Source) -> tuple[bytes, int]:
    end = data.find(b"\0", pos, pos + 256)
    if end < 0:
        if len(data) - pos < 256:
            raise ImageError("EXR: truncated: the file ends inside the header", source)
        raise ImageError("EXR: bad header: a name longer than 255 bytes", source)
    return data[pos:end], end + 1


def _channels(value: bytes, source: Source) -> list[tuple[str, int, int, int]]:
    out, pos = [], 0
    while pos < len(value) and value[pos] != 0:
        name, pos = _read_name(value, pos, source)
        if pos + 16 > len(value):
            raise ImageError("EXR: bad header: the channel list is cut short", source)
        kind, _, xs, ys = struct.unpack_from("<iI2i", value, pos)
        out.append((_text(name), kind, xs, ys))
        pos += 16
    return out


def _text(raw: bytes) -> str:
    return repr(raw[:40].decode("latin-1"))
