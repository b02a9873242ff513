"""Atomic file writes: every file envpaint writes goes through ``write_atomic``.

The data go to a temporary file in the same folder, which is fsynced and renamed over the
target with ``os.replace`` (keeping the old file's permissions); the folder is fsynced
after. Readers see the old file or the new one, never a partial one, and on any failure
the temporary file is removed and the old file is untouched. ``write_new`` is the same
for a file that must not exist yet (the versions kept by ``envpaint.io.history``).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from envpaint.errors import InputError


def write_atomic(path: str | os.PathLike[str], data: bytes, *,
                 error: type[InputError] = InputError, verb: str = "write",
                 prefix: str = "") -> None:
    """Write ``data`` to ``path`` atomically; an OSError becomes ``error`` naming ``path``,
    with the message "<prefix>cannot <verb>: <reason>"."""
    target = Path(path)
    folder = target.parent
    try:
        mode = target.stat().st_mode & 0o777 if target.exists() else 0o644
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise error(f"{prefix}cannot {verb}: {exc.strerror or exc}", target) from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise error(f"{prefix}cannot {verb}: {exc.strerror or exc}", target) from None
        raise
    fsync_folder(folder)


def write_new(path: str | os.PathLike[str], data: bytes) -> bool:
    """Create ``path`` holding ``data`` atomically, never replacing a file: returns False
    (and writes nothing) if ``path`` exists. OSError passes through.

    The data go to an fsynced temporary file, hard-linked to ``path`` (which fails if it
    exists) or, where links are not supported, renamed to it after a check.
    """
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        try:
            os.link(tmp, target)
        except FileExistsError:
            return False
        except OSError:  # no hard links here (FAT, some network shares)
            if target.exists():
                return False
            os.replace(tmp, target)
    finally:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
    fsync_folder(target.parent)
    return True


def fsync_folder(folder: Path) -> None:
    """Make a rename durable. Best effort: some systems cannot open folders."""
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
