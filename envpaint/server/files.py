"""The HTTP file endpoints: environment-map downloads and uploads into the project folder.

Uploads are streamed to a hidden temporary file beside their destination, parsed with the
engine's own loader (a file that does not load is deleted and answered 400 with the
loader's message), then linked to a fresh, sanitised name: nothing already there is ever
replaced, and nothing outside the project folder is ever written.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import re
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from aiohttp import web

from envpaint.composite.plate import MAX_PIXELS, check_size, load_plate, plate_size
from envpaint.document import limits
from envpaint.errors import EnvpaintError, InputError
from envpaint.filetypes import BRDF, ENVIRONMENT, IMAGE, MESH, PLATE
from envpaint.io.envmap import PRESETS
from envpaint.io.images import load_image
from envpaint.io.mesh import load_mesh
from envpaint.materials.merl import load_merl
from envpaint.server.session import Session

EXPORT_WIDTHS = (64, 8192)
DEFAULT_UPLOAD_LIMIT = 200 * 1024 * 1024
#: the largest base HDRI: the largest export (8192 x 4096), 400 MB as float32
ENVIRONMENT_PIXELS = 8192 * 4096


def _load_brdf(path: Path) -> Any:
    return load_merl(path)


def load_environment_upload(path: Path) -> Any:
    """A base HDRI as the Document will load it (envpaint/base/image.py): an (H, W, 3)
    lat-long map of finite radiance >= 0."""
    image = load_image(path)
    if image.ndim != 3 or image.shape[2] != 3 or min(image.shape[:2]) < 3:
        raise InputError(f"expected an (H, W, 3) lat-long map, got shape {image.shape}", path)
    if not np.all(np.isfinite(image)) or image.min() < 0:
        raise InputError("an environment map needs finite radiance >= 0", path)
    return image


#: kind -> (folder in the project, allowed endings, loader); folders and endings come from
#: the one table of file types (envpaint/data/filetypes.json), which the page imports too
UPLOADS: dict[str, tuple[str, tuple[str, ...], Callable[[Path], Any]]] = {
    t.kind: (t.folder, t.endings, loader)
    for t, loader in ((MESH, load_mesh), (BRDF, _load_brdf), (IMAGE, load_image),
                      (PLATE, load_plate), (ENVIRONMENT, load_environment_upload))
}
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


def _fail(status: int, message: str) -> web.Response:
    return web.json_response({"error": message}, status=status,
                             headers={"Cache-Control": "no-store"})


def upload_name(name: str) -> tuple[str, str]:
    """(sanitised stem, lower-case ending) of an uploaded file's name, or InputError for
    anything that is not a plain file name."""
    if not name or len(name) > 255 or any(c in name for c in "/\\\0") or name.startswith("."):
        raise InputError(f"{name[:80]!r} is not a plain file name")
    base, ext = os.path.splitext(name)
    stem = _UNSAFE.sub("_", base).strip("._-")[:80] or "file"
    return stem, ext.lower()


def _unique_link(tmp: Path, folder: Path, stem: str, ext: str) -> Path:
    """Give the temporary file a name that is not taken (link: never replaces a file)."""
    for n in range(1, 10_000):
        target = folder / (f"{stem}{ext}" if n == 1 else f"{stem}-{n}{ext}")
        try:
            os.link(tmp, target)
            return target
        except FileExistsError:
            continue
    raise InputError(f"too many files named {stem}{ext}")


async def upload(request: web.Request, session: Session, limit: int) -> web.Response:
    kind, name = request.query.get("kind", ""), request.query.get("name", "")
    if kind not in UPLOADS:
        return _fail(400, f"kind must be one of {', '.join(UPLOADS)}")
    sub, endings, loader = UPLOADS[kind]
    try:
        stem, ext = upload_name(name)
    except InputError as exc:
        return _fail(400, str(exc))
    if ext not in endings:
        return _fail(415, f"{name}: a {kind} must be one of {', '.join(endings)}")
    if request.content_length is not None and request.content_length > limit:
        return _fail(413, f"{name}: {request.content_length:,} bytes is over the "
                          f"{limit:,}-byte upload limit")
    doc = session.doc
    try:
        folder = doc.resolve(f"{sub}/x{ext}").parent  # refuses a folder that leads outside
        created = not folder.exists()
        folder.mkdir(exist_ok=True)
        if Path(os.path.realpath(folder)) != folder:
            raise InputError(f"{sub}/ leaves the project folder")
    except (EnvpaintError, OSError) as exc:
        return _fail(400, str(exc))
    fd, tmp_name = tempfile.mkstemp(prefix=".upload-", suffix=ext, dir=folder)
    tmp = Path(tmp_name)
    target = None
    try:
        size = 0
        with os.fdopen(fd, "wb") as fh:
            async for chunk in request.content.iter_chunked(1 << 20):
                size += len(chunk)
                if size > limit:
                    return _fail(413, f"{name}: over the {limit:,}-byte upload limit")
                fh.write(chunk)
            fh.flush()
            os.fsync(fh.fileno())
        estimate = None
        if kind == "mesh":  # a mesh too large for this machine is refused before it loads
            with open(tmp, "rb") as fh:
                counts = limits.header_counts(fh.read(65536), ext)
            if counts is not None:
                estimate = await asyncio.to_thread(_mesh_estimate, session, *counts)
                if estimate.verdict == "refuse":
                    return _refuse(name, estimate)
        if kind == "plate":  # the size from the header, before any pixel is decoded
            refused = await asyncio.to_thread(_plate_header, tmp, name)
            if refused is not None:
                return refused
        if kind == "environment":
            refused = await asyncio.to_thread(_environment_header, tmp, name)
            if refused is not None:
                return refused
        try:
            loaded = await asyncio.to_thread(loader, tmp)
        except InputError as exc:
            return _fail(400, f"{name}: {_reason(exc, tmp, name)}")
        if kind == "mesh":
            estimate = await asyncio.to_thread(_mesh_estimate, session, len(loaded.vertices),
                                               len(loaded.faces))
            if estimate.verdict == "refuse":
                return _refuse(name, estimate)
        target = _unique_link(tmp, folder, stem, ext)
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()
            if target is None and created:
                folder.rmdir()  # a refused first upload leaves no empty folder behind
    answer: dict[str, Any] = {"path": target.relative_to(doc.folder).as_posix()}
    if kind == "plate":
        answer.update(width=int(loaded.shape[1]), height=int(loaded.shape[0]))
        doc.plates.remember(target, loaded)
    if estimate is not None:
        answer.update(estimate=estimate.as_json(), message=f"{name}: {estimate.message()}")
    return web.json_response(answer, headers={"Cache-Control": "no-store"})


def _plate_header(tmp: Path, name: str) -> web.Response | None:
    """A refusal for a plate whose header gives a size the engine cannot composite at
    (413 when it has too many pixels), else None."""
    try:
        width, height = plate_size(tmp)
    except InputError as exc:
        status = 413 if "too large" in str(exc) else 400
        return _fail(status, f"{name}: {_reason(exc, tmp, name)}")
    try:
        check_size(width, height, tmp)
    except InputError as exc:
        return _fail(413 if width * height > MAX_PIXELS else 400,
                     f"{name}: {_reason(exc, tmp, name)}")
    return None


def _environment_header(tmp: Path, name: str) -> web.Response | None:
    """A refusal for a base HDRI whose header is unreadable (400) or gives more than
    ENVIRONMENT_PIXELS (413), else None."""
    try:
        width, height = plate_size(tmp)
    except InputError as exc:
        return _fail(400, f"{name}: {_reason(exc, tmp, name)}")
    if width * height > ENVIRONMENT_PIXELS:
        return _fail(413, f"{name}: {width}x{height} pixels is over the largest environment "
                          f"map, 8192x4096")
    return None


def _mesh_estimate(session: Session, vertices: int, faces: int) -> limits.Estimate:
    """The precompute of this mesh alone at the document's basis and samples."""
    lit = session.doc.project.lighting
    return limits.estimate(vertices, faces, lit.basis, lit.samples)


