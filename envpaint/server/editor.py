"""The document behind the designer: a Design, its Project file, the undo history.

Everything here is synchronous and not thread-safe: the session calls it from its one
worker thread. Every applied change is saved to the project file (atomically) before the
method returns; a change that fails, or whose save fails, is rolled back, so the design in
memory and on disk stay the one the user last saw acknowledged.

Undo keeps, per history entry, the whole project (strokes, rotation, prior, scene) and the
exact solved coefficients: restoring an entry re-applies the difference of stroke sets and
then puts back the cached coefficients, so an undo is bit-identical to the state it returns
to (the solver's warm start would otherwise leave round-off differences).

Every save keeps the file's previous content as a version (``keep_versions``, in
``.envpaint-history/`` beside it, see envpaint.io.history); ``restore_version`` makes one
of them the design again, as one undoable change. Every file a project names (meshes,
BRDFs, the prior's image) must lie inside the project folder or one of ``allowed_roots``;
building a Design (those checks, the admission of large scenes, the precompute) is
envpaint.server.building.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from envpaint.design import Design, constant_prior
from envpaint.errors import EnvpaintError, InputError, ProjectError, StrokeError
from envpaint.io.history import DEFAULT_KEEP
from envpaint.maths.blas import single_threaded
from envpaint.maths.rotation import DragSolver
from envpaint.maths.srbf import SRBFBasis
from envpaint.precompute.cache import ArrayCache
from envpaint.project import (
    CompositeSpec,
    GroundSpec,
    History,
    PriorSpec,
    Project,
    composite_from_json,
    dump_project,
    list_versions,
    load_project,
    parse_project,
    resolve_path,
    save_project,
)
from envpaint.server.building import (
    Cancelled,
    NeedsConfirmation,
    Report,
    Roots,
    admission,
    build_design,
    check_paths,
    prior_coefficients,
    project_names,
    scene_key,
    transfer_cached,
)
from envpaint.server.composite import CompositeJob, Plates, no_ground_error
from envpaint.strokes import Stroke
from envpaint.workflow import (
    project_with_design,
    stroke_from_spec,
    stroke_to_spec,
)

F64 = NDArray[np.float64]

PREVIEW_ID = "\0preview"  # the uncommitted stroke of a preview; no project id can be this
ENV_SIZE = (256, 128)  # the lighting frame's lat-long preview
HISTORY_LIMIT = 200
DRAG_TOL = 1e-3  # relative colour error at which a rotate drag has arrived
DRAG_STALL = 150  # steps without a 1% improvement: the target cannot be reached
DRAG_MAX_STEPS = 3000




@dataclass(frozen=True)
class Snapshot:
    """One undo entry: the document and its exact solved lights."""

    project: Project
    coefficients: F64
    prior: F64


@dataclass
class Drag:
    """A rotate drag in progress (rotate.start .. rotate.end)."""

    grab: F64
    eye: F64
    start: F64  # the rotation when the drag began
    solver: DragSolver | None = None
    steps: int = 0
    best: float = np.inf
    best_step: int = 0
    arrived: bool = True


@dataclass
class Lighting:
    """A lighting frame's payload (header without seq, and arrays)."""

    header: dict[str, Any]
    arrays: dict[str, np.ndarray]
    lights: F64  # the displayed coefficients in float64 (exports are made from these)


def _vec(v: Any) -> F64:
    return np.asarray(v, dtype=np.float64).reshape(3)


def _list3(v: Any) -> list[float]:
    return [float(x) for x in np.asarray(v, dtype=np.float64).reshape(3)]


