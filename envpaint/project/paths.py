"""Path security: the files a project names stay inside its folder (or an allowed one).

A project names meshes, MERL files, an HDRI and a background plate, each relative to the
project file's folder with ``/`` as the separator. :func:`resolve_path` turns one into a
real path and refuses any that leaves the folder (by ``..`` or a symlink) or is absolute,
unless it lands in one of ``allowed_roots``; :func:`check_paths` does that for every file
the project names, before anything is loaded.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path, PurePosixPath, PureWindowsPath

from envpaint.errors import ProjectError
from envpaint.project.model import BUILTIN_PREFIX, Project


def path_text_problem(text: str) -> str | None:
    """What is wrong with the text of a path in a project file, or None."""
    if "\0" in text:
        return "must not contain a NUL character"
    if "\\" in text:
        return "must use '/' as the separator, not '\\'"
    return None


def named_files(project: Project) -> list[tuple[str, str]]:
    """``(field, path)`` of every file the project names (builtin meshes are not files)."""
    objects = project.scene.objects
    fields = [(f"scene.objects[{i}].mesh", o.mesh) for i, o in enumerate(objects)
              if not o.mesh.startswith(BUILTIN_PREFIX)]
    fields += [(f"scene.objects[{i}].material.path", o.material.path)
               for i, o in enumerate(objects) if o.material.path]
    if project.lighting.prior.path:
        fields.append(("lighting.prior.path", project.lighting.prior.path))
    return fields


def check_paths(project: Project, roots: Iterable[str | os.PathLike[str]] = ()) -> None:
    """Refuse a project that names a file outside its folder and ``roots`` (ProjectError
    naming the project, the field and the way to allow it)."""
    roots = tuple(roots)
    for where, text in named_files(project):
        try:
            resolve_path(project, text, allowed_roots=roots)
        except ProjectError as exc:
            reason = str(exc).removeprefix(f"{exc.source}: ") if exc.source else str(exc)
            raise ProjectError(f"{where}: {reason}; files must lie inside the project folder "
                               "(or a folder given with envpaint serve --allow-folder)",
                               project.path) from None


def resolve_path(
    project: Project,
    relative: str | os.PathLike[str],
    *,
    allowed_roots: Iterable[str | os.PathLike[str]] = (),
) -> Path:
    """Resolve a mesh or HDRI path from a project file to a real path.

    Relative paths resolve against the project's folder and must stay inside
    it after ``..`` and symlinks are resolved. Absolute paths, and paths that
    leave the folder, are refused unless they land inside one of
    ``allowed_roots``.

    Returns
    -------
    Path
        The resolved path (symlinks followed); it need not exist.

    Raises
    ------
    ProjectError
    """
    text = os.fspath(relative)
    source = project.path
    if not isinstance(text, str):
        raise ProjectError(f"path must be text (got {text!r})", source)
    if text.startswith(BUILTIN_PREFIX):
        raise ProjectError(f"{text}: a builtin mesh, not a file", source)
    problem = path_text_problem(text)
    if problem:
        raise ProjectError(f"{text!r}: {problem}", source)
    absolute = PurePosixPath(text).is_absolute() or bool(PureWindowsPath(text).drive)
    base = None if project.path is None else Path(project.path).parent
    if base is None and not absolute:
        raise ProjectError(f"{text}: the project has no folder to resolve against", source)
    try:
        real = Path(os.path.realpath(text if absolute or base is None else base / text))
        roots = [Path(os.path.realpath(r)) for r in allowed_roots]
        base_real = None if base is None else Path(os.path.realpath(base))
    except (OSError, ValueError) as e:
        raise ProjectError(f"{text}: cannot resolve ({e})", source) from e
    if any(real.is_relative_to(r) for r in roots):
        return real
    if absolute:
        raise ProjectError(
            f"{text}: absolute paths are refused; give a path relative to the project folder",
            source,
        )
    if base_real is None or not real.is_relative_to(base_real):
        raise ProjectError(f"{text}: leaves the project folder (via '..' or a symlink)", source)
    return real
