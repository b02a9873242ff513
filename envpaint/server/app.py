"""`envpaint serve`: the aiohttp application (page, WebSocket, files) and its startup."""

from __future__ import annotations

import asyncio
import contextlib
import glob
import os
import secrets
import signal
import socket
import sys
import time
import webbrowser
from collections.abc import AsyncIterator, Callable, Sequence
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import TextIO

from aiohttp import WSMsgType, web

from envpaint.document import Document, document_path
from envpaint.errors import InputError
from envpaint.io.atomic import write_atomic
from envpaint.io.history import DEFAULT_KEEP
from envpaint.server import composite_routes, files
from envpaint.server.access import Access, is_loopback
from envpaint.server.protocol import MAX_MESSAGE_BYTES
from envpaint.server.session import Client, Session

SESSION: web.AppKey[Session] = web.AppKey("session", Session)
ACCESS: web.AppKey[Access] = web.AppKey("access", Access)


def web_dist() -> Path:
    """The built page: $ENVPAINT_WEB_DIST, the package's copy, or web/dist (server/page.py)."""
    from envpaint.server.page import built_page

    return built_page()


def make_app(session: Session, access: Access, dist: Path, *,
             upload_limit: int = files.DEFAULT_UPLOAD_LIMIT) -> web.Application:
    app = web.Application(middlewares=[access.middleware()], client_max_size=upload_limit)
    app[SESSION], app[ACCESS] = session, access
    dist_real = Path(os.path.realpath(dist))
    export_lock = asyncio.Lock()
    sockets: set[web.WebSocketResponse] = set()

    async def index(request: web.Request) -> web.StreamResponse:
        response = web.FileResponse(dist_real / "index.html",
                                    headers={"Cache-Control": "no-store"})
        for name in access.cookies:
            response.set_cookie(name, access.token, httponly=True, samesite="Strict", path="/")
        return response

    async def static(request: web.Request) -> web.StreamResponse:
        rel = request.match_info["path"]
        parts = PurePosixPath(rel).parts
        if "\\" in rel or "\0" in rel or any(p == ".." or p.startswith(".") for p in parts):
            raise web.HTTPNotFound()
        real = Path(os.path.realpath(dist_real / rel))
        if not real.is_relative_to(dist_real) or not real.is_file():
            raise web.HTTPNotFound()
        return web.FileResponse(real)

    async def websocket(request: web.Request) -> web.StreamResponse:
        ws = web.WebSocketResponse(max_msg_size=MAX_MESSAGE_BYTES, heartbeat=30.0)
        await ws.prepare(request)
        client = Client(ws)
        sockets.add(ws)
        try:
            async for msg in ws:
                if msg.type == WSMsgType.TEXT:
                    session.receive(client, msg.data)
                elif msg.type == WSMsgType.BINARY:
                    client.error(None, "client messages are JSON text frames")
        finally:
            sockets.discard(ws)
            session.drop(client)
            await client.close()
        return ws

    async def export(request: web.Request) -> web.StreamResponse:
        return await files.export(request, session, export_lock)

    async def upload(request: web.Request) -> web.StreamResponse:
        return await files.upload(request, session, upload_limit)

    async def plate(request: web.Request) -> web.StreamResponse:
        return await composite_routes.plate_endpoint(request, session)

    async def composite_image(request: web.Request) -> web.StreamResponse:
        return await composite_routes.composite_endpoint(request, session, export_lock)

    app.router.add_get("/", index)
    app.router.add_get("/ws", websocket)
    app.router.add_get("/api/export", export)
    app.router.add_post("/api/upload", upload)
    app.router.add_get("/api/plate", plate)
    app.router.add_get("/api/composite", composite_image)
    from envpaint.server.live import add_live_map  # the Blender add-on's map (docs/blender.md)

    add_live_map(app, session, export_lock)
    app.router.add_get("/{path:.+}", static)

    async def lifecycle(app: web.Application) -> AsyncIterator[None]:
        session.start()
        yield
        await session.close()

    async def close_sockets(app: web.Application) -> None:  # else shutdown waits for them
        for ws in list(sockets):
            await ws.close(code=1001, message=b"server stopped")

    app.on_shutdown.append(close_sockets)
    app.cleanup_ctx.append(lifecycle)
    return app


def _say(stream: TextIO, line: str) -> None:
    stream.write(line + "\n")
    stream.flush()


def _listen(host: str, port: int) -> socket.socket:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise InputError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None
    sock.listen(128)
    sock.setblocking(False)
    return sock


#: test only: seconds to wait between a save's temporary file and its rename onto the
#: document, so that a test's kill lands inside saves (tests/reliability)
SAVE_DELAY_ENV = "ENVPAINT_TEST_SAVE_DELAY"
#: folders (os.pathsep-separated) whose files projects may name, like --allow-folder
ALLOW_ENV = "ENVPAINT_ALLOW_FOLDERS"


