"""The Document: a Design, its project file and its edit history.

Everything here is synchronous and not thread-safe: one thread at a time (the designer's
session calls it from its one worker thread). Every applied change is saved to the project
file (atomically) before the method returns; a change that fails, or whose save fails, is
rolled back, so the design in memory and on disk stay the one last acknowledged.

Undo keeps, per history entry, the whole project (strokes, placed lights, rotation, prior,
scene) and the exact solved coefficients: restoring an entry re-applies the difference of
light and stroke sets and then puts back the cached coefficients, so an undo is
bit-identical to the state it returns to (the solver's warm start would otherwise leave
round-off differences).

Every save keeps the file's previous content as a version (``keep_versions``, in
``.envpaint-history/`` beside it, see envpaint.io.history); ``restore_version`` makes one
of them the design again, as one undoable change. Every file a project names (meshes,
BRDFs, the prior's image) must lie inside the project folder or one of ``allowed_roots``.
Previews and the rotate drag are envpaint.document.live, the plate and the composite
envpaint.document.composite, the placed lights and their presets envpaint.document.lights.
"""

from __future__ import annotations

import dataclasses
import json
import os
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from envpaint.base.image import BaseMap
from envpaint.design import Design, constant_prior
from envpaint.document.building import (
    Report,
    Roots,
    admission,
    build_design,
    check_paths,
    prior_coefficients,
    project_names,
    scene_key,
)
from envpaint.document.composite import Compositing, matched_camera
from envpaint.document.history import EditHistory, Snapshot
from envpaint.document.lights import LightEdits
from envpaint.document.live import Drag, LiveEdits, vec3
from envpaint.document.plates import Plates
from envpaint.document.strokes import default_name, place_strokes
from envpaint.errors import InputError, ProjectError, StrokeError
from envpaint.io.history import DEFAULT_KEEP, keep_version
from envpaint.precompute.cache import ArrayCache
from envpaint.project import (
    GroundSpec,
    History,
    PriorSpec,
    Project,
    ViewSpec,
    dump_project,
    list_versions,
    load_project,
    parse_project,
    resolve_path,
    save_project,
    view_from_json,
)
from envpaint.project.codec import jsonable
from envpaint.workflow import keep_matched, project_with_design, stroke_from_spec, stroke_to_spec

SceneKey = tuple[Any, ...]


def _list3(v: Any) -> list[float]:
    return [float(x) for x in np.asarray(v, dtype=np.float64).reshape(3)]


