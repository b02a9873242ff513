"""The designer's compositing: the plate cache, the plate for display and the composite.

Plates are decoded once per file version (real path, mtime, size) and kept, a few at most,
for the state's size, the eyedropper, the display PNG and the composite. Everything here is
thread-safe: the session's worker, the HTTP handlers and their threads all use it.

``GET /api/composite`` renders the committed design while the worker goes on editing: the
worker hands out a frozen copy of the design (``Editor.composite_job``), whose lights are a
copy and whose scene, transfer and ray caster are never changed in place by anything (a new
scene is a new Design), so the render shares them safely.
"""

from __future__ import annotations

import asyncio
import io
import os
import threading
import zipfile
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from aiohttp import web
from numpy.typing import NDArray
from PIL import Image

from envpaint.composite.plate import check_size, load_plate, plate_size
from envpaint.errors import EnvpaintError, ProjectError
from envpaint.io.images import to_srgb8
from envpaint.project import CompositeSpec, Project

if TYPE_CHECKING:
    from envpaint.design import Design
    from envpaint.server.session import Session

F32 = NDArray[np.float32]
DISPLAY_MAX = 4096  # longest side of the display PNG
KEEP = 3  # plates kept (their sizes; decoded ones within KEEP_BYTES)
KEEP_BYTES = 1 << 30  # decoded pixels kept beyond the newest plate (a 40 Mpx plate: 480 MB)
FORMATS = ("png", "exr", "zip")
ENV_WIDTH = 2048


def no_ground_error(project: Project) -> ProjectError:
    """The engine's message (composite_project) for a shadow catcher without a ground."""
    return ProjectError("composite.shadow_catcher: the scene has no ground to catch the "
                        "shadow (add scene.ground, or set shadow_catcher to false)",
                        project.path)


@dataclass
class _Entry:
    size: tuple[int, int]
    linear: F32 | None = None
    display: bytes | None = None


