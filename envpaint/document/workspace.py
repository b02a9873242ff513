"""Which project file `envpaint serve` opens: the workspace's, a given project, the bundled
example, or a new one made around a mesh. The file is the document: the session autosaves
into it."""

from __future__ import annotations

import dataclasses
import hashlib
import os
import shutil
from pathlib import Path

import numpy as np

from envpaint.errors import InputError, ProjectError
from envpaint.filetypes import MESH
from envpaint.io.history import DEFAULT_KEEP
from envpaint.io.mesh import load_mesh
from envpaint.project import (
    GroundSpec,
    MaterialSpec,
    ObjectSpec,
    Project,
    SceneSpec,
    load_project,
    save_project,
)
from envpaint.workflow import example_project_path

UNTITLED = "untitled.json"
EXAMPLE = "example.json"
MESH_SUFFIXES = MESH.endings  # envpaint/data/filetypes.json


def workspace_home() -> Path:
    """$ENVPAINT_HOME, else ~/.local/share/envpaint: where the untitled design lives."""
    env = os.environ.get("ENVPAINT_HOME")
    return Path(env) if env else Path.home() / ".local" / "share" / "envpaint"


def document_path(target: str | None, folder: str | None = None, *,
                  example: bool = False) -> Path:
    """The project file to open for ``envpaint serve [target] [--folder DIR] [--example]``,
    creating it when it is new: the workspace's untitled.json (a new, empty design: the
    bundled example's scene and settings without its strokes), with ``example`` a fresh
    copy of the bundled example (``write_example``), the given project, or ``<stem>.json``
    made around a mesh (beside it, or in DIR)."""
    if example:
        if target is not None:
            raise InputError("--example opens the bundled example: give no project or mesh "
                             "with it", Path(target))
        return write_example(_workspace(Path(folder) if folder else workspace_home()))
    if target is None:
        return _untitled(Path(folder) if folder else workspace_home())
    path = Path(target)
    suffix = path.suffix.lower()
    if suffix == ".json":
        if folder:
            raise InputError("--folder is for a new design (no argument) or a mesh, "
                             "not for a project file", path)
        if not path.is_file():
            raise ProjectError("no such project file", path)
        return _real(path)
    if suffix in MESH_SUFFIXES:
        return _project_for_mesh(path, Path(folder) if folder else None)
    raise InputError("not a project (.json) or a mesh (" + ", ".join(MESH_SUFFIXES) + ")", path)


def write_example(folder: Path, keep_versions: int = DEFAULT_KEEP) -> Path:
    """A fresh copy of the bundled showcase example as example.json in ``folder`` (an
    earlier example.json there is kept as a version of it, envpaint.io.history)."""
    path = folder / EXAMPLE
    example = load_project(example_project_path())
    save_project(path, dataclasses.replace(example, path=path), keep_versions=keep_versions)
    return _real(path)


def _real(path: Path) -> Path:
    return Path(os.path.realpath(path))


def _workspace(home: Path) -> Path:
    try:
        home.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the workspace folder: {exc.strerror or exc}",
                         home) from None
    return home


def _untitled(home: Path) -> Path:
    doc = _workspace(home) / UNTITLED
    if not doc.exists():  # a new design starts empty: the example's scene, no strokes
        empty = dataclasses.replace(load_project(example_project_path()), strokes=(), path=doc)
        save_project(doc, empty)
    return _real(doc)


def _project_for_mesh(mesh: Path, folder: Path | None) -> Path:
    if not mesh.is_file():
        raise InputError("no such mesh file", mesh)
    home = _real(folder if folder else mesh.parent)
    doc = home / f"{mesh.stem}.json"
    if doc.exists():  # the design made around this mesh last time
        try:
            load_project(doc)
        except ProjectError as exc:
            raise ProjectError(f"{doc.name} exists but is not a usable envpaint project "
                               f"({exc}); move it away or open it", doc) from None
        return doc
    home.mkdir(parents=True, exist_ok=True)
    relative = _mesh_in_folder(mesh, home)
    loaded = load_mesh(home / relative)
    scene = SceneSpec((ObjectSpec(mesh.stem or "object", relative, MaterialSpec.lambert(),
                                  fit_transform(np.asarray(loaded.vertices))),), GroundSpec())
    save_project(doc, dataclasses.replace(Project(scene=scene), path=doc))
    return doc


def _mesh_in_folder(mesh: Path, home: Path) -> str:
    """The mesh's path relative to the project folder, copying it into meshes/ if outside."""
    real = _real(mesh)
    if real.is_relative_to(home):
        return real.relative_to(home).as_posix()
    store = home / "meshes"
    store.mkdir(exist_ok=True)
    digest = hashlib.sha256(real.read_bytes()).hexdigest()[:8]
    target = store / f"{mesh.stem}-{digest}{mesh.suffix.lower()}"
    if not target.exists():
        tmp = store / f".{target.name}.tmp"
        shutil.copyfile(real, tmp)
        os.replace(tmp, target)
    return target.relative_to(home).as_posix()


def fit_transform(vertices: np.ndarray) -> tuple[float, ...]:
    """Row-major 4x4 that scales a mesh to unit size (largest side) and stands it on the
    origin (centred in x and z, lowest point at y = 0), as the bundled bunny is."""
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    size = float((hi - lo).max())
    s = 1.0 / size if size > 0 else 1.0
    t = -s * np.array([(lo[0] + hi[0]) / 2, lo[1], (lo[2] + hi[2]) / 2])
    m = np.diag([s, s, s, 1.0])
    m[:3, 3] = t
    return tuple(float(v) for v in m.ravel())