class Editor:
    """The open document. ``revision`` counts applied changes (it never goes back).

    ``on_solved``, when set, is called once a change is solved and before it is saved (the
    session sends the new lights from it without waiting for the disk)."""

    def __init__(self, project: Project, design: Design, *, cache: ArrayCache | None = None,
                 keep_versions: int = DEFAULT_KEEP, roots: Roots = ()) -> None:
        if project.path is None:
            raise ProjectError("the document needs a file")
        self.cache = cache
        self.keep_versions = keep_versions
        self.roots = tuple(Path(os.path.realpath(r)) for r in roots)
        self.on_solved: Callable[[], None] | None = None
        self._env_lobes: tuple[SRBFBasis | None, np.ndarray] = (None, np.zeros((0, 0)))
        self.plates = Plates()
        self.revision = 0
        self._issued: set[str] = set()
        self._next_id = 1
        self._reset(project, design)

    @classmethod
    def open(cls, path: str | Path, *, progress: Report | None = None,
             cache: ArrayCache | None = None, keep_versions: int = DEFAULT_KEEP,
             roots: Roots = ()) -> Editor:
        """Load and precompute the project; one that does not fit in memory is refused
        (the user named it, so a long precompute needs no confirmation)."""
        project = load_project(path)
        real = tuple(Path(os.path.realpath(r)) for r in roots)
        design = build_design(project, progress=progress, cache=cache, roots=real,
                              admit=admission(project, confirmed=True, cache=cache))
        return cls(project, design, cache=cache, keep_versions=keep_versions, roots=real)

    def _reset(self, project: Project, design: Design) -> None:
        self.design = design
        self.project = project_with_design(project, design)
        self.history = [self._snapshot()]
        self.pos = 0
        self._designs: dict[tuple[Any, ...], Design] = {scene_key(project): design}
        self._overlay: str | None = None
        self._drag: Drag | None = None
        self._settings: tuple[Any, dict[str, Any]] = ((), {})

    # -- the document --------------------------------------------------------------------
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

    def _build(self, project: Project, progress: Report | None = None,
               cancel: threading.Event | None = None, *, confirmed: bool = True) -> Design:
        return build_design(project, progress=progress, cancel=cancel, cache=self.cache,
                            roots=self.roots,
                            admit=admission(project, confirmed=confirmed, cache=self.cache))

    def _snapshot(self) -> Snapshot:
        return Snapshot(self.project, self.design.coefficients.copy(),
                        self.design.solver.prior.copy())

    @property
    def can_undo(self) -> bool:
        return self.pos > 0

    @property
    def can_redo(self) -> bool:
        return self.pos < len(self.history) - 1

    def _change(self, apply: Callable[[], Any], *, undoable: bool = True) -> Any:
        """Apply a change, refresh the project, save it; roll everything back on failure."""
        self._settle()
        before = self._snapshot()
        saved = self.design, self.project, self.history, self.pos, dict(self._designs)
        try:
            result = apply()
            self.project = project_with_design(self.project, self.design)
            if self.on_solved is not None:
                self.on_solved()
            save_project(self.path, self.project, keep_versions=self.keep_versions)
        except BaseException:
            self.design, self.project, self.history, self.pos, self._designs = saved
            self._restore(before)
            raise
        if undoable:
            self.history = [*self.history[: self.pos + 1], self._snapshot()][-HISTORY_LIMIT:]
            self.pos = len(self.history) - 1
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
        self._match_strokes(target)
        if not np.array_equal(d.solver.prior, snap.prior):
            d.set_prior(snap.prior)
        d.set_rotation(np.array(target.lighting.rotation))
        d.coefficients = snap.coefficients.copy()
        # the file and the view are not undone: an undo after "save as" stays in the new file
        self.project = dataclasses.replace(target, camera=self.project.camera,
                                           composite=self.project.composite,
                                           path=self.project.path)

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

    def _keep(self, key: tuple[Any, ...], design: Design) -> None:
        """Switch to ``design``, keeping the previous one for a quick undo (two at most)."""
        self._designs = {k: v for k, v in self._designs.items() if v is self.design}
        self._designs[key] = design
        self.design = design

    # -- strokes -------------------------------------------------------------------------
    def _new_id(self) -> str:
        while (sid := f"s{self._next_id}") in self.design.strokes or sid in self._issued:
            self._next_id += 1
        self._issued.add(sid)
        return sid

    def _stroke(self, sid: str, data: dict[str, Any]) -> Stroke:
        return Stroke(sid, data["brush"], np.array(data["color"], dtype=np.float64),
                      np.array(data["points"], dtype=np.float64), float(data["radius"]),
                      _vec(data["eye"]), self.design.rotation.copy())

    def add_stroke(self, data: dict[str, Any]) -> str:
        sid = self._new_id()
        stroke = self._stroke(sid, data)  # validates before anything changes
        self._change(lambda: self.design.add_stroke(stroke))
        return sid

    def update_stroke(self, sid: str, changes: dict[str, Any]) -> None:
        if sid not in self.design.strokes or sid == PREVIEW_ID:
            raise StrokeError(f"no stroke with id {sid!r}")
        kwargs = {k: (np.array(v, dtype=np.float64) if isinstance(v, list) else v)
                  for k, v in changes.items()}
        if "radius" in kwargs:
            kwargs["radius"] = float(kwargs["radius"])
        self._change(lambda: self.design.update_stroke(sid, **kwargs))

    def remove_stroke(self, sid: str) -> None:
        if sid not in self.design.strokes or sid == PREVIEW_ID:
            raise StrokeError(f"no stroke with id {sid!r}")
        self._change(lambda: self.design.remove_stroke(sid))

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
        target = self.history[self.pos + by]

        def apply() -> None:
            self._restore(target, progress)
            self.pos += by

        self._change(apply, undoable=False)
        return scene_key(self.project) != key

    # -- lighting settings ---------------------------------------------------------------
    def set_rotation(self, angles: Any) -> None:
        self._change(lambda: self.design.set_rotation(_vec(angles)))

    def set_prior(self, color: Any) -> None:
        rgb = _list3(color)
        if min(rgb) < 0:
            raise InputError(f"prior colour must be >= 0, got {rgb}")

        def apply() -> None:
            self.design.set_prior(constant_prior(self.design.basis, tuple(rgb)))  # type: ignore[arg-type]
            lighting = dataclasses.replace(self.project.lighting,
                                           prior=PriorSpec.constant(tuple(rgb)))  # type: ignore[arg-type]
            self.project = dataclasses.replace(self.project, lighting=lighting)

        self._change(apply)

    def prior_colour(self) -> list[float]:
        """The prior as one linear colour (an image prior: its mean radiance)."""
        prior = self.project.lighting.prior
        if prior.type == "constant" and prior.color is not None:
            return [float(c) for c in prior.color]
        from envpaint.export import environment_image

        env = environment_image(self.design.basis, self.design.solver.prior, 64, 32)
        rows = np.cos((np.arange(32) + 0.5) / 32 * np.pi - np.pi / 2)  # solid angle per row
        return [float(v) for v in np.einsum("h,hwc->c", rows, env) / (rows.sum() * 64)]

    def set_camera(self, eye: Any, target: Any, fov_y: float) -> None:
        e, t = _list3(eye), _list3(target)
        camera = dataclasses.replace(self.project.camera, eye=(e[0], e[1], e[2]),
                                     target=(t[0], t[1], t[2]), fov_y=float(fov_y))

        if self.project.composite is not None:  # the matched camera must stay defined
            self._matched_camera(dataclasses.replace(self.project, camera=camera),
                                 self.project.composite, (16, 16))

        def apply() -> None:
            self.project = dataclasses.replace(self.project, camera=camera)

        self._change(apply, undoable=False)

    # -- compositing ---------------------------------------------------------------------
    def resolve_plate(self, spec: CompositeSpec) -> Path:
        """The plate's real path, inside the project folder (or an allowed folder)."""
        try:
            return self.resolve(spec.plate)
        except ProjectError as exc:
            reason = str(exc).removeprefix(f"{exc.source}: ") if exc.source else str(exc)
            raise ProjectError(f"composite.plate: {reason}", self.path) from None

    def set_composite(self, doc: dict[str, Any] | None) -> None:
        """Set (or with None remove) the composite settings; the plate is loaded and
        checked first. Saved, not an undo step."""
        spec = None if doc is None else composite_from_json(doc, self.path)
        if spec is not None:
            if spec.shadow_catcher and self.project.scene.ground is None:
                raise no_ground_error(self.project)
            plate = self.plates.load(self.resolve_plate(spec))
            self._matched_camera(self.project, spec, (plate.shape[1], plate.shape[0]))

        def apply() -> None:
            self.project = dataclasses.replace(self.project, composite=spec)

        self._change(apply, undoable=False)

    @staticmethod
    def _matched_camera(project: Project, spec: CompositeSpec, size: tuple[int, int]) -> Any:
        from envpaint.composite.render import plate_camera
        from envpaint.workflow import camera_from_project

        return plate_camera(spec, camera_from_project(project), size[0], size[1])

    def composite_state(self) -> dict[str, Any] | None:
        """The state's CompositeState; None without settings or when the plate cannot
        be read (the settings stay in the file until the page sets others)."""
        from envpaint.project import composite_to_json

        spec = self.project.composite
        if spec is None:
            return None
        try:
            width, height = self.plates.size(self.resolve_plate(spec))
            camera = self._matched_camera(self.project, spec, (width, height))
        except EnvpaintError:
            return None
        return {"settings": composite_to_json(spec), "width": width, "height": height,
                "camera": {"eye": _list3(camera.eye), "target": _list3(camera.target),
                           "fov_y": float(camera.fov_y)},
                "shadowCatcher": bool(spec.shadow_catcher
                                      and self.project.scene.ground is not None)}

    def pick_plate(self, x: float, y: float, radius: float = 2.0) -> list[float]:
        """The eyedropper on the plate: mean linear RGB within ``radius`` pixels."""
        from envpaint.composite.plate import pick_colour

        spec = self.project.composite
        if spec is None:
            raise InputError("plate.pick: there is no plate (set one with composite.set)")
        plate = self.plates.load(self.resolve_plate(spec))
        return [float(c) for c in pick_colour(plate, x, y, radius)]

    def composite_job(self) -> CompositeJob:
        """What the composite of the committed design needs, frozen (call it on the
        worker): a shallow copy of the Design with the committed lights as its own."""
        spec = self.project.composite
        if spec is None:
            raise InputError("composite: there is no plate (set one with composite.set)")
        if spec.shadow_catcher and self.project.scene.ground is None:
            raise no_ground_error(self.project)
        _ = self.design.caster  # built here, on the worker, and shared with the copy
        frozen = copy.copy(self.design)
        snap = self.history[self.pos]
        frozen.coefficients = self.design.rotated(  # its own array: the worker goes on
            snap.coefficients, np.array(self.project.lighting.rotation)).copy()
        frozen.rotation = np.zeros(3)
        _ = frozen.scene.face_object, frozen.scene.offsets  # cached properties: built here
        return CompositeJob(self.project, spec, self.resolve_plate(spec), frozen)

    # -- scene ---------------------------------------------------------------------------
    def scene_settings(self) -> dict[str, Any]:
        """The protocol's SceneSettings of the document."""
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
        from envpaint.io.mesh import load_mesh
        from envpaint.server.document import fit_transform

        return list(fit_transform(np.asarray(load_mesh(self.resolve(mesh)).vertices)))

    def set_scene(self, settings: dict[str, Any], *, progress: Report | None = None,
                  cancel: threading.Event | None = None, confirmed: bool = False) -> None:
        self._settle()
        project = self._with_scene(settings)
        key = scene_key(project)
        if key == scene_key(self.project):
            return  # nothing to do
        design = self._build(project, progress, cancel, confirmed=confirmed)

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
        path = self._named(name)
        if path.exists() and path != self.path:
            raise InputError(f"{path.name} already exists in the project folder; "
                             "choose another name")

        def apply() -> None:
            self.project = dataclasses.replace(self.project, path=path)

        self._change(apply, undoable=False)

    def open_project(self, name: str, *, progress: Report | None = None,
                     cancel: threading.Event | None = None, confirmed: bool = False) -> None:
        path = self._named(name)
        if not path.is_file():
            raise InputError(f"no project {path.name} in the project folder")
        self._settle()
        project = load_project(path)
        design = self._build(project, progress, cancel, confirmed=confirmed)
        self._reset(project, design)
        self.revision += 1

    # -- kept versions -------------------------------------------------------------------
    def versions(self) -> History:
        """The document's kept versions, newest first (safe to call from any thread)."""
        return list_versions(self.path)

    def restore_version(self, number: int, *, progress: Report | None = None,
                        cancel: threading.Event | None = None, confirmed: bool = False) -> None:
        """Make kept version ``number`` the design (strokes, rotation, prior, scene and
        lighting settings; the camera and the composite stay), as one undoable change, saved
        like any other:
        the current file becomes a version in turn."""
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
            self._match_strokes(target)
            if not np.array_equal(self.design.solver.prior, prior):
                self.design.set_prior(prior)
            self.design.set_rotation(np.array(target.lighting.rotation))
            self.project = dataclasses.replace(target, camera=self.project.camera,
                                               composite=self.project.composite,
                                               path=self.project.path)

        self._change(apply)

    # -- previews ------------------------------------------------------------------------
    def preview(self, data: dict[str, Any], replaces: str | None = None) -> Lighting:
        """Solve the design with this stroke added (or standing in for ``replaces``), without
        recording it. Consecutive previews for the same stroke reuse one overlay."""
        self._abandon_drag()
        if replaces is not None and (replaces == PREVIEW_ID
                                     or replaces not in self._committed_ids()):
            raise StrokeError(f"no stroke with id {replaces!r}")
        key = replaces or PREVIEW_ID
        if self._overlay not in (None, key):
            self._clear_overlay()
        stroke = self._stroke(key, data)
        t0 = time.perf_counter()
        self._overlay = key
        self.design.add_stroke(stroke)
        return self.lighting(preview=True, solve_ms=(time.perf_counter() - t0) * 1e3)

    @property
    def previewing(self) -> bool:
        return self._overlay is not None

    def clear_preview(self) -> None:
        """Take the preview stroke out again (the session does it once previews stop)."""
        self._clear_overlay()

    def _committed_ids(self) -> set[str]:
        return {s.id for s in self.project.strokes}

    def _clear_overlay(self) -> None:
        key, self._overlay = self._overlay, None
        if key is None:
            return
        d = self.design
        if key == PREVIEW_ID:
            d.strokes.pop(key, None)
            if key in d.solver.keys:
                d.solver.remove(key)
        else:
            spec = next(s for s in self.project.strokes if s.id == key)
            d.add_stroke(stroke_from_spec(spec))
            d.strokes = {s.id: d.strokes[s.id] for s in self.project.strokes}
        d.coefficients = self.history[self.pos].coefficients.copy()

    def _settle(self) -> None:
        """Back to the committed design: no preview stroke, no drag in progress."""
        self._clear_overlay()
        self._abandon_drag()

    # -- rotate drags --------------------------------------------------------------------
    @property
    def dragging(self) -> bool:
        return self._drag is not None and not self._drag.arrived

    def drag_start(self, point: Any, eye: Any) -> None:
        self._settle()
        self._drag = Drag(_vec(point), _vec(eye), self.design.rotation.copy())

    def drag_target(self, point: Any) -> None:
        """Aim the drag at a new cursor point, continuing from the angles reached."""
        drag = self._drag
        if drag is None:
            raise InputError("rotate.move without rotate.start")
        d = self.design
        angles = d.rotation.copy()
        d.set_rotation(drag.start)  # the grabbed colour is the one at the drag's start
        solver = d.drag(drag.grab, _vec(point), drag.eye)
        solver.angles = angles
        d.set_rotation(angles)
        drag.solver, drag.steps, drag.best, drag.best_step = solver, 0, np.inf, 0
        drag.arrived = False

    def drag_steps(self, budget_s: float = 0.03) -> Lighting | None:
        """Iterate towards the target for about ``budget_s``; the frame reached (None if
        there is no drag to run)."""
        drag = self._drag
        if drag is None or drag.solver is None or drag.arrived:
            return None
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < budget_s and not drag.arrived:
            error = drag.solver.step()
            drag.steps += 1
            if error < 0.99 * drag.best:
                drag.best, drag.best_step = error, drag.steps
            drag.arrived = (error < DRAG_TOL or drag.steps - drag.best_step > DRAG_STALL
                            or drag.steps >= DRAG_MAX_STEPS)
        self.design.set_rotation(drag.solver.angles)
        return self.lighting(preview=True, solve_ms=(time.perf_counter() - t0) * 1e3)

    def drag_end(self, point: Any | None = None) -> bool:
        """Finish the drag (towards ``point`` if given) and commit the rotation as one undo
        step. False if there was no drag or it did not move."""
        drag = self._drag
        if drag is None:
            return False
        if point is not None:
            self.drag_target(point)
        while self.dragging:
            self.drag_steps(1.0)
        angles = self.design.rotation.copy()
        self._abandon_drag()
        if np.array_equal(angles, self.design.rotation):
            return False
        self._change(lambda: self.design.set_rotation(angles))
        return True

    def _abandon_drag(self) -> None:
        if self._drag is not None:
            self.design.set_rotation(self._drag.start)
            self._drag = None

    # -- views ---------------------------------------------------------------------------
    def lighting(self, *, preview: bool = False, solve_ms: float = 0.0, env: bool = True,
                 revision: int | None = None) -> Lighting:
        """A lighting frame of the design as it is. ``env=False``: the coefficients alone,
        marked ``partial`` (the session sends the environment preview after the save)."""
        from envpaint.viewport.payload import lighting_arrays

        d = self.design
        lights = d.lighting.copy()
        arrays: dict[str, np.ndarray] = {"coeffs": lights.astype(np.float32)}
        if env:
            arrays["env"] = self.environment_preview(lights)
        arrays.update(lighting_arrays(d))
        header: dict[str, Any] = {
            "type": "lighting", "revision": self.revision if revision is None else revision,
            "preview": preview, "rotation": _list3(d.rotation),
            "solveMs": round(float(solve_ms), 3)}
        if not env:
            header["partial"] = True
        return Lighting(header, arrays, lights)

    def environment_preview(self, lights: F64) -> np.ndarray:
        """The lat-long preview (ENV_SIZE, Mitsuba layout) of displayed lights, as
        envpaint.export.environment_image computes it, but from the basis' lobes on the
        preview's directions kept per basis: one (w h, n) x (n, 3) product."""
        basis = self.design.basis
        if self._env_lobes[0] is not basis:
            from envpaint.io.envmap import preset_directions

            w, h = ENV_SIZE
            dirs = np.ones((w * h, 4), np.float32)  # (d, 1) @ (lam xi, -lam): lam (d.xi - 1)
            dirs[:, :3] = preset_directions("mitsuba", w, h).reshape(-1, 3)
            lam = basis.sharpness
            exponent = np.vstack([lam * basis.centres.T, np.full((1, basis.size), -lam)])
            lobes = dirs @ exponent.astype(np.float32)
            np.exp(lobes, out=lobes)
            self._env_lobes = (basis, lobes)
        with single_threaded():  # a thin product; BLAS threads would only spin afterwards
            out = self._env_lobes[1] @ np.asarray(lights, dtype=np.float32)
        np.maximum(out, 0.0, out=out)
        return out.reshape(ENV_SIZE[1], ENV_SIZE[0], 3)

    def state(self) -> dict[str, Any]:
        p = self.project
        strokes = [{"id": s.id, "brush": s.brush, "color": list(s.color),
                    "points": [list(q) for q in s.points], "radius": s.radius,
                    "eye": list(s.eye), "rotation": list(s.rotation), "hidden": s.hidden}
                   for s in p.strokes]
        c = p.camera
        return {"type": "state", "revision": self.revision, "strokes": strokes,
                "canUndo": self.can_undo, "canRedo": self.can_redo,
                "rotation": list(p.lighting.rotation), "prior": self.prior_colour(),
                "scene": self.scene_settings(),
                "project": {"name": self.path.stem, "folder": str(self.folder)},
                "camera": {"eye": list(c.eye), "target": list(c.target), "fov_y": c.fov_y},
                "composite": self.composite_state()}

    def scene(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        from envpaint.viewport.payload import scene_payload

        meta, arrays = scene_payload(self.design)
        return ({"type": "scene", "revision": self.revision, "scene": self.scene_settings(),
                 "gpu": meta}, arrays)


__all__ = ["Cancelled", "Editor", "Lighting", "NeedsConfirmation", "Snapshot", "build_design",
           "project_names", "scene_key", "transfer_cached"]
