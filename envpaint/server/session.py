"""One design shared by every connected page: the message loop in front of a Document.

All design work runs on one worker thread, fed by one scheduler task, so the Document never
sees two calls at once and the asyncio loop stays free to talk. Each client message's lane
comes from the protocol's schema (x-lane, see envpaint.server.protocol.lanes) and its
Document call from the one table, envpaint.server.handlers.HANDLERS. The scheduler takes,
in order of priority:

1. edits and reads (lanes edit and read), first come first served; an edit drops any
   pending preview and rotate target (rotate.end finishes towards that target first);
2. the pending stroke preview or light drag (light.drag): only the newest one is kept, so
   a preview that was superseded while a solve ran is never solved;
3. the pending rotate target, then the drag's iteration towards it, ~30 ms at a time, each
   batch answered by a lighting frame;
4. a base HDRI's fixed layer at the committed rotation (a 'fixed' frame to every page),
   once it is not the one the pages have, but never while a rotate drag is under way: it
   casts rays (a second or more), so a drag shows the lobes alone and its release is
   shaded once, after the release's own frames; when the pages' lighting stood in for
   the layer's lights (Lighting.stand_in: a light drag's or a light edit's lobes), the
   committed lighting without it follows the frame at once;
5. when nothing else is waiting, taking the last preview's stroke out of the design again
   (``preview.drop``, sent when the painting is cancelled, does it at once and sends the
   committed lights back);
6. a refined design whose strokes were solved coarse alone while its fine glossy table was
   being built (a stroke never waits for it): once built, the committed design is solved
   again with its fine lobes and sent to every page (state, then a lighting frame); until
   then the scheduler looks every REFINE_POLL_S.

Lane now (hello, precompute.cancel, the listings) is answered on the loop at once. What the
pages see of the committed design (scene frame, state, lighting) is cached in ``view``, so a
hello is answered at once, even while a precompute runs.

A change whose lights change (x-changes-lights) sends them to every page as soon as they are
solved, before the autosave, in a ``partial`` lighting frame (coefficients only); the
``ack`` still follows the save, then ``state``, then the full lighting frame with the
environment preview.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Coroutine
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

from aiohttp import web

from envpaint.document import Document, NeedsConfirmation
from envpaint.errors import EnvpaintError, InputError
from envpaint.maths.srbf import SRBFBasis
from envpaint.server.fixed_frames import FixedKey, fixed_frame, fixed_key
from envpaint.server.handlers import HANDLERS, Call, Message
from envpaint.server.messages import Lighting, Messages, held_lights, to_json
from envpaint.server.protocol import ProtocolError, lanes, parse_client_message, protocol_version

log = logging.getLogger(__name__)

PROGRESS_EVERY_S = 0.1
#: how often the scheduler looks whether a fine table a solve did not wait for is built
REFINE_POLL_S = 0.2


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
        self.put(to_json(msg))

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
    #: the 'fixed' frame the pages have and what it shows (None: no base, none sent)
    fixed: tuple[FixedKey, bytes] | None = None


@dataclass
class Job:
    """An edit or read waiting for the worker."""

    client: Client
    msg: Message
    received: float
    target: Message | None = None  # the rotate target pending when it arrived


@dataclass
class Outcome:
    """What a job on the worker produced, for the loop to send."""

    answer: Message  # the ack, or the message instead of it
    scene: bytes | None = None
    state: str | None = None
    lighting: Lighting | None = None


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
    fixed_frames: int = 0
    refined_frames: int = 0  # lighting frames of a refinement that a stroke did not wait for
    fixed_ms: list[float] = field(default_factory=list)  # building each, on the worker
    edits: int = 0
    timings: dict[str, list[float]] = field(default_factory=dict)  # seconds, per type
    first_lights: dict[str, list[float]] = field(default_factory=dict)  # to the early frame


class Session:
    def __init__(self, doc: Document) -> None:
        self.doc = doc
        self.messages = Messages(doc)
        self.view = View(self.messages.scene_frame(), to_json(self.messages.state()),
                         self.messages.lighting(), doc.design.basis)
        self.messages.held = lambda: held_lights(self.view.fixed, self.doc)
        self.stats = Stats()
        self.clients: set[Client] = set()  # those that said hello
        self._worker = ThreadPoolExecutor(1, thread_name_prefix="envpaint-design")
        self._edits: deque[Job] = deque()
        self._preview: tuple[Client, Message] | None = None
        self._target: tuple[Client, Message] | None = None
        self._dragger: tuple[Client, int] | None = None
        self._in_drag = False  # between rotate.start and the edit that settles it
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
        (e.g. Document.composite_job, which hands the HTTP side a frozen design)."""
        return await self._call(fn, *args)

    def side_task(self, work: Coroutine[Any, Any, None]) -> None:
        task = asyncio.create_task(work)
        self._side_tasks.add(task)
        task.add_done_callback(self._side_tasks.discard)

    # -- incoming ------------------------------------------------------------------------
    def receive(self, client: Client, text: str) -> None:
        """One text frame from a page (called on the loop, never blocks)."""
        try:
            msg = parse_client_message(text)
        except ProtocolError as exc:
            client.error(exc.seq, exc)
            return
        kind = msg["type"]
        lane = lanes()[kind].lane
        if lane == "now":
            HANDLERS[kind](self, client, msg)
            return
        if lane == "preview":
            self._preview = (client, msg)
        elif lane == "drag":
            self._target = (client, msg)
        elif lane == "read":
            self._edits.append(Job(client, msg, time.perf_counter()))
        else:  # edit
            self._preview = None
            target, self._target = self._target, None
            self._edits.append(Job(client, msg, time.perf_counter(),
                                   target[1] if target else None))
        self._wake.set()

    # -- lane now (HANDLERS' entries) -----------------------------------------------------
    def greet(self, client: Client, msg: Message) -> None:
        seq, version = msg["seq"], protocol_version()
        client.send({"type": "welcome", "seq": seq, "protocol": version})
        page = msg.get("protocol")
        if page != version:
            spoken = f"protocol {page}" if page is not None else "no protocol version"
            client.error(seq, f"this page speaks {spoken} and the envpaint server protocol "
                              f"{version}: reload the page (or rebuild it with ./run)")
            return
        view = self.view
        client.put(view.scene)
        client.put(view.state)
        client.put(view.lighting.frame(seq))
        if view.fixed is not None and view.fixed[1] and view.fixed[0] == fixed_key(self.doc):
            client.put(view.fixed[1])
        client.greeted = True
        self.clients.add(client)

    def cancel_precompute(self, client: Client, msg: Message) -> None:
        if self._precomputing:
            self._cancel.set()
        client.send({"type": "ack", "seq": msg["seq"], "revision": self.doc.revision})

    async def list_projects(self, client: Client, msg: Message) -> None:
        names = await asyncio.to_thread(self.doc.project_names)
        client.send({"type": "project.listing", "seq": msg["seq"], "projects": names})

    async def list_versions(self, client: Client, msg: Message) -> None:
        history = await asyncio.to_thread(self.doc.versions)
        versions = [{"number": v.number, "time": v.time.isoformat(timespec="milliseconds"),
                     "strokes": v.strokes, "size": v.size} for v in history.versions]
        client.send({"type": "history.listing", "seq": msg["seq"], "versions": versions,
                     "notes": [n[:300] for n in history.notes]})

    def drop(self, client: Client) -> None:
        self.clients.discard(client)

    # -- outgoing ------------------------------------------------------------------------
    def _audience(self, client: Client) -> list[Client]:
        return [*self.clients, *([] if client in self.clients else [client])]

    def broadcast(self, msg: Message, client: Client | None = None) -> None:
        text = to_json(msg)
        for c in self._audience(client) if client else list(self.clients):
            c.put(text)

    def _send_lighting(self, lit: Lighting, client: Client, seq: int) -> None:
        others = None
        for c in self._audience(client):
            if c is client:
                c.put(lit.frame(seq))
            else:
                others = others or lit.frame(-1)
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

    def _call_for(self, msg: Message, progress: Callable[[str, float], None] | None = None,
                  target: Message | None = None) -> Call:
        return Call(msg, progress or (lambda _s, _f: None), self._cancel,
                    {"type": "ack", "seq": msg["seq"]}, pending_target=target)

    async def _next(self) -> None:
        """Run the most urgent piece of work, or wait for some."""
        doc = self.doc
        if self._edits:
            await self._edit(self._edits.popleft())
        elif self._preview is not None:
            client, msg = self._preview
            self._preview = None
            await self._solve_preview(client, msg)
        elif self._target is not None:
            client, msg = self._target
            self._target = None
            try:
                await self._call(HANDLERS[msg["type"]], doc, self._call_for(msg))
                self._dragger = (client, msg["seq"])
            except EnvpaintError as exc:
                client.error(msg["seq"], exc)
        elif self._dragger is not None and doc.dragging:
            client, seq = self._dragger
            lit = await self._call(self._drag_frame)
            if lit is not None:
                self.stats.drag_frames += 1
                client.put(lit.frame(seq), preview=True)
        elif not self._in_drag and self._fixed_due():
            await self._send_fixed()
        elif doc.previewing:  # previews stopped: back to the committed design
            await self._call(doc.clear_preview)
        elif doc.refine_due():  # the fine table the last solve did not wait for is built
            await self._send_refined()
        else:
            self._wake.clear()
            if not doc.refining:
                await self._wake.wait()
                return
            with contextlib.suppress(asyncio.TimeoutError):  # look at the table's build again
                await asyncio.wait_for(self._wake.wait(), REFINE_POLL_S)

    def _fixed_due(self) -> bool:
        """The pages' fixed layer is not the committed design's."""
        have = self.view.fixed[0] if self.view.fixed is not None else None
        return have != fixed_key(self.doc)

    async def _send_fixed(self) -> None:
        try:
            key, frame, ms = await self._call(fixed_frame, self.doc)
        except EnvpaintError as exc:  # e.g. a base whose shading fails: say so, once
            self.view.fixed = (fixed_key(self.doc), b"")
            self.broadcast({"type": "error", "message": f"the base HDRI's shading: {exc}"})
            return
        self.stats.fixed_frames += 1
        self.stats.fixed_ms.append(ms)
        self.view.fixed = (key, frame)
        relit = None
        if self.view.lighting.stand_in:  # its lobes stood in for this layer's lights
            relit = await self._call(self._committed_lighting)
            self.view.lighting = relit
        for c in list(self.clients):
            c.put(frame)
            if relit is not None:
                c.put(relit.frame(-1))

    def _committed_lighting(self) -> Lighting:  # on the worker
        self.doc.clear_preview()
        return self.messages.lighting()

    async def _send_refined(self) -> None:
        """The committed design solved again with its fine lobes, to every page: state
        (the strokes' attainment) and lighting, as a committed change's."""
        def solve() -> tuple[str, Lighting]:  # on the worker
            self.doc.show_refined()
            return to_json(self.messages.state()), self.messages.lighting()

        state, lit = await self._call(solve)
        self.stats.refined_frames += 1
        self.view.state, self.view.lighting = state, lit
        for c in list(self.clients):
            c.put(state)
            c.put(lit.frame(-1))

    def _drag_frame(self) -> Lighting | None:  # on the worker
        ms = self.doc.drag_steps()
        return None if ms is None else self.messages.lighting(preview=True, solve_ms=ms)

    async def _solve_preview(self, client: Client, msg: Message) -> None:
        def solve() -> Lighting:  # on the worker
            ms = HANDLERS[msg["type"]](self.doc, self._call_for(msg))
            return self.messages.lighting(preview=True, solve_ms=ms)

        try:
            lit = await self._call(solve)
        except EnvpaintError as exc:
            client.error(msg["seq"], exc)
            return
        except Exception as exc:  # a bug: say so in one line, keep serving
            log.exception("%s failed", msg["type"])
            client.error(msg["seq"], f"internal error: {type(exc).__name__}: {exc}")
            return
        self.stats.previews_solved += 1
        self._in_drag = False  # a preview abandons any drag
        client.put(lit.frame(msg["seq"]), preview=True)

    async def _edit(self, job: Job) -> None:
        client, msg, received = job.client, job.msg, job.received
        kind, seq = msg["type"], msg["seq"]
        lane = lanes()[kind]
        if lane.precomputes:
            self._cancel.clear()
            self._precomputing = True
        early = self._early_lights(client, seq, kind, received) if lane.changes_lights else None
        self._in_drag = kind == "rotate.start"  # any other edit settles a drag first
        try:
            out = await self._call(self._apply, job, self._progress(client), early)
        except NeedsConfirmation as exc:
            self._in_drag = False
            client.send({"type": "confirm", "seq": seq, "request": kind,
                         "message": str(exc), "estimate": exc.estimate.as_json()})
            return
        except Exception as exc:
            self._in_drag = False
            if not isinstance(exc, EnvpaintError):
                log.exception("%s failed", kind)
                exc = InputError(f"internal error: {type(exc).__name__}: {exc}")
            client.error(seq, exc)
            if early is not None and early.sent:  # the pages saw lights that were undone
                self._send_lighting(self.view.lighting, client, seq)
            return
        finally:
            if lane.precomputes:
                self._precomputing = False
                self.broadcast({"type": "progress", "stage": "done", "fraction": 1.0,
                                "done": True}, client)
        self.stats.edits += 1
        client.send(out.answer)
        if out.scene is not None:  # the pages drop their fixed layer with it
            self.view.scene = out.scene
            self.view.fixed = None
            for c in self._audience(client):
                c.put(out.scene)
        if out.state is not None:
            self.view.state = out.state
            for c in self._audience(client):
                c.put(out.state)
        if out.lighting is not None:
            if out.state is not None:  # a committed change, not rotate.end's no-op
                self.view.lighting = out.lighting
                self.view.basis = self.doc.design.basis
                self._send_lighting(out.lighting, client, seq)
            else:
                client.put(out.lighting.frame(seq))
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
    def _apply(self, job: Job, progress: Callable[[str, float], None],
               early: EarlyLights | None = None) -> Outcome:
        doc, msg = self.doc, job.msg
        kind = msg["type"]
        revision, design = doc.revision, doc.design
        call = self._call_for(msg, progress, job.target)
        t0 = time.perf_counter()
        if early is not None:
            def solved() -> None:  # before the save: the new lights, unless a new scene
                if doc.design is design:
                    early.sent = True
                    early.post(self.messages.lighting(
                        env=False, revision=doc.revision + 1,
                        solve_ms=(time.perf_counter() - t0) * 1e3))
            doc.on_solved = solved
        try:
            HANDLERS[kind](doc, call)
        finally:
            doc.on_solved = None
        solve_ms = (time.perf_counter() - t0) * 1e3  # the change, its solve and its save
        call.ack["revision"] = doc.revision
        out = Outcome(call.reply or call.ack)
        if doc.revision != revision:
            out.state = to_json(self.messages.state())
            if lanes()[kind].changes_lights:
                out.lighting = self.messages.lighting(solve_ms=solve_ms)
            if doc.design is not design:
                out.scene = self.messages.scene_frame()
        if call.lights == "current":
            out.lighting = self.messages.lighting()
        elif call.lights == "committed":
            out.lighting = self.view.lighting
        return out
