"""One design shared by every connected page: the message loop in front of an Editor.

All design work runs on one worker thread, fed by one scheduler task, so the Editor never
sees two calls at once and the asyncio loop stays free to talk. The scheduler takes, in
order of priority:

1. edits (every message that changes the document, and rotate.start), first come first
   served; an edit arriving drops any pending preview;
2. the pending stroke preview: only the newest one is kept, so a preview that was
   superseded while a solve ran is never solved;
3. the pending rotate target, then the drag's iteration towards it, ~30 ms at a time, each
   batch answered by a lighting frame;
4. when nothing else is waiting, taking the last preview's stroke out of the design again
   (``preview.drop``, sent when the painting is cancelled, does it at once and sends the
   committed lights back).

What the pages see of the committed design (scene frame, state, lighting) is cached in
``view``, so a hello is answered at once, even while a precompute runs.

A change's new lights go to every page as soon as they are solved, before the autosave,
in a ``partial`` lighting frame (coefficients only); the ``ack`` still follows the save,
then ``state``, then the full lighting frame with the environment preview.
"""

from __future__ import annotations

import asyncio
import json
import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

from aiohttp import web

from envpaint.errors import EnvpaintError, InputError
from envpaint.maths.srbf import SRBFBasis
from envpaint.server.editor import Editor, Lighting, NeedsConfirmation, project_names
from envpaint.server.frames import encode_frame
from envpaint.server.protocol import ProtocolError, parse_client_message

log = logging.getLogger(__name__)

PROGRESS_EVERY_S = 0.1
#: messages that take the precompute path (progress, cancellable, may need a confirm)
PRECOMPUTING = ("scene.set", "project.open", "history.restore")
#: changes that leave the lights as they were
LIGHTS_KEPT = ("camera.set", "project.save", "composite.set")
#: changes whose lights are sent before their autosave (a partial lighting frame)
EARLY_LIGHTS = ("stroke.add", "stroke.update", "stroke.remove", "undo", "redo",
                "rotation.set", "prior.set", "rotate.end", "history.restore")


def _json(msg: dict[str, Any]) -> str:
    return json.dumps(msg, separators=(",", ":"), allow_nan=False)


class Client:
    """One WebSocket. Everything sent to it goes through its queue, in order; a lighting
    preview replaces any older preview still waiting, so a slow page only gets the newest."""

    def __init__(self, ws: web.WebSocketResponse) -> None:
        self.ws = ws
        self.greeted = False
        self._queue: deque[tuple[str | bytes, bool]] = deque()
        self._ready = asyncio.Event()
        self._task = asyncio.create_task(self._pump())

    def put(self, data: str | bytes, *, preview: bool = False) -> None:
        if preview and self._queue:
            self._queue = deque(item for item in self._queue if not item[1])
        self._queue.append((data, preview))
        self._ready.set()

    def send(self, msg: dict[str, Any]) -> None:
        self.put(_json(msg))

    def error(self, seq: int | None, exc: BaseException | str) -> None:
        msg: dict[str, Any] = {"type": "error", "message": " ".join(str(exc).split())[:500]}
        if seq is not None:
            msg["seq"] = seq
        if isinstance(exc, InputError) and exc.source:
            msg["file"] = exc.source
        self.send(msg)

    async def _pump(self) -> None:
        try:
            while True:
                await self._ready.wait()
                self._ready.clear()
                while self._queue:
                    data, _ = self._queue.popleft()
                    if isinstance(data, bytes):
                        await self.ws.send_bytes(data)
                    else:
                        await self.ws.send_str(data)
        except (ConnectionError, RuntimeError):  # the socket closed under us
            pass

    async def close(self) -> None:
        self._task.cancel()
        await asyncio.gather(self._task, return_exceptions=True)


@dataclass
class View:
    """The committed design as the pages get it."""

    scene: bytes
    state: str
    lighting: Lighting
    basis: SRBFBasis


@dataclass
class Outcome:
    """What a job on the worker produced, for the loop to send."""

    ack: dict[str, Any]
    scene: bytes | None = None
    state: str | None = None
    lighting: Lighting | None = None
    reply: dict[str, Any] | None = None  # a message instead of the ack (project.listing)


@dataclass
class EarlyLights:
    """A change's partial lighting frame: ``post`` hands it to the loop (from the worker);
    ``sent`` says whether it went out, so a change that then fails can take it back."""

    post: Callable[[Lighting], Any] = lambda _lit: None
    sent: bool = False