class Plates:
    """Decoded plates by file version; ImageError (naming the file) for a bad one."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._entries: OrderedDict[tuple[str, int, int], _Entry] = OrderedDict()

    @staticmethod
    def _key(path: Path) -> tuple[str, int, int]:
        real = os.path.realpath(path)
        try:
            st = os.stat(real)
        except OSError:
            return real, -1, -1  # plate_size names the file and says it is missing
        return real, st.st_mtime_ns, st.st_size

    def _entry(self, path: Path) -> tuple[tuple[str, int, int], _Entry]:
        key = self._key(path)
        with self._lock:
            entry = self._entries.get(key)
            if entry is not None:
                self._entries.move_to_end(key)
                return key, entry
        width, height = plate_size(path)
        check_size(width, height, path)
        return key, self._put(key, _Entry((width, height)))

    def _put(self, key: tuple[str, int, int], entry: _Entry) -> _Entry:
        with self._lock:
            entry = self._entries.setdefault(key, entry)
            self._entries.move_to_end(key)
            self._trim()
        return entry

    def _trim(self) -> None:
        """Forget the oldest plates beyond KEEP, and the oldest pixels beyond KEEP_BYTES."""
        while len(self._entries) > KEEP:
            self._entries.popitem(last=False)
        total = 0
        for entry in reversed(self._entries.values()):  # newest first; the newest stays
            if entry.linear is not None:
                total += entry.linear.nbytes
                if total > KEEP_BYTES and entry is not next(reversed(self._entries.values())):
                    entry.linear = None

    def size(self, path: Path) -> tuple[int, int]:
        """(width, height) from the header alone, checked."""
        return self._entry(path)[1].size

    def load(self, path: Path) -> F32:
        """The plate (H, W, 3) float32 linear RGB (the engine's load_plate), read-only."""
        _, entry = self._entry(path)
        linear = entry.linear
        if linear is None:
            linear = load_plate(path)
            linear.setflags(write=False)
            with self._lock:
                entry.linear = linear
                self._trim()
        return linear

    def remember(self, path: Path, linear: F32) -> None:
        """A plate just loaded (an upload's), so that composite.set need not decode it."""
        linear.setflags(write=False)
        h, w = linear.shape[:2]
        self._put(self._key(path), _Entry((w, h), linear))

    def display(self, path: Path) -> bytes:
        """The plate as an 8-bit sRGB PNG, longest side at most DISPLAY_MAX."""
        _, entry = self._entry(path)
        if entry.display is None:
            entry.display = display_png(self.load(path))
        return entry.display


def display_png(linear: F32) -> bytes:
    """to_srgb8 of the plate, scaled down (box filter) if a side is over DISPLAY_MAX."""
    image = Image.fromarray(to_srgb8(linear))
    longest = max(image.size)
    if longest > DISPLAY_MAX:
        scale = DISPLAY_MAX / longest
        size = (max(1, round(image.size[0] * scale)), max(1, round(image.size[1] * scale)))
        image = image.resize(size, Image.Resampling.BOX)
    out = io.BytesIO()
    image.save(out, format="PNG", compress_level=1)
    return out.getvalue()


@dataclass(frozen=True)
class CompositeJob:
    """What a composite is made of, frozen by the worker: the project (its camera and
    name), the settings, the plate's path and a copy of the committed design."""

    project: Project
    spec: CompositeSpec
    plate: Path
    design: Design


def render_job(job: CompositeJob, plates: Plates, fmt: str, exposure: float
               ) -> tuple[bytes, str]:
    """(file bytes, file name) of the composite, as ``envpaint composite`` renders it."""
    from envpaint.composite.output import encode_composite
    from envpaint.composite.render import plate_camera, render_composite
    from envpaint.workflow import camera_from_project

    plate = plates.load(job.plate)
    height, width = plate.shape[:2]
    camera = plate_camera(job.spec, camera_from_project(job.project), width, height)
    result = render_composite(job.design, camera, plate, shadow_catcher=job.spec.shadow_catcher,
                              antialias=job.spec.antialias)
    stem = file_stem(job.project)
    if fmt != "zip":
        name = f"{stem}-composite.{fmt}"
        return encode_composite(Path(name), result.image, exposure), name
    return _zip(job, result.image, stem, exposure), f"{stem}-composite.zip"


def _zip(job: CompositeJob, image: F32, stem: str, exposure: float) -> bytes:
    from envpaint.composite.output import encode_composite
    from envpaint.export import environment_image
    from envpaint.io.exr import encode_exr

    env = environment_image(job.design.basis, job.design.lighting, ENV_WIDTH, preset="mitsuba")
    files = {f"{stem}-composite.png": encode_composite(Path("c.png"), image, exposure),
             f"{stem}-composite.exr": encode_composite(Path("c.exr"), image),
             f"{stem}-environment.exr": encode_exr(env)}
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as z:
        for name, data in files.items():
            z.writestr(name, data)
    return out.getvalue()


def file_stem(project: Project) -> str:
    import re

    stem = Path(project.path).stem if project.path else "design"
    return re.sub(r"[^A-Za-z0-9._-]+", "_", stem).strip("._-") or "design"


# -- HTTP ----------------------------------------------------------------------------------


def _fail(status: int, message: str) -> web.Response:
    return web.json_response({"error": " ".join(message.split())[:500]}, status=status,
                             headers={"Cache-Control": "no-store"})


async def plate_endpoint(request: web.Request, session: Session) -> web.StreamResponse:
    """GET /api/plate: the current plate for display (PNG), 404 without one."""
    editor = session.editor
    project = editor.project
    if project.composite is None:
        return _fail(404, "no plate: the project has no composite settings")
    try:
        path = editor.resolve_plate(project.composite)
        data = await asyncio.to_thread(editor.plates.display, path)
    except EnvpaintError as exc:
        return _fail(400, str(exc))
    return web.Response(body=data, content_type="image/png",
                        headers={"Cache-Control": "no-store"})


def _query(request: web.Request) -> tuple[str, float]:
    fmt = request.query.get("format", "png")
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}")
    try:
        exposure = float(request.query.get("exposure", "0"))
    except ValueError:
        raise ValueError("exposure must be a number of stops") from None
    if not -20 <= exposure <= 20:
        raise ValueError("exposure must be from -20 to 20 stops")
    return fmt, exposure


async def composite_endpoint(request: web.Request, session: Session, lock: asyncio.Lock
                             ) -> web.StreamResponse:
    """GET /api/composite?format=png|exr|zip&exposure=stops: the committed design's
    composite at the plate's resolution."""
    try:
        fmt, exposure = _query(request)
    except ValueError as exc:
        return _fail(400, str(exc))
    editor = session.editor
    try:
        async with lock:  # one export at a time
            job = await session.run_on_worker(editor.composite_job)
            data, name = await asyncio.to_thread(render_job, job, editor.plates, fmt, exposure)
    except EnvpaintError as exc:
        return _fail(400, str(exc))
    types = {"png": "image/png", "exr": "image/x-exr", "zip": "application/zip"}
    headers: dict[str, Any] = {"Content-Disposition": f'attachment; filename="{name}"',
                               "Cache-Control": "no-store"}
    return web.Response(body=data, content_type=types[fmt], headers=headers)
