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
(``index``), so a stroke's rows and blocks never need recomputing, only extending.
"""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from envpaint.maths.qp import solve_nonnegative
from envpaint.maths.solver import LightingSolver, brush_weights
from envpaint.precompute.cache import ArrayCache
from envpaint.precompute.raycast import RayCaster
from envpaint.refine.blocks import FineBlocks, fine_blocks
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
    support: I64 = field(default_factory=lambda: np.zeros(0, np.int64))  # nonzero columns
    fine: F64 | None = None  # (m, s, 3) rows on the support
    front: NDArray[np.bool_] | None = None  # (m, s)
    known: int = 0  # index positions examined so far
    blocks: FineBlocks | None = None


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
        stroke = _Stroke(ids, np.asarray(eye, np.float64), rot, brush,
                         np.asarray(coarse_rows, np.float64),
                         np.broadcast_to(np.asarray(targets, np.float64), (len(ids), 3)),
                         np.asarray(falloff, np.float64), float(strength), bool(locked), asks)
        self._strokes[key] = stroke
        for s in self._strokes.values():
            self._extend(s)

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

    def _extend(self, s: _Stroke) -> None:
        """Rows and blocks of stroke s for the index positions it has not yet seen."""
        if s.known == len(self.index) or len(s.ids) == 0:
            return
        assert self.level is not None and self.transfer is not None
        new = np.arange(s.known, len(self.index))
        axes = self.level.centres[self.index[new]] @ s.rotation.T  # R xi, world
        rows = self.transfer.rows(s.ids, s.eye, axes)
        s.known = len(self.index)
        lit = np.flatnonzero(np.any(rows != 0, axis=(0, 2)))
        if len(lit) == 0:
            return
        front = (self.scene.normals[s.ids] @ axes[lit].T) > 0
        s.support = np.concatenate([s.support, new[lit]])
        s.fine = rows[:, lit] if s.fine is None else np.concatenate([s.fine, rows[:, lit]], 1)
        s.front = front if s.front is None else np.concatenate([s.front, front], 1)
        s.blocks = fine_blocks(s.coarse, s.fine, s.targets, s.falloff,
                               brush_weights(s.fine, s.front, s.brush),  # type: ignore[arg-type]
                               strength=s.strength, locked=s.locked)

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
        a, b = solver.system()
        n, active = solver.n, self.active
        e = len(active)
        keys = [k for k in solver.keys if k in self._strokes]
        mass = sum(solver.part(k).mass for k in solver.keys)
        channels = max([len(a)] + [len(self._strokes[k].blocks.cross)  # type: ignore[union-attr]
                                   for k in keys if self._strokes[k].blocks is not None])
        joint = np.zeros((channels, n + e, n + e))
        joint[:, :n, :n] = a
        rhs = np.zeros((n + e, 3))
        rhs[:n] = b
        weight, trace = np.zeros(e), np.zeros(e)
        slot = np.full(len(self.index), -1)
        slot[active] = np.arange(e)
        for k in keys:
            s = self._strokes[k]
            if s.blocks is None:
                continue
            at = slot[s.support]
            keep = np.flatnonzero(at >= 0)
            if len(keep) == 0:
                continue
            cols, blocks = n + at[keep], s.blocks
            cross = blocks.cross[:, :, keep] / mass
            joint[:, :n, cols] += cross
            joint[:, cols, :n] += cross.transpose(0, 2, 1)
            joint[:, cols[:, None], cols[None, :]] += blocks.fine[:, keep][:, :, keep] / mass
            rhs[cols] += blocks.moment[keep] / mass
            weight[at[keep]] += blocks.weight[keep]
            trace[at[keep]] += blocks.trace[keep]
        if e and mass > 0:
            settings = solver.settings
            scale = max(float(trace.sum()) / (mass * e), 1e-30)
            reg = float(settings.kappa or 0.0) * scale * (weight / mass + settings.floor) ** 2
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
