"""Load and save images by file extension, always as linear RGB inside envpaint.

- ``.exr`` and ``.hdr`` hold linear radiance and are read and written as is.
- ``.png`` and ``.jpg``/``.jpeg`` (through Pillow) are display images: they are decoded
  from sRGB to linear on load, and ``save_image`` writes PNG as 8-bit sRGB after
  multiplying by ``2 ** exposure``.

Every failure is an :class:`~envpaint.errors.ImageError` naming the file.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray
from PIL import Image

from envpaint.errors import ImageError
from envpaint.io.exr import load_exr, save_exr
from envpaint.io.hdr import load_hdr, save_hdr, write_atomic

LOAD_TYPES = (".exr", ".hdr", ".png", ".jpg", ".jpeg")
SAVE_TYPES = (".exr", ".hdr", ".png")
_LDR_TYPES = (".png", ".jpg", ".jpeg")
_PIL_ERRORS = (OSError, ValueError, SyntaxError, EOFError, Image.DecompressionBombError)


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
        data = path.read_bytes()
    except OSError as exc:
        raise ImageError(f"cannot read file: {exc.strerror or exc}", path) from None
    return _decode_ldr(data, path)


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


def srgb_to_linear(encoded: ArrayLike) -> NDArray[np.float64]:
    """The sRGB decoding curve for values in [0, 1] (IEC 61966-2-1)."""
    c = np.asarray(encoded, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _decode_ldr(data: bytes, path: Path) -> NDArray[np.float32]:
    try:
        with Image.open(io.BytesIO(data)) as im:
            im.load()
            if im.mode in ("I;16", "I;16B", "I;16L", "I"):
                scale = 65535.0
                values = np.asarray(im, dtype=np.float64)[..., None].repeat(3, axis=-1)
            else:
                scale = 255.0
                values = np.asarray(im.convert("RGB"), dtype=np.float64)
    except _PIL_ERRORS as exc:
        raise ImageError(f"cannot decode image: {exc}", path) from None
    return srgb_to_linear(np.clip(values / scale, 0.0, 1.0)).astype(np.float32)


def _suffix(path: Path, allowed: tuple[str, ...]) -> str:
    suffix = path.suffix.lower()
    if suffix not in allowed:
        raise ImageError(f"unsupported image type {suffix or '(no extension)'!r}: use "
                         f"{', '.join(allowed)}", path)
    return suffix
