"""The fixed layer shaded with some of base/shading.py's switches set, for the gates that
show what each part is for: the design's cached shadings are dropped before and after."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import pytest

from envpaint.base import shading
from envpaint.design import Design


@contextmanager
def switched(design: Design, monkeypatch: pytest.MonkeyPatch, **switches: bool
             ) -> Iterator[None]:
    """Within the block, ``shading.NAME = value`` for each switch (undone after)."""
    for name, value in switches.items():
        assert hasattr(shading, name), f"base/shading.py has no switch {name}"
        monkeypatch.setattr(shading, name, value)
    design._fixed.clear()
    try:
        yield
    finally:
        monkeypatch.undo()
        design._fixed.clear()
