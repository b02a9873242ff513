"""Radiance RGBE (``.hdr``) images: a small reader and writer of our own.

``parse_hdr(bytes)`` is the loader and ``load_hdr(path)`` a thin wrapper; ``save_hdr``
writes RLE scanlines atomically. Images are (H, W, 3) float32 linear RGB, row 0 at the
top of the file (the ``-Y H +X W`` orientation, the only one we accept). The reader
takes new-style RLE scanlines and flat ones; old-style RLE (``1 1 1 n`` repeat pixels,
which no current writer emits) is read as flat pixels.

Every malformed input raises :class:`~envpaint.errors.ImageError` with a message that
starts with ``HDR:`` and says what was wrong. The reader checks the declared size
against the data before it allocates anything, so a hostile header cannot make it
allocate gigabytes. ``EXPOSURE`` and ``COLORCORR`` header lines are ignored, as
Blender, three.js and Mitsuba ignore them.

``write_atomic`` is the temp-file, fsync and rename helper that every writer in
``envpaint.io`` shares.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from envpaint.errors import ImageError
from envpaint.io import atomic

MAX_SIDE = 32768
"""Largest width or height the reader and the writer accept."""

_MAX_HEADER = 65536
_RLE_MIN_WIDTH, _RLE_MAX_WIDTH = 8, 0x7FFF
_MIN_RUN = 4  # shorter runs are cheaper as literals
_RES_LINE = re.compile(rb"([-+])([XY]) (\d{1,9}) ([-+])([XY]) (\d{1,9})")

Source = str | Path | None


def parse_hdr(data: bytes, source: Source = None) -> NDArray[np.float32]:
    """Decode a Radiance RGBE file. Returns (H, W, 3) float32 linear RGB, row 0 = top."""
    if not isinstance(data, bytes | bytearray | memoryview):
        raise ImageError(f"HDR: expected bytes, got {type(data).__name__}", source)
    buf = bytes(data)
    width, height, pos = _parse_header(buf, source)
    rgbe = _decode_scanlines(buf, pos, width, height, source)
    return _rgbe_to_float(rgbe)


def load_hdr(path: str | os.PathLike[str]) -> NDArray[np.float32]:
    """Read a ``.hdr`` file: (H, W, 3) float32 linear RGB, row 0 = top."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ImageError(f"HDR: cannot read file: {exc.strerror or exc}", path) from None
    return parse_hdr(data, path)


def encode_hdr(image: ArrayLike, source: Source = None) -> bytes:
    """The bytes of a ``.hdr`` file for (H, W, 3) linear RGB, with RLE scanlines."""
    img = _checked_image(image, source)
    height, width = img.shape[:2]
    rgbe = _float_to_rgbe(img, source)
    out = bytearray(b"#?RADIANCE\n# written by envpaint\nFORMAT=32-bit_rle_rgbe\n\n")
    out += f"-Y {height} +X {width}\n".encode("ascii")
    if not _RLE_MIN_WIDTH <= width <= _RLE_MAX_WIDTH:
        out += rgbe.tobytes()  # the format only allows flat scanlines at these widths
        return bytes(out)
    line_start = bytes((2, 2, width >> 8, width & 0xFF))
    for row in rgbe:
        out += line_start
        for channel in range(4):
            _rle_channel(np.ascontiguousarray(row[:, channel]), out)
    return bytes(out)


def save_hdr(path: str | os.PathLike[str], image: ArrayLike) -> None:
    """Write (H, W, 3) linear RGB, values >= 0 and finite, as an RLE ``.hdr`` file.

    The write is atomic (see :func:`write_atomic`): on any error ``path`` is untouched.
    """
    write_atomic(path, encode_hdr(image, Path(path)))


def write_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    """``io.atomic.write_atomic`` raising ImageError (the image writers' helper)."""
    atomic.write_atomic(path, data, error=ImageError)


# --- reading -------------------------------------------------------------------------


def _read_line(buf: bytes, pos: int, source: Source) -> tuple[bytes, int]:
    end = buf.find(b"\n", pos, _MAX_HEADER)
    if end < 0:
        if len(buf) < _MAX_HEADER:
            raise ImageError("HDR: truncated: the file ends inside the header", source)
        raise ImageError(f"HDR: bad header: longer than {_MAX_HEADER} bytes", source)
    return buf[pos:end].rstrip(b"\r"), end + 1


