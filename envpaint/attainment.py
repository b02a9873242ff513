"""How well each stroke is met, and when it is not, what holds it back.

A stroke's achieved colour is the falloff-weighted mean of the rendered colour over its
vertices at its paint-time view (eye and rotation), Tbar . L: what the solve aims at. The
relative miss is |achieved - target| / max(|target|, |DARK|) (2-norms over RGB), so a black
target has a finite miss. For a missed stroke (miss > ``MET``):

- **conflicts**: the strokes without which its colour would be closer to its target,
  largest first, and the regulariser ("prior") if its pull holds it back; from
  ``LightingSolver.influence`` (docs/solver.md);
- **limits** that no lighting can lift: a colour the surface does not reflect, a brightness
  ratio to a conflicting stroke outside what any non-negative lights give (with the one
  light that comes closest, e.g. a shadow next to a lit floor needs light from behind the
  object), a highlight asked of a dielectric (F0 about 0.04) or of a matte surface;
- **advice**: raise the strength, lock it, or change the material.

``attainment(design).to_json()`` is what the server sends; ``table()`` what the CLI prints.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from envpaint.design import Design
    from envpaint.strokes import Stroke

F64 = NDArray[np.float64]
#: a stroke within this relative miss of its colour is met
MET = 0.05
#: targets darker than this (linear) count as this in the miss's denominator
DARK = np.full(3, 0.02)
#: a term is named when it explains at least this share of the miss
NAMED_SHARE = 0.2
#: F0 below this is a dielectric's (highlights reflect a few percent of their source)
DIELECTRIC_F0 = 0.1
_LUMINANCE = np.array([0.2126, 0.7152, 0.0722])
_CHANNELS = ("red", "green", "blue")


@dataclass(frozen=True)
class Conflict:
    """A term pulling a stroke off its colour: another stroke's id, or None (the prior).
    ``push`` is how far it moves the stroke's colour away from the target, relative to the
    target (the same units as ``miss``)."""

    stroke: str | None
    push: float

    def to_json(self) -> dict[str, Any]:
        return {"stroke": self.stroke, "push": round(self.push, 6)}


@dataclass(frozen=True)
class Limit:
    """A physical reason the stroke cannot be met. kind: "colour", "ratio" or "highlight";
    ``other`` is the stroke it is measured against (ratio)."""

    kind: str
    text: str
    other: str | None = None

    def to_json(self) -> dict[str, Any]:
        return {"kind": self.kind, "text": self.text, "other": self.other}


@dataclass(frozen=True)
class StrokeAttainment:
    """status: "met", "missed", "hidden", "orphaned" (off the surface since a mesh change)
    or "empty" (the stroke covers no vertex)."""

    id: str
    brush: str
    target: tuple[float, float, float]
    achieved: tuple[float, float, float] | None
    miss: float | None
    status: str
    strength: float = 1.0
    locked: bool = False
    conflicts: tuple[Conflict, ...] = ()
    limits: tuple[Limit, ...] = ()
    advice: tuple[str, ...] = ()

    def to_json(self) -> dict[str, Any]:
        return {
            "id": self.id, "brush": self.brush, "status": self.status,
            "target": [round(v, 6) for v in self.target],
            "achieved": None if self.achieved is None else [round(v, 6) for v in self.achieved],
            "miss": None if self.miss is None else round(self.miss, 6),
            "strength": self.strength, "locked": self.locked,
            "conflicts": [c.to_json() for c in self.conflicts],
            "limits": [lim.to_json() for lim in self.limits],
            "advice": list(self.advice),
        }


@dataclass(frozen=True)
class Attainment:
    strokes: tuple[StrokeAttainment, ...] = field(default_factory=tuple)

    def __getitem__(self, stroke_id: str) -> StrokeAttainment:
        return next(s for s in self.strokes if s.id == stroke_id)

    def to_json(self) -> dict[str, Any]:
        return {"met": MET, "strokes": [s.to_json() for s in self.strokes]}

    def table(self) -> str:
        """A plain-text table: one row per stroke, then the reasons for each miss."""
        def rgb(v: tuple[float, float, float] | None) -> str:
            return "-" if v is None else " ".join(f"{x:6.3f}" for x in v)

        lines = [f"{'stroke':<14} {'brush':<8} {'target':<20} {'achieved':<20} miss"]
        for s in self.strokes:
            miss = s.status if s.miss is None else f"{100 * s.miss:5.1f} %"
            flag = " (locked)" if s.locked else ""
            lines.append(f"{s.id[:14]:<14} {s.brush:<8} {rgb(s.target):<20} "
                         f"{rgb(s.achieved):<20} {miss}{flag}")
        for s in self.strokes:
            if s.status != "missed":
                continue
            named = [c.stroke or "the prior" for c in s.conflicts]
            if named:
                lines.append(f"  {s.id}: pulled off by {', '.join(named)}")
            lines.extend(f"  {s.id}: {lim.text}" for lim in s.limits)
            lines.extend(f"  {s.id}: {a}" for a in s.advice)
        return "\n".join(lines)


def relative_miss(achieved: F64, target: F64) -> float:
    return float(np.linalg.norm(achieved - target)
                 / max(np.linalg.norm(target), np.linalg.norm(DARK)))


def attainment(design: Design) -> Attainment:
    solver = design.solver
    keys, effects = solver.influence(design.solution)
    index = {k: i for i, k in enumerate(keys)}
    rows = {}
    for s in design.strokes.values():
        target = _vec(s.color)
        if s.id not in index:
            rows[s.id] = StrokeAttainment(s.id, s.brush, target, None, None,
                                          "hidden" if s.hidden
                                          else "orphaned" if s.orphaned else "empty",
                                          s.strength, s.locked)
            continue
        part = solver.part(s.id)
        # what the lobes add to what a base HDRI gives (the solve's target is the rest)
        achieved = np.einsum("nc,nc->c", part.mean_row, design.solution) + (
            np.asarray(s.color, np.float64) - part.target) + design.fine_share(s.id)
        miss = relative_miss(achieved, s.color)
        if miss <= MET:
            rows[s.id] = StrokeAttainment(s.id, s.brush, target, _vec(achieved), miss, "met",
                                          s.strength, s.locked)
            continue
        conflicts = _conflicts(s, achieved, effects[:, index[s.id]], keys)
        limits = _limits(design, s, [c.stroke for c in conflicts if c.stroke is not None])
        rows[s.id] = StrokeAttainment(s.id, s.brush, target, _vec(achieved), miss, "missed",
                                      s.strength, s.locked, conflicts, limits,
                                      _advice(s, conflicts, limits))
    return Attainment(tuple(rows[s] for s in design.strokes))


def _vec(v: F64) -> tuple[float, float, float]:
    return float(v[0]), float(v[1]), float(v[2])


def _conflicts(stroke: Stroke, achieved: F64, effects: F64, keys: list) -> tuple[Conflict, ...]:
    """Terms that move this stroke's colour away from its target (taking one out would
    bring the colour closer): effects (K + 1, 3) from ``LightingSolver.influence``."""
    residual = stroke.color - achieved
    size = max(np.linalg.norm(stroke.color), np.linalg.norm(DARK))
    direction = residual / max(float(np.linalg.norm(residual)), 1e-30)
    away = -(effects @ direction) / size  # (K + 1,) relative shift away from the target
    names: list[str | None] = [*keys, None]
    total = float(np.linalg.norm(residual)) / size
    found = [Conflict(names[b], float(away[b])) for b in np.argsort(-away)
             if names[b] != stroke.id and away[b] >= NAMED_SHARE * total]
    return tuple(found)


def _limits(design: Design, stroke: Stroke, others: list[str]) -> tuple[Limit, ...]:
    solver = design.solver
    n = design.basis.size  # the lobes alone (not a matched light's column)
    row = solver.part(stroke.id).mean_row[:n]  # (n, 3)
    out: list[Limit] = []
    for c, name in enumerate(_CHANNELS):
        if stroke.color[c] > DARK[c] and row[:, c].max() <= 1e-9 * max(row.max(), 1e-30):
            out.append(Limit("colour", f"the surface reflects no {name} light, so no "
                                       f"lighting gives it {name}"))
    lum = row @ _LUMINANCE
    for other_id in others:
        other = design.strokes[other_id]
        ratio = _ratio_limit(design, stroke, lum, other, solver.part(other_id).mean_row[:n])
        if ratio is not None:
            out.append(ratio)
    if stroke.brush == "specular":
        out.extend(_highlight_limit(design, stroke))
    return tuple(out)


def _ratio_limit(design: Design, stroke: Stroke, lum: F64, other: Stroke, other_row: F64
                 ) -> Limit | None:
    """Under non-negative lights L, (lum_a . L) / (lum_b . L) lies between the smallest and
    the largest per-light ratio lum_a,j / lum_b,j, each reached by light j alone."""
    want_a, want_b = float(stroke.color @ _LUMINANCE), float(other.color @ _LUMINANCE)
    lum_b = other_row @ _LUMINANCE
    seen = (lum > 0) | (lum_b > 0)
    if want_b <= 0 or not seen.any():
        return None
    ratios = np.full(len(lum), np.inf)
    np.divide(lum, lum_b, out=ratios, where=lum_b > 1e-12 * lum_b.max())
    ratios[~seen] = np.nan
    want = want_a / want_b
    lo, hi = int(np.nanargmin(ratios)), int(np.nanargmax(ratios))
    if want < ratios[lo] * (1 - MET):
        light = design.basis.centres[lo]
        where = describe_direction(light, stroke.eye, stroke.points[0])
        behind = _occluder(design, stroke, light)
        if behind:
            where = f"behind {behind} as seen from it ({where})"
        return Limit("ratio", f"no lighting makes it darker than {ratios[lo]:.0%} of "
                              f"{other.id} (it asks for {want:.0%}); the darkest comes from a "
                              f"single light {where}, which lights {other.id} and not it",
                     other.id)
    if np.isfinite(ratios[hi]) and want > ratios[hi] * (1 + MET):
        where = describe_direction(design.basis.centres[hi], stroke.eye, stroke.points[0])
        return Limit("ratio", f"no lighting makes it brighter than {ratios[hi]:.2g}x "
                              f"{other.id} (it asks for {want:.2g}x); the brightest comes from "
                              f"a single light {where}", other.id)
    return None


def _occluder(design: Design, stroke: Stroke, direction: F64) -> str | None:
    """The object a ray from the stroke's first point towards ``direction`` hits first."""
    scene = design.scene
    start = stroke.points[:1] + 1e-3 * scene.extent * np.asarray(direction)[None]
    hit = design.caster.first_hit(start, np.asarray(direction, dtype=np.float64)[None])
    face = int(hit["primID"][0])
    return None if face < 0 else scene.objects[int(scene.face_object[face])].name


