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

``list_versions(path)`` lists the versions, newest first, with their time, number of
strokes and size; files it cannot read are skipped, each with a note.
``restore_version(path, version)`` validates a version and saves it as the current
project, keeping the current one in the history.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as dt
import errno
import json
import logging
import os
import re
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from envpaint.errors import InputError, ProjectError
from envpaint.io.atomic import fsync_folder, write_atomic, write_new

if TYPE_CHECKING:
    from envpaint.io.project import Project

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
class Version:
    """One kept version: ``number`` grows with every version of the file; ``time`` is
    when that content was saved (UTC); ``size`` is in bytes."""

    path: Path
    number: int
    time: dt.datetime
    strokes: int
    size: int


@dataclasses.dataclass(frozen=True)
class History:
    """The versions of a file, newest first, and one note per file that was skipped."""

    versions: tuple[Version, ...]
    notes: tuple[str, ...]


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


def list_versions(path: str | os.PathLike[str]) -> History:
    """The kept versions of ``path``, newest first. Files in the history folder that are
    not complete project files are left out, each with a note saying why."""
    folder = history_folder(path)
    versions: list[Version] = []
    notes: list[str] = []
    try:
        names = sorted(os.listdir(folder))
    except FileNotFoundError:
        return History((), ())
    except OSError as exc:
        return History((), (f"{folder}: cannot list: {exc.strerror or exc}",))
    for name in names:
        if name == LOCK_NAME:
            continue
        match = _VERSION_NAME.fullmatch(name)
        if match is None:
            why = ("an unfinished write (left by a crash)" if name.endswith(".tmp")
                   else "not a version file")
            notes.append(f"{folder / name}: skipped: {why}")
            continue
        try:
            versions.append(_read_version(folder / name, match))
        except (OSError, ValueError) as exc:
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
            notes.append(f"{folder / name}: skipped: {reason}")
    versions.sort(key=lambda v: v.number, reverse=True)
    return History(tuple(versions), tuple(notes))


def restore_version(path: str | os.PathLike[str], version: Version | int, *,
                    keep: int = DEFAULT_KEEP) -> Project:
    """Make a kept version (a :class:`Version` or its number) the current project.

    The version is read and validated (a ProjectError names it if it is not a valid
    project), then saved atomically over ``path``, whose current content is kept in the
    history like at any save. Returns the restored project.
    """
    from envpaint.io.project import parse_project, save_project

    path = Path(path)
    number = version.number if isinstance(version, Version) else version
    folder = history_folder(path)
    found = [folder / n for n in _version_names(folder) if _number(n) == number]
    if not found:
        raise ProjectError(f"no kept version number {number!r} in {folder}", path)
    source = found[0]
    try:
        data = source.read_bytes()
    except OSError as exc:
        raise ProjectError(f"cannot read: {exc.strerror or exc}", source) from None
    project = dataclasses.replace(parse_project(data, source), path=path)
    save_project(path, project, keep_versions=keep)
    return project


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


def _read_version(path: Path, match: re.Match[str]) -> Version:
    """A listing entry; ValueError if the file is not a complete project file."""
    from envpaint.io.project import FORMAT

    data = path.read_bytes()
    try:
        doc = json.loads(data)
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
        raise ValueError(f"not a complete JSON file ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ValueError("not an envpaint project")
    strokes = doc.get("strokes", [])
    if not isinstance(strokes, list):
        raise ValueError("its strokes are not a list")
    when = dt.datetime.strptime(match.group(1), "%Y%m%dT%H%M%S.%fZ").replace(
        tzinfo=dt.timezone.utc)
    return Version(path, int(match.group(2)), when, len(strokes), len(data))
