"""On-disk cache of precomputed arrays, keyed by a content hash of geometry and settings.

File layout (little-endian), one array per file ``<key>.epc``:

    magic    8 bytes  b"EPCACHE\\0"
    version  uint32   FORMAT_VERSION
    dtype    4 bytes  numpy dtype code, e.g. b"<f4\\0"
    ndim     uint32, then ndim x uint64 shape
    digest   32 bytes sha256 of the payload
    payload  the array in C order

A file that fails any check is reported (CacheError) and treated as a miss by ``get``.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import struct
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from envpaint.errors import CacheError, InputError
from envpaint.io.atomic import write_atomic

log = logging.getLogger(__name__)

MAGIC = b"EPCACHE\0"
FORMAT_VERSION = 1


def cache_dir() -> Path:
    """$ENVPAINT_CACHE, else $XDG_CACHE_HOME/envpaint, else ~/.cache/envpaint."""
    if os.environ.get("ENVPAINT_CACHE"):
        return Path(os.environ["ENVPAINT_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "envpaint"


def cache_key(kind: str, **parts: Any) -> str:
    """A stable hex key from a kind and JSON-serialisable settings."""
    text = json.dumps({"kind": kind, "format": FORMAT_VERSION, **parts}, sort_keys=True)
    return f"{kind}-{hashlib.sha256(text.encode()).hexdigest()[:32]}"


def encode(array: NDArray) -> bytes:
    a = np.ascontiguousarray(array)
    code = a.dtype.newbyteorder("<").str.encode().ljust(4, b"\0")
    a = a.astype(a.dtype.newbyteorder("<"), copy=False)
    payload = a.tobytes()
    head = MAGIC + struct.pack("<I", FORMAT_VERSION) + code + struct.pack("<I", a.ndim)
    head += struct.pack(f"<{a.ndim}Q", *a.shape)
    return head + hashlib.sha256(payload).digest() + payload


def decode(data: bytes, source: str | Path = "cache") -> NDArray:
    if len(data) < 20 or data[:8] != MAGIC:
        raise CacheError(f"{source}: not an envpaint cache file")
    (version,) = struct.unpack_from("<I", data, 8)
    if version != FORMAT_VERSION:
        raise CacheError(f"{source}: cache format {version}, expected {FORMAT_VERSION}")
    code = data[12:16].rstrip(b"\0").decode("ascii", "replace")
    (ndim,) = struct.unpack_from("<I", data, 16)
    if code not in ("<f4", "<f8", "<f2", "<i4", "<i8", "|u1") or ndim > 8:
        raise CacheError(f"{source}: bad header")
    off = 20 + 8 * ndim
    if len(data) < off + 32:
        raise CacheError(f"{source}: truncated header")
    shape = struct.unpack_from(f"<{ndim}Q", data, 20)
    digest, payload = data[off : off + 32], data[off + 32 :]
    dtype = np.dtype(code)
    if len(payload) != int(np.prod(shape)) * dtype.itemsize:
        raise CacheError(f"{source}: truncated payload")
    if hashlib.sha256(payload).digest() != digest:
        raise CacheError(f"{source}: checksum mismatch")
    return np.frombuffer(payload, dtype=dtype).reshape(shape).astype(dtype.newbyteorder("="))


class ArrayCache:
    def __init__(self, root: Path | None = None) -> None:
        self.root = Path(root) if root else cache_dir()

    def path(self, key: str) -> Path:
        return self.root / f"{key}.epc"

    def get(self, key: str) -> NDArray | None:
        p = self.path(key)
        try:
            return decode(p.read_bytes(), p)
        except FileNotFoundError:
            return None
        except (OSError, CacheError) as exc:
            log.warning("ignoring unusable cache entry: %s", exc)
            return None

    def put(self, key: str, array: NDArray) -> None:
        """Write atomically; a cache that cannot be written is logged, never fatal."""
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            write_atomic(self.path(key), encode(array))
        except (OSError, InputError) as exc:
            log.warning("could not write cache %s: %s", self.path(key), exc)
