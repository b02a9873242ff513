"""A document's compositing: its plate, the camera matched to it, the eyedropper and the
composite of the committed design.

``composite_job`` hands out a frozen copy of the design, whose lights are a copy and whose
scene, transfer and ray caster are never changed in place by anything (a new scene is a new
Design), so ``render_job`` may run on another thread while the document goes on editing.
"""

from __future__ import annotations

import copy
import dataclasses
import io
import re
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from envpaint.design import Design
from envpaint.document.history import EditHistory
from envpaint.document.plates import Plates
from envpaint.errors import EnvpaintError, InputError, ProjectError
from envpaint.project import CompositeSpec, Project, composite_from_json
from envpaint.render.camera import Camera

F32 = NDArray[np.float32]
FORMATS = ("png", "exr", "zip")
ENV_WIDTH = 2048  # the environment map in the zip


def no_ground_error(project: Project) -> ProjectError:
    """The engine's message (composite_project) for a shadow catcher without a ground."""
    return ProjectError("composite.shadow_catcher: the scene has no ground to catch the "
                        "shadow (add scene.ground, or set shadow_catcher to false)",
                        project.path)


def matched_camera(project: Project, spec: CompositeSpec, size: tuple[int, int]) -> Camera:
    """The camera matched to a plate of ``size`` (envpaint.composite.render.plate_camera)."""
    from envpaint.composite.render import plate_camera
    from envpaint.workflow import camera_from_project

    return plate_camera(spec, camera_from_project(project), size[0], size[1])


@dataclass(frozen=True)
class CompositeView:
    """The composite as the engine renders it: settings, plate size, matched camera, and
    whether the shadow catcher is on (the settings say so and there is a ground)."""

    spec: CompositeSpec
    width: int
    height: int
    camera: Camera
    shadow_catcher: bool


@dataclass(frozen=True)
class CompositeJob:
    """What a composite is made of, frozen: the project (its camera and name), the
    settings, the plate's path and a copy of the committed design."""

    project: Project
    spec: CompositeSpec
    plate: Path
    design: Design


class Compositing:
    """The compositing part of a Document (whose attributes are declared here)."""

    design: Design
    project: Project
    history: EditHistory
    plates: Plates
    resolve: Callable[[str], Path]
    _change: Callable[..., Any]

    def resolve_plate(self, spec: CompositeSpec) -> Path:
        """The plate's real path, inside the project folder (or an allowed folder)."""
        try:
            return self.resolve(spec.plate)
        except ProjectError as exc:
            reason = str(exc).removeprefix(f"{exc.source}: ") if exc.source else str(exc)
            raise ProjectError(f"composite.plate: {reason}", self.project.path) from None

    def set_composite(self, doc: dict[str, Any] | None) -> None:
        """Set (or with None remove) the composite settings, the project file's
        ``composite`` object; the plate is loaded and checked first. Saved, not an undo
        step."""
        spec = None if doc is None else composite_from_json(doc, self.project.path)
        if spec is not None:
            if spec.shadow_catcher and self.project.scene.ground is None:
                raise no_ground_error(self.project)
            plate = self.plates.load(self.resolve_plate(spec))
            matched_camera(self.project, spec, (plate.shape[1], plate.shape[0]))

        def apply() -> None:
            self.project = dataclasses.replace(self.project, composite=spec)

        self._change(apply, undoable=False)

    def composite_view(self) -> CompositeView | None:
        """None without settings or when the plate cannot be read (the settings stay in
        the file until others are set)."""
        spec = self.project.composite
        if spec is None:
            return None
        try:
            width, height = self.plates.size(self.resolve_plate(spec))
            camera = matched_camera(self.project, spec, (width, height))
        except EnvpaintError:
            return None
        return CompositeView(spec, width, height, camera,
                             bool(spec.shadow_catcher and self.project.scene.ground is not None))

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
        document's thread): a shallow copy of the Design with the committed lights."""
        spec = self.project.composite
        if spec is None:
            raise InputError("composite: there is no plate (set one with composite.set)")
        if spec.shadow_catcher and self.project.scene.ground is None:
            raise no_ground_error(self.project)
        _ = self.design.caster  # built here, and shared with the copy
        frozen = copy.copy(self.design)
        # its own arrays: the document goes on
        frozen.coefficients = self.history.current.coefficients.copy()
        frozen.rotation = np.array(self.project.lighting.rotation, np.float64)
        _ = frozen.scene.face_object, frozen.scene.offsets  # cached properties: built here
        return CompositeJob(self.project, spec, self.resolve_plate(spec), frozen)


def render_job(job: CompositeJob, plates: Plates, fmt: str) -> tuple[bytes, str]:
    """(file bytes, file name) of the composite, as ``envpaint composite`` renders it;
    ``fmt`` is one of FORMATS (zip: the PNG, the EXR and the environment map).

    The composite is at the photo's own exposure, whatever the view's (docs/compositing.md,
    "Exposure"): outside the object and its shadow the PNG of an 8-bit plate is the
    photo's own pixels."""
    from envpaint.composite.output import encode_composite
    from envpaint.composite.render import render_composite

    plate = plates.load(job.plate)
    height, width = plate.shape[:2]
    camera = matched_camera(job.project, job.spec, (width, height))
    result = render_composite(job.design, camera, plate, shadow_catcher=job.spec.shadow_catcher,
                              antialias=job.spec.antialias)
    stem = file_stem(job.project)
    if fmt != "zip":
        name = f"{stem}-composite.{fmt}"
        return encode_composite(Path(name), result.image), name
    return _zip(job, result.image, stem), f"{stem}-composite.zip"


def _zip(job: CompositeJob, image: F32, stem: str) -> bytes:
    from envpaint.composite.output import encode_composite
    from envpaint.io.exr import encode_exr

    env = job.design.environment(ENV_WIDTH, preset="mitsuba")
    files = {f"{stem}-composite.png": encode_composite(Path("c.png"), image),
             f"{stem}-composite.exr": encode_composite(Path("c.exr"), image),
             f"{stem}-environment.exr": encode_exr(env)}
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as z:
        for name, data in files.items():
            z.writestr(name, data)
    return out.getvalue()


def file_stem(project: Project) -> str:
    """The project file's stem, safe as a download's name."""
    stem = Path(project.path).stem if project.path else "design"
    return re.sub(r"[^A-Za-z0-9._-]+", "_", stem).strip("._-") or "design"