def _highlight_limit(design: Design, stroke: Stroke) -> list[Limit]:
    ids, _ = design.constraints(stroke)
    if len(ids) == 0:
        return []
    material = design.scene.objects[int(design.scene.vertex_object[ids[0]])].material
    f0 = getattr(material, "f0", None)
    if f0 is None:
        return [Limit("highlight", "this material has no specular reflection: a highlight "
                                   "brush acts as a diffuse one here; give it a glossy material")]
    f0 = float(np.max(f0))
    if f0 >= DIELECTRIC_F0:
        return []
    return [Limit("highlight", f"a highlight on a dielectric (F0 {f0:.2f}) reflects about "
                               f"{f0:.0%} of its source: a light bright enough for it also "
                               "lights the surface diffusely and washes it out; lock it to "
                               "accept that, or make the material metallic or glossier")]


def _advice(stroke: Stroke, conflicts: tuple[Conflict, ...], limits: tuple[Limit, ...]
            ) -> tuple[str, ...]:
    out = []
    others = [c.stroke for c in conflicts if c.stroke is not None]
    if others and not stroke.locked:
        out.append(f"raise its strength (now {stroke.strength:g}) or lock it to have "
                   f"{', '.join(others)} give way, or weaken them")
    if any(c.stroke is None for c in conflicts) and not stroke.locked:
        out.append("the prior environment holds it back: raise its strength or lock it")
    if any(lim.kind in ("colour", "highlight") for lim in limits):
        out.append("change the material")
    return tuple(out)


def describe_direction(direction: F64, eye: F64, point: F64) -> str:
    """'from behind the object, above, on the left', as seen from ``eye`` looking at point."""
    d = np.asarray(direction, dtype=np.float64)
    forward = np.asarray(point, dtype=np.float64) - np.asarray(eye, dtype=np.float64)
    forward[1] = 0.0
    forward /= max(float(np.linalg.norm(forward)), 1e-12)
    right = np.cross(forward, [0.0, 1.0, 0.0])
    words = []
    depth, height, side = float(d @ forward), float(d[1]), float(d @ right)
    if depth > 0.3:
        words.append("from behind the object")
    elif depth < -0.3:
        words.append("from the viewer's side")
    words.append("above" if height > 0.5 else "low" if height > -0.2 else "below")
    if abs(side) > 0.3:
        words.append("on the right" if side > 0 else "on the left")
    return ", ".join(words) if words[0].startswith("from") else "from " + ", ".join(words)