def _parse_header(buf: bytes, source: Source) -> tuple[int, int, int]:
    """(width, height, offset of the first scanline)."""
    if not buf.startswith((b"#?RADIANCE", b"#?RGBE")):
        raise ImageError("HDR: bad header: expected '#?RADIANCE' or '#?RGBE'", source)
    _, pos = _read_line(buf, 0, source)
    while True:
        line, pos = _read_line(buf, pos, source)
        if not line:
            break
        if _RES_LINE.fullmatch(line):  # a few writers omit the blank line
            return (*_parse_resolution(line, source), pos)
        if line.startswith(b"FORMAT="):
            fmt = line[7:].strip()
            if fmt == b"32-bit_rle_xyze":
                raise ImageError("HDR: unsupported format '32-bit_rle_xyze': only RGB "
                                 "(FORMAT=32-bit_rle_rgbe) is supported", source)
            if fmt != b"32-bit_rle_rgbe":
                raise ImageError(f"HDR: bad header: unknown FORMAT {_show(fmt)}", source)
    line, pos = _read_line(buf, pos, source)
    return (*_parse_resolution(line, source), pos)


def _parse_resolution(line: bytes, source: Source) -> tuple[int, int]:
    match = _RES_LINE.fullmatch(line)
    if match is None:
        raise ImageError(f"HDR: bad resolution line: expected '-Y <height> +X <width>', "
                         f"got {_show(line)}", source)
    sign1, axis1, n1, sign2, axis2, n2 = match.groups()
    if (sign1, axis1, sign2, axis2) != (b"-", b"Y", b"+", b"X"):
        raise ImageError(f"HDR: unsupported orientation {_show(line)}: only '-Y H +X W' "
                         "(rows top to bottom, pixels left to right) is supported", source)
    height, width = int(n1), int(n2)
    if width < 1 or height < 1:
        raise ImageError(f"HDR: bad resolution: {width} x {height} is empty", source)
    if width > MAX_SIDE or height > MAX_SIDE:
        raise ImageError(f"HDR: image too large: {width} x {height} "
                         f"(at most {MAX_SIDE} per side)", source)
    return width, height


