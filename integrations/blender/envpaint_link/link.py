"""The connection to an envpaint server, over its documented protocol (docs/protocol.md).

HTTP requests carry the session's token (``X-Envpaint-Token``); the WebSocket ``/ws`` is
opened with ``?token=`` and the server's own Origin, and read on a background thread.
A committed change's lights, from its partial lighting frame (sent as soon as they are
solved, before the save) or a full frame, make a second thread post them to
``/api/live-map?preset=blender`` (envpaint/server/live.py) and write the map file it
answers; only the newest lights pending are fetched. Previews are not followed.
Blender's main thread takes what happened from :meth:`Link.events` (a timer calls it).
No bpy here.
"""

from __future__ import annotations

import json
import os
import queue
import re
import shutil
import struct
import subprocess
import tempfile
import threading
import time
import urllib.error
import urllib.parse
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import websocket  # websocket-client, bundled with the extension as a wheel

URL = re.compile(r"^http://(127\.0\.0\.1|localhost|\[::1\]):(\d+)/\?token=([A-Za-z0-9_\-]+)$")
HTTP_TIMEOUT = 30.0
#: the protocol this add-on speaks (protocol.schema.json's x-protocol-version); hello says so
PROTOCOL_VERSION = 3
Message = dict[str, Any]


class LinkError(Exception):
    """One line for the artist: what failed and why (``status``: the HTTP status, if any)."""

    def __init__(self, message: str, status: int | None = None) -> None:
        super().__init__(message)
        self.status = status


@dataclass
class Event:
    """Something the main thread should act on: ``kind`` is map, state, error, confirm,
    progress or lost."""

    kind: str
    data: dict[str, Any] = field(default_factory=dict)


def parse_url(url: str) -> tuple[str, str]:
    """(http://HOST:PORT, token) of the URL that ``envpaint serve`` prints."""
    m = URL.match(url.strip())
    if not m:
        raise LinkError(f"{url.strip()[:120]!r} is not an envpaint URL "
                        "(http://127.0.0.1:PORT/?token=...)")
    return f"http://{m.group(1)}:{m.group(2)}", m.group(3)


def decode_header(frame: bytes) -> Message:
    """The JSON header of a binary frame (u32 length, then UTF-8 JSON); arrays unread."""
    (length,) = struct.unpack_from("<I", frame)
    return json.loads(frame[4:4 + length].decode())


class Server:
    """An ``envpaint serve`` this add-on started (``--no-browser``); its URL is the first
    line it prints."""

    def __init__(self, process: subprocess.Popen, url: str, log: Path) -> None:
        self.process, self.url, self.log = process, url, log

    @classmethod
    def start(cls, executable: str, *, folder: str | None = None, project: str | None = None,
              timeout: float = 600.0) -> Server:
        exe = shutil.which(executable) or executable
        if not os.path.isfile(exe):
            raise LinkError(f"envpaint executable {executable!r} not found: set its path in "
                            "the add-on's preferences")
        args = [exe, "--quiet", "serve", "--no-browser"]
        if project:
            args.append(project)
        elif folder:
            os.makedirs(folder, exist_ok=True)
            args += ["--folder", folder]
        fd, log_name = tempfile.mkstemp(prefix="envpaint-serve-", suffix=".log")
        with os.fdopen(fd, "wb") as log:
            process = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=log,
                                       stdin=subprocess.DEVNULL)
        first: list[str] = []
        reader = threading.Thread(target=lambda: first.append(
            process.stdout.readline().decode(errors="replace")), daemon=True)
        reader.start()
        reader.join(timeout)
        line = first[0].strip() if first else ""
        if not URL.match(line):
            process.kill()
            process.wait()
            said = Path(log_name).read_text(errors="replace").strip().splitlines()
            raise LinkError("envpaint serve did not start: " + (said[-1] if said else
                            f"no URL within {timeout:.0f} s (exit {process.returncode})"))
        return cls(process, line, Path(log_name))

    def running(self) -> bool:
        return self.process.poll() is None

    def stop(self, timeout: float = 15.0) -> None:
        if self.process.poll() is None:
            self.process.terminate()  # SIGTERM: envpaint stops cleanly
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        if self.process.stdout is not None:
            self.process.stdout.close()


