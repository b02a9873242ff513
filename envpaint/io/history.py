"""The last N versions of a saved file, kept in a hidden folder beside it.

``save_with_history(path, data, keep=N)`` writes ``data`` to ``path`` atomically, but
first keeps the file's current content as a version in
``<folder>/.envpaint-history/<file name>/<UTC time>-<number>.json`` and afterwards prunes
that folder to the newest N versions. Saving the same bytes again adds no version.

A version is made by hard-linking the current file into the history folder (the file
was itself written atomically, so the link is a complete copy at no cost) and fsyncing
that folder; where links are not possible the bytes are copied with the atomic writer.
Savers of one file (threads or processes) take turns through a lock file in its history
folder, so versions are never lost to a race. A failure of the history never blocks the
save itself: it is logged and the file is saved.

``keep_version(path)`` keeps the current content as a version on demand.
``kept_files(path)`` lists the version files, newest first, with a note for each other
file in the folder; ``kept_file(path, number)`` finds one. This module knows nothing of
what the files hold: ``envpaint.project.versions`` reads them as projects.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as dt
import errno
import logging
import os
import re
import time
from collections.abc import Iterator
from pathlib import Path

from envpaint.errors import InputError
from envpaint.io.atomic import fsync_folder, write_atomic, write_new

try:
    import fcntl
except ImportError:  # Windows: saves are still atomic, only not serialised
    fcntl = None  # type: ignore[assignment]

FOLDER = ".envpaint-history"
DEFAULT_KEEP = 20
LOCK_NAME = ".lock"
_VERSION_NAME = re.compile(r"(\d{8}T\d{6}\.\d{6}Z)-(\d{6,})\.json")
_STALE_TEMP_SECONDS = 3600.0  # temporary files older than this were left by a crash
log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class KeptFile:
    """One kept version file: ``number`` grows with every version of the file; ``time``
    is when that content was saved (UTC)."""

    path: Path
    number: int
    time: dt.datetime


def history_folder(path: str | os.PathLike[str]) -> Path:
    """Where the versions of ``path`` are kept."""
    path = Path(path)
    return path.parent / FOLDER / path.name


def save_with_history(path: str | os.PathLike[str], data: bytes, *, keep: int = DEFAULT_KEEP,
                      error: type[InputError] = InputError, verb: str = "save") -> None:
    """Write ``data`` to ``path`` atomically (as ``atomic.write_atomic``), keeping the
    file's current content as a version and pruning the versions to the newest ``keep``."""
    path = Path(path)
    if isinstance(keep, bool) or not isinstance(keep, int) or keep < 1:
        raise error(f"versions to keep must be a whole number >= 1 (got {keep!r})", path)
    folder = history_folder(path)
    with _locked(folder):
        try:
            _keep_current(path, data, folder)
        except OSError as exc:
            log.warning("%s: cannot keep the previous version in %s: %s", path, folder,
                        exc.strerror or exc)
        write_atomic(path, data, error=error, verb=verb)
        try:
            _prune(folder, keep)
        except OSError as exc:
            log.warning("%s: cannot prune old versions: %s", folder, exc.strerror or exc)


def keep_version(path: str | os.PathLike[str], *, keep: int = DEFAULT_KEEP) -> bool:
    """Keep the file's current content as a version now (the user asked to, Ctrl+S), unless
    the newest version is that content already; False if nothing was added."""
    path = Path(path)
    folder = history_folder(path)
    with _locked(folder):
        before = _version_names(folder)
        _keep_current(path, b"", folder)
        added = _version_names(folder) != before
        _prune(folder, keep)
    return added


