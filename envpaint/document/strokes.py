"""Strokes of a Document: their default names, and placing them on a new surface.

A new stroke is named "Stroke N" after its id ``sN``, so the names of the others never
shift when one is deleted. When the mesh changes, ``place_strokes`` moves each stroke onto
the new surface or flags it orphaned (envpaint/relocate.py); an orphaned stroke stays in the
list and in the file but not in the solve until it is placed again (the move tool) or
removed (``Document.remove_orphaned``).
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from envpaint.attainment import attainment
from envpaint.design import Design
from envpaint.relocate import relocate
from envpaint.scene import Scene
from envpaint.strokes import Stroke

_NUMBERED = re.compile(r"s(\d+)")


def default_name(sid: str) -> str:
    """The name a stroke shows without one of its own: "Stroke N" for id sN, else the id."""
    m = _NUMBERED.fullmatch(sid)
    return f"Stroke {int(m.group(1))}" if m else sid


def same_surface(a: Scene, b: Scene) -> bool:
    """Whether two scenes have the same triangles (a new material or basis keeps them)."""
    return (a.vertices.shape == b.vertices.shape and a.faces.shape == b.faces.shape
            and np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces))


def place_strokes(design: Design, old: Scene, strokes: Sequence[Stroke],
                  report: Callable[[str, float], None] | None = None) -> list[str]:
    """Add ``strokes`` (painted on ``old``) to ``design``, in order: on the same surface as
    they are; else each moved onto the new surface when it lies within 2 % of the scene's
    size, or orphaned. ``report("strokes", fraction)`` after each. The ids orphaned."""
    if same_surface(old, design.scene):
        placed, orphaned = list(strokes), []
    else:
        moved = relocate(strokes, design.scene)
        lost = set(moved.orphaned)
        placed = [dataclasses.replace(s, orphaned=s.id in lost) for s in moved.strokes]
        orphaned = moved.orphaned
    for i, s in enumerate(placed):
        design.add_stroke(s)
        if report is not None:
            report("strokes", (i + 1) / len(placed))
    return orphaned


def stroke_attainment(design: Design) -> dict[str, dict[str, Any]]:
    """Each committed stroke's attainment (envpaint/attainment.py) as the protocol's
    StrokeAttainment, by id: status, achieved, miss, conflicts, limits, advice."""
    keep = ("status", "achieved", "miss", "conflicts", "limits", "advice")
    rows = attainment(design).to_json()["strokes"]
    return {row["id"]: {k: row[k] for k in keep} for row in rows}
