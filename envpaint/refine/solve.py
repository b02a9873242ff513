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
(``index``), so a stroke's rows never need recomputing, only extending.

One more stroke is cheap (docs/solver.md, "Refinement"):
- the blocks are running sums over the index (``_Totals``): a stroke adds its own X^T X
  over the columns its rows reach (a metal's fine rows are zero away from its mirror
  directions), and a new lobe adds one column per stroke; removing subtracts;
- the solve is a primal-dual active-set method (Hintermueller, Ito and Kunisch 2002) on the
  joint system, warm-started from the last solution's free lights: each step factors only
  the free block (the coarse lights and the lit fine ones), never the whole system.
"""

from __future__ import annotations

import threading
from collections.abc import Hashable
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.linalg.lapack
from numpy.typing import NDArray

from envpaint.maths.qp import solve_nonnegative
from envpaint.maths.solver import LightingSolver
from envpaint.precompute.cache import ArrayCache
from envpaint.precompute.raycast import RayCaster
from envpaint.refine.blocks import weighted_rows
from envpaint.refine.lobes import FineLevel, asked_lobes, material_width, refinable, scene_level
from envpaint.refine.rows import FineTransfer
from envpaint.refine.totals import Totals, is_grey, nonzero_columns
from envpaint.scene import Scene
from envpaint.transfer import SceneTransfer

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
B = NDArray[np.bool_]
#: active-set steps before the dense fallback
MAX_STEPS = 40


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
    fine: F64  # (m, >= known, 3) rows of index positions [0, known) where ``have``, else 0
    have: B  # (known,) positions whose rows were computed (the active ones, when asked)
    counted: B | None = None  # (<= known,) positions in the totals; None: not in them
    # weighted rows (blocks.py) of the coarse columns and of the counted fine positions
    # whose rows are not all zero (``reached``; fine_w has room for more columns after
    # those), the values, whether every row is grey, and
    # the hessian diagonal and brush weight added at each counted position (0 elsewhere)
    coarse_w: F64 | None = None
    fine_w: F64 | None = None
    values: F64 | None = None
    reached: I64 | None = None
    grey: bool = True
    trace: F64 | None = None
    weight: F64 | None = None
    peak: F64 | None = None  # (m,) each vertex's largest fine row over the lobes asked

    @property
    def known(self) -> int:
        return len(self.have)


@dataclass(frozen=True)
class RefinedSolution:
    """coarse (n, 3) lights on the basis; fine (e, 3) lights on the unrotated axes centres
    (e, 3) of sharpness ``sharpness``; positions (e,) their places in the index."""

    coarse: F64
    fine: F64
    centres: F64
    sharpness: float
    positions: I64 = field(default_factory=lambda: np.zeros(0, np.int64))


class Refinement:
    """The fine lobes the strokes asked for, every stroke's fine rows, and the joint solve."""

    def __init__(self, scene: Scene, caster: RayCaster, coarse_sharpness: float, *,
                 cache: ArrayCache | None = None, level: FineLevel | None = None,
                 coarse: SceneTransfer | None = None, n: int | None = None) -> None:
        self.scene, self.coarse_sharpness = scene, coarse_sharpness
        self.level = level or scene_level(scene, coarse_sharpness)
        self.transfer = (FineTransfer(scene, caster, self.level.sharpness, cache=cache,
                                      coarse=coarse)
                         if self.level is not None else None)
        self.index = np.zeros(0, np.int64)  # fine-level centre ids, in the order asked
        self._strokes: dict[Hashable, _Stroke] = {}
        self._totals: Totals | None = None if n is None else Totals(n)
        # warm start: per channel, the last free coarse lights and fine positions
        self._free: dict[int, B] = {}
        self._coarse_free: dict[int, B] = {}
        #: the last solve was the coarse one alone: a fine table was still being built
        self.waiting = False
        self._warmer: threading.Thread | None = None

    # -- strokes ------------------------------------------------------------------------
    def add(self, key: Hashable, *, ids: I64, falloff: F64, eye: F64, brush: str,
            coarse_rows: F64, targets: F64, strength: float = 1.0, locked: bool = False,
            rotation: F64 | None = None) -> None:
        """Register (or replace) a stroke with the coarse rows (m, n, 3) and targets (m, 3)
        its coarse Contribution was built from; rotation (3, 3) its paint-time R."""
        if self.level is None or self.transfer is None:
            return
        self.remove(key)
        ids = np.asarray(ids, dtype=np.int64)
        if len(ids) == 0:
            return
        rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
        asks = np.zeros(0, np.int64)
        width = self._width(ids, brush)
        if width is not None:
            wanted = asked_lobes(self.level, self.scene, ids, eye, width, rot)
            known = np.isin(wanted, self.index)
            self.index = np.concatenate([self.index, wanted[~known]])
            where = {int(c): i for i, c in enumerate(self.index)}
            asks = np.array([where[int(c)] for c in wanted], dtype=np.int64)
        coarse = np.asarray(coarse_rows, np.float64)
        self._strokes[key] = _Stroke(
            ids, np.asarray(eye, np.float64), rot, brush, coarse,
            np.broadcast_to(np.asarray(targets, np.float64), (len(ids), 3)),
            np.asarray(falloff, np.float64), float(strength), bool(locked), asks,
            np.zeros((len(ids), 0, 3)), np.zeros(0, bool))

    def remove(self, key: Hashable) -> None:
        stroke = self._strokes.pop(key, None)
        if stroke is not None and stroke.counted is not None and self._totals is not None:
            self._count(stroke, sign=-1.0)

    def clear(self) -> None:
        self._strokes.clear()
        if self._totals is not None:
            self._totals = Totals(self._totals.n)

    @property
    def keys(self) -> list[Hashable]:
        return list(self._strokes)

    def warm(self) -> None:
        """Build (or read from the cache) the fine glossy tables of every glossy material
        (a stroke's rows look them up on every glossy object it covers, sharp or not)."""
        if self.transfer is None or self.level is None:
            return
        for o in self.scene.objects:
            if o.material.glossy:
                self.transfer.table(o.material)

    def warm_in_background(self) -> threading.Thread:
        """``warm`` on a daemon thread (started once; the same thread after)."""
        if self._warmer is None:
            self._warmer = threading.Thread(target=self.warm, daemon=True, name="fine-tables")
            self._warmer.start()
        return self._warmer

    @property
    def ready(self) -> bool:
        """Every glossy material's fine table is built (a solve need not wait)."""
        return self.transfer is None or all(
            self.transfer.has_table(o.material) for o in self.scene.objects
            if o.material.glossy)

    def share(self, key: Hashable, solution: RefinedSolution) -> F64:
        """The fine lights' part (3,) of stroke ``key``'s colour: its falloff-weighted mean
        fine row over the solution's positions times the fine lights."""
        s = self._strokes.get(key)
        if s is None or len(solution.positions) == 0:
            return np.zeros(3)
        if s.known <= int(solution.positions.max()) or not s.have[solution.positions].all():
            self._extend_all()
        mean = np.einsum("mec,m->ec", s.fine[:, solution.positions], s.falloff)
        return np.einsum("ec,ec->c", mean, solution.fine) / float(s.falloff.sum())

    def _width(self, ids: I64, brush: str) -> float | None:
        """The narrowest refinable material width among the stroke's objects, or None."""
        objects = [self.scene.objects[int(k)] for k in np.unique(self.scene.vertex_object[ids])]
        widths = [w for o in objects if refinable(o.material, brush, self.coarse_sharpness)
                  and (w := material_width(o.material)) is not None]
        return min(widths) if widths else None

    def _extend_all(self) -> None:
        """Rows of every stroke for the active index positions it has not computed: one
        ray batch per (eye, rotation, positions) group. Inactive positions (asked only by
        strokes since removed) wait until a stroke asks for them again, so one more stroke
        pays for the lobes in use, not for every lobe ever asked."""
        wanted = np.zeros(len(self.index), bool)
        wanted[self.active] = True
        groups: dict[tuple[bytes, bytes, bytes], list[_Stroke]] = {}
        for st in self._strokes.values():
            if st.fine.shape[1] < len(self.index):  # room for twice as many, zeros
                room = max(len(self.index), 2 * st.fine.shape[1])
                fine = np.zeros((len(st.ids), room, 3))
                fine[:, : st.known] = st.fine[:, : st.known]
                st.fine = fine
            if st.known < len(self.index):
                st.have = np.concatenate([st.have, np.zeros(len(self.index) - st.known, bool)])
            need = wanted & ~st.have
            if need.any():
                key = (st.eye.tobytes(), st.rotation.tobytes(), np.packbits(need).tobytes())
                groups.setdefault(key, []).append(st)
        for group in groups.values():
            first = group[0]
            new = np.flatnonzero(wanted & ~first.have)
            rows = self._rows(np.concatenate([g.ids for g in group]), first.eye,
                              first.rotation, new)
            bounds = np.cumsum([0] + [len(g.ids) for g in group])
            for g, a, b in zip(group, bounds[:-1], bounds[1:], strict=True):
                g.fine[:, new] = rows[a:b]
                g.have[new] = True

    def _rows(self, ids: I64, eye: F64, rotation: F64, positions: I64) -> F64:
        assert self.level is not None and self.transfer is not None
        axes = self.level.centres[self.index[positions]] @ rotation.T  # R xi, world
        return self.transfer.rows(ids, eye, axes)

    def _brush_weight(self, s: _Stroke, positions: I64, rows: F64) -> F64:
        """Strength x falloff-weighted mean brush weight (len(positions),) of fine lobes:
        the paper's W_i with t = row / the vertex's peak over the lobes the stroke asked for
        (fixed once, so a stroke's weights do not change as other strokes add lobes)."""
        assert self.level is not None
        if len(positions) == 0:
            return np.zeros(0)
        if s.peak is None:
            asked = s.fine[:, s.asks].mean(axis=2)
            s.peak = asked.max(axis=1) if asked.size else np.zeros(len(s.ids))
        axes = self.level.centres[self.index[positions]] @ s.rotation.T
        front = (self.scene.normals[s.ids] @ axes.T) > 0
        peak = s.peak[:, None]
        t = np.clip(np.divide(rows.mean(axis=2), peak, out=np.zeros(front.shape),
                              where=peak > 0), 0.0, 1.0)
        w = np.where(front, t if s.brush == "diffuse" else 1.0 - t, 0.0)
        return s.strength * (s.falloff @ w) / float(s.falloff.sum())

    def _count(self, s: _Stroke, sign: float = 1.0) -> None:
        """Adds the stroke's computed fine positions not yet counted to the totals (sign -1:
        takes every counted one out, as it was added). Weighted rows are separable by
        columns (blocks.py), so only the new columns are weighted; the counted ones are
        kept, over the positions their rows reach only."""
        assert self._totals is not None
        if sign < 0:
            if s.coarse_w is not None and s.counted is not None and s.counted.any():
                assert s.fine_w is not None and s.reached is not None and s.values is not None
                assert s.trace is not None and s.weight is not None
                self._totals.add(s.coarse_w, s.fine_w[:, :0], np.zeros(0, np.int64),
                                 s.fine_w[:, : len(s.reached)], s.reached, s.values, -1.0,
                                 grey=s.grey)
                at = np.flatnonzero(s.counted)
                self._totals.add_diagonal(at, s.trace[at], s.weight[at], -1.0)
            s.counted, s.coarse_w, s.fine_w, s.values, s.reached = None, None, None, None, None
            return
        if s.coarse_w is None or s.counted is None:
            x = weighted_rows(s.coarse, s.targets, s.falloff, strength=s.strength,
                              locked=s.locked)
            s.coarse_w, s.values, s.grey = x.rows, x.values, is_grey(x.rows)
            s.fine_w, s.reached = x.rows[:, :0], np.zeros(0, np.int64)
            s.counted, s.trace, s.weight = np.zeros(0, bool), np.zeros(0), np.zeros(0)
        assert s.fine_w is not None and s.reached is not None and s.values is not None
        assert s.trace is not None and s.weight is not None
        if len(s.counted) < s.known:
            grow = s.known - len(s.counted)
            s.counted = np.concatenate([s.counted, np.zeros(grow, bool)])
            s.trace = np.concatenate([s.trace, np.zeros(grow)])
            s.weight = np.concatenate([s.weight, np.zeros(grow)])
        positions = np.flatnonzero(s.have & ~s.counted)
        if len(positions) == 0:
            return
        rows = s.fine[:, positions]
        x = weighted_rows(rows, s.targets, s.falloff, strength=s.strength, locked=s.locked)
        keep = nonzero_columns(x.rows)
        new, at = x.rows[:, keep], positions[keep]
        s.grey = s.grey and is_grey(new)
        have = len(s.reached)
        run = int(positions[-1]) - int(positions[0]) + 1 == len(positions)
        self._totals.add(s.coarse_w, s.fine_w[:, :have], s.reached,  # a run kept whole
                         x.rows if run else new, positions if run else at, s.values,
                         grey=s.grey)
        weight = self._brush_weight(s, positions, rows)
        self._totals.add_diagonal(positions, x.trace, weight)
        s.trace[positions], s.weight[positions] = x.trace, weight
        if s.fine_w.shape[1] < have + len(at):  # room for twice as many
            room = np.zeros((len(new), max(have + len(at), 2 * s.fine_w.shape[1]), 3))
            room[:, :have] = s.fine_w[:, :have]
            s.fine_w = room
        s.fine_w[:, have : have + len(at)] = new
        s.reached = np.concatenate([s.reached, at])
        s.counted[positions] = True

    def _sync(self, n: int) -> Totals:
        self._extend_all()
        if self._totals is None or self._totals.n != n:
            self._totals = Totals(n)
            for st in self._strokes.values():
                st.counted, st.coarse_w, st.fine_w, st.reached = None, None, None, None
        for st in self._strokes.values():
            self._count(st)
        return self._totals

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

    def _parts(self, solver: LightingSolver) -> tuple[F64, F64, _Joint] | None:
        """The coarse system, and the joint one over the active fine lobes (None: none)."""
        active = self.active
        if len(active) == 0 or solver.settings.mode != "prior" or not solver.keys:
            return None
        totals = self._sync(solver.n)
        mass = sum(solver.part(k).mass for k in solver.keys)
        if mass <= 0:
            return None
        a, b = solver.system()
        return a, b, _Joint(a, b, totals, active, mass, solver)

    def system(self, solver: LightingSolver) -> tuple[F64, F64, I64]:
        """The joint normal equations, dense (a (C, n + e, n + e), b (n + e, 3)), over the
        coarse lights and the active fine lobes (their index positions, (e,), last)."""
        parts = self._parts(solver)
        if parts is None:
            a, b = solver.system()
            return a, b, np.zeros(0, np.int64)
        joint = parts[2]
        every = np.arange(joint.size)
        return (np.stack([joint.block(c, every, every) for c in range(joint.channels)]),
                joint.rhs, joint.active)

    def solve(self, solver: LightingSolver, *, wait: bool = True) -> RefinedSolution:
        """L (n, 3) and L_f (e, 3) >= 0. With no active fine lobe (or in paper mode, which
        has no fine terms) this is solver.solve() and no fine lights. ``wait`` False: while a
        fine table is still being built (on the warm-up thread, started here if need be)
        it is solver.solve() too, and ``waiting`` says so; solve again once ``ready``."""
        sharpness = self.level.sharpness if self.level is not None else 0.0
        self.waiting = not wait and len(self.active) > 0 and not self.ready
        if self.waiting:
            self.warm_in_background()
            return RefinedSolution(solver.solve(), np.zeros((0, 3)), np.zeros((0, 3)),
                                   sharpness)
        parts = self._parts(solver)
        if parts is None:
            return RefinedSolution(solver.solve(), np.zeros((0, 3)), np.zeros((0, 3)),
                                   sharpness)
        joint = parts[2]
        n, out = solver.n, np.zeros((joint.size, 3))
        for c in range(3):
            same = joint.channels == 1 and c and np.array_equal(joint.rhs[:, c],
                                                                   joint.rhs[:, c - 1])
            if same:  # a grey system and a grey target: the last channel's solution
                out[:, c] = out[:, c - 1]
                self._free[c] = self._free[c - 1]
                self._coarse_free[c] = self._coarse_free[c - 1]
                continue
            last = self._free.get(c, np.ones(0, bool))  # new lobes start at zero
            last = np.concatenate([last, np.zeros(len(self.index) - len(last), bool)])
            fine = last[joint.active]
            coarse = self._coarse_free.get(c)
            if coarse is None or len(coarse) != n:
                coarse = np.ones(n, bool)
            out[:, c] = joint.solve(c, np.concatenate([coarse, fine]))
            self._coarse_free[c] = out[:n, c] > 0
            store = np.zeros(len(self.index), bool)
            store[joint.active] = out[n:, c] > 0
            self._free[c] = store
        return RefinedSolution(out[:n], out[n:], self.centres(joint.active), sharpness,
                               joint.active)


