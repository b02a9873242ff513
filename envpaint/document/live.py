"""A document's uncommitted work: stroke previews and the rotate drag.

A preview solves the design with one more stroke (or one stroke moved) without recording
anything; consecutive previews of the same stroke reuse one overlay, and taking it out puts
the committed coefficients back exactly. A rotate drag (paper section 3.2) iterates the
rotation towards the grabbed colour at the cursor, a budget at a time, and commits the
rotation reached as one undo step. Every change first settles both: back to the committed
design.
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
from envpaint.maths.rotation import DragSolver
from envpaint.project import Project
from envpaint.strokes import Stroke
from envpaint.workflow import stroke_from_spec

F64 = NDArray[np.float64]
PREVIEW_ID = "\0preview"  # the uncommitted stroke of a preview; no project id can be this
DRAG_TOL = 1e-3  # relative colour error at which a rotate drag has arrived
DRAG_STALL = 150  # steps without a 1% improvement: the target cannot be reached
DRAG_MAX_STEPS = 3000


def vec3(v: Any) -> F64:
    return np.asarray(v, dtype=np.float64).reshape(3)


@dataclass
class Drag:
    """A rotate drag in progress (drag_start .. drag_end)."""

    grab: F64
    eye: F64
    start: F64  # the rotation when the drag began
    solver: DragSolver | None = None
    steps: int = 0
    best: float = np.inf
    best_step: int = 0
    arrived: bool = True


class LiveEdits:
    """Previews and the rotate drag of a Document (whose attributes are declared here)."""

    design: Design
    project: Project
    history: EditHistory
    _overlay: str | None
    _drag: Drag | None
    _change: Callable[..., Any]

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
        return self._overlay is not None

    def clear_preview(self) -> None:
        """Take the preview stroke out again: the committed design, exactly."""
        self._clear_overlay()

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
        else:
            spec = next(s for s in self.project.strokes if s.id == key)
            d.add_stroke(stroke_from_spec(spec))
            d.strokes = {s.id: d.strokes[s.id] for s in self.project.strokes}
        d.coefficients = self.history.current.coefficients.copy()

    def _settle(self) -> None:
        """Back to the committed design: no preview stroke, no drag in progress."""
        self._clear_overlay()
        self._abandon_drag()

    # -- rotate drags --------------------------------------------------------------------
    @property
    def dragging(self) -> bool:
        return self._drag is not None and not self._drag.arrived

    def drag_start(self, point: Any, eye: Any) -> None:
        """Grab the lighting at a surface point seen from ``eye``."""
        self._settle()
        self._drag = Drag(vec3(point), vec3(eye), self.design.rotation.copy())

    def drag_target(self, point: Any) -> None:
        """Aim the drag at a new cursor point, continuing from the angles reached."""
        drag = self._drag
        if drag is None:
            raise InputError("rotate.move without rotate.start")
        d = self.design
        angles = d.rotation.copy()
        d.set_rotation(drag.start)  # the grabbed colour is the one at the drag's start
        solver = d.drag(drag.grab, vec3(point), drag.eye)
        solver.angles = angles
        d.set_rotation(angles)
        drag.solver, drag.steps, drag.best, drag.best_step = solver, 0, np.inf, 0
        drag.arrived = False

    def drag_steps(self, budget_s: float = 0.03) -> float | None:
        """Iterate towards the target for about ``budget_s``; the milliseconds spent (None
        if there is no drag to run). ``design.lighting`` shows the rotation reached."""
        drag = self._drag
        if drag is None or drag.solver is None or drag.arrived:
            return None
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < budget_s and not drag.arrived:
            error = drag.solver.step()
            drag.steps += 1
            if error < 0.99 * drag.best:
                drag.best, drag.best_step = error, drag.steps
            drag.arrived = (error < DRAG_TOL or drag.steps - drag.best_step > DRAG_STALL
                            or drag.steps >= DRAG_MAX_STEPS)
        self.design.set_rotation(drag.solver.angles)
        return (time.perf_counter() - t0) * 1e3

    def drag_end(self, point: Any | None = None) -> bool:
        """Finish the drag (towards ``point`` if given) and commit the rotation as one undo
        step. False if there was no drag or it did not move."""
        drag = self._drag
        if drag is None:
            return False
        if point is not None:
            self.drag_target(point)
        while self.dragging:
            self.drag_steps(1.0)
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
