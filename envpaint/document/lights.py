"""Placed lights of a Document (issue 15): add, move, reshape, hide, rename, match (the
solve finds its colour x intensity), remove and the presets, each one undoable change like a
stroke edit.

The design keeps its lights in the environment's frame (they turn with the rotation); the
artist gives them as they show now. So a light's centre and roll are taken in the world
frame at the committed rotation R and kept at R^T of that (lights.placed.rotated); the
other fields are the same in both frames.

LIVE_DRAG: while a light is dragged (``preview_light``, the protocol's light.drag) nothing
is committed and the fixed layer, which shades the placed lights exactly (base/), still
holds the light at its old place: the view shows the solved lobes l plus
``stand_in(held)`` = P(light at the new place) - P(light at the old place), the lights'
L2 lobe projections, so the highlight follows the cursor at the lobes' sharpness and the
old one is taken out as far as the lobes reach (on a glossy receiver its sharp core less
its lobe blur stays until the release's layer is shaded: tests/lights/test_drag_preview.py
measures it). The release is one light.update, solved and shaded exactly as ever.

Presets (:func:`preset_lights`) are placed around the view: azimuth about +Y from the
horizontal direction towards the eye (positive: to the viewer's right), elevation above
the horizon.
"""

from __future__ import annotations

import dataclasses
import math
import re
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from envpaint.design import Design
from envpaint.errors import InputError, StrokeError
from envpaint.lights.matching import Projections
from envpaint.lights.placed import PlacedLight, rotated
from envpaint.lights.placement import place
from envpaint.lights.shapes import DEFAULT_ASPECT, FIELDS, Light
from envpaint.maths.rotation import euler_matrix
from envpaint.project import Project

F64 = NDArray[np.float64]
PRESETS = ("three-point", "product-strip", "soft-overhead")
SHAPE_FIELDS = tuple(f for f in FIELDS if f != "centre")
_NUMBERED = re.compile(r"l(\d+)")
#: width of the lat-long a dragged light's lobe projection integrates its coverage on
#: (512: 10 ms, 0.09 % of the 1024-wide projection's largest coefficient apart)
STAND_IN_WIDTH = 512


def default_light_name(lid: str) -> str:
    """"Light N" for id lN, else the id."""
    m = _NUMBERED.fullmatch(lid)
    return f"Light {m.group(1)}" if m else lid


def _vec3(value: Any, name: str) -> F64:
    v = np.asarray(value, dtype=np.float64)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise InputError(f"{name}: expected 3 finite numbers (got {value!r})")
    return v


def _around(eye: F64, target: F64, azimuth: float, elevation: float
            ) -> tuple[float, float, float]:
    """The direction ``azimuth`` degrees to the viewer's right of the horizontal direction
    from ``target`` towards ``eye``, ``elevation`` degrees above the horizon (world)."""
    v = eye - target
    v[1] = 0.0
    norm = float(np.linalg.norm(v))
    front = v / norm if norm > 1e-9 else np.array([0.0, 0.0, 1.0])
    right = np.cross(np.array([0.0, 1.0, 0.0]), front)  # the viewer's right, looking at -front
    a, e = math.radians(azimuth), math.radians(elevation)
    d = math.cos(e) * (math.cos(a) * front + math.sin(a) * right)
    return (float(d[0]), math.sin(e), float(d[2]))


def preset_lights(name: str, eye: Any, target: Any = (0.0, 0.0, 0.0)) -> list[tuple[str, Light]]:
    """(name, light) pairs of a preset in the world frame, placed relative to the view."""
    e, t = _vec3(eye, "eye"), _vec3(target, "target")
    deg = math.radians
    if name == "three-point":
        return [
            ("Key", Light("rectangle", _around(e, t, 45, 45), deg(40), 0.75, 0.0, deg(4),
                          (1.0, 0.96, 0.9), 8.0)),
            ("Fill", Light("disc", _around(e, t, -60, 15), deg(60), 1.0, 0.0, deg(12),
                           (0.9, 0.95, 1.0), 2.0)),
            ("Rim", Light("strip", _around(e, t, 160, 35), deg(50), 0.2, 0.0, deg(2),
                          (1.0, 1.0, 1.0), 10.0)),
        ]
    if name == "product-strip":
        tall = math.pi / 2  # a strip's long side upright
        return [
            ("Strip left", Light("strip", _around(e, t, -80, 10), deg(80), 0.15, tall,
                                 deg(2), (1.0, 1.0, 1.0), 8.0)),
            ("Strip right", Light("strip", _around(e, t, 80, 10), deg(80), 0.15, tall,
                                  deg(2), (1.0, 1.0, 1.0), 8.0)),
            ("Top", Light("rectangle", _around(e, t, 0, 75), deg(50), 1.0, 0.0, deg(6),
                          (1.0, 1.0, 1.0), 4.0)),
        ]
    if name == "soft-overhead":
        return [("Overhead", Light("disc", (0.0, 1.0, 0.0), deg(90), 1.0, 0.0, deg(20),
                                   (1.0, 1.0, 1.0), 2.0))]
    raise InputError(f"light preset must be one of {', '.join(PRESETS)} (got {name!r})")