def _min_scanline_bytes(width: int) -> int:
    """Fewest bytes any valid scanline of this width can take."""
    if _RLE_MIN_WIDTH <= width <= _RLE_MAX_WIDTH:
        return 4 + 4 * 2 * -(-width // 127)  # marker + one 127-pixel run per 2 bytes
    return 4 * width


def _decode_scanlines(buf: bytes, pos: int, width: int, height: int,
                      source: Source) -> NDArray[np.uint8]:
    need = height * _min_scanline_bytes(width)
    if len(buf) - pos < need:
        raise ImageError(f"HDR: truncated: a {width} x {height} image needs at least {need} "
                         f"bytes of pixels, the file has {len(buf) - pos}", source)
    out = np.empty((height, width, 4), dtype=np.uint8)
    rle_ok = _RLE_MIN_WIDTH <= width <= _RLE_MAX_WIDTH
    for y in range(height):
        head = buf[pos:pos + 4]
        if rle_ok and len(head) == 4 and head[0] == 2 and head[1] == 2 and head[2] < 128:
            if (head[2] << 8 | head[3]) != width:
                raise ImageError(f"HDR: bad scanline {y}: its RLE width "
                                 f"{head[2] << 8 | head[3]} is not the image width {width}",
                                 source)
            pos = _decode_rle_line(buf, pos + 4, out[y], y, source)
        else:
            end = pos + 4 * width
            if end > len(buf):
                raise ImageError(f"HDR: truncated: the file ends in scanline {y}", source)
            out[y] = np.frombuffer(buf, np.uint8, 4 * width, pos).reshape(width, 4)
            pos = end
    return out


def _decode_rle_line(buf: bytes, pos: int, row: NDArray[np.uint8], y: int,
                     source: Source) -> int:
    """Decode one new-style RLE scanline into ``row`` (W, 4); returns the new offset."""
    width, size = row.shape[0], len(buf)
    for channel in range(4):
        dest = row[:, channel]
        x = 0
        while x < width:
            if pos >= size:
                raise ImageError(f"HDR: truncated: the file ends in scanline {y}", source)
            count = buf[pos]
            pos += 1
            if count > 128:
                count -= 128
                if pos >= size:
                    raise ImageError(f"HDR: truncated: the file ends in scanline {y}", source)
                _check_run(x, count, width, y, source)
                dest[x:x + count] = buf[pos]
                pos += 1
            else:
                if count == 0:
                    raise ImageError(f"HDR: bad scanline {y}: a run of length 0", source)
                _check_run(x, count, width, y, source)
                if pos + count > size:
                    raise ImageError(f"HDR: truncated: the file ends in scanline {y}", source)
                dest[x:x + count] = np.frombuffer(buf, np.uint8, count, pos)
                pos += count
            x += count
    return pos


def _check_run(x: int, count: int, width: int, y: int, source: Source) -> None:
    if x + count > width:
        raise ImageError(f"HDR: bad scanline {y}: a run of {count} at pixel {x} overruns "
                         f"the {width}-pixel scanline", source)


def _rgbe_to_float(rgbe: NDArray[np.uint8]) -> NDArray[np.float32]:
    """Radiance's ``colr_color``: (m + 0.5) * 2^(e - 136), and 0 where e == 0."""
    exponent = rgbe[..., 3:4].astype(np.int32)
    scale = np.where(exponent > 0, np.ldexp(1.0, exponent - 136), 0.0)
    return ((rgbe[..., :3] + 0.5) * scale).astype(np.float32)


# --- writing -------------------------------------------------------------------------


def _checked_image(image: ArrayLike, source: Source) -> NDArray[np.float64]:
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ImageError(f"HDR: expected an (H, W, 3) RGB image, got shape {img.shape}", source)
    if not (np.issubdtype(img.dtype, np.floating) or np.issubdtype(img.dtype, np.integer)):
        raise ImageError(f"HDR: expected real pixel values, got dtype {img.dtype}", source)
    height, width = img.shape[:2]
    if not (1 <= width <= MAX_SIDE and 1 <= height <= MAX_SIDE):
        raise ImageError(f"HDR: cannot write a {width} x {height} image "
                         f"(1 to {MAX_SIDE} per side)", source)
    img = img.astype(np.float64)
    bad = ~np.isfinite(img)
    if bad.any():
        raise ImageError(f"HDR: cannot write {int(bad.sum())} NaN or infinite values", source)
    if (img < 0).any():
        raise ImageError(f"HDR: cannot write negative values (min {img.min():g}); "
                         "RGBE stores only radiance >= 0", source)
    return img


def _float_to_rgbe(img: NDArray[np.float64], source: Source) -> NDArray[np.uint8]:
    """Radiance's ``setcolr``: a shared exponent from the largest channel, truncated."""
    peak = img.max(axis=2)
    if peak.max() >= 2.0**127:
        raise ImageError(f"HDR: value {peak.max():g} is too large for RGBE (< 2^127)", source)
    _, exponent = np.frexp(peak)  # peak = mantissa * 2^exponent, mantissa in [0.5, 1)
    zero = peak < 1e-32
    mant = np.floor(np.ldexp(img, (8 - exponent)[..., None]))
    rgbe = np.empty((*img.shape[:2], 4), dtype=np.uint8)
    rgbe[..., :3] = np.clip(mant, 0, 255)
    rgbe[..., 3] = np.clip(exponent + 128, 0, 255)
    rgbe[zero] = 0
    return rgbe


def _rle_channel(values: NDArray[np.uint8], out: bytearray) -> None:
    """Append one channel of one scanline, run-length encoded, to ``out``."""
    n = values.shape[0]
    starts = np.flatnonzero(np.diff(values)) + 1
    starts = np.concatenate(([0], starts))
    lengths = np.diff(np.append(starts, n))
    long_runs = lengths >= _MIN_RUN
    cursor = 0
    for start, length in zip(starts[long_runs].tolist(), lengths[long_runs].tolist(),
                             strict=True):
        _literals(values, cursor, start, out)
        value, left = int(values[start]), length
        while left > 0:
            step = min(left, 127)
            out += bytes((128 + step, value))
            left -= step
        cursor = start + length
    _literals(values, cursor, n, out)


def _literals(values: NDArray[np.uint8], start: int, stop: int, out: bytearray) -> None:
    while start < stop:
        step = min(stop - start, 128)
        out.append(step)
        out += values[start:start + step].tobytes()
        start += step


def _show(raw: bytes) -> str:
    """A short, printable rendering of header bytes for an error message."""
    text = raw[:60].decode("ascii", errors="replace")
    return repr(text + ("..." if len(raw) > 60 else ""))