def kept_files(path: str | os.PathLike[str]) -> tuple[tuple[KeptFile, ...], tuple[str, ...]]:
    """The version files of ``path``, newest first, and a note for each other file in its
    history folder (an unfinished write, a stray file, a folder that cannot be listed)."""
    folder = history_folder(path)
    kept: list[KeptFile] = []
    notes: list[str] = []
    try:
        names = sorted(os.listdir(folder))
    except FileNotFoundError:
        return (), ()
    except OSError as exc:
        return (), (f"{folder}: cannot list: {exc.strerror or exc}",)
    for name in names:
        if name == LOCK_NAME:
            continue
        match = _VERSION_NAME.fullmatch(name)
        if match is None:
            why = ("an unfinished write (left by a crash)" if name.endswith(".tmp")
                   else "not a version file")
            notes.append(f"{folder / name}: skipped: {why}")
            continue
        when = dt.datetime.strptime(match.group(1), "%Y%m%dT%H%M%S.%fZ").replace(
            tzinfo=dt.timezone.utc)
        kept.append(KeptFile(folder / name, int(match.group(2)), when))
    kept.sort(key=lambda v: v.number, reverse=True)
    return tuple(kept), tuple(notes)


def kept_file(path: str | os.PathLike[str], number: int) -> Path | None:
    """The kept version ``number`` of ``path``, or None if there is none."""
    folder = history_folder(path)
    found = [folder / n for n in _version_names(folder) if _number(n) == number]
    return found[0] if found else None


# --- internals -----------------------------------------------------------------------


@contextlib.contextmanager
def _locked(folder: Path) -> Iterator[None]:
    """Hold the history folder's lock (best effort: without one, saves stay atomic)."""
    fd = -1
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(folder / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
        if fcntl is not None:
            fcntl.flock(fd, fcntl.LOCK_EX)
    except OSError as exc:
        log.warning("%s: cannot lock the history folder: %s", folder, exc.strerror or exc)
    try:
        yield
    finally:
        if fd >= 0:
            os.close(fd)  # releases the lock


def _keep_current(path: Path, data: bytes, folder: Path) -> None:
    """Add the current content of ``path`` to the history, unless it is ``data`` already
    or the newest version is that very file (a save that failed or crashed after it)."""
    try:
        current = os.stat(path)
    except FileNotFoundError:
        return
    if current.st_size == len(data) and path.read_bytes() == data:
        return
    names = _version_names(folder)
    if names:
        with contextlib.suppress(OSError):
            newest = os.stat(folder / names[-1])
            if (newest.st_ino, newest.st_dev) == (current.st_ino, current.st_dev):
                return
    number = _number(names[-1]) + 1 if names else 1
    stamp = dt.datetime.fromtimestamp(current.st_mtime_ns / 1e9, dt.timezone.utc)
    while True:
        target = folder / f"{stamp:%Y%m%dT%H%M%S.%fZ}-{number:06d}.json"
        try:
            os.link(path, target)
        except FileExistsError:
            number += 1  # another saver without a lock got there first
            continue
        except OSError as exc:
            if exc.errno not in (errno.EPERM, errno.EXDEV, errno.ENOTSUP, errno.EMLINK,
                                 errno.EOPNOTSUPP, errno.EACCES):
                raise
            if not write_new(target, path.read_bytes()):
                number += 1
                continue
        break
    fsync_folder(folder)


def _prune(folder: Path, keep: int) -> None:
    names = _version_names(folder)
    for name in names[:-keep]:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(folder / name)
    now = time.time()
    for name in os.listdir(folder):
        if name.endswith(".tmp"):
            with contextlib.suppress(OSError):
                if now - os.stat(folder / name).st_mtime > _STALE_TEMP_SECONDS:
                    os.unlink(folder / name)


def _version_names(folder: Path) -> list[str]:
    """The version files in ``folder``, oldest first (by number)."""
    try:
        names = os.listdir(folder)
    except FileNotFoundError:
        return []
    return sorted((n for n in names if _VERSION_NAME.fullmatch(n)), key=_number)


def _number(name: str) -> int:
    return int(name.rsplit("-", 1)[1].split(".", 1)[0])
