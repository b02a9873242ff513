"""The compositing endpoints: ``GET /api/plate`` (the plate for display) and
``GET /api/composite`` (the committed design's composite at the plate's resolution).

The composite renders while the worker goes on editing: the worker hands out a frozen copy
of the design (envpaint.document.CompositeJob), rendered on a thread of its own.
"""

from __future__ import annotations

import asyncio
from typing import Any

from aiohttp import web

from envpaint.document import FORMATS, render_job
from envpaint.errors import EnvpaintError
from envpaint.server.session import Session

TYPES = {"png": "image/png", "exr": "image/x-exr", "zip": "application/zip"}


def _fail(status: int, message: str) -> web.Response:
    return web.json_response({"error": " ".join(message.split())[:500]}, status=status,
                             headers={"Cache-Control": "no-store"})


async def plate_endpoint(request: web.Request, session: Session) -> web.StreamResponse:
    """GET /api/plate: the current plate for display (PNG), 404 without one."""
    doc = session.doc
    project = doc.project
    if project.composite is None:
        return _fail(404, "no plate: the project has no composite settings")
    try:
        path = doc.resolve_plate(project.composite)
        data = await asyncio.to_thread(doc.plates.display, path)
    except EnvpaintError as exc:
        return _fail(400, str(exc))
    return web.Response(body=data, content_type="image/png",
                        headers={"Cache-Control": "no-store"})


def _query(request: web.Request) -> str:
    fmt = request.query.get("format", "png")
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}")
    if "exposure" in request.query:  # the view's exposure is the view's (docs/compositing.md)
        raise ValueError("exposure: the composite is written at the photo's own exposure "
                         "and takes none")
    return fmt


async def composite_endpoint(request: web.Request, session: Session, lock: asyncio.Lock
                             ) -> web.StreamResponse:
    """GET /api/composite?format=png|exr|zip, at the photo's own exposure."""
    try:
        fmt = _query(request)
    except ValueError as exc:
        return _fail(400, str(exc))
    doc = session.doc
    try:
        async with lock:  # one export at a time
            job = await session.run_on_worker(doc.composite_job)
            data, name = await asyncio.to_thread(render_job, job, doc.plates, fmt)
    except EnvpaintError as exc:
        return _fail(400, str(exc))
    headers: dict[str, Any] = {"Content-Disposition": f'attachment; filename="{name}"',
                               "Cache-Control": "no-store"}
    return web.Response(body=data, content_type=TYPES[fmt], headers=headers)
