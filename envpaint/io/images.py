"""Load and save images by file extension, always as linear RGB inside envpaint.

- ``.exr`` and ``.hdr`` hold linear radiance and are read and written as is.
- ``.png`` and ``.jpg``/``.jpeg`` (through Pillow) are display images: they are decoded
  from sRGB to linear on load, and ``save_image`` writes PNG as 8-bit sRGB after
  multiplying by ``2 ** exposure``.

Every failure is an :class:`~envpaint.errors.ImageError` naming the file. PNG and JPEG
files are refused before decoding when they declare more than :data:`MAX_PIXELS`
pixels (decompression bombs), and only Pillow's PNG and JPEG decoders are used, whatever
the bytes claim to be. ``parse_image(bytes, suffix)`` decodes uploads without a file.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray
from PIL import Image, UnidentifiedImageError

from envpaint.errors import ImageError
from envpaint.filetypes import IMAGE
from envpaint.io.exr import load_exr, parse_exr, save_exr
from envpaint.io.hdr import load_hdr, parse_hdr, save_hdr, write_atomic

LOAD_TYPES = IMAGE.endings  # .exr, .hdr, .png, .jpg, .jpeg
SAVE_TYPES = (".exr", ".hdr", ".png")
_LDR_TYPES = (".png", ".jpg", ".jpeg")
_LDR_FORMATS = ("PNG", "JPEG")
MAX_PIXELS = 8192 * 4096
"""Most pixels a PNG or JPEG may declare; larger ones are refused before decoding."""
MAX_PIXELS_PER_BYTE = 2048
"""A PNG or JPEG must hold at least one byte per this many pixels (PNG: per this many
bytes of 8-bit samples). Real files hold far more (deflate packs at most about 1032:1,
flat JPEGs about 64 to 200 pixels per byte): a few bytes cannot keep the decoder busy on
a huge declared image."""
_MIN_BITS = {"RGB": 24, "RGBA": 32, "LA": 16, "I;16": 16, "I;16B": 16, "I;16L": 16, "I": 16}
MAX_LDR_BYTES = 256 * 2**20
"""Largest PNG or JPEG file ``load_image`` reads."""


def load_image(path: str | os.PathLike[str]) -> NDArray[np.float32]:
    """Read an image as (H, W, 3) float32 linear RGB, row 0 = top.

    PNG/JPEG are decoded from sRGB (alpha is dropped, grey is copied to R, G, B).
    """
    path = Path(path)
    suffix = _suffix(path, LOAD_TYPES)
    if suffix == ".exr":
        return load_exr(path)
    if suffix == ".hdr":
        return load_hdr(path)
    try:
        with path.open("rb") as fh:
            data = fh.read(MAX_LDR_BYTES + 1)
    except OSError as exc:
        raise ImageError(f"cannot read file: {exc.strerror or exc}", path) from None
    if len(data) > MAX_LDR_BYTES:
        raise ImageError(f"file too large: over {MAX_LDR_BYTES >> 20} MiB", path)
    return _decode_ldr(data, path)


def parse_image(data: bytes, suffix: str, source: str | os.PathLike[str] | None = None
                ) -> NDArray[np.float32]:
    """Decode the bytes of an image file of type ``suffix`` (".exr", "png", ...) as
    ``load_image`` decodes the file. ``source`` is named in errors."""
    kind = "." + suffix.lower().lstrip(".")
    name = None if source is None else Path(source)
    _suffix(Path("image" + kind), LOAD_TYPES, name)
    if not isinstance(data, bytes | bytearray | memoryview):
        raise ImageError(f"expected bytes, got {type(data).__name__}", name)
    if kind == ".exr":
        return parse_exr(data, name)
    if kind == ".hdr":
        return parse_hdr(bytes(data), name)
    return _decode_ldr(bytes(data), name)


def save_image(path: str | os.PathLike[str], linear_rgb: ArrayLike, *,
               exposure: float = 0.0) -> None:
    """Write (H, W, 3) linear RGB to ``.exr``, ``.hdr`` or ``.png``, atomically.

    ``exposure`` (stops) applies to PNG only: the PNG holds
    ``to_srgb8(linear_rgb, exposure)``. EXR and HDR store the radiance unchanged.
    """
    path = Path(path)
    suffix = _suffix(path, SAVE_TYPES)
    if suffix == ".exr":
        save_exr(path, linear_rgb)
    elif suffix == ".hdr":
        save_hdr(path, linear_rgb)
    else:
        img = np.asarray(linear_rgb)
        if img.ndim != 3 or img.shape[2] != 3 or 0 in img.shape:
            raise ImageError(f"PNG: expected a non-empty (H, W, 3) RGB image, got shape "
                             f"{img.shape}", path)
        if not np.isfinite(img).all():
            raise ImageError("PNG: cannot write NaN or infinite values", path)
        stream = io.BytesIO()
        Image.fromarray(to_srgb8(img, exposure)).save(stream, format="PNG")
        write_atomic(path, stream.getvalue())


def to_srgb8(linear: ArrayLike, exposure: float = 0.0) -> NDArray[np.uint8]:
    """Display encoding: ``linear * 2**exposure``, clipped to [0, 1], sRGB, 8 bits.

    Any shape; NaN maps to 0 and +inf to 255.
    """
    x = np.asarray(linear, dtype=np.float64) * 2.0**exposure
    x = np.clip(np.nan_to_num(x, nan=0.0, posinf=1.0, neginf=0.0), 0.0, 1.0)
    encoded = np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)
    return np.round(encoded * 255.0).astype(np.uint8)


def _decode_ldr(data: bytes, path: Path | None) -> NDArray[np.float32]:
    try:
        with Image.open(io.BytesIO(data), formats=_LDR_FORMATS) as im:
            width, height = im.size
            if width * height > MAX_PIXELS:
                raise ImageError(f"image too large: {width} x {height} pixels (at most "
                                 f"{MAX_PIXELS:,}); refused before decoding", path)
            bits = 8 if im.format == "JPEG" else _MIN_BITS.get(im.mode, 1)
            if len(data) * MAX_PIXELS_PER_BYTE * 8 < width * height * bits:
                raise ImageError(f"corrupt image: {len(data):,} bytes cannot hold "
                                 f"{width} x {height} pixels", path)
            im.load()
            if im.mode in ("I;16", "I;16B", "I;16L", "I"):
                codes = np.clip(np.asarray(im), 0, 65535).astype(np.uint16)
                return _LINEAR_16[codes][..., None].repeat(3, axis=-1)
            return _LINEAR_8[np.asarray(im.convert("RGB"))]
    except ImageError:
        raise
    except UnidentifiedImageError:  # its message names the BytesIO object, not the file
        raise ImageError("cannot decode image: not a PNG or JPEG file", path) from None
    except Image.DecompressionBombError:
        raise ImageError(f"image too large: over {MAX_PIXELS:,} pixels; refused before "
                         "decoding", path) from None
    except Exception as exc:  # Pillow's decoders raise OSError, ValueError, SyntaxError...
        text = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise ImageError(f"cannot decode image: {text}", path) from None


def srgb_to_linear(encoded: ArrayLike) -> NDArray[np.float64]:
    """The sRGB decoding curve for values in [0, 1] (IEC 61966-2-1)."""
    c = np.asarray(encoded, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


# linear float32 of every 8- and 16-bit sRGB code: decoding is one lookup per value
_LINEAR_8 = srgb_to_linear(np.arange(256) / 255.0).astype(np.float32)
_LINEAR_16 = srgb_to_linear(np.arange(65536) / 65535.0).astype(np.float32)


def _suffix(path: Path, allowed: tuple[str, ...], source: Path | None = None) -> str:
    suffix = path.suffix.lower()
    if suffix not in allowed:
        raise ImageError(f"unsupported image type {suffix or '(no extension)'!r}: use "
                         f"{', '.join(allowed)}", source or path)
    return suffix
