"""A test client for the designer's WebSocket: every message it receives is checked against
the protocol's schema; binary frames are decoded (their arrays under ``"_arrays"``)."""

from __future__ import annotations

import asyncio
import json
import time
from collections.abc import Callable
from typing import Any

import aiohttp

from envpaint.server.frames import decode_frame
from envpaint.server.protocol import protocol_version, server_validator

Message = dict[str, Any]


def cookie_jar() -> aiohttp.CookieJar:
    return aiohttp.CookieJar(unsafe=True)  # cookies for 127.0.0.1 too


class Client:
    def __init__(self, ws: aiohttp.ClientWebSocketResponse) -> None:
        self.ws = ws
        self.seq = 0
        self.received: list[Message] = []

    @classmethod
    async def connect(cls, http: aiohttp.ClientSession, base: str, token: str, *,
                      origin: str | None = None) -> Client:
        ws = await http.ws_connect(f"{base.replace('http', 'ws', 1)}/ws?token={token}",
                                   origin=origin or base, max_msg_size=0)
        return cls(ws)

    async def send(self, msg: Message) -> int:
        """Send with the next seq (unless the message has one); returns the seq."""
        if "seq" not in msg:
            self.seq += 1
            msg = {**msg, "seq": self.seq}
        await self.ws.send_str(json.dumps(msg))
        return msg["seq"]

    async def recv(self, timeout: float = 60.0) -> Message:
        m = await self.ws.receive(timeout=timeout)
        if m.type == aiohttp.WSMsgType.TEXT:
            msg = json.loads(m.data)
        elif m.type == aiohttp.WSMsgType.BINARY:
            msg, arrays = decode_frame(m.data)
            msg["_bytes"] = len(m.data)
        else:
            raise ConnectionError(f"WebSocket {m.type.name}: {m.data!r}")
        plain = {k: v for k, v in msg.items() if not k.startswith("_")}
        errors = sorted(server_validator().iter_errors(plain), key=str)
        assert not errors, f"server message off the schema: {errors[0].message[:300]}"
        if m.type == aiohttp.WSMsgType.BINARY:
            msg["_arrays"] = arrays
        msg["_t"] = time.perf_counter()
        self.received.append(msg)
        return msg

    async def until(self, pred: Callable[[Message], bool], timeout: float = 120.0
                    ) -> list[Message]:
        """Messages up to and including the first that satisfies ``pred``."""
        out: list[Message] = []
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"no such message; got {[m['type'] for m in out]}")
            out.append(await self.recv(left))
            if pred(out[-1]):
                return out

    async def hello(self) -> tuple[Message, Message, Message]:
        seq = await self.send({"type": "hello", "protocol": protocol_version()})
        got = await self.until(lambda m: m["type"] == "lighting" and m["seq"] == seq)
        welcome = next(m for m in got if m["type"] == "welcome")
        assert welcome == {**welcome, "seq": seq, "protocol": protocol_version()}
        scene, state, lighting = [m for m in got if m["type"] in ("scene", "state", "lighting")]
        assert [scene["type"], state["type"], lighting["type"]] == ["scene", "state", "lighting"]
        return scene, state, lighting

    async def change(self, msg: Message, *, lights: bool = True, timeout: float = 240.0
                     ) -> dict[str, Message]:
        """Send an edit; wait for its ack (or error), then its state and lighting frame.
        Returns the messages by type (the last of each)."""
        seq = await self.send(msg)
        got = await self.until(lambda m: m["type"] in ("ack", "error") and m.get("seq") == seq,
                               timeout)
        out = {m["type"]: m for m in got}
        if got[-1]["type"] == "error":
            return out
        rest = await self.until(lambda m: m["type"] == "state", timeout)
        if lights:
            rest += await self.until(lambda m: m["type"] == "lighting" and m["seq"] == seq,
                                     timeout)
        out.update({m["type"]: m for m in rest})
        return out

    async def expect_error(self, msg: Message | str) -> Message:
        if isinstance(msg, str):
            await self.ws.send_str(msg)
            got = await self.until(lambda m: m["type"] == "error")
        else:
            seq = await self.send(msg)
            got = await self.until(lambda m: m["type"] in ("ack", "error")
                                   and m.get("seq") == seq)
        assert got[-1]["type"] == "error", got[-1]
        return got[-1]

    async def quiet(self, seconds: float = 0.3) -> list[Message]:
        """Whatever arrives within ``seconds``."""
        out = []
        try:
            while True:
                out.append(await self.recv(seconds))
        except (asyncio.TimeoutError, TimeoutError):
            return out

    async def close(self) -> None:
        await self.ws.close()