class Document(LiveEdits, Compositing, LightEdits):
    """The open design. ``revision`` counts applied changes (it never goes back).

    ``on_solved``, when set, is called once a change is solved and before it is saved (the
    designer sends the new lights from it without waiting for the disk)."""

    def __init__(self, project: Project, design: Design, *, cache: ArrayCache | None = None,
                 keep_versions: int = DEFAULT_KEEP, roots: Roots = ()) -> None:
        if project.path is None:
            raise ProjectError("the document needs a file")
        self.cache = cache
        self.keep_versions = keep_versions
        self.roots = tuple(Path(os.path.realpath(r)) for r in roots)
        self.on_solved: Callable[[], None] | None = None
        self.plates = Plates()
        self.revision = 0
        self._issued: set[str] = set()
        self._next_id = 1
        self._reset(project, design)

    @classmethod
    def open(cls, path: str | Path, *, progress: Report | None = None,
             cache: ArrayCache | None = None, keep_versions: int = DEFAULT_KEEP,
             roots: Roots = ()) -> Document:
        """Load and precompute the project; one that does not fit in memory is refused
        (the user named it, so a long precompute needs no confirmation)."""
        project = load_project(path)
        real = tuple(Path(os.path.realpath(r)) for r in roots)
        design = build_design(project, progress=progress, cache=cache, roots=real,
                              admit=admission(project, confirmed=True, cache=cache))
        return cls(project, design, cache=cache, keep_versions=keep_versions, roots=real)

    def _reset(self, project: Project, design: Design) -> None:
        self.design = design
        design.wait_for_tables = False  # a stroke never waits for a fine table: refine_due
        self.project = project_with_design(project, design)
        self.history = EditHistory(self._snapshot())
        self._designs: dict[SceneKey, Design] = {scene_key(project): design}
        self._overlay: str | None = None
        self._drag: Drag | None = None
        self._settings: tuple[Any, dict[str, Any]] = ((), {})

    # -- the file ------------------------------------------------------------------------
    @property
    def path(self) -> Path:
        assert self.project.path is not None
        return Path(self.project.path)

    @property
    def folder(self) -> Path:
        return self.path.parent

    def resolve(self, relative: str) -> Path:
        """A path inside the project folder or an allowed folder (ProjectError otherwise)."""
        return resolve_path(self.project, relative, allowed_roots=self.roots)

    def project_names(self) -> list[str]:
        """The envpaint projects in the document's folder (safe from any thread)."""
        return project_names(self.folder)

    def versions(self) -> History:
        """The document's kept versions, newest first (safe from any thread)."""
        return list_versions(self.path)

    def keep_version(self) -> bool:
        """Keep the saved design as a version now (it is saved after every change); False if
        the newest version holds it already."""
        self._settle()
        return keep_version(self.path, keep=self.keep_versions)

    # -- changes -------------------------------------------------------------------------
    def _build(self, project: Project, progress: Report | None = None,
               cancel: threading.Event | None = None, *, confirmed: bool = True) -> Design:
        return build_design(project, progress=progress, cancel=cancel, cache=self.cache,
                            roots=self.roots,
                            admit=admission(project, confirmed=confirmed, cache=self.cache))

    def _snapshot(self) -> Snapshot:
        return Snapshot(self.project, self.design.coefficients.copy(),
                        self.design.solver.prior.copy(), self.design.fine)

    @property
    def can_undo(self) -> bool:
        return self.history.can_undo

    @property
    def can_redo(self) -> bool:
        return self.history.can_redo

    def _change(self, apply: Callable[[], Any], *, undoable: bool = True) -> Any:
        """Apply a change, refresh the project, save it; roll everything back on failure."""
        self._settle()
        before = self._snapshot()
        saved = self.design, self.project, self.history.state(), dict(self._designs)
        try:
            result = apply()
            self.project = project_with_design(self.project, self.design)
            if self.on_solved is not None:
                self.on_solved()
            save_project(self.path, self.project, keep_versions=self.keep_versions)
        except BaseException:
            self.design, self.project, history, self._designs = saved
            self.history.restore(history)
            self._restore(before)
            raise
        if undoable:
            self.history.record(self._snapshot())
        self.revision += 1
        return result

    def _restore(self, snap: Snapshot, progress: Report | None = None) -> None:
        """Make the design and project equal to the snapshot (the camera and the composite
        stay as they are)."""
        target = snap.project
        key = scene_key(target)
        if key != scene_key(self.project):
            design = self._designs.get(key)
            if design is None:  # an older scene: precompute it again (usually from the cache)
                design = self._build(dataclasses.replace(target, strokes=()), progress)
            self._keep(key, design)
        d = self.design
        self._match_lights(target)
        self._match_strokes(target)
        self._apply_prior(target.lighting.prior, snap.prior)
        d.set_rotation(np.array(target.lighting.rotation))
        if snap.fine is not None or d.fine is None:  # else solved coarse alone, now refined
            d.coefficients, d.fine = snap.coefficients.copy(), snap.fine
        keep_matched(d, target)
        self._adopt(target)

    def _adopt(self, target: Project) -> None:
        """``target`` as the document, but for the file, the camera, the composite and the
        view (an undo after "save as" stays in the new file)."""
        self.project = dataclasses.replace(target, camera=self.project.camera,
                                           composite=self.project.composite,
                                           view=self.project.view, path=self.project.path)

    def _match_strokes(self, target: Project) -> None:
        """Make the design's strokes those of ``target`` (in its order), re-solving only
        for the strokes that differ."""
        d = self.design
        want = {s.id: s for s in target.strokes}
        for sid in [s for s in d.strokes if s not in want]:
            d.remove_stroke(sid)
        for spec in target.strokes:
            current = d.strokes.get(spec.id)
            if current is None or stroke_to_spec(current) != spec:
                d.add_stroke(stroke_from_spec(spec))
        d.strokes = {s.id: d.strokes[s.id] for s in target.strokes}

    def _keep(self, key: SceneKey, design: Design) -> None:
        """Switch to ``design``, keeping the previous one for a quick undo (two at most)."""
        self._designs = {k: v for k, v in self._designs.items() if v is self.design}
        self._designs[key] = design
        self.design = design
        design.wait_for_tables = False

    # -- strokes -------------------------------------------------------------------------
    def _new_id(self) -> str:
        while (sid := f"s{self._next_id}") in self.design.strokes or sid in self._issued:
            self._next_id += 1
        self._issued.add(sid)
        return sid

    def add_stroke(self, data: dict[str, Any]) -> str:
        """Add a stroke (brush, color, points, radius, eye); its new id. It is named
        "Stroke N" from its id, so a name never shifts when another stroke goes."""
        sid = self._new_id()
        stroke = dataclasses.replace(self.stroke(sid, data), name=default_name(sid))
        self._change(lambda: self.design.add_stroke(stroke))
        return sid

    def _known(self, sid: str) -> None:
        if sid not in self._committed_ids():
            raise StrokeError(f"no stroke with id {sid!r}")

    def update_stroke(self, sid: str, changes: dict[str, Any]) -> None:
        self._known(sid)
        kwargs = {k: (np.array(v, dtype=np.float64) if isinstance(v, list) else v)
                  for k, v in changes.items()}
        if "radius" in kwargs:
            kwargs["radius"] = float(kwargs["radius"])
        if "points" in kwargs:  # placed on the surface (the move tool): solved again
            kwargs.setdefault("orphaned", False)
        self._change(lambda: self.design.update_stroke(sid, **kwargs))

    def remove_stroke(self, sid: str) -> None:
        self._known(sid)
        self._change(lambda: self.design.remove_stroke(sid))

    def orphaned(self) -> list[str]:
        """The ids of the strokes a mesh change left off the surface, in order."""
        return [s.id for s in self.project.strokes if s.orphaned]

    def remove_orphaned(self) -> int:
        """Remove every orphaned stroke, as one undoable change; how many went."""
        ids = self.orphaned()
        if not ids:
            raise InputError("no orphaned strokes to remove")

        def apply() -> None:
            for sid in ids:
                self.design.remove_stroke(sid)

        self._change(apply)
        return len(ids)

    # -- history -------------------------------------------------------------------------
    def undo(self, progress: Report | None = None) -> bool:
        """Step back; True if the scene changed."""
        if not self.can_undo:
            raise InputError("nothing to undo")
        return self._step(-1, progress)

    def redo(self, progress: Report | None = None) -> bool:
        if not self.can_redo:
            raise InputError("nothing to redo")
        return self._step(+1, progress)

    def _step(self, by: int, progress: Report | None) -> bool:
        key = scene_key(self.project)
        target = self.history.at(by)

        def apply() -> None:
            self._restore(target, progress)
            self.history.pos += by

        self._change(apply, undoable=False)
        return scene_key(self.project) != key

    # -- lighting settings ---------------------------------------------------------------
    def set_rotation(self, angles: Any) -> None:
        self._change(lambda: self.design.set_rotation(vec3(angles)))

    def set_prior(self, color: Any) -> None:
        """A constant prior environment of this linear colour."""
        rgb = _list3(color)
        if min(rgb) < 0:
            raise InputError(f"prior colour must be >= 0, got {rgb}")

        def apply() -> None:
            self.design.set_prior(constant_prior(self.design.basis, tuple(rgb)))  # type: ignore[arg-type]
            lighting = dataclasses.replace(self.project.lighting,
                                           prior=PriorSpec.constant(tuple(rgb)))  # type: ignore[arg-type]
            self.project = dataclasses.replace(self.project, lighting=lighting)

        self._change(apply)

    def set_prior_image(self, path: str, preset: str = "mitsuba") -> None:
        """Start from an HDRI (``path`` relative to the project folder, in ``preset``'s
        layout), kept at full resolution under the lights (base/)."""
        spec = PriorSpec.hdri(str(path), preset)
        check_paths(dataclasses.replace(
            self.project, lighting=dataclasses.replace(self.project.lighting, prior=spec)),
            self.roots)
        base = BaseMap.load(self.resolve(spec.path or ""), preset)

        def apply() -> None:
            self.design.set_base(base)
            lighting = dataclasses.replace(self.project.lighting, prior=spec)
            self.project = dataclasses.replace(self.project, lighting=lighting)

        self._change(apply)

    def _apply_prior(self, spec: PriorSpec, coefficients: np.ndarray) -> None:
        """Make the design's prior ``spec``: its HDRI as the base (loaded again only when
        it is another file), or these lobe ``coefficients``."""
        d = self.design
        if spec.type == "hdri":
            path = self.resolve(spec.path or "")
            base = d.base
            if base is None or base.source != path or base.preset != (spec.preset or "mitsuba"):
                d.set_base(BaseMap.load(path, spec.preset or "mitsuba"))
        elif d.base is not None or not np.array_equal(d.solver.prior, coefficients):
            d.set_prior(coefficients)

    def prior_colour(self) -> list[float]:
        """The prior as one linear colour (an image prior: its mean radiance)."""
        prior = self.project.lighting.prior
        if prior.type == "constant" and prior.color is not None:
            return [float(c) for c in prior.color]
        if self.design.base is not None:
            return [float(c) for c in self.design.base.mean]
        from envpaint.export import environment_image

        env = environment_image(self.design.basis, self.design.solver.prior, 64, 32)
        rows = np.cos((np.arange(32) + 0.5) / 32 * np.pi - np.pi / 2)  # solid angle per row
        return [float(v) for v in np.einsum("h,hwc->c", rows, env) / (rows.sum() * 64)]

    def set_camera(self, eye: Any, target: Any, fov_y: float) -> None:
        """Remember the view (saved, not an undo step)."""
        e, t = _list3(eye), _list3(target)
        camera = dataclasses.replace(self.project.camera, eye=(e[0], e[1], e[2]),
                                     target=(t[0], t[1], t[2]), fov_y=float(fov_y))
        if self.project.composite is not None:  # the matched camera must stay defined
            matched_camera(dataclasses.replace(self.project, camera=camera),
                           self.project.composite, (16, 16))

        def apply() -> None:
            self.project = dataclasses.replace(self.project, camera=camera)

        self._change(apply, undoable=False)

    def set_view(self, settings: dict[str, Any]) -> None:
        """Remember the view settings (exposure, backdrop; saved, not an undo step)."""
        doc = {**jsonable(self.project.view or ViewSpec()), **settings}
        view = view_from_json(doc, self.path)

        def apply() -> None:
            self.project = dataclasses.replace(self.project, view=view)

        self._change(apply, undoable=False)

    # -- scene ---------------------------------------------------------------------------
    def scene_settings(self) -> dict[str, Any]:
        """The scene as settings: objects in the project file's format, ground (a flag)
        and basis (the protocol's SceneSettings)."""
        key = scene_key(self.project)
        if self._settings[0] != key:
            doc = json.loads(dump_project(dataclasses.replace(self.project, strokes=())))
            objects = [{"name": o["name"], "mesh": o["mesh"], "material": o["material"],
                        "transform": o.get("transform")} for o in doc["scene"]["objects"]]
            self._settings = (key, {"objects": objects,
                                    "ground": doc["scene"].get("ground") is not None,
                                    "basis": self.project.lighting.basis})
        return self._settings[1]

    def _with_scene(self, settings: dict[str, Any]) -> Project:
        """The document with the scene settings applied, validated as a project file."""
        doc = json.loads(dump_project(dataclasses.replace(self.project, strokes=())))
        old = {(o["name"], o["mesh"]): o.get("transform") for o in doc["scene"]["objects"]}
        objects = []
        for o in settings["objects"]:
            transform = o["transform"] if "transform" in o else old.get((o["name"], o["mesh"]),
                                                                       "fit")
            if transform == "fit":
                transform = self._fit(o["mesh"])
            objects.append({"name": o["name"], "mesh": o["mesh"], "material": o["material"],
                            "transform": transform})
        doc["scene"]["objects"] = objects
        ground = doc["scene"].get("ground") or dataclasses.asdict(GroundSpec())
        doc["scene"]["ground"] = ground if settings["ground"] else None
        doc["lighting"]["basis"] = settings["basis"]
        new = parse_project(json.dumps(doc), self.path.name, base_dir=self.folder)
        for o in new.scene.objects:  # every file must lie inside the project folder
            if not o.mesh.startswith("builtin:"):
                self.resolve(o.mesh)
            if o.material.path:
                self.resolve(o.material.path)
        return dataclasses.replace(new, strokes=self.project.strokes)

    def _fit(self, mesh: str) -> list[float] | None:
        """A new object's transform: unit size, standing on the origin (builtins as they are)."""
        if mesh.startswith("builtin:"):
            return None
        from envpaint.document.workspace import fit_transform
        from envpaint.io.mesh import load_mesh

        return list(fit_transform(np.asarray(load_mesh(self.resolve(mesh)).vertices)))

    def set_scene(self, settings: dict[str, Any], *, progress: Report | None = None,
                  cancel: threading.Event | None = None, confirmed: bool = False) -> None:
        """New objects, materials, ground or basis (``scene_settings``' form). The strokes
        stay; when the surface changed they move onto the new one, or are orphaned
        (``place_strokes``). May precompute: progress, cancel, and NeedsConfirmation
        unless ``confirmed``."""
        self._settle()
        project = self._with_scene(settings)
        key = scene_key(project)
        if key == scene_key(self.project):
            return  # nothing to do
        design = self._build(dataclasses.replace(project, strokes=()), progress, cancel,
                             confirmed=confirmed)
        place_strokes(design, self.design.scene,
                      [stroke_from_spec(s) for s in self.project.strokes], progress)

        def apply() -> None:
            self._keep(key, design)
            self.project = dataclasses.replace(project, path=self.project.path)

        self._change(apply)

    # -- files ---------------------------------------------------------------------------
    def _named(self, name: str) -> Path:
        stem = name[:-5] if name.lower().endswith(".json") else name
        if not stem:
            raise InputError(f"{name!r} is not a project name")
        return self.resolve(f"{stem}.json")

    def save_as(self, name: str) -> None:
        """Save as NAME.json in the project folder and continue in it."""
        path = self._named(name)
        if path.exists() and path != self.path:
            raise InputError(f"{path.name} already exists in the project folder; "
                             "choose another name")

        def apply() -> None:
            self.project = dataclasses.replace(self.project, path=path)

        self._change(apply, undoable=False)

    def open_project(self, name: str, *, progress: Report | None = None,
                     cancel: threading.Event | None = None, confirmed: bool = False) -> None:
        """Open NAME.json of the project folder instead (a new history)."""
        path = self._named(name)
        if not path.is_file():
            raise InputError(f"no project {path.name} in the project folder")
        self._settle()
        project = load_project(path)
        design = self._build(project, progress, cancel, confirmed=confirmed)
        self._reset(project, design)
        self.revision += 1

    def open_example(self, *, progress: Report | None = None,
                     cancel: threading.Event | None = None, confirmed: bool = False) -> None:
        """Open a fresh copy of the bundled example as example.json of the project folder
        (an earlier one is kept as a version), as ``open_project``."""
        from envpaint.document.workspace import EXAMPLE, write_example

        self._settle()
        write_example(self.folder, self.keep_versions)
        self.open_project(EXAMPLE, progress=progress, cancel=cancel, confirmed=confirmed)

    def restore_version(self, number: int, *, progress: Report | None = None,
                        cancel: threading.Event | None = None, confirmed: bool = False) -> None:
        """Make kept version ``number`` the design (strokes, rotation, prior, scene and
        lighting settings; the camera and the composite stay), as one undoable change,
        saved like any other: the current file becomes a version in turn."""
        self._settle()
        found = [v for v in self.versions().versions if v.number == number]
        if not found:
            raise InputError(f"no kept version {number} of {self.path.name}")
        source = found[0].path
        try:
            data = source.read_bytes()
        except OSError as exc:
            raise ProjectError(f"cannot read: {exc.strerror or exc}", source) from None
        target = dataclasses.replace(parse_project(data, source), path=self.path)
        check_paths(target, self.roots)
        key = scene_key(target)
        design = self._designs.get(key)
        if design is None:
            design = self._build(dataclasses.replace(target, strokes=()), progress, cancel,
                                 confirmed=confirmed)
        prior = prior_coefficients(target, design.basis, self.roots)

        def apply() -> None:
            if design is not self.design:
                self._keep(key, design)
            self._match_lights(target)
            self._match_strokes(target)
            self._apply_prior(target.lighting.prior, prior)
            self.design.set_rotation(np.array(target.lighting.rotation))
            self._adopt(target)

        self._change(apply)

    # -- refinement ----------------------------------------------------------------------
    @property
    def refining(self) -> bool:
        """The committed lights are the coarse solve alone while a fine table is built."""
        return self.design.refinement_waiting

    def refine_due(self) -> bool:
        """That table is built, and nothing uncommitted is shown: ``show_refined``."""
        return self.design.refinement_due and not self.previewing and self._drag is None

    def show_refined(self) -> None:
        """Solve the committed design again with its fine lobes (not an undo step, nothing
        to save: the strokes are the same), and keep it as the current history entry's."""
        self.design.refine_now()
        pos = self.history.pos
        self.history.entries[pos] = dataclasses.replace(
            self.history.entries[pos], coefficients=self.design.coefficients.copy(),
            fine=self.design.fine)

    # -- views ---------------------------------------------------------------------------
    def committed_lights(self) -> np.ndarray:
        """The committed design's displayed (rotated) coefficients, whatever is previewed."""
        return self.design.rotated(self.history.current.coefficients,
                                   np.array(self.project.lighting.rotation))