class Link:
    """One connection: requests, messages, and the map file kept up to date."""

    def __init__(self, url: str, map_folder: str, map_width: int = 256) -> None:
        self.base, self.token = parse_url(url)
        self.url = f"{self.base}/?token={self.token}"
        self.map_folder = map_folder
        self.map_path = os.path.join(map_folder, "envpaint-map.exr")  # named once state comes
        self.map_width = map_width
        self.state: Message | None = None
        self.closed = False
        self._events: queue.Queue[Event] = queue.Queue()
        self._seq = 0
        self._seq_lock = threading.Lock()
        self._replies: dict[int, Message] = {}
        self._replied = threading.Condition()
        self._partial_revision: int | None = None
        self.live_posts = True  # False for a server without POST /api/live-map
        #: the newest lights to fetch: revision, when they arrived, the frame's coeffs bytes,
        #: whether they came before the change's save
        self._wanted: tuple[int, float, bytes | None, bool] | None = None
        self._fetch_wake = threading.Condition()
        self._ws: websocket.WebSocket | None = None
        self._hello = -1
        self._threads: list[threading.Thread] = []

    # -- connection ----------------------------------------------------------------------
    def connect(self, timeout: float = 10.0) -> None:
        ws_url = self.base.replace("http", "ws", 1) + f"/ws?token={self.token}"
        try:
            self._ws = websocket.create_connection(ws_url, timeout=timeout, origin=self.base)
        except (OSError, websocket.WebSocketException) as exc:
            raise LinkError(f"cannot reach envpaint at {self.base}: {_reason(exc)}") from None
        self._ws.settimeout(None)
        for target in (self._read, self._fetch):
            thread = threading.Thread(target=target, daemon=True, name=f"envpaint {target}")
            thread.start()
            self._threads.append(thread)
        self._hello = self._seq + 1  # known before its answer can come
        self.send({"type": "hello", "protocol": PROTOCOL_VERSION})

    def close(self) -> None:
        """Disconnect; the World keeps the last map."""
        self.closed = True
        with self._fetch_wake:
            self._fetch_wake.notify_all()
        if self._ws is not None:
            try:
                self._ws.close(timeout=2)
            except (OSError, websocket.WebSocketException):
                pass
        for thread in self._threads:
            thread.join(5)

    def events(self) -> list[Event]:
        out = []
        while True:
            try:
                out.append(self._events.get_nowait())
            except queue.Empty:
                return out

    # -- messages ------------------------------------------------------------------------
    def send(self, msg: Message) -> int:
        """Send a client message with the next seq; returns the seq."""
        if self._ws is None or self.closed:
            raise LinkError("not connected to envpaint")
        with self._seq_lock:
            self._seq += 1
            seq = self._seq
            try:
                self._ws.send(json.dumps({**msg, "seq": seq}))
            except (OSError, websocket.WebSocketException) as exc:
                raise LinkError(f"envpaint went away: {_reason(exc)}") from None
        return seq

    def wait(self, seq: int, timeout: float = 600.0) -> Message:
        """The ack, error or confirm answering ``seq``."""
        deadline = time.monotonic() + timeout
        with self._replied:
            while seq not in self._replies:
                left = deadline - time.monotonic()
                if left <= 0 or self.closed:
                    raise LinkError(f"no answer from envpaint to message {seq}")
                self._replied.wait(min(left, 0.5))
            return self._replies.pop(seq)

    def _read(self) -> None:
        assert self._ws is not None
        try:
            while not self.closed:
                opcode, data = self._ws.recv_data()
                if opcode == websocket.ABNF.OPCODE_CLOSE:
                    raise LinkError("the server closed the connection")
                if opcode == websocket.ABNF.OPCODE_BINARY:
                    self._frame(decode_header(data), data)
                elif opcode == websocket.ABNF.OPCODE_TEXT:
                    self._message(json.loads(data.decode()))
        except (OSError, LinkError, websocket.WebSocketException, ValueError) as exc:
            if not self.closed:
                self.closed = True
                self._events.put(Event("lost", {"reason": _reason(exc)}))
                with self._fetch_wake:
                    self._fetch_wake.notify_all()
                with self._replied:
                    self._replied.notify_all()

    def _frame(self, header: Message, frame: bytes) -> None:
        """A committed change's lights (its partial frame, as soon as they are solved, or a
        full frame whose lights no partial frame brought) are fetched as a map."""
        if header.get("type") != "lighting" or header.get("preview"):
            return
        revision = int(header["revision"])
        if header.get("partial") and not self.live_posts:
            return  # an older server: wait for the committed map, with the full frame
        if not header.get("partial") and revision == self._partial_revision and \
                self.live_posts:
            return  # the same lights as the partial frame just before it
        self._partial_revision = revision if header.get("partial") else None
        info = header.get("arrays", {}).get("coeffs", {})
        coeffs = None
        if info.get("dtype") == "float32" and len(info.get("shape", ())) == 2:
            count = int(info["shape"][0]) * int(info["shape"][1])
            coeffs = frame[info["offset"]:info["offset"] + 4 * count]
        with self._fetch_wake:
            self._wanted = (revision, time.perf_counter(), coeffs, bool(header.get("partial")))
            self._fetch_wake.notify_all()

    def _message(self, msg: Message) -> None:
        kind = msg.get("type")
        if kind == "state":
            self.state = msg
            name = re.sub(r"[^A-Za-z0-9._-]+", "_", str(msg["project"]["name"]))
            self.map_path = os.path.join(self.map_folder, f"envpaint-{name}.exr")
            self._events.put(Event("state", msg))
        elif kind == "error" and msg.get("seq") == self._hello:  # e.g. another protocol
            raise LinkError(str(msg.get("message", msg)))
        elif kind in ("ack", "error", "confirm") and msg.get("seq") is not None:
            with self._replied:
                self._replies[int(msg["seq"])] = msg
                self._replied.notify_all()
            if kind != "ack":
                self._events.put(Event(kind, msg))
        elif kind in ("error", "progress"):
            self._events.put(Event(kind, msg))

    # -- the map -------------------------------------------------------------------------
    def _fetch(self) -> None:
        while True:
            with self._fetch_wake:
                while self._wanted is None and not self.closed:
                    self._fetch_wake.wait()
                if self.closed:
                    return
                revision, solved_at, coeffs, partial = self._wanted  # type: ignore[misc]
                self._wanted = None
            path = self.map_path
            try:
                if not self.fetch_map(path, lights=coeffs) and partial:
                    continue  # an older server: the committed map comes with the full frame
            except (LinkError, OSError) as exc:
                self._events.put(Event("error", {"message": str(exc)}))
                continue
            self._events.put(Event("map", {"revision": revision, "path": path,
                                           "solved_at": solved_at,
                                           "fetched_at": time.perf_counter()}))

    def fetch_map(self, path: str, width: int | None = None, lights: bytes | None = None
                  ) -> bool:
        """Write the map in Blender's layout to ``path`` (an EXR, atomically): of ``lights``
        (a lighting frame's coeffs) by POST /api/live-map, else of the committed design.
        False when the server cannot render given lights (no live map: /api/export, which
        gives the committed map, was fetched instead)."""
        # half floats: 11 bits of mantissa (5e-4, far below what a render shows), a tenth of
        # the bytes and half the encoding time of float32
        query = {"preset": "blender", "width": str(width or self.map_width), "half": "1"}
        given = True
        try:
            if lights is not None:
                data = self.request("POST", "/api/live-map", query=query, body=lights)
            else:
                data = self.request("GET", "/api/live-map", query=query)
        except LinkError as exc:
            if exc.status not in (404, 405):
                raise
            self.live_posts = False
            data = self.request("GET", "/api/export", query={**query, "format": "exr"})
            given = lights is None
        folder = os.path.dirname(os.path.abspath(path))
        os.makedirs(folder, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".envpaint-", suffix=".exr", dir=folder)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
        return given

    # -- HTTP ----------------------------------------------------------------------------
    def request(self, method: str, path: str, *, query: dict[str, str] | None = None,
                body: bytes | None = None) -> bytes:
        url = self.base + path + ("?" + urllib.parse.urlencode(query) if query else "")
        req = urllib.request.Request(url, data=body, method=method,
                                     headers={"X-Envpaint-Token": self.token})
        try:
            with urllib.request.urlopen(req, timeout=HTTP_TIMEOUT) as response:
                return response.read()
        except urllib.error.HTTPError as exc:
            raise LinkError(f"envpaint refused {path}: {_server_message(exc)}",
                            exc.code) from None
        except (OSError, urllib.error.URLError) as exc:
            raise LinkError(f"cannot reach envpaint at {self.base}: {_reason(exc)}") from None

    def upload(self, kind: str, name: str, data: bytes) -> Message:
        """POST /api/upload: the stored file's path (relative to the project folder)."""
        answer = json.loads(self.request("POST", "/api/upload",
                                         query={"kind": kind, "name": name}, body=data))
        return answer


def _server_message(exc: urllib.error.HTTPError) -> str:
    try:
        return str(json.loads(exc.read().decode())["error"])
    except (ValueError, KeyError, OSError):
        return f"HTTP {exc.code}"


def _reason(exc: BaseException) -> str:
    if isinstance(exc, urllib.error.URLError) and exc.reason:
        exc = exc.reason if isinstance(exc.reason, BaseException) else exc
    text = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
    return text.splitlines()[0] if text else type(exc).__name__