@dataclass
class Stats:
    """Counters for tests and measurements."""

    previews_solved: int = 0
    drag_frames: int = 0
    edits: int = 0
    timings: dict[str, list[float]] = field(default_factory=dict)  # seconds, per type
    first_lights: dict[str, list[float]] = field(default_factory=dict)  # to the early frame


def lighting_frame(lit: Lighting, seq: int) -> bytes:
    return encode_frame({**lit.header, "seq": seq}, lit.arrays)


def build_view(editor: Editor) -> View:
    header, arrays = editor.scene()
    return View(encode_frame(header, arrays), _json(editor.state()), editor.lighting(),
                editor.design.basis)


class Session:
    def __init__(self, editor: Editor) -> None:
        self.editor = editor
        self.view = build_view(editor)
        self.stats = Stats()
        self.clients: set[Client] = set()  # those that said hello
        self._worker = ThreadPoolExecutor(1, thread_name_prefix="envpaint-design")
        self._edits: deque[tuple[Client, dict[str, Any], float]] = deque()
        self._preview: tuple[Client, dict[str, Any]] | None = None
        self._target: tuple[Client, dict[str, Any]] | None = None
        self._dragger: tuple[Client, int] | None = None
        self._cancel = threading.Event()
        self._precomputing = False
        self._wake = asyncio.Event()
        self._task: asyncio.Task[None] | None = None
        self._side_tasks: set[asyncio.Task[None]] = set()

    # -- lifecycle -----------------------------------------------------------------------
    def start(self) -> None:
        self._task = asyncio.create_task(self._run())

    async def close(self) -> None:
        self._cancel.set()
        if self._task is not None:
            self._task.cancel()
            await asyncio.gather(self._task, return_exceptions=True)
        for client in list(self.clients):
            await client.close()
        self._worker.shutdown(wait=True, cancel_futures=True)

    async def _call(self, fn: Callable[..., Any], *args: Any) -> Any:
        return await asyncio.get_running_loop().run_in_executor(self._worker, fn, *args)

    async def run_on_worker(self, fn: Callable[..., Any], *args: Any) -> Any:
        """Run ``fn`` on the design's worker thread, between two of the scheduler's jobs
        (e.g. Editor.composite_job, which hands the HTTP side a frozen design)."""
        return await self._call(fn, *args)

    # -- incoming ------------------------------------------------------------------------
    def receive(self, client: Client, text: str) -> None:
        """One text frame from a page (called on the loop, never blocks)."""
        try:
            msg = parse_client_message(text)
        except ProtocolError as exc:
            client.error(exc.seq, exc)
            return
        kind, seq = msg["type"], msg["seq"]
        if kind == "hello":
            self.greet(client, seq)
        elif kind == "precompute.cancel":
            if self._precomputing:
                self._cancel.set()
            client.send({"type": "ack", "seq": seq, "revision": self.editor.revision})
        elif kind in ("project.list", "history.list"):
            lister = self._list_projects if kind == "project.list" else self._list_versions
            task = asyncio.create_task(lister(client, seq))
            self._side_tasks.add(task)
            task.add_done_callback(self._side_tasks.discard)
        elif kind == "plate.pick":  # in order with the edits, but a preview stays pending
            self._edits.append((client, msg, time.perf_counter()))
        elif kind == "preview.drop":  # after the preview being solved, if any
            self._preview = None
            self._edits.append((client, msg, time.perf_counter()))
        elif kind == "stroke.preview":
            self._preview = (client, msg)
        elif kind == "rotate.move":
            self._target = (client, msg)
        else:
            self._preview = None
            if kind == "rotate.end":  # finish towards the newest target, then commit
                target, self._target = self._target, None
                if target is not None:
                    msg = {**msg, "point": target[1]["point"]}
            else:
                self._target = None
            self._edits.append((client, msg, time.perf_counter()))
        self._wake.set()

    def greet(self, client: Client, seq: int) -> None:
        view = self.view
        client.put(view.scene)
        client.put(view.state)
        client.put(lighting_frame(view.lighting, seq))
        client.greeted = True
        self.clients.add(client)

    def drop(self, client: Client) -> None:
        self.clients.discard(client)

    async def _list_projects(self, client: Client, seq: int) -> None:
        names = await asyncio.to_thread(project_names, self.editor.folder)
        client.send({"type": "project.listing", "seq": seq, "projects": names})

    async def _list_versions(self, client: Client, seq: int) -> None:
        history = await asyncio.to_thread(self.editor.versions)
        versions = [{"number": v.number, "time": v.time.isoformat(timespec="milliseconds"),
                     "strokes": v.strokes, "size": v.size} for v in history.versions]
        client.send({"type": "history.listing", "seq": seq, "versions": versions,
                     "notes": [n[:300] for n in history.notes]})

    # -- outgoing ------------------------------------------------------------------------
    def _audience(self, client: Client) -> list[Client]:
        return [*self.clients, *([] if client in self.clients else [client])]

    def broadcast(self, msg: dict[str, Any], client: Client | None = None) -> None:
        text = _json(msg)
        for c in self._audience(client) if client else list(self.clients):
            c.put(text)

    def _send_lighting(self, lit: Lighting, client: Client, seq: int) -> None:
        others = None
        for c in self._audience(client):
            if c is client:
                c.put(lighting_frame(lit, seq))
            else:
                others = others or lighting_frame(lit, -1)
                c.put(others)

    # -- the scheduler -------------------------------------------------------------------
    async def _run(self) -> None:
        while True:
            try:
                await self._next()
            except asyncio.CancelledError:
                raise
            except Exception:  # a bug: keep the session alive, say so in the log
                log.exception("envpaint session: scheduler step failed")
                self._dragger = None
                await asyncio.sleep(0.1)

    async def _next(self) -> None:
        """Run the most urgent piece of work, or wait for some."""
        if self._edits:
            await self._edit(*self._edits.popleft())
        elif self._preview is not None:
            client, msg = self._preview
            self._preview = None
            await self._solve_preview(client, msg)
        elif self._target is not None:
            client, msg = self._target
            self._target = None
            try:
                await self._call(self.editor.drag_target, msg["point"])
                self._dragger = (client, msg["seq"])
            except EnvpaintError as exc:
                client.error(msg["seq"], exc)
        elif self._dragger is not None and self.editor.dragging:
            client, seq = self._dragger
            lit = await self._call(self.editor.drag_steps)
            if lit is not None:
                self.stats.drag_frames += 1
                client.put(lighting_frame(lit, seq), preview=True)
        elif self.editor.previewing:  # previews stopped: back to the committed design
            await self._call(self.editor.clear_preview)
        else:
            self._wake.clear()
            await self._wake.wait()

    async def _solve_preview(self, client: Client, msg: dict[str, Any]) -> None:
        try:
            lit = await self._call(self.editor.preview, msg["stroke"], msg.get("replaces"))
        except EnvpaintError as exc:
            client.error(msg["seq"], exc)
            return
        except Exception as exc:  # a bug: say so in one line, keep serving
            log.exception("stroke.preview failed")
            client.error(msg["seq"], f"internal error: {type(exc).__name__}: {exc}")
            return
        self.stats.previews_solved += 1
        client.put(lighting_frame(lit, msg["seq"]), preview=True)

    async def _edit(self, client: Client, msg: dict[str, Any], received: float) -> None:
        kind, seq = msg["type"], msg["seq"]
        if kind in PRECOMPUTING:
            self._cancel.clear()
            self._precomputing = True
        early = self._early_lights(client, seq, kind, received) if kind in EARLY_LIGHTS else None
        try:
            out = await self._call(self._apply, msg, self._progress(client), early)
        except NeedsConfirmation as exc:
            client.send({"type": "confirm", "seq": seq, "request": kind,
                         "message": str(exc), "estimate": exc.estimate.as_json()})
            return
        except Exception as exc:
            if not isinstance(exc, EnvpaintError):
                log.exception("%s failed", kind)
                exc = InputError(f"internal error: {type(exc).__name__}: {exc}")
            client.error(seq, exc)
            if early is not None and early.sent:  # the pages saw lights that were undone
                self._send_lighting(self.view.lighting, client, seq)
            return
        finally:
            if kind in PRECOMPUTING:
                self._precomputing = False
                self.broadcast({"type": "progress", "stage": "done", "fraction": 1.0,
                                "done": True}, client)
        self.stats.edits += 1
        client.send(out.reply or out.ack)
        if out.scene is not None:
            self.view.scene = out.scene
            for c in self._audience(client):
                c.put(out.scene)
        if out.state is not None:
            self.view.state = out.state
            for c in self._audience(client):
                c.put(out.state)
        if out.lighting is not None:
            if out.state is not None:  # a committed change, not rotate.end's no-op
                self.view.lighting = out.lighting
                self.view.basis = self.editor.design.basis
                self._send_lighting(out.lighting, client, seq)
            else:
                client.put(lighting_frame(out.lighting, seq))
        # from the message's arrival to its last frame queued for sending
        self.stats.timings.setdefault(kind, []).append(time.perf_counter() - received)

    def _early_lights(self, client: Client, seq: int, kind: str, received: float
                      ) -> EarlyLights:
        loop = asyncio.get_running_loop()
        early = EarlyLights()

        def send(lit: Lighting) -> None:  # on the loop
            self._send_lighting(lit, client, seq)
            self.stats.first_lights.setdefault(kind, []).append(time.perf_counter() - received)

        early.post = lambda lit: loop.call_soon_threadsafe(send, lit)
        return early

    def _progress(self, client: Client) -> Callable[[str, float], None]:
        loop = asyncio.get_running_loop()
        last: list[Any] = ["", 0.0]  # stage, time

        def report(stage: str, fraction: float) -> None:
            now = time.monotonic()
            if stage == last[0] and fraction < 1 and now - last[1] < PROGRESS_EVERY_S:
                return
            last[:] = [stage, now]
            msg = {"type": "progress", "stage": stage,
                   "fraction": min(max(float(fraction), 0.0), 1.0)}
            loop.call_soon_threadsafe(self.broadcast, msg, client)

        return report

    # -- on the worker -------------------------------------------------------------------
    def _apply(self, msg: dict[str, Any], progress: Callable[[str, float], None],
               early: EarlyLights | None = None) -> Outcome:
        ed = self.editor
        kind = msg["type"]
        revision, design = ed.revision, ed.design
        ack: dict[str, Any] = {"type": "ack", "seq": msg["seq"]}
        out = Outcome(ack)
        t0 = time.perf_counter()
        if early is not None:
            def solved() -> None:  # before the save: the new lights, unless a new scene
                if ed.design is design:
                    early.sent = True
                    early.post(ed.lighting(env=False, revision=ed.revision + 1,
                                           solve_ms=(time.perf_counter() - t0) * 1e3))
            ed.on_solved = solved
        try:
            self._dispatch(ed, kind, msg, ack, out, progress)
        finally:
            ed.on_solved = None
        solve_ms = (time.perf_counter() - t0) * 1e3  # the change, its solve and its save
        ack["revision"] = ed.revision
        if ed.revision != revision:
            out.state = _json(ed.state())
            if kind not in LIGHTS_KEPT:
                out.lighting = ed.lighting(solve_ms=solve_ms)
            if ed.design is not design:
                header, arrays = ed.scene()
                out.scene = encode_frame(header, arrays)
        return out

    def _dispatch(self, ed: Editor, kind: str, msg: dict[str, Any], ack: dict[str, Any],
                  out: Outcome, progress: Callable[[str, float], None]) -> None:
        confirmed = bool(msg.get("confirm", False))
        if kind == "stroke.add":
            ack["id"] = ed.add_stroke(msg["stroke"])
        elif kind == "stroke.update":
            ed.update_stroke(msg["id"], msg["changes"])
        elif kind == "stroke.remove":
            ed.remove_stroke(msg["id"])
        elif kind == "undo":
            ed.undo(progress)
        elif kind == "redo":
            ed.redo(progress)
        elif kind == "rotation.set":
            ed.set_rotation(msg["rotation"])
        elif kind == "prior.set":
            ed.set_prior(msg["color"])
        elif kind == "camera.set":
            ed.set_camera(msg["eye"], msg["target"], msg["fov_y"])
        elif kind == "composite.set":
            ed.set_composite(msg["composite"])
        elif kind == "preview.drop":
            if ed.previewing:
                ed.clear_preview()
            out.lighting = self.view.lighting  # the committed lights, as the pages last saw
        elif kind == "plate.pick":
            color = ed.pick_plate(msg["x"], msg["y"], msg.get("radius", 2.0))
            out.reply = {"type": "plate.colour", "seq": msg["seq"], "color": color}
        elif kind == "scene.set":
            ed.set_scene(msg["scene"], progress=progress, cancel=self._cancel,
                         confirmed=confirmed)
        elif kind == "project.save":
            ed.save_as(msg["name"])
        elif kind == "project.open":
            ed.open_project(msg["name"], progress=progress, cancel=self._cancel,
                            confirmed=confirmed)
        elif kind == "history.restore":
            ed.restore_version(msg["version"], progress=progress, cancel=self._cancel,
                               confirmed=confirmed)
        elif kind == "rotate.start":
            ed.drag_start(msg["point"], msg["eye"])
        elif kind == "rotate.end":
            if not ed.drag_end(msg.get("point")):
                out.lighting = ed.lighting()  # back to the committed lights
        else:  # the schema lists no other type
            raise InputError(f"{kind}: not handled by the server")
