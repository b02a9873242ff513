"""The server's one table of client messages: each type's Document call.

``HANDLERS`` has one entry per client message type of protocol.schema.json (a test checks
it); when and where an entry runs is the message's lane, read from the schema's x-lane
(protocol.lanes), and whether the change's lights are sent is its x-changes-lights:

- now: ``handler(session, client, msg)`` on the asyncio loop, at once;
- edit, read: ``handler(doc, call)`` on the design's worker thread, in order; the handler
  may add fields to ``call.ack``, replace it with ``call.reply``, or ask for a lighting
  frame with ``call.lights``; the session sends state, lighting and scene frames after
  it from what changed;
- preview: ``handler(doc, call)`` on the worker, returning the solve's milliseconds (a
  stroke's preview, or a light drag's position);
- drag: ``handler(doc, call)`` on the worker, aiming the rotate drag.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable, Coroutine
from dataclasses import dataclass
from typing import Any, Literal, Protocol

from envpaint.document import Document

Message = dict[str, Any]


class Session(Protocol):
    """What a now-lane entry needs of server/session.Session (named here, not imported, so
    the session's table does not import the session back)."""

    def side_task(self, work: Coroutine[Any, Any, None]) -> None: ...


Client = Any  # server/session.Client: handed through to the session's method
Report = Callable[[str, float], None]


@dataclass
class Call:
    """One client message on the worker: its progress report, cancel flag, and answer."""

    msg: Message
    progress: Report
    cancel: threading.Event
    ack: Message
    reply: Message | None = None  # sent instead of the ack (plate.colour)
    #: a lighting frame to send to the sender although nothing changed: the committed
    #: frame the pages last saw, or the design as it is now
    lights: Literal["committed", "current"] | None = None
    #: the newest rotate.move still pending when this edit arrived (rotate.end aims at it)
    pending_target: Message | None = None

    @property
    def precompute(self) -> dict[str, Any]:
        """The keyword arguments of a change that may precompute."""
        return {"progress": self.progress, "cancel": self.cancel,
                "confirmed": bool(self.msg.get("confirm", False))}


def _rotate_end(doc: Document, call: Call) -> None:
    target = call.pending_target  # finish towards the newest target, then commit
    if not doc.drag_end(target["point"] if target is not None else None):
        call.lights = "current"  # back to the committed lights


def _preview_drop(doc: Document, call: Call) -> None:
    if doc.previewing:
        doc.clear_preview()
    call.lights = "committed"  # the committed lights, as the pages last saw them


def _plate_pick(doc: Document, call: Call) -> None:
    m = call.msg
    call.reply = {"type": "plate.colour", "seq": m["seq"],
                  "color": doc.pick_plate(m["x"], m["y"], m.get("radius", 2.0))}


def _history_keep(doc: Document, call: Call) -> None:
    call.ack["kept"] = doc.keep_version()


def _stroke_add(doc: Document, call: Call) -> None:
    call.ack["id"] = doc.add_stroke(call.msg["stroke"])


_SHAPE = ("shape", "size", "aspect", "rotation", "softness", "colour", "intensity")


def _light_add(doc: Document, call: Call) -> None:
    m = call.msg
    call.ack["id"] = doc.add_light(m["method"], m["point"], m["normal"], m["eye"],
                                   name=m.get("name"), **{k: m[k] for k in _SHAPE if k in m})


def _light_update(doc: Document, call: Call) -> None:
    m = call.msg
    fields = ("centre", "place", "name", "hidden", "match", *_SHAPE)
    doc.update_light(m["id"], **{k: m[k] for k in fields if k in m})


def _light_preset(doc: Document, call: Call) -> None:
    m = call.msg
    call.ack["ids"] = doc.apply_preset(m["name"], m["eye"], m.get("target", (0.0, 0.0, 0.0)),
                                       replace=bool(m.get("replace", False)))


def _on_loop(name: str) -> Callable[[Session, Client, Message], None]:
    """A now-lane entry: the session's method ``name`` (it may start a side task)."""
    def run(session: Session, client: Client, msg: Message) -> None:
        result = getattr(session, name)(client, msg)
        if asyncio.iscoroutine(result):
            session.side_task(result)
    return run


HANDLERS: dict[str, Callable[..., Any]] = {
    # now
    "hello": _on_loop("greet"),
    "precompute.cancel": _on_loop("cancel_precompute"),
    "project.list": _on_loop("list_projects"),
    "history.list": _on_loop("list_versions"),
    # edit
    "stroke.add": _stroke_add,
    "stroke.update": lambda doc, c: doc.update_stroke(c.msg["id"], c.msg["changes"]),
    "stroke.remove": lambda doc, c: doc.remove_stroke(c.msg["id"]),
    "orphans.remove": lambda doc, c: doc.remove_orphaned(),
    "light.add": _light_add,
    "light.update": _light_update,
    "light.remove": lambda doc, c: doc.remove_light(c.msg["id"]),
    "light.preset": _light_preset,
    "undo": lambda doc, c: doc.undo(c.progress),
    "redo": lambda doc, c: doc.redo(c.progress),
    "rotation.set": lambda doc, c: doc.set_rotation(c.msg["rotation"]),
    "prior.set": lambda doc, c: doc.set_prior(c.msg["color"]),
    "prior.image": lambda doc, c: doc.set_prior_image(c.msg["path"], c.msg["preset"]),
    "camera.set": lambda doc, c: doc.set_camera(c.msg["eye"], c.msg["target"], c.msg["fov_y"]),
    "composite.set": lambda doc, c: doc.set_composite(c.msg["composite"]),
    "view.set": lambda doc, c: doc.set_view(c.msg["view"]),
    "scene.set": lambda doc, c: doc.set_scene(c.msg["scene"], **c.precompute),
    "project.save": lambda doc, c: doc.save_as(c.msg["name"]),
    "project.open": lambda doc, c: doc.open_project(c.msg["name"], **c.precompute),
    "project.example": lambda doc, c: doc.open_example(**c.precompute),
    "history.restore": lambda doc, c: doc.restore_version(c.msg["version"], **c.precompute),
    "history.keep": _history_keep,
    "rotate.start": lambda doc, c: doc.drag_start(c.msg["point"], c.msg["eye"]),
    "rotate.end": _rotate_end,
    "preview.drop": _preview_drop,
    # read
    "plate.pick": _plate_pick,
    # preview
    "stroke.preview": lambda doc, c: doc.preview(c.msg["stroke"], c.msg.get("replaces")),
    "light.drag": lambda doc, c: doc.preview_light(c.msg["id"], centre=c.msg.get("centre"),
                                                   place=c.msg.get("place")),
    # drag
    "rotate.move": lambda doc, c: doc.drag_target(c.msg["point"]),
}