def allowed_folders(named: Sequence[str] = ()) -> tuple[Path, ...]:
    """The folders given with --allow-folder and $ENVPAINT_ALLOW_FOLDERS, which must exist."""
    folders = [*named, *filter(None, os.environ.get(ALLOW_ENV, "").split(os.pathsep))]
    out = []
    for f in folders:
        path = Path(os.path.realpath(os.path.expanduser(f)))
        if not path.is_dir():
            raise InputError("--allow-folder: not a folder", f)
        out.append(path)
    return tuple(out)


def serve(target: str | None = None, *, port: int = 0, host: str = "127.0.0.1",
          browser: bool = True, folder: str | None = None, ready_file: str | None = None,
          upload_mb: float = 200.0, progress: Callable[[int, int], None] | None = None,
          allow_folders: Sequence[str] = (), keep_versions: int = DEFAULT_KEEP,
          example: bool = False) -> int:
    """Open the document, precompute it, serve it until Ctrl+C. Prints the URL (with the
    token) as the first line on stdout."""
    dist = web_dist()
    doc = document_path(target, folder, example=example)
    roots = allowed_folders(allow_folders)
    host = "127.0.0.1" if host == "localhost" else host
    if not is_loopback(host):
        _say(sys.stderr, f"envpaint: warning: listening on {host}, not only on this machine; "
             "anyone who learns the URL's token can edit the design")
    for root in roots:
        _say(sys.stderr, f"envpaint: projects may use files from {root}")
    delay = os.environ.get(SAVE_DELAY_ENV)
    if delay:
        _slow_saves(float(delay), doc)

    def report(stage: str, fraction: float) -> None:
        if progress is not None and stage == "transfer":
            progress(int(fraction * 1000), 1000)

    remove_stale_temporaries(doc)
    document = Document.open(doc, progress=report, roots=roots, keep_versions=keep_versions)
    return asyncio.run(_serve(document, dist, port=port, host=host, browser=browser,
                              ready_file=ready_file, upload_limit=int(upload_mb * 2**20)))


STALE_TEMPORARY_S = 60.0


def remove_stale_temporaries(document: Path) -> int:
    """Delete the temporary files an interrupted save of ``document`` left beside it
    (``.NAME.*.tmp``, older than a minute, so never one that a live save is writing).
    Returns how many."""
    removed = 0
    now = time.time()
    for tmp in document.parent.glob(f".{glob.escape(document.name)}.*.tmp"):
        with contextlib.suppress(OSError):
            if tmp.is_file() and not tmp.is_symlink() and now - tmp.stat().st_mtime > \
                    STALE_TEMPORARY_S:
                tmp.unlink()
                removed += 1
    return removed


def _slow_saves(delay: float, document: Path) -> None:
    """Test only: every rename onto the document waits ``delay`` seconds first."""
    real = os.replace
    target = os.path.realpath(document)

    def replace(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> None:
        if os.path.realpath(dst) == target:
            time.sleep(delay)
        real(src, dst)

    os.replace = replace  # type: ignore[assignment]
    _say(sys.stderr, f"envpaint: test mode: saves wait {delay} s before their rename")


@dataclass
class Running:
    """A server that is listening: its URL (with the token) and its session."""

    url: str
    port: int
    access: Access
    session: Session
    runner: web.AppRunner

    async def stop(self) -> None:
        await self.runner.cleanup()


async def start(doc: Document, dist: Path, *, host: str = "127.0.0.1", port: int = 0,
                upload_limit: int = files.DEFAULT_UPLOAD_LIMIT) -> Running:
    """Listen on host:port (0: a free port) and serve the document."""
    access = Access(secrets.token_urlsafe(24), host)
    sock = _listen(host, port)
    port = sock.getsockname()[1]
    access.bind(port)
    session = Session(doc)
    app = make_app(session, access, dist, upload_limit=upload_limit)
    runner = web.AppRunner(app, handle_signals=False, access_log=None)
    await runner.setup()
    await web.SockSite(runner, sock).start()
    shown = "127.0.0.1" if host in ("0.0.0.0", "::", "127.0.0.1") else host
    shown = f"[{shown}]" if ":" in shown else shown
    return Running(f"http://{shown}:{port}/?token={access.token}", port, access, session,
                   runner)


async def _serve(doc: Document, dist: Path, *, port: int, host: str, browser: bool,
                 ready_file: str | None, upload_limit: int) -> int:
    running = await start(doc, dist, host=host, port=port, upload_limit=upload_limit)
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        with contextlib.suppress(NotImplementedError, RuntimeError):
            loop.add_signal_handler(sig, stop.set)
    url = running.url
    if ready_file:
        write_atomic(ready_file, (url + "\n").encode())
    _say(sys.stdout, url)  # the first line on stdout: machine-readable
    _say(sys.stderr, f"envpaint: designing {doc.path} (autosaved); Ctrl+C stops")
    if browser:
        loop.run_in_executor(None, webbrowser.open, url)
    try:
        await stop.wait()
    finally:
        await running.stop()
    _say(sys.stderr, "envpaint: stopped")
    return 0
