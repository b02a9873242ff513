"""A document's background plates: decoded once per file version, for display too.

Plates are decoded once per file version (real path, mtime, size) and kept, a few at most,
for the state's size, the eyedropper, the display PNG and the composite. Everything here is
thread-safe: a document's owner thread and any reader threads may all use it.
"""

from __future__ import annotations

import io
import os
import threading
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image

from envpaint.composite.plate import check_size, load_plate, plate_size
from envpaint.io.images import to_srgb8

F32 = NDArray[np.float32]
DISPLAY_MAX = 4096  # longest side of the display PNG
KEEP = 3  # plates kept (their sizes; decoded ones within KEEP_BYTES)
KEEP_BYTES = 1 << 30  # decoded pixels kept beyond the newest plate (a 40 Mpx plate: 480 MB)


@dataclass
class _Entry:
    size: tuple[int, int]
    linear: F32 | None = None
    display: bytes | None = None


class Plates:
    """Decoded plates by file version; ImageError (naming the file) for a bad one."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._entries: OrderedDict[tuple[str, int, int], _Entry] = OrderedDict()

    @staticmethod
    def _key(path: Path) -> tuple[str, int, int]:
        real = os.path.realpath(path)
        try:
            st = os.stat(real)
        except OSError:
            return real, -1, -1  # plate_size names the file and says it is missing
        return real, st.st_mtime_ns, st.st_size

    def _entry(self, path: Path) -> tuple[tuple[str, int, int], _Entry]:
        key = self._key(path)
        with self._lock:
            entry = self._entries.get(key)
            if entry is not None:
                self._entries.move_to_end(key)
                return key, entry
        width, height = plate_size(path)
        check_size(width, height, path)
        return key, self._put(key, _Entry((width, height)))

    def _put(self, key: tuple[str, int, int], entry: _Entry) -> _Entry:
        with self._lock:
            entry = self._entries.setdefault(key, entry)
            self._entries.move_to_end(key)
            self._trim()
        return entry

    def _trim(self) -> None:
        """Forget the oldest plates beyond KEEP, and the oldest pixels beyond KEEP_BYTES."""
        while len(self._entries) > KEEP:
            self._entries.popitem(last=False)
        total = 0
        for entry in reversed(self._entries.values()):  # newest first; the newest stays
            if entry.linear is not None:
                total += entry.linear.nbytes
                if total > KEEP_BYTES and entry is not next(reversed(self._entries.values())):
                    entry.linear = None

    def size(self, path: Path) -> tuple[int, int]:
        """(width, height) from the header alone, checked."""
        return self._entry(path)[1].size

    def load(self, path: Path) -> F32:
        """The plate (H, W, 3) float32 linear RGB (the engine's load_plate), read-only."""
        _, entry = self._entry(path)
        linear = entry.linear
        if linear is None:
            linear = load_plate(path)
            linear.setflags(write=False)
            with self._lock:
                entry.linear = linear
                self._trim()
        return linear

    def remember(self, path: Path, linear: F32) -> None:
        """A plate just loaded (an upload's), so that composite.set need not decode it."""
        linear.setflags(write=False)
        h, w = linear.shape[:2]
        self._put(self._key(path), _Entry((w, h), linear))

    def display(self, path: Path) -> bytes:
        """The plate as an 8-bit sRGB PNG, longest side at most DISPLAY_MAX."""
        _, entry = self._entry(path)
        if entry.display is None:
            entry.display = display_png(self.load(path))
        return entry.display


def display_png(linear: F32) -> bytes:
    """to_srgb8 of the plate, scaled down (box filter) if a side is over DISPLAY_MAX."""
    image = Image.fromarray(to_srgb8(linear))
    longest = max(image.size)
    if longest > DISPLAY_MAX:
        scale = DISPLAY_MAX / longest
        size = (max(1, round(image.size[0] * scale)), max(1, round(image.size[1] * scale)))
        image = image.resize(size, Image.Resampling.BOX)
    out = io.BytesIO()
    image.save(out, format="PNG", compress_level=1)
    return out.getvalue()