def set_lights(design: Design, lights: dict[str, PlacedLight]) -> None:
    """Make the design's placed lights ``lights`` (in that order) with one re-solve."""
    if lights == design.lights and list(lights) == list(design.lights):
        return
    if lights:
        *rest, (last, placed) = lights.items()
        design.lights.clear()
        design.lights.update(rest)
        design.add_light(last, placed.light, name=placed.name, hidden=placed.hidden)
        design.lights = dict(lights)  # the order asked for (add_light appends)
    else:
        last = next(iter(design.lights))
        design.lights = {last: design.lights[last]}
        design.remove_light(last)


def _world_centre(centre: Any, where: dict[str, Any] | None) -> tuple[float, float, float]:
    """A light's new centre (world): ``centre`` as given, or placed from ``where``
    ({method, point, normal, eye}) as light.add places one."""
    if where is not None:
        c = place(where["method"], _vec3(where["point"], "place.point"),
                  _vec3(where["normal"], "place.normal"), eye=_vec3(where["eye"], "place.eye"))
    else:
        c = _vec3(centre, "centre")
    x, y, z = (float(v) for v in c)
    return (x, y, z)


class LightEdits:
    """The placed lights of a Document (whose attributes are declared here)."""

    design: Design
    project: Project
    _change: Callable[..., Any]
    _settle: Callable[[], None]
    _issued: set[str]
    _clear_overlay: Callable[[], None]
    _abandon_drag: Callable[[], None]
    #: a light drag in progress: (id, the light where the drag has it, environment frame)
    _light_preview: tuple[str, Light] | None = None
    _stand_ins: Projections | None = None  # the lights' lobe projections, per shape

    # -- frames --------------------------------------------------------------------------
    def _shown(self) -> F64:
        """R: environment frame -> world at the committed rotation."""
        return euler_matrix(np.array(self.project.lighting.rotation, np.float64))

    def shown_light(self, lid: str) -> Light:
        """A light as it shows at the committed rotation (world frame)."""
        return rotated(self._placed(lid).light, self._shown())

    def _kept(self, world: Light) -> Light:
        return rotated(world, self._shown().T)

    def _placed(self, lid: str) -> PlacedLight:
        if lid not in self.design.lights:
            raise StrokeError(f"no light with id {lid!r}")
        return self.design.lights[lid]

    def _new_light_id(self, taken: dict[str, PlacedLight] | None = None) -> str:
        """lN, never one issued before in this document (like stroke ids)."""
        n = 1
        while (lid := f"l{n}") in self.design.lights or lid in self._issued or (
                taken is not None and lid in taken):
            n += 1
        self._issued.add(lid)
        return lid

    # -- edits ---------------------------------------------------------------------------
    def add_light(self, method: str, point: Any, normal: Any, eye: Any, *,
                  name: str | None = None, **shape: Any) -> str:
        """Place a light where a click puts it (reflection, illumination, rim: point,
        normal and eye in the world frame as shown now), with the shape's fields as given
        (a shape's default aspect); its new id."""
        self._settle()
        kind = shape.get("shape", "rectangle")
        if isinstance(kind, str):
            shape.setdefault("aspect", DEFAULT_ASPECT.get(kind, 1.0))
        unknown = sorted(set(shape) - set(SHAPE_FIELDS))
        if unknown:
            raise InputError(f"light: unknown field(s) {', '.join(unknown)}")
        light = self.design.placed_light(method, _vec3(point, "point"), _vec3(normal, "normal"),
                                         _vec3(eye, "eye"), **shape)
        lid = self._new_light_id()
        self._change(lambda: self.design.add_light(lid, light,
                                                   name=name or default_light_name(lid)))
        return lid

    def update_light(self, lid: str, **changes: Any) -> None:
        """Change a light's fields as it shows now (centre: a world direction; place:
        {method, point, normal, eye}, placed again), name, hidden or match (the solve finds
        its colour x intensity, lights/matching.py)."""
        self._settle()
        placed = self._placed(lid)
        own = {k: changes.pop(k) for k in ("name", "hidden", "match") if k in changes}
        if "match" in own and not isinstance(own["match"], bool):
            raise InputError(f"light.match: expected true or false (got {own['match']!r})")
        where = changes.pop("place", None)
        unknown = sorted(set(changes) - set(FIELDS))
        if unknown:
            raise InputError(f"light: unknown field(s) {', '.join(unknown)}")
        if "centre" in changes or where is not None:
            changes["centre"] = _world_centre(changes.get("centre"), where)
        if {"centre", "rotation"} & set(changes):  # given in the world frame
            light = self._kept(dataclasses.replace(self.shown_light(lid), **changes))
        else:
            light = dataclasses.replace(placed.light, **changes)
        fields = {f: getattr(light, f) for f in FIELDS if getattr(light, f)
                  != getattr(placed.light, f)}
        if not fields and not own:
            return
        self._change(lambda: self.design.update_light(lid, **fields, **own))

    def remove_light(self, lid: str) -> None:
        self._settle()
        self._placed(lid)
        self._change(lambda: self.design.remove_light(lid))

    def apply_preset(self, name: str, eye: Any, target: Any = (0.0, 0.0, 0.0), *,
                     replace: bool = False) -> list[str]:
        """Add a preset's lights around the view, as one change (``replace``: instead of
        the others); their ids."""
        self._settle()
        made = preset_lights(name, eye, target)
        lights = {} if replace else dict(self.design.lights)
        ids = []
        for label, light in made:
            lid = self._new_light_id(lights)
            lights[lid] = PlacedLight(self._kept(light), label)
            ids.append(lid)
        self._change(lambda: set_lights(self.design, lights))
        return ids

    # -- the live drag --------------------------------------------------------------------
    def preview_light(self, lid: str, *, centre: Any = None, place: Any = None) -> float:
        """Show light ``lid`` moved to ``centre`` (a world direction) or placed by ``place``
        ({method, point, normal, eye}), without recording anything (a drag in progress: its
        release is update_light, one undo step); the milliseconds it took. The design and
        the fixed layer stay as committed: ``placed_shown`` draws the light there and
        ``stand_in`` gives the lobes that carry it (LIVE_DRAG in the module's docstring)."""
        t0 = time.perf_counter()
        if (centre is None) == (place is None):
            raise InputError("light.drag: give centre or place")
        self._clear_overlay()  # a stroke preview and a rotate drag end: one preview at a time
        self._abandon_drag()
        shown = self.shown_light(lid)
        moved = dataclasses.replace(shown, centre=_world_centre(centre, place))
        self._light_preview = (lid, self._kept(moved))
        return (time.perf_counter() - t0) * 1e3

    def _clear_light_preview(self) -> None:
        self._light_preview = None

    def fixed_lights(self) -> tuple[tuple[str, Light], ...]:
        """(id, light) of the lights a fixed layer holds as shown now (environment frame, not
        hidden, as Design.fixed_at keys them), the dragged one where the drag has it."""
        moved = self._light_preview
        return tuple((i, moved[1] if moved is not None and moved[0] == i else p.light)
                     for i, p in self.design.lights.items() if not p.hidden)

    def placed_shown(self) -> list[Light]:
        """The lights not hidden as they show now (world frame, the design's rotation), the
        dragged one where the drag has it."""
        r = euler_matrix(self.design.rotation)
        return [rotated(light, r) for _, light in self.fixed_lights()]

    def stand_in(self, held: tuple[tuple[str, Light], ...]) -> F64 | None:
        """Displayed lobe coefficients (n, 3) that stand in for the difference between the
        lights shown now (``fixed_lights``) and those a fixed layer ``held`` holds: the sum
        of P(l) over the lights shown and not held minus that over the lights held and not
        shown, each projected as it shows (world frame, the design's rotation) on a
        STAND_IN_WIDTH map; None when the two hold the same lights."""
        now = self.fixed_lights()
        new = [light for light in now if light not in held]
        gone = [light for light in held if light not in now]
        if not new and not gone:
            return None
        basis = self.design.basis
        if self._stand_ins is None or self._stand_ins.basis is not basis:
            self._stand_ins = Projections(basis, width=STAND_IN_WIDTH)
        r = euler_matrix(self.design.rotation)
        lights = [rotated(light, r) for _, light in new + gone]
        sign = np.array([1.0] * len(new) + [-1.0] * len(gone))
        radiance = np.array([light.radiance_inside() for light in lights])  # (e, 3)
        return np.einsum("e,en,ec->nc", sign, self._stand_ins.of(lights), radiance)

    # -- undo ----------------------------------------------------------------------------
    def _match_lights(self, target: Project) -> None:
        """Make the design's lights those of ``target`` (one re-solve if they differ)."""
        from envpaint.workflow import placed_from_spec

        set_lights(self.design, {s.id: placed_from_spec(s) for s in target.lighting.lights})

    def light_states(self) -> list[dict[str, Any]]:
        """The lights as the protocol's state shows them (world, committed rotation)."""
        out = []
        for lid, placed in self.design.lights.items():
            light = rotated(placed.light, self._shown())
            out.append({"id": lid, "name": placed.name or default_light_name(lid),
                        "hidden": placed.hidden, "match": placed.match, **light.to_dict()})
        return out
