"""The joint solve of the coarse lights L >= 0 and the fine lights L_f >= 0.

    min  (coarse solver's objective in L)  +  the refined terms in [L; L_f]
         + kappa s_f |diag(W_f + delta) L_f|^2

Every registered stroke's term E_k is taken on its joined rows [T_i, F_i] (blocks.py): the
coarse solver's normal equations (LightingSolver.system(), left as they are) get the
coarse-fine and fine-fine blocks added. The fine lights' prior is 0 (the coarse lights and
the base carry the starting environment), with the coarse lights' floor ``delta`` and
brush weights W_f; their scale s_f is the mean diagonal of the fine data hessian, as s is
the coarse one's, so kappa stays dimensionless in each basis (a fine lobe's rows are far
smaller than a coarse lobe's: one scale for both would pin the fine lights).

Only the fine lobes some current specular stroke asked for take part (``active``): taking
a stroke out gives the solution without it. Lobes are kept, in the order asked, once asked
(``index``), so a stroke's rows never need recomputing, only extending (done when the
system is next built, so that many strokes added at once cost one extension each).
"""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from envpaint.maths.qp import solve_nonnegative
from envpaint.maths.solver import LightingSolver, brush_weights
from envpaint.precompute.cache import ArrayCache
from envpaint.precompute.raycast import RayCaster
from envpaint.refine.blocks import WeightedRows, is_grey, weighted_rows
from envpaint.refine.lobes import FineLevel, asked_lobes, material_width, refinable, scene_level
from envpaint.refine.rows import FineTransfer
from envpaint.scene import Scene

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


@dataclass
class _Stroke:
    ids: I64
    eye: F64
    rotation: F64  # (3, 3) paint-time environment rotation
    brush: str
    coarse: F64  # (m, n, 3)
    targets: F64  # (m, 3)
    falloff: F64
    strength: float
    locked: bool
    asks: I64  # positions in Refinement.index this stroke asked for
    fine: F64  # (m, known, 3) rows for index positions [0, known)
    weighted: WeightedRows | None = None  # of the joined rows [coarse, fine]
    weight: F64 | None = None  # (known,) strength x falloff-weighted mean brush weight

    @property
    def known(self) -> int:
        return self.fine.shape[1]


@dataclass(frozen=True)
class RefinedSolution:
    """coarse (n, 3) lights on the basis; fine (e, 3) lights on the unrotated axes centres
    (e, 3) of sharpness ``sharpness``."""

    coarse: F64
    fine: F64
    centres: F64
    sharpness: float