def _refuse(name: str, estimate: limits.Estimate) -> web.Response:
    return web.json_response({"error": f"{name}: {estimate.message()}",
                              "estimate": estimate.as_json()}, status=413,
                             headers={"Cache-Control": "no-store"})


def _reason(exc: InputError, tmp: Path, name: str) -> str:
    """The loader's message without the temporary file's name: neither as the message's
    source nor quoted inside it (decoders quote the path they were given)."""
    text = str(exc)
    prefix = f"{exc.source}: " if exc.source else ""
    text = text[len(prefix):] if prefix and text.startswith(prefix) else text
    return text.replace(str(tmp), name)


async def export(request: web.Request, session: Session, lock: asyncio.Lock) -> web.Response:
    from envpaint.export import environment_image
    from envpaint.io.exr import encode_exr
    from envpaint.io.hdr import encode_hdr

    q = request.query
    fmt, preset = q.get("format", "exr"), q.get("preset", "mitsuba")
    half = q.get("half", "") in ("1", "true")
    if fmt not in ("exr", "hdr"):
        return _fail(400, "format must be exr or hdr")
    if preset not in PRESETS:
        return _fail(400, f"preset must be one of {', '.join(PRESETS)}")
    try:
        width = int(q.get("width", "2048"))
    except ValueError:
        return _fail(400, "width must be an integer")
    if not EXPORT_WIDTHS[0] <= width <= EXPORT_WIDTHS[1] or width % 2:
        return _fail(400, f"width must be an even number from {EXPORT_WIDTHS[0]} to "
                          f"{EXPORT_WIDTHS[1]}")
    view = session.view  # the committed design, never a preview

    def render() -> bytes:
        lit = view.lighting
        image = (environment_image(view.basis, lit.lights, width, preset=preset)
                 if lit.environment is None else lit.environment(width, preset))
        return encode_exr(image, half=half) if fmt == "exr" else encode_hdr(image)

    try:
        async with lock:  # one at a time: an 8192-wide map is 400 MB of pixels
            data = await asyncio.to_thread(render)
    except EnvpaintError as exc:
        return _fail(400, str(exc))
    stem = _UNSAFE.sub("_", session.doc.path.stem) or "environment"
    return web.Response(body=data, content_type="image/x-exr" if fmt == "exr" else
                        "image/vnd.radiance", headers={
                            "Content-Disposition": f'attachment; filename="{stem}.{fmt}"',
                            "Cache-Control": "no-store"})
