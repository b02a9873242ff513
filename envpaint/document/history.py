"""The edit history of a document: exact snapshots, an undo position, a length limit."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from envpaint.project import Project

F64 = NDArray[np.float64]
HISTORY_LIMIT = 200


@dataclass(frozen=True)
class Snapshot:
    """One undo entry: the project and its exact solved lights (unrotated) and prior, so
    that returning to it is bit-identical (the solver's warm start would leave round-off)."""

    project: Project
    coefficients: F64
    prior: F64
    fine: Any = None  # the design's refined lights (RefinedSolution), if any


class EditHistory:
    """Snapshots with a position: ``record`` drops the redo branch, the oldest beyond
    ``limit`` are forgotten."""

    def __init__(self, first: Snapshot, limit: int = HISTORY_LIMIT) -> None:
        self.entries = [first]
        self.pos = 0
        self.limit = limit

    @property
    def current(self) -> Snapshot:
        return self.entries[self.pos]

    @property
    def can_undo(self) -> bool:
        return self.pos > 0

    @property
    def can_redo(self) -> bool:
        return self.pos < len(self.entries) - 1

    def at(self, by: int) -> Snapshot:
        return self.entries[self.pos + by]

    def record(self, snap: Snapshot) -> None:
        self.entries = [*self.entries[: self.pos + 1], snap][-self.limit:]
        self.pos = len(self.entries) - 1

    def state(self) -> tuple[list[Snapshot], int]:
        return list(self.entries), self.pos

    def restore(self, state: tuple[list[Snapshot], int]) -> None:
        self.entries, self.pos = list(state[0]), state[1]
