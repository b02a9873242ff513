"""The inverse-lighting solve: light coefficients from painted colour constraints.

A painted vertex i gives one row T'_i (n,) of transfer at its paint-time view, a target
linear colour c_i (3,) and a falloff weight w_i. Two formulations (docs/solver.md):

``paper`` -- eq. 11 of Okabe et al. exactly:
    min_L sum_i (c_i - T'_i L)^2 + kappa |diag(W) L|^2,  kappa = 1e-4,
    W = sum_i W_i, with W_i = t'_i (diffuse) or 1 - t'_i (specular), t'_i = T'_i / max T'_i,
    and 0 for lights behind the surface. Unweighted rows. W vanishes for lights no stroke
    sees, so the system is singular there; we take the minimum-norm solution.

``prior`` (default) -- four changes, each a documented choice:
    1. L >= 0, a physical environment has no negative light;
    2. the regulariser pulls towards a prior environment L_p, not towards black, and has a
       floor ``delta`` so every light is regularised: lights no stroke can affect keep L_p;
    3. each stroke k is one term of its own, weighted by its ``strength`` s_k and normalised
       by its falloff mass, so its pull does not depend on how many vertices it covers;
    4. a stroke asks for its colour: the falloff-weighted mean of the rendered colour over
       its vertices, Tbar_k L, is to be c_k. How flat the colour is across the stroke (real
       shading never is) counts ``FLATNESS`` as much. Per stroke (falloff w_i, mass M_k):
           E_k = |c_k - Tbar_k L|^2 + beta sum_i w_i |(T'_i - Tbar_k) L|^2 / M_k;
       beta = 1 would be the falloff-weighted mean of the per-vertex errors. A ``locked``
       stroke's mean term is weighted ``LOCK`` times, so it is met wherever the other terms
       allow it at all.
    min_L  sum_k s_k E_k / sum_k s_k + kappa s |diag(Wbar + delta) (L - L_p)|^2,
    Wbar = sum_k s_k (sum_i w_i W_i / M_k) / sum_k s_k, with s the data term's mean eigenvalue
    (locks left out), so kappa is dimensionless.

Unknowns after the n lobes (``LightingSolver.extra``: placed lights whose radiance is
solved, lights/matching.py) are columns like the lobes' with brush weight 0, regularised
towards their ``extra`` prior by ``EXTRA`` times the floor's weight: the strokes decide them
before the lobes leave their prior, and one no stroke sees keeps its prior. They are left
out of the data's scale s.

Each stroke's contribution to the normal equations is kept, so adding a stroke costs only
its own rows and deleting or editing one never accumulates round-off.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from envpaint.maths.qp import solve_nonnegative

F64 = NDArray[np.float64]
Brush = Literal["diffuse", "specular"]
Mode = Literal["prior", "paper"]
BRUSHES: tuple[Brush, ...] = ("diffuse", "specular")
MODES: tuple[Mode, ...] = ("prior", "paper")
DEFAULT_KAPPA: dict[str, float] = {"paper": 1e-4, "prior": 1e-2}
#: prior mode: weight of a stroke's flatness (spread of the colour over its vertices)
#: relative to its mean colour; 1 would be the per-vertex errors' mean (docs/solver.md)
FLATNESS = 0.3
#: prior mode: a locked stroke's mean-colour term counts this many times
LOCK = 1e3
#: prior mode: the extra unknowns' regulariser relative to a lobe's floor (module docstring)
EXTRA = 1e-3


@dataclass(frozen=True)
class SolverSettings:
    mode: Mode = "prior"
    #: eq. 10's kappa; None takes the mode's default (the paper's 1e-4, ours 3e-2, which is
    #: relative to the data's scale)
    kappa: float | None = None
    #: regulariser floor of the prior mode, relative to the brush weight's range [0, 1]
    floor: float = 0.2

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"solver mode must be one of {MODES}, got {self.mode!r}")
        if self.kappa is None:
            object.__setattr__(self, "kappa", DEFAULT_KAPPA[self.mode])
        if not (float(self.kappa or 0.0) >= 0 and self.floor >= 0):
            raise ValueError("solver kappa and floor must be >= 0")


def brush_weights(rows: F64, front: NDArray[np.bool_], brush: Brush) -> F64:
    """The paper's per-vertex regulariser weights W_i (m, n) from transfer rows (m, n, 3).

    front : (m, n) True where light j is in front of vertex i's surface (n . xi_j > 0).
    The channels' rows are averaged first, so the weight is one per light.
    """
    rows = rows.mean(axis=2)
    peak = rows.max(axis=1, keepdims=True)
    t = np.divide(rows, peak, out=np.zeros_like(rows), where=peak > 0)
    w = t if brush == "diffuse" else 1.0 - t
    return np.where(front, w, 0.0)


@dataclass
class Contribution:
    """One stroke's share of the normal equations (mode-specific sums).

    hessian is (1, n, n) when the rows are the same in every channel (grey materials), so
    the three channels share one matrix and one factorisation, and (3, n, n) otherwise.
    In paper mode the sums are the unweighted ones of eq. 11; in prior mode they are the
    stroke's normalised term E_k times its strength (module docstring).
    """

    hessian: F64  # (1 or 3, n, n)
    moment: F64  # (n, 3)
    weight: F64  # (n,) the brush weights' sum (paper) or strength x falloff-weighted mean
    mass: float  # the vertex count (paper) or the strength (prior)
    mean_row: F64  # (n, 3) falloff-weighted mean transfer row Tbar: the stroke's colour is Tbar.L
    target: F64  # (3,) falloff-weighted mean target colour
    trace: float = 0.0  # trace of the data term's mean hessian, locks left out (prior)

    @classmethod
    def build(cls, rows: F64, targets: F64, falloff: F64, w_brush: F64, mode: Mode, *,
              strength: float = 1.0, locked: bool = False, extra: int = 0) -> Contribution:
        """rows (m, n, 3), targets (m, 3), falloff (m,), w_brush (m, n).

        strength and locked act in prior mode only; paper mode is eq. 11 as printed.
        ``extra``: the last columns that are not lobes, left out of the trace.
        """
        falloff = np.asarray(falloff, dtype=np.float64)
        mass = float(falloff.sum())
        mean_row = np.einsum("mnc,m->nc", rows, falloff) / mass
        target = falloff @ targets / mass
        grey = bool(np.array_equal(rows[..., 0], rows[..., 1])
                    and np.array_equal(rows[..., 0], rows[..., 2]))
        channels = [0] if grey else [0, 1, 2]
        if mode == "paper":
            hessian = np.stack([rows[..., c].T @ rows[..., c] for c in channels])
            moment = np.einsum("mnc,mc->nc", rows, targets)
            return cls(hessian, moment, w_brush.sum(axis=0), float(len(rows)), mean_row, target)
        # s [beta sum_i w_i T_i T_i^T / M + (lock - beta) Tbar Tbar^T], and the same for the
        # moment: the flatness term is beta (sum_i w_i T_i T_i^T / M - Tbar Tbar^T)
        w = falloff * (FLATNESS / mass)
        mean_weight = (LOCK if locked else 1.0) - FLATNESS
        hessian = np.stack([(rows[..., c] * w[:, None]).T @ rows[..., c]
                            + mean_weight * np.outer(mean_row[:, c], mean_row[:, c])
                            for c in channels])
        moment = np.einsum("mnc,m,mc->nc", rows, w, targets) + mean_weight * mean_row * target
        # trace of the unlocked hessian, averaged over channels
        lobes = rows.shape[1] - extra
        trace = float(np.einsum("mnc,m->", rows[:, :lobes] ** 2, w) / 3
                      + (1.0 - FLATNESS) * np.sum(mean_row[:lobes] ** 2) / 3)
        strength = float(strength)
        return cls(strength * hessian, strength * moment,
                   strength * (falloff @ w_brush) / mass, strength, mean_row, target,
                   strength * trace)

    def __iadd__(self, other: Contribution) -> Contribution:
        self.hessian = self.hessian + other.hessian  # broadcasts (1, n, n) with (3, n, n)
        self.moment = self.moment + other.moment
        self.weight = self.weight + other.weight
        self.mass += other.mass
        self.trace += other.trace
        return self


class LightingSolver:
    """Incremental normal equations over strokes, and the solve for RGB coefficients (n, 3)."""

    def __init__(self, n_lights: int, settings: SolverSettings | None = None) -> None:
        self.n = n_lights
        self.settings = settings or SolverSettings()
        self.prior = np.full((n_lights, 3), 0.0)
        #: priors (e, 3) of the unknowns after the lobes (module docstring); set it before
        #: adding parts with e extra columns
        self.extra = np.zeros((0, 3))
        self._parts: dict[Hashable, Contribution] = {}
        self._zeros: NDArray[np.bool_] | None = None
        self._total = self._empty()

    @property
    def size(self) -> int:
        """The unknowns: the n lobes, then the extra ones."""
        return self.n + len(self.extra)

    def _priors(self) -> F64:
        return np.vstack([self.prior, self.extra]) if len(self.extra) else self.prior

    def _empty(self) -> Contribution:
        n = self.size
        return Contribution(np.zeros((1, n, n)), np.zeros((n, 3)), np.zeros(n), 0.0,
                            np.zeros((n, 3)), np.zeros(3))

    def part(self, key: Hashable) -> Contribution:
        return self._parts[key]

    @property
    def keys(self) -> list[Hashable]:
        return list(self._parts)

    def add(self, key: Hashable, part: Contribution) -> None:
        """Add (or replace) the contribution stored under ``key``."""
        if key in self._parts:
            self.remove(key)
        self._parts[key] = part
        self._total += part

    def remove(self, key: Hashable) -> None:
        del self._parts[key]
        total = self._empty()
        for p in self._parts.values():
            total += p
        self._total = total

    def clear(self) -> None:
        self._parts.clear()
        self._total = self._empty()

    def system(self) -> tuple[F64, F64]:
        """The prior mode's normal equations (a (1 or 3, n, n), b (n, 3)): the solution is
        the minimiser of 1/2 L^T a L - b^T L over L >= 0, channel by channel."""
        t, s = self._total, self.settings
        h = t.hessian / t.mass
        scale = max(t.trace / (t.mass * self.n), 1e-30)
        reg = float(s.kappa or 0.0) * scale * (t.weight / t.mass + s.floor) ** 2
        reg[self.n :] *= EXTRA
        return h + np.diag(reg), t.moment / t.mass + reg[:, None] * self._priors()

    def solve(self) -> F64:
        """Light coefficients (n, 3), then the extra unknowns (e, 3). With no strokes this is
        the prior (black in paper mode)."""
        t, s = self._total, self.settings
        if t.mass == 0:
            return np.zeros((self.size, 3)) if s.mode == "paper" else self._priors().copy()
        if s.mode == "paper":
            reg = float(s.kappa or 0.0) * t.weight**2
            return self._per_channel(t.hessian + np.diag(reg), t.moment,
                                     lambda a, b, _: _min_norm(a, b))
        a, b = self.system()
        zeros = self._zeros  # the last solution's active set: a warm start for this one
        if zeros is not None and len(zeros) != self.size:
            zeros = None

        def bounded(a: F64, b: F64, channels: slice) -> F64:
            return solve_nonnegative(a, b, start=None if zeros is None else zeros[:, channels])

        x = self._per_channel(a, b, bounded)
        self._zeros = x <= 0
        return x

    def influence(self, x: F64) -> tuple[list[Hashable], F64]:
        """What each term does to each stroke's colour at the solution x (size, 3): (keys, E)
        with E (K + 1, K, 3). E[b, a] is how much stroke a's mean colour Tbar_a.x would
        drop if stroke b's term were taken out, the rest (the active set, the normalisation)
        kept: with A the system matrix on the free lights F (x > 0), H_b and m_b b's share
        of it and of the right-hand side, and g_b = m_b - H_b x its pull,

            x - x_without_b = (A - H_b)^-1 g_b   (exact, since (A - H_b) x_without_b = r - m_b).

        Row K is the regulariser's pull g_R = R (L_p - x) (paper: -R x) through A^-1: it
        cannot be taken out (without it the system is singular), so this is how far its pull
        moves the colour. One factorisation per stroke and distinct free set (docs/solver.md).
        """
        keys = list(self._parts)
        parts = [self._parts[k] for k in keys]
        t, s = self._total, self.settings
        out = np.zeros((len(keys) + 1, len(keys), 3))
        if not keys or t.mass == 0:
            return keys, out
        if s.mode == "paper":
            a, norm, prior = t.hessian + np.diag(float(s.kappa or 0.0) * t.weight**2), 1.0, 0 * x
        else:
            (a, _), norm, prior = self.system(), t.mass, self._priors()
        reg = np.diag(a[0]) - np.diag(t.hessian[0]) / norm
        rows = np.stack([p.mean_row for p in parts])  # (K, n, 3)
        solve = _min_norm if s.mode == "paper" else _spd_solve
        for c in range(3):
            free = x[:, c] > 0
            if not free.any():
                continue
            ff = np.ix_(free, free)
            a_free = a[min(c, len(a) - 1)][ff]
            rows_free = rows[:, free, c]
            for b, p in enumerate(parts):
                h = p.hessian[min(c, len(p.hessian) - 1)]
                pull = (p.moment[:, c] - h @ x[:, c])[free] / norm
                out[b, :, c] = rows_free @ solve(a_free - h[ff] / norm, pull[:, None])[:, 0]
            pull = (reg * (prior[:, c] - x[:, c]))[free]
            out[-1, :, c] = rows_free @ solve(a_free, pull[:, None])[:, 0]
        return keys, out

    @staticmethod
    def _per_channel(a: F64, b: F64, solve: Callable[[F64, F64, slice], F64]) -> F64:
        """One solve for all channels when a is shared (1, n, n), else one per channel."""
        if len(a) == 1:
            return solve(a[0], b, slice(0, 3))
        return np.concatenate([solve(a[c], b[:, c : c + 1], slice(c, c + 1)) for c in range(3)],
                              axis=1)


def _spd_solve(a: F64, b: F64) -> F64:
    """a is positive definite up to round-off; fall back to least squares if it is not."""
    try:
        return scipy.linalg.solve(a, b, assume_a="pos")
    except np.linalg.LinAlgError:
        return _min_norm(a, b)


def _min_norm(a: F64, b: F64) -> F64:
    return scipy.linalg.lstsq(a, b, cond=1e-12, lapack_driver="gelsy")[0]
