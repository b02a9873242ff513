"""The protocol's schema (protocol.schema.json), the checks on every client message, and
what the schema says about each message: its lane and whether it changes the lights.

The schema refers to the project format's schema for materials (by its ``$id``); both are
served to jsonschema from the package, never fetched.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Any

import jsonschema
from referencing import Registry, Resource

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


@cache
def _registry() -> Registry:
    text = resources.files("envpaint").joinpath("schema/project.schema.json").read_text("utf-8")
    project = json.loads(text)
    return Registry().with_resource(project["$id"], Resource.from_contents(project))


def _def_validator(name: str) -> jsonschema.Draft202012Validator:
    doc = schema()
    return jsonschema.Draft202012Validator({"$ref": f"#/$defs/{name}", "$defs": doc["$defs"]},
                                           registry=_registry())


def protocol_version() -> int:
    """The schema's x-protocol-version, which hello and welcome carry."""
    return int(schema()["x-protocol-version"])


LANES = ("now", "edit", "read", "preview", "drag")


@dataclass(frozen=True)
class Lane:
    """What the schema says of a client message: its lane (one of LANES), whether its
    change's lights are sent, whether it may precompute."""

    lane: str
    changes_lights: bool = False
    precomputes: bool = False


@cache
def lanes() -> dict[str, Lane]:
    """The Lane of every client message type, from the schema's x- annotations."""
    defs = schema()["$defs"]
    out = {}
    for ref in defs["ClientMessage"]["oneOf"]:
        d = defs[ref["$ref"].rsplit("/", 1)[1]]
        lane = Lane(d["x-lane"], bool(d.get("x-changes-lights", False)),
                    bool(d.get("x-precomputes", False)))
        if lane.lane not in LANES:
            raise ValueError(f"protocol.schema.json: {d['properties']['type']['const']}: "
                             f"x-lane {lane.lane!r} is not one of {', '.join(LANES)}")
        out[d["properties"]["type"]["const"]] = lane
    return out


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
