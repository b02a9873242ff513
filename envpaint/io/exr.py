"""OpenEXR images through the official bindings (``OpenEXR.File``, openexr 3.x).

``parse_exr(bytes)`` is the loader and ``load_exr(path)`` a thin wrapper; ``save_exr``
writes atomically. Images are (H, W, 3) float32 linear RGB with row 0 at the top of the
data window. The reader takes R, G, B (A is dropped) or Y (grey, copied to R, G, B), as
HALF or FLOAT. The writer uses lossless ZIP compression, so float32 round-trips exactly
and ``half=True`` round-trips to half precision.

Errors are :class:`~envpaint.errors.ImageError` with messages that start with ``EXR:``.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
import OpenEXR
from numpy.typing import ArrayLike, NDArray

from envpaint.errors import ImageError
from envpaint.io.hdr import write_atomic

MAGIC = b"\x76\x2f\x31\x01"
HALF_MAX = 65504.0
_FLOAT_TYPES = (np.float16, np.float32)

Source = str | Path | None


def parse_exr(data: bytes, source: Source = None) -> NDArray[np.float32]:
    """Decode an OpenEXR file (first part). Returns (H, W, 3) float32 linear RGB."""
    if not isinstance(data, bytes | bytearray | memoryview):
        raise ImageError(f"EXR: expected bytes, got {type(data).__name__}", source)
    data = bytes(data)
    if not data.startswith(MAGIC):
        raise ImageError("EXR: not an OpenEXR file (bad magic number)", source)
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
