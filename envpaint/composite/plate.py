"""The background plate: a photo loaded as linear RGB at its own size, and the eyedropper.

PNG and JPEG are sRGB and are linearised; EXR and HDR are linear already
(``envpaint.io.images``). The size is read from the file's header and checked before any
pixel is decoded, so a hostile header cannot make envpaint allocate gigabytes. An alpha
channel is accepted when it is fully opaque (then it changes nothing); a plate with
transparent pixels is refused, since a photograph has no "behind" to show through.
"""

from __future__ import annotations

import io
import math
import os
import re
import warnings
from pathlib import Path

import numpy as np
import OpenEXR
from numpy.typing import NDArray
from PIL import Image

from envpaint.errors import ImageError
from envpaint.io.images import LOAD_TYPES, load_image

MAX_PIXELS = 40_000_000
"""Largest plate, width x height (a 40-megapixel photo; 8K UHD is 33 Mpx)."""
MIN_SIDE = 16
MAX_ASPECT = 8.0

_HDR_SIZE = re.compile(rb"\n[-+]([XY]) (\d{1,12}) [-+]([XY]) (\d{1,12})\s")
_PIL_ERRORS = (OSError, ValueError, SyntaxError, EOFError, Image.DecompressionBombError)


def plate_size(path: str | os.PathLike[str]) -> tuple[int, int]:
    """(width, height) from the file's header alone; ImageError if it cannot be read."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in LOAD_TYPES:
        raise ImageError(f"unsupported plate type {suffix or '(no extension)'!r}: use "
                         f"{', '.join(LOAD_TYPES)}", path)
    if suffix == ".exr":
        return _exr_size(path)
    if suffix == ".hdr":
        return _hdr_size(path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(path) as im:
                return int(im.size[0]), int(im.size[1])
    except Image.DecompressionBombError as exc:
        raise ImageError(f"plate is too large: the limit is {MAX_PIXELS / 1e6:.0f} Mpx "
                         f"({exc})", path) from None
    except FileNotFoundError:
        raise ImageError("cannot read file: no such file", path) from None
    except _PIL_ERRORS as exc:
        raise ImageError(f"cannot decode image: {exc}", path) from None


def check_size(width: int, height: int, source: str | os.PathLike[str]) -> None:
    """ImageError unless the size is one a composite can be made at."""
    path = Path(source)
    if width <= 0 or height <= 0:
        raise ImageError(f"plate is {width}x{height} pixels: the image is empty", path)
    if width * height > MAX_PIXELS:
        raise ImageError(f"plate is {width}x{height} pixels ({width * height / 1e6:.0f} Mpx): "
                         f"the limit is {MAX_PIXELS / 1e6:.0f} Mpx", path)
    if min(width, height) < MIN_SIDE:
        raise ImageError(f"plate is {width}x{height} pixels: each side must be at least "
                         f"{MIN_SIDE}", path)
    if max(width, height) > MAX_ASPECT * min(width, height):
        raise ImageError(f"plate is {width}x{height} pixels: the aspect ratio must be within "
                         f"{MAX_ASPECT:g}:1", path)


def load_plate(path: str | os.PathLike[str]) -> NDArray[np.float32]:
    """The plate as (H, W, 3) float32 linear RGB, row 0 at the top. ImageError naming the
    file for an unreadable, corrupt, empty, tiny, huge or transparent image."""
    path = Path(path)
    width, height = plate_size(path)
    check_size(width, height, path)
    rgb = load_image(path)
    if rgb.shape[:2] != (height, width):  # a header that lies about the data
        raise ImageError(f"plate decodes to {rgb.shape[1]}x{rgb.shape[0]} pixels, but its "
                         f"header says {width}x{height}", path)
    alpha = _alpha(path)
    if alpha is not None and float(alpha.min()) < 1.0:
        clear = int(np.count_nonzero(alpha < 1.0))
        raise ImageError(f"plate has transparent pixels ({clear} of {alpha.size} have alpha "
                         "< 1): a background plate must be opaque; flatten it first", path)
    return rgb


def pick_colour(plate: NDArray, x: float, y: float, radius: float = 2.0) -> NDArray[np.float64]:
    """The eyedropper: mean linear RGB (3,) of the plate's pixels whose centres lie within
    ``radius`` pixels of (x, y) = (column, row), pixel (i, j) centred at (i, j).

    A point outside the image is clamped to the nearest pixel; the disc is clipped to the
    image (at least the pixel under the point is always taken)."""
    plate = np.asarray(plate)
    if plate.ndim != 3 or plate.shape[2] != 3 or 0 in plate.shape:
        raise ImageError(f"eyedropper: expected an (H, W, 3) plate, got shape {plate.shape}")
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(radius) and radius >= 0):
        raise ImageError(f"eyedropper: position and radius must be finite, radius >= 0 "
                         f"(got x={x}, y={y}, radius={radius})")
    h, w = plate.shape[:2]
    cx, cy = min(max(x, 0.0), w - 1.0), min(max(y, 0.0), h - 1.0)
    reach = min(radius, float(max(h, w)))
    ni, nj = round(cx), round(cy)  # the pixel under the point
    i0, i1 = min(max(math.ceil(cx - reach), 0), ni), max(min(math.floor(cx + reach), w - 1), ni)
    j0, j1 = min(max(math.ceil(cy - reach), 0), nj), max(min(math.floor(cy + reach), h - 1), nj)
    jj, ii = np.mgrid[j0 : j1 + 1, i0 : i1 + 1]
    inside = (ii - cx) ** 2 + (jj - cy) ** 2 <= radius**2
    inside[nj - j0, ni - i0] = True  # also when the radius reaches no pixel centre
    return plate[j0 : j1 + 1, i0 : i1 + 1][inside].astype(np.float64).mean(axis=0)


def _exr_size(path: Path) -> tuple[int, int]:
    try:
        header = OpenEXR.File(str(path), header_only=True).header()
        lo, hi = header["dataWindow"]
    except Exception as exc:  # the bindings raise RuntimeError, ValueError, ...
        if not path.is_file():
            raise ImageError("EXR: cannot read file: no such file", path) from None
        raise ImageError(f"EXR: corrupt or truncated file ({exc})", path) from None
    return int(hi[0]) - int(lo[0]) + 1, int(hi[1]) - int(lo[1]) + 1


def _hdr_size(path: Path) -> tuple[int, int]:
    try:
        with open(path, "rb") as f:
            head = f.read(65536)
    except OSError as exc:
        raise ImageError(f"HDR: cannot read file: {exc.strerror or exc}", path) from None
    end = head.find(b"\n\n")
    match = _HDR_SIZE.search(head, max(end, 0)) if end >= 0 else None
    if not head.startswith((b"#?RADIANCE", b"#?RGBE")) or match is None:
        raise ImageError("HDR: not a Radiance file, or no resolution line in its header", path)
    first, second = int(match.group(2)), int(match.group(4))
    return (second, first) if match.group(1) == b"Y" else (first, second)


def _alpha(path: Path) -> NDArray | None:
    """The alpha channel in [0, 1], or None if the file has none."""
    suffix = path.suffix.lower()
    if suffix == ".hdr":
        return None
    if suffix == ".exr":
        channels = OpenEXR.File(str(path), separate_channels=True).channels()
        return None if "A" not in channels else np.asarray(channels["A"].pixels, np.float64)
    with Image.open(io.BytesIO(path.read_bytes())) as im:
        if "A" not in im.getbands() and "transparency" not in im.info:
            return None
        return np.asarray(im.convert("RGBA").getchannel("A"), np.float64) / 255.0
