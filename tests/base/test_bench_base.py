"""bench/base.py's rows, run small (the full 4k and 8k rows run in `bench/run.py` only)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from bench.base import run_base
from bench.common import Results
from envpaint.design import Design
from envpaint.scene import default_scene


@pytest.mark.slow  # ~30 s: two loads, exports and releases on the whole bunny
def test_base_rows_are_measured(cache, tmp_path: Path) -> None:
    results = Results()
    shared = Design(default_scene(ground_resolution=11), samples=64, cache=cache)
    run_base(results, shared, tmp_path, quick=True, rng=np.random.default_rng(0))
    rows = results.section("base")
    assert [r.data["part"] for r in rows] == ["load", "export", "lobes", "release"]
    for r in rows:
        assert r.seconds and all(math.isfinite(s) and s > 0 for s in r.seconds), r
        assert math.isnan(r.data["peak_bytes"]) or r.data["peak_bytes"] >= 0, r
    export = next(r for r in rows if r.data["part"] == "export")
    assert export.data["width"] == 1024 and (tmp_path / "base-export.exr").stat().st_size > 0
