"""The protocol's schema (protocol.schema.json) and the checks on every client message."""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any

import jsonschema

from envpaint.errors import InputError

MAX_MESSAGE_BYTES = 4 * 1024 * 1024  # a 4096-point stroke is ~250 kB of JSON


class ProtocolError(InputError):
    """A client message that is not JSON or does not follow the schema. ``seq`` is the
    message's own seq when it had a usable one, so the error can echo it."""

    def __init__(self, message: str, seq: int | None = None) -> None:
        super().__init__(message)
        self.seq = seq


@cache
def schema() -> dict[str, Any]:
    text = resources.files("envpaint.server").joinpath("protocol.schema.json").read_text("utf-8")
    return json.loads(text)


def _def_validator(name: str) -> jsonschema.Draft202012Validator:
    doc = schema()
    return jsonschema.Draft202012Validator({"$ref": f"#/$defs/{name}", "$defs": doc["$defs"]})


@cache
def _client_validators() -> dict[str, jsonschema.Draft202012Validator]:
    """One validator per client message type, keyed by its ``type`` constant."""
    defs = schema()["$defs"]
    out = {}
    for ref in defs["ClientMessage"]["oneOf"]:
        name = ref["$ref"].rsplit("/", 1)[1]
        out[defs[name]["properties"]["type"]["const"]] = _def_validator(name)
    return out


@cache
def server_validator() -> jsonschema.Draft202012Validator:
    """Checks a server message (tests use it on everything the server sends)."""
    return _def_validator("ServerMessage")


def client_types() -> tuple[str, ...]:
    return tuple(_client_validators())


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def _where(error: jsonschema.ValidationError) -> str:
    return "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in error.absolute_path)


def parse_client_message(text: str) -> dict[str, Any]:
    """The message as a dict, or ProtocolError with a one-line reason."""
    try:
        msg = json.loads(text, parse_constant=_reject_constant)
    except (ValueError, RecursionError) as exc:
        raise ProtocolError(f"message is not JSON: {str(exc)[:120]}") from None
    if not isinstance(msg, dict):
        raise ProtocolError("message must be a JSON object")
    seq = msg.get("seq")
    seq = seq if isinstance(seq, int) and not isinstance(seq, bool) and seq >= 0 else None
    kind = msg.get("type")
    validator = _client_validators().get(kind) if isinstance(kind, str) else None
    if validator is None:
        raise ProtocolError(f"unknown message type {str(kind)[:60]!r}", seq)
    error = jsonschema.exceptions.best_match(validator.iter_errors(msg))
    if error is not None:
        raise ProtocolError(f"{kind}{_where(error)}: {error.message[:200]}", seq)
    return msg
