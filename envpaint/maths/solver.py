"""The inverse-lighting solve: light coefficients from painted colour constraints.

A painted vertex i gives one row T'_i (n,) of transfer at its paint-time view, a target
linear colour c_i (3,) and a falloff weight w_i. Two formulations (docs/solver.md):

``paper`` -- eq. 11 of Okabe et al. exactly:
    min_L sum_i (c_i - T'_i L)^2 + kappa |diag(W) L|^2,  kappa = 1e-4,
    W = sum_i W_i, with W_i = t'_i (diffuse) or 1 - t'_i (specular), t'_i = T'_i / max T'_i,
    and 0 for lights behind the surface. Unweighted rows. W vanishes for lights no stroke
    sees, so the system is singular there; we take the minimum-norm solution.

``prior`` (default) -- three changes, each a documented choice:
    1. L >= 0, a physical environment has no negative light;
    2. the regulariser pulls towards a prior environment L_p, not towards black, and has a
       floor ``delta`` so every light is regularised: lights no stroke can affect keep L_p;
    3. the data term is the falloff-weighted mean and the regulariser is scaled by the mean
       eigenvalue of the data term, so kappa is dimensionless and a stroke's strength does not
       depend on how many vertices it happens to cover:
    min_L  sum_i w_i (c_i - T'_i L)^2 / sum_i w_i
           + kappa s |diag(Wbar + delta) (L - L_p)|^2,   Wbar = sum_i w_i W_i / sum_i w_i.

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
DEFAULT_KAPPA: dict[str, float] = {"paper": 1e-4, "prior": 3e-2}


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
    """

    hessian: F64  # (1 or 3, n, n) sum w_i T_i^T T_i
    moment: F64  # (n, 3) sum w_i T_i^T c_i
    weight: F64  # (n,) sum w_i W_i
    mass: float  # sum w_i

    @classmethod
    def build(cls, rows: F64, targets: F64, falloff: F64, w_brush: F64, mode: Mode
              ) -> Contribution:
        """rows (m, n, 3), targets (m, 3), falloff (m,), w_brush (m, n)."""
        w = np.ones(len(rows)) if mode == "paper" else np.asarray(falloff, dtype=np.float64)
        grey = bool(np.array_equal(rows[..., 0], rows[..., 1])
                    and np.array_equal(rows[..., 0], rows[..., 2]))
        channels = [rows[..., 0]] if grey else [rows[..., c] for c in range(3)]
        hessian = np.stack([(r * w[:, None]).T @ r for r in channels])
        moment = np.einsum("mnc,m,mc->nc", rows, w, targets)
        return cls(hessian, moment, w @ w_brush, float(w.sum()))

    def __iadd__(self, other: Contribution) -> Contribution:
        self.hessian = self.hessian + other.hessian  # broadcasts (1, n, n) with (3, n, n)
        self.moment = self.moment + other.moment
        self.weight = self.weight + other.weight
        self.mass += other.mass
        return self


class LightingSolver:
    """Incremental normal equations over strokes, and the solve for RGB coefficients (n, 3)."""

    def __init__(self, n_lights: int, settings: SolverSettings | None = None) -> None:
        self.n = n_lights
        self.settings = settings or SolverSettings()
        self.prior = np.full((n_lights, 3), 0.0)
        self._parts: dict[Hashable, Contribution] = {}
        self._zeros: NDArray[np.bool_] | None = None
        self._total = self._empty()

    def _empty(self) -> Contribution:
        n = self.n
        return Contribution(np.zeros((1, n, n)), np.zeros((n, 3)), np.zeros(n), 0.0)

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

    def solve(self) -> F64:
        """Light coefficients (n, 3). With no strokes this is the prior (black in paper mode)."""
        t, s = self._total, self.settings
        if t.mass == 0:
            return np.zeros((self.n, 3)) if s.mode == "paper" else self.prior.copy()
        if s.mode == "paper":
            reg = float(s.kappa or 0.0) * t.weight**2
            return self._per_channel(t.hessian + np.diag(reg), t.moment,
                                     lambda a, b, _: _min_norm(a, b))
        h = t.hessian / t.mass
        scale = max(float(np.trace(h.mean(axis=0))) / self.n, 1e-30)
        kappa = float(s.kappa or 0.0)
        reg = kappa * scale * (t.weight / t.mass + s.floor) ** 2
        b = t.moment / t.mass + reg[:, None] * self.prior
        zeros = self._zeros  # the last solution's active set: a warm start for this one

        def bounded(a: F64, b: F64, channels: slice) -> F64:
            return solve_nonnegative(a, b, start=None if zeros is None else zeros[:, channels])

        x = self._per_channel(h + np.diag(reg), b, bounded)
        self._zeros = x <= 0
        return x

    @staticmethod
    def _per_channel(a: F64, b: F64, solve: Callable[[F64, F64, slice], F64]) -> F64:
        """One solve for all channels when a is shared (1, n, n), else one per channel."""
        if len(a) == 1:
            return solve(a[0], b, slice(0, 3))
        return np.concatenate([solve(a[c], b[:, c : c + 1], slice(c, c + 1)) for c in range(3)],
                              axis=1)


def _min_norm(a: F64, b: F64) -> F64:
    return scipy.linalg.lstsq(a, b, cond=1e-12, lapack_driver="gelsy")[0]
