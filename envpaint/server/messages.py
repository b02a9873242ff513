"""A Document as protocol messages: the scene frame, the state and lighting frames.

Every message here follows protocol.schema.json; the Document itself knows nothing of it.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from envpaint.document import Document, default_name, stroke_attainment
from envpaint.lights import add_lights
from envpaint.maths.rotation import euler_matrix
from envpaint.project import composite_to_json
from envpaint.project.codec import jsonable
from envpaint.server.frames import encode_frame
from envpaint.viewport import ENV_SIZE, EnvironmentPreview, scene_payload
from envpaint.viewport.fine import fine_payload

F64 = NDArray[np.float64]


def to_json(msg: dict[str, Any]) -> str:
    return json.dumps(msg, separators=(",", ":"), allow_nan=False)


def _list3(v: Any) -> list[float]:
    return [float(x) for x in np.asarray(v, dtype=np.float64).reshape(3)]


@dataclass
class Lighting:
    """A lighting frame's payload (header without seq, and arrays)."""

    header: dict[str, Any]
    arrays: dict[str, np.ndarray]
    lights: F64  # the displayed coefficients in float64 (exports are made from these)
    #: the exported map of these lights (width, preset) -> (width / 2, width, 3), with
    #: the base HDRI under them if there is one
    environment: Callable[[int, str], NDArray[np.float32]] | None = None
    #: the same for other lights of this design (a live map of posted coefficients), set
    #: when the map holds more than the lobes (a base HDRI or placed lights)
    layered: Callable[[F64], Callable[[int, str], NDArray[np.float32]]] | None = None

    #: the coeffs array holds lobes standing in for lights the pages' fixed layer does not
    #: hold as shown (document/lights.py, LIVE_DRAG): sent again once that layer comes
    stand_in: bool = False

    def frame(self, seq: int) -> bytes:
        return encode_frame({**self.header, "seq": seq}, self.arrays)


Held = tuple[tuple[str, Any], ...]


def held_lights(fixed: tuple[Any, bytes] | None, doc: Document) -> Held | None:
    """The placed lights the pages' fixed layer holds (id, light), as far as the pages
    show that layer with the design's lights now: () when they have none, None when it
    is of another design, base or rotation (hidden by the page, or a frame to come: no
    stand-in then). ``fixed``: the session's View.fixed, (fixed_frames.fixed_key, frame)."""
    design = doc.design
    if fixed is None or not fixed[1] or fixed[0] is None:
        return ()
    if not isinstance(fixed[0], tuple) or len(fixed[0]) != 4:
        return None  # a key of another make: no stand-in
    ref, base, lights, rotation = fixed[0]
    if ref() is not design or (base() if base is not None else None) is not design.base:
        return None
    if not np.array_equal(np.array(rotation, np.float64), design.rotation):
        return None
    return tuple(lights)


def _prior_image(project: Any) -> dict[str, str] | None:
    prior = project.lighting.prior
    if prior.type != "hdri" or prior.path is None:
        return None
    return {"path": str(prior.path), "preset": prior.preset or "mitsuba"}


class Messages:
    """The messages of one document (it keeps the environment preview's lobes)."""

    def __init__(self, doc: Document) -> None:
        self.doc = doc
        self._environment = EnvironmentPreview()
        #: the placed lights the pages' fixed layer holds (``held_lights``; None: unknown)
        self.held: Callable[[], Held | None] = lambda: None

    def lighting(self, *, preview: bool = False, solve_ms: float = 0.0, env: bool = True,
                 revision: int | None = None) -> Lighting:
        """A lighting frame of the design as it is (a preview, a drag or the committed
        one). ``env=False``: the coefficients alone, marked ``partial``."""
        d = self.doc.design
        lights = d.lighting.copy()
        held = self.held()
        extra = None if held is None else self.doc.stand_in(held)
        shown = lights if extra is None else lights + extra
        arrays: dict[str, np.ndarray] = {"coeffs": shown.astype(np.float32)}
        if env:
            arrays["env"] = self.environment_preview(lights)
        header: dict[str, Any] = {
            "type": "lighting", "revision": self.doc.revision if revision is None else revision,
            "preview": preview, "rotation": _list3(d.rotation),
            "solveMs": round(float(solve_ms), 3)}
        if not env:
            header["partial"] = True
        else:  # a refined design's fine lobes (null without; a partial frame keeps the last)
            header["fine"], fine_arrays = fine_payload(d)
            arrays.update(fine_arrays)
        layered = d.exporter if d.base is not None or d.shown_lights() else None
        return Lighting(header, arrays, lights, d.exporter(lights), layered,
                        stand_in=extra is not None)

    def environment_preview(self, lights: F64) -> NDArray[np.float32]:
        """The lighting frame's env: the displayed ``lights`` (n, 3), and with a base HDRI
        the base at the design's rotation under their change (an area-reduced copy at the
        preview's width, so a small sun is neither missed nor aliased); the placed lights
        drawn in as they show at the design's rotation."""
        d = self.doc.design
        if d.base is None:
            env = self._environment(d.basis, lights)
        else:
            width, height = ENV_SIZE
            base = d.base.reduced(width).raster(width, height, "mitsuba",
                                                euler_matrix(d.rotation))
            env = self._environment(d.basis, d.change(lights), add=base)
        shown = self.doc.placed_shown()  # a dragged light where the drag has it
        if shown:  # the placed lights, sharp, at the preview's own size
            env = env.copy()
            add_lights(env, shown, "mitsuba")
        return env

    def state(self) -> dict[str, Any]:
        doc = self.doc
        p = doc.project
        reached = stroke_attainment(doc.design)
        strokes = [{"id": s.id, "brush": s.brush, "color": list(s.color),
                    "points": [list(q) for q in s.points], "radius": s.radius,
                    "eye": list(s.eye), "rotation": list(s.rotation), "hidden": s.hidden,
                    "name": s.name or default_name(s.id), "strength": s.strength,
                    "locked": s.locked, "orphaned": s.orphaned, "attainment": reached[s.id]}
                   for s in p.strokes]
        c = p.camera
        return {"type": "state", "revision": doc.revision, "strokes": strokes,
                "lights": doc.light_states(),
                "canUndo": doc.can_undo, "canRedo": doc.can_redo,
                "rotation": list(p.lighting.rotation), "prior": doc.prior_colour(),
                "priorImage": _prior_image(p),
                "scene": doc.scene_settings(),
                "project": {"name": doc.path.stem, "folder": str(doc.folder)},
                "camera": {"eye": list(c.eye), "target": list(c.target), "fov_y": c.fov_y},
                "composite": self.composite_state(),
                "view": None if p.view is None else jsonable(p.view)}

    def composite_state(self) -> dict[str, Any] | None:
        view = self.doc.composite_view()
        if view is None:
            return None
        cam = view.camera
        return {"settings": composite_to_json(view.spec), "width": view.width,
                "height": view.height,
                "camera": {"eye": _list3(cam.eye), "target": _list3(cam.target),
                           "fov_y": float(cam.fov_y)},
                "shadowCatcher": view.shadow_catcher}

    def scene_frame(self) -> bytes:
        meta, arrays = scene_payload(self.doc.design)
        return encode_frame({"type": "scene", "revision": self.doc.revision,
                             "scene": self.doc.scene_settings(), "gpu": meta}, arrays)