class _Joint:
    """The joint system over [coarse (n), active fine (e)] read from the coarse system and
    the totals, block by block."""

    def __init__(self, a: F64, b: F64, totals: Totals, active: I64, mass: float,
                 solver: LightingSolver) -> None:
        self.a, self.totals, self.active, self.mass = a, totals, active, mass
        self.n, e = solver.n, len(active)
        self.size = self.n + e
        self.channels = max(len(a), totals.channels)
        settings = solver.settings
        # fine lobes no stroke's rows reach (hidden, behind) keep a floor from the coarse scale
        floor = 1e-6 * float(np.mean([np.mean(np.diag(x)) for x in a]))
        scale = max(float(np.sum(totals.trace[active])) / (mass * e), floor, 1e-30)
        reg = float(settings.kappa or 0.0) * scale * (totals.weight[active] / mass
                                                      + settings.floor) ** 2
        self.reg = np.maximum(reg, 1e-12 * scale)
        self.rhs = np.concatenate([b, totals.moment[active] / mass])
        self._dense: dict[int, F64] = {}
        self.steps = 0

    def block(self, channel: int, rows: I64, cols: I64) -> F64:
        """A[rows, cols] of one channel (joint indices: coarse first, then active fine)."""
        n, t = self.n, self.totals
        a, ct = self.a[min(channel, len(self.a) - 1)], min(channel, t.channels - 1)
        rc, rf = rows[rows < n], self.active[rows[rows >= n] - n]
        cc, cf = cols[cols < n], self.active[cols[cols >= n] - n]
        out = np.empty((len(rows), len(cols)))
        r0, c0 = len(rc), len(cc)  # rows and cols are ascending: coarse first
        square = np.array_equal(rows, cols)  # the solve's case: one gather per block
        out[:r0, :c0] = _gather(a, rc, cc)
        out[:r0, c0:] = _gather(t.cross[ct], rc, cf)
        out[:r0, c0:] *= 1.0 / self.mass
        out[r0:, :c0] = (out[:r0, c0:].T if square
                         else _gather(t.cross[ct], cc, rf).T * (1.0 / self.mass))
        out[r0:, c0:] = _gather(t.gram[ct], rf, cf)
        out[r0:, c0:] *= 1.0 / self.mass
        diag = np.flatnonzero(np.isin(cols[c0:], rows[r0:]))
        if len(diag):  # the fine regulariser on the shared fine indices
            at = cols[c0:][diag]
            out[r0 + np.searchsorted(rows[r0:], at), c0 + diag] += self.reg[at - n]
        return out

    def solve(self, channel: int, free: B) -> F64:
        """x (n + e,) >= 0 of one channel: primal-dual active set from the free set ``free``,
        over the coarse lights and the fine lobes some stroke's rows reach (the others have
        no data, only their regulariser, and stay 0); the dense non-negative solve if it
        does not settle. Each step reads only the free block and the rows of the rest."""
        b = self.rhs[:, channel]
        live = np.concatenate([np.ones(self.n, bool), self.totals.trace[self.active] > 0])
        free = free & live
        every = np.arange(self.size)
        tol = 1e-12 * max(float(np.abs(b).max()), 1e-300)
        # the live part of the matrix once: each step then reads a block of it
        at = every[live]
        a = self.block(channel, at, at)
        where = np.full(self.size, -1)
        where[at] = np.arange(len(at))
        for step in range(MAX_STEPS):
            f, i = every[free], every[live & ~free]
            x = np.zeros(self.size)
            if len(f):  # LAPACK's Cholesky solve (scipy's solve adds a condition estimate)
                block = _gather(a, where[f], where[f])
                _, x[f], info = scipy.linalg.lapack.dposv(block.T, b[f], overwrite_a=True)
                if info:
                    break
            new = free & (x > 0)
            if len(i):  # the duals: one product with the live matrix (x is 0 off f)
                new[i] = (a @ x[at])[where[i]] - b[i] < -tol
            if np.array_equal(new, free) and x.min() >= 0:
                self.steps += step + 1
                return x
            free = new
        self.steps += MAX_STEPS
        return solve_nonnegative(self.dense(channel), b[:, None])[:, 0]

    def dense(self, channel: int) -> F64:
        """The whole matrix of one channel (kept: the three channels often share it)."""
        key = min(channel, self.channels - 1)
        if key not in self._dense:
            every = np.arange(self.size)
            self._dense[key] = self.block(key, every, every)
        return self._dense[key]


def _gather(m: F64, rows: I64, cols: I64) -> F64:
    """m[np.ix_(rows, cols)], by two takes (twice as fast on a large m)."""
    return np.take(np.take(m, rows, axis=0), cols, axis=1)
