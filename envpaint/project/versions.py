"""The kept versions of a project file: listing them, and restoring one.

The versions are kept by :func:`envpaint.io.history.save_with_history` (what
``save_project(..., keep_versions=N)`` does). ``list_versions(path)`` lists them, newest
first, with their time, number of strokes and size; files it cannot read are skipped,
each with a note. ``restore_version(path, version)`` validates a version and saves it as
the current project, keeping the current one in the history.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import json
import os
from pathlib import Path

from envpaint.errors import ProjectError
from envpaint.io.history import DEFAULT_KEEP, KeptFile, history_folder, kept_file, kept_files
from envpaint.project.dump import save_project
from envpaint.project.model import FORMAT, Project
from envpaint.project.parse import parse_project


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


def list_versions(path: str | os.PathLike[str]) -> History:
    """The kept versions of ``path``, newest first. Files in the history folder that are
    not complete project files are left out, each with a note saying why."""
    kept, notes = kept_files(path)
    versions: list[Version] = []
    skipped = list(notes)
    for file in kept:
        try:
            versions.append(_read_version(file))
        except (OSError, ValueError) as exc:
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
            skipped.append(f"{file.path}: skipped: {reason}")
    return History(tuple(versions), tuple(sorted(skipped)))


def restore_version(path: str | os.PathLike[str], version: Version | int, *,
                    keep: int = DEFAULT_KEEP) -> Project:
    """Make a kept version (a :class:`Version` or its number) the current project.

    The version is read and validated (a ProjectError names it if it is not a valid
    project), then saved atomically over ``path``, whose current content is kept in the
    history like at any save. Returns the restored project.
    """
    path = Path(path)
    number = version.number if isinstance(version, Version) else version
    source = kept_file(path, number)
    if source is None:
        raise ProjectError(f"no kept version number {number!r} in {history_folder(path)}", path)
    try:
        data = source.read_bytes()
    except OSError as exc:
        raise ProjectError(f"cannot read: {exc.strerror or exc}", source) from None
    project = dataclasses.replace(parse_project(data, source), path=path)
    save_project(path, project, keep_versions=keep)
    return project


def _read_version(file: KeptFile) -> Version:
    """A listing entry; ValueError if the file is not a complete project file."""
    data = file.path.read_bytes()
    try:
        doc = json.loads(data)
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
        raise ValueError(f"not a complete JSON file ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ValueError("not an envpaint project")
    strokes = doc.get("strokes", [])
    if not isinstance(strokes, list):
        raise ValueError("its strokes are not a list")
    return Version(file.path, file.number, file.time, len(strokes), len(data))