class Refinement:
    """The fine lobes the strokes asked for, every stroke's fine rows, and the joint solve."""

    def __init__(self, scene: Scene, caster: RayCaster, coarse_sharpness: float, *,
                 cache: ArrayCache | None = None, level: FineLevel | None = None) -> None:
        self.scene, self.coarse_sharpness = scene, coarse_sharpness
        self.level = level or scene_level(scene, coarse_sharpness)
        self.transfer = (FineTransfer(scene, caster, self.level.sharpness, cache=cache)
                         if self.level is not None else None)
        self.index = np.zeros(0, np.int64)  # fine-level centre ids, in the order asked
        self._strokes: dict[Hashable, _Stroke] = {}

    # -- strokes ------------------------------------------------------------------------
    def add(self, key: Hashable, *, ids: I64, falloff: F64, eye: F64, brush: str,
            coarse_rows: F64, targets: F64, strength: float = 1.0, locked: bool = False,
            rotation: F64 | None = None) -> None:
        """Register (or replace) a stroke with the coarse rows (m, n, 3) and targets (m, 3)
        its coarse Contribution was built from; rotation (3, 3) its paint-time R."""
        if self.level is None or self.transfer is None:
            return
        ids = np.asarray(ids, dtype=np.int64)
        if len(ids) == 0:
            self._strokes.pop(key, None)
            return
        rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
        self._strokes.pop(key, None)
        asks = np.zeros(0, np.int64)
        width = self._width(ids, brush)
        if width is not None and len(ids):
            wanted = asked_lobes(self.level, self.scene, ids, eye, width, rot)
            known = np.isin(wanted, self.index)
            self.index = np.concatenate([self.index, wanted[~known]])
            where = {int(c): i for i, c in enumerate(self.index)}
            asks = np.array([where[int(c)] for c in wanted], dtype=np.int64)
        coarse = np.asarray(coarse_rows, np.float64)
        stroke = _Stroke(ids, np.asarray(eye, np.float64), rot, brush, coarse,
                         np.broadcast_to(np.asarray(targets, np.float64), (len(ids), 3)),
                         np.asarray(falloff, np.float64), float(strength), bool(locked), asks,
                         np.zeros((len(ids), 0, 3)))
        self._strokes[key] = stroke

    def remove(self, key: Hashable) -> None:
        self._strokes.pop(key, None)

    def clear(self) -> None:
        self._strokes.clear()

    @property
    def keys(self) -> list[Hashable]:
        return list(self._strokes)

    def _width(self, ids: I64, brush: str) -> float | None:
        """The narrowest refinable material width among the stroke's objects, or None."""
        objects = [self.scene.objects[int(k)] for k in np.unique(self.scene.vertex_object[ids])]
        widths = [w for o in objects if refinable(o.material, brush, self.coarse_sharpness)
                  and (w := material_width(o.material)) is not None]
        return min(widths) if widths else None

    def _extend_all(self) -> None:
        """Rows of every stroke for the index positions it has not seen yet: one ray batch
        per (eye, rotation, positions) group."""
        groups: dict[tuple[bytes, bytes, int], list[_Stroke]] = {}
        for st in self._strokes.values():
            if st.known < len(self.index) or st.weighted is None:
                key = (st.eye.tobytes(), st.rotation.tobytes(), st.known)
                groups.setdefault(key, []).append(st)
        for group in groups.values():
            first = group[0]
            new = np.arange(first.known, len(self.index))
            rows = self._rows(np.concatenate([g.ids for g in group]), first.eye,
                              first.rotation, new)
            bounds = np.cumsum([0] + [len(g.ids) for g in group])
            for g, a, b in zip(group, bounds[:-1], bounds[1:], strict=True):
                self._update(g, rows[a:b], new)

    def _rows(self, ids: I64, eye: F64, rotation: F64, positions: I64) -> F64:
        assert self.level is not None and self.transfer is not None
        axes = self.level.centres[self.index[positions]] @ rotation.T  # R xi, world
        return self.transfer.rows(ids, eye, axes)

    def _update(self, s: _Stroke, rows: F64, new: I64) -> None:
        assert self.level is not None
        s.fine = np.concatenate([s.fine, rows], axis=1)
        joined = np.concatenate([s.coarse, s.fine], axis=1)
        s.weighted = weighted_rows(joined, s.targets, s.falloff, strength=s.strength,
                                   locked=s.locked)
        axes = self.level.centres[self.index[: s.known]] @ s.rotation.T
        front = (self.scene.normals[s.ids] @ axes.T) > 0
        w = brush_weights(s.fine, front, s.brush)  # type: ignore[arg-type]
        s.weight = s.strength * (s.falloff @ w) / float(s.falloff.sum())

    # -- the joint solve ----------------------------------------------------------------
    @property
    def active(self) -> I64:
        """Index positions some registered stroke asked for, ascending."""
        asks = [s.asks for s in self._strokes.values()]
        return np.unique(np.concatenate(asks)) if asks else np.zeros(0, np.int64)

    def centres(self, positions: I64 | None = None) -> F64:
        """Unrotated axes (e, 3) of the active fine lobes (or of index ``positions``)."""
        if self.level is None:
            return np.zeros((0, 3))
        return self.level.centres[self.index[self.active if positions is None else positions]]

    def system(self, solver: LightingSolver) -> tuple[F64, F64, I64]:
        """The joint normal equations (a (C, n + e, n + e), b (n + e, 3)) over the coarse
        lights and the active fine lobes (their index positions, (e,), last)."""
        self._extend_all()
        a, b = solver.system()
        n, active = solver.n, self.active
        e = len(active)
        keys = [k for k in solver.keys if k in self._strokes]
        mass = sum(solver.part(k).mass for k in solver.keys)
        parts = [self._strokes[k] for k in keys]
        grey = len(a) == 1 and all(is_grey(p.weighted.rows) for p in parts if p.weighted)
        channels = [0] if grey else [0, 1, 2]
        joint = np.zeros((len(channels), n + e, n + e))
        joint[:, :n, :n] = a
        rhs = np.zeros((n + e, 3))
        rhs[:n] = b
        if e == 0 or not parts or mass <= 0:
            return joint, rhs, active
        cols = np.concatenate([np.arange(n), n + active])
        stacked = np.concatenate([p.weighted.rows[:, cols] for p in parts
                                  if p.weighted is not None])
        values = np.concatenate([p.weighted.values for p in parts if p.weighted is not None])
        for i, c in enumerate(channels):
            x = stacked[..., c]
            fine = x[:, n:]
            cross = x[:, :n].T @ fine / mass
            joint[i, :n, n:] = cross
            joint[i, n:, :n] = cross.T
            joint[i, n:, n:] = fine.T @ fine / mass
        rhs[n:] = np.einsum("rec,rc->ec", stacked[:, n:], values) / mass
        weight = sum(p.weight[active] for p in parts if p.weight is not None)
        trace = sum(p.weighted.trace[n + active] for p in parts if p.weighted is not None)
        settings = solver.settings
        scale = max(float(np.sum(trace)) / (mass * e), 1e-30)
        reg = float(settings.kappa or 0.0) * scale * (np.asarray(weight) / mass
                                                      + settings.floor) ** 2
        idx = np.arange(n, n + e)
        joint[:, idx, idx] += np.maximum(reg, 1e-12 * scale)
        return joint, rhs, active

    def solve(self, solver: LightingSolver) -> RefinedSolution:
        """L (n, 3) and L_f (e, 3) >= 0. With no active fine lobe (or in paper mode, which
        has no fine terms) this is solver.solve() and no fine lights."""
        sharpness = self.level.sharpness if self.level is not None else 0.0
        active = self.active
        if len(active) == 0 or solver.settings.mode != "prior" or not solver.keys:
            return RefinedSolution(solver.solve(), np.zeros((0, 3)), np.zeros((0, 3)), sharpness)
        a, b, active = self.system(solver)
        if len(a) == 1:
            x = solve_nonnegative(a[0], b)
        else:
            x = np.concatenate([solve_nonnegative(a[c], b[:, c : c + 1]) for c in range(3)], 1)
        n = solver.n
        return RefinedSolution(x[:n], x[n:], self.centres(active), sharpness)
