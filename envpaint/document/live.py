"""A document's uncommitted work: stroke previews and the rotate drag.

A preview solves the design with one more stroke (or one stroke moved) without recording
anything; consecutive previews of the same stroke reuse one overlay, and taking it out puts
the committed coefficients back exactly. A rotate drag grabs the light seen at a surface
point and carries it to the cursor's point by the smallest rotation (envpaint.grab, issue
12): each new cursor point is one rotation from the drag's start, shown as a preview, and
the release commits it as one undo step. Every change first settles both: back to the
committed design.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from envpaint.design import Design
from envpaint.document.history import EditHistory
from envpaint.errors import InputError, StrokeError
from envpaint.grab import Grab
from envpaint.project import Project
from envpaint.strokes import Stroke
from envpaint.workflow import keep_matched, stroke_from_spec

F64 = NDArray[np.float64]
PREVIEW_ID = "\0preview"  # the uncommitted stroke of a preview; no project id can be this


def vec3(v: Any) -> F64:
    return np.asarray(v, dtype=np.float64).reshape(3)


@dataclass
class Drag:
    """A rotate drag in progress (drag_start .. drag_end)."""

    grab: Grab
    start: F64  # the rotation when the drag began
    aim: F64 | None = None  # the rotation for the newest cursor point, not yet shown


class LiveEdits:
    """Previews and the rotate drag of a Document (whose attributes are declared here)."""

    design: Design
    project: Project
    history: EditHistory
    _overlay: str | None
    _drag: Drag | None
    _change: Callable[..., Any]
    _light_preview: Any  # document/lights.py: a light drag shown
    _clear_light_preview: Callable[[], None]

    def stroke(self, sid: str, data: dict[str, Any]) -> Stroke:
        """A stroke as painted now (the design's current rotation); validates ``data``:
        brush, color, points, radius, eye."""
        return Stroke(sid, data["brush"], np.array(data["color"], dtype=np.float64),
                      np.array(data["points"], dtype=np.float64), float(data["radius"]),
                      vec3(data["eye"]), self.design.rotation.copy())

    # -- previews ------------------------------------------------------------------------
    def preview(self, data: dict[str, Any], replaces: str | None = None) -> float:
        """Solve the design with this stroke added (or standing in for ``replaces``),
        without recording it; the solve's milliseconds. ``design.lighting`` shows it."""
        self._abandon_drag()
        self._clear_light_preview()
        if replaces is not None and (replaces == PREVIEW_ID
                                     or replaces not in self._committed_ids()):
            raise StrokeError(f"no stroke with id {replaces!r}")
        key = replaces or PREVIEW_ID
        if self._overlay not in (None, key):
            self._clear_overlay()
        stroke = self.stroke(key, data)
        t0 = time.perf_counter()
        self._overlay = key
        self.design.add_stroke(stroke)
        return (time.perf_counter() - t0) * 1e3

    @property
    def previewing(self) -> bool:
        """A preview stroke in the design, or a light drag shown (document/lights.py)."""
        return self._overlay is not None or self._light_preview is not None

    def clear_preview(self) -> None:
        """Take the preview stroke out again (and a light drag's position): the committed
        design, exactly."""
        self._clear_overlay()
        self._clear_light_preview()

    def _committed_ids(self) -> set[str]:
        return {s.id for s in self.project.strokes}

    def _clear_overlay(self) -> None:
        key, self._overlay = self._overlay, None
        if key is None:
            return
        d = self.design
        if key == PREVIEW_ID:
            d.strokes.pop(key, None)
            if key in d.solver.keys:
                d.solver.remove(key)
            if d.refinement is not None:
                d.refinement.remove(key)
        else:
            spec = next(s for s in self.project.strokes if s.id == key)
            d.add_stroke(stroke_from_spec(spec))
            d.strokes = {s.id: d.strokes[s.id] for s in self.project.strokes}
        d.coefficients = self.history.current.coefficients.copy()
        d.fine = self.history.current.fine
        keep_matched(d, self.project)  # a matched light's radiance as committed

    def _settle(self) -> None:
        """Back to the committed design: no preview stroke, no drag in progress."""
        self._clear_overlay()
        self._abandon_drag()
        self._clear_light_preview()

    # -- rotate drags --------------------------------------------------------------------
    @property
    def dragging(self) -> bool:
        """A rotation aimed at and not yet shown (drag_steps shows it)."""
        return self._drag is not None and self._drag.aim is not None

    def drag_start(self, point: Any, eye: Any) -> None:
        """Grab the light seen at a surface point from ``eye`` (its nearest vertex)."""
        self._settle()
        d = self.design
        grab = Grab.begin(d.transfer, d.lighting, d.rotation, d.nearest_vertex(vec3(point)),
                          vec3(eye))
        self._drag = Drag(grab, d.rotation.copy())

    def drag_target(self, point: Any) -> None:
        """Aim the drag at a new cursor point: the rotation that carries the grabbed light
        there from the drag's start (whatever points came between)."""
        drag = self._drag
        if drag is None:
            raise InputError("rotate.move without rotate.start")
        drag.aim = drag.grab.to(self.design.nearest_vertex(vec3(point)))

    def drag_steps(self, budget_s: float = 0.03) -> float | None:
        """Show the rotation aimed at (``design.lighting`` shows it); the milliseconds spent,
        None if there is nothing new to show. ``budget_s`` is unused: a grab takes one step."""
        drag = self._drag
        if drag is None or drag.aim is None:
            return None
        t0 = time.perf_counter()
        self.design.set_rotation(drag.aim)
        drag.aim = None
        return (time.perf_counter() - t0) * 1e3

    def drag_end(self, point: Any | None = None) -> bool:
        """Finish the drag (at ``point`` if given) and commit the rotation as one undo
        step. False if there was no drag or it did not move."""
        drag = self._drag
        if drag is None:
            return False
        if point is not None:
            self.drag_target(point)
        self.drag_steps()
        angles = self.design.rotation.copy()
        self._abandon_drag()
        if np.array_equal(angles, self.design.rotation):
            return False
        self._change(lambda: self.design.set_rotation(angles))
        return True

    def _abandon_drag(self) -> None:
        if self._drag is not None:
            self.design.set_rotation(self._drag.start)
            self._drag = None
