"""The benchmark command's quick mode runs and its output is complete and sane.

One run of ``python bench/run.py --quick --write DOC --json JSON`` in a subprocess (a fresh
process, as a user runs it); the checks read what it wrote. No timing is asserted beyond
"finite and positive": the machine is shared.
"""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from PIL import Image

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    out = tmp_path_factory.mktemp("bench")
    doc, data = out / "benchmarks.md", out / "results.json"
    proc = subprocess.run([sys.executable, str(ROOT / "bench" / "run.py"), "--quick",
                           "--write", str(doc), "--json", str(data)],
                          capture_output=True, text=True, timeout=900, cwd=out, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return {"doc": doc, "text": doc.read_text(), "json": json.loads(data.read_text()),
            "stdout": proc.stdout}


def rows(run: dict[str, Any], section: str) -> list[dict[str, Any]]:
    return [r for r in run["json"]["rows"] if r["section"] == section]


def middle(xs: list[float]) -> float:
    """The median by its definition: the middle sample, or the mean of the middle two."""
    s, h = sorted(xs), len(xs) // 2
    return s[h] if len(xs) % 2 else (s[h - 1] + s[h]) / 2


@pytest.mark.parametrize("samples", [[3.0], [2.0, 1.0], [5.0, 1.0, 3.0], [4.0, 1.0, 3.0, 2.0],
                                     [1.0, 1.0, 9.0, 9.0]])
def test_row_median_of_odd_and_even_counts(samples: list[float]) -> None:
    from bench.common import Row

    row = Row("s", "w", seconds=samples)
    assert row.median == middle(samples) == row.as_json()["median"]


def test_every_section_and_expected_row_is_present(run: dict[str, Any]) -> None:
    sections = {r["section"] for r in run["json"]["rows"]}
    assert sections == {"limits", "precompute", "solve", "stroke", "rotation", "forward",
                        "export", "composite", "peer"}  # quick mode: no per-material tables
    pre = rows(run, "precompute")
    assert {r["data"].get("sweep") for r in pre} >= {"size", "samples", "bound"}
    parts = [r["data"]["part"] for r in pre if "part" in r["data"]]
    assert any(p.startswith("ray casting") for p in parts)
    assert any(p.startswith("chunk bookkeeping") for p in parts)
    assert any(p.startswith("glossy tables") for p in parts)
    solve = {(r["data"]["lights"], r["data"]["constraints"], r["data"]["mode"])
             for r in rows(run, "solve")}
    assert solve == {(162, m, mode) for m in (100, 1000, 10_000) for mode in ("paper", "prior")}
    assert {r["data"]["width"] for r in rows(run, "export")} == {1024, 2048}
    assert {(r["data"]["width"], r["data"]["antialias"]) for r in rows(run, "composite")} == {
        (480, 1), (480, 2)}
    what = [r["what"] for r in rows(run, "rotation")]
    assert any("drag.step" in w for w in what) and any("drag.run" in w for w in what)
    forward = [r["what"] for r in rows(run, "forward")]
    assert any("Lambert" in w for w in forward) and any("GGX" in w for w in forward)
    assert any("browser" in w for w in forward)


def test_medians_are_finite_and_positive(run: dict[str, Any]) -> None:
    for r in run["json"]["rows"]:
        if r["skipped"]:
            assert r["section"] == "forward" and "browser" in r["what"], r
            assert r["status"] == "not measured" and len(r["skipped"]) > 10
            continue
        if r["seconds"]:
            assert all(math.isfinite(s) and s > 0 for s in r["seconds"]), r
            assert r["median"] == pytest.approx(middle(r["seconds"]), rel=1e-12), r
        else:
            assert r["value"], r  # a derived figure (share, error, rate) instead of a time


def test_precompute_rows_count_the_rays_the_precompute_casts(run: dict[str, Any]) -> None:
    """About K rays per vertex: 2K Fibonacci directions, half above a vertex's horizon."""
    timed = [r["data"] for r in rows(run, "precompute") if "sweep" in r["data"]]
    assert {d["sweep"] for d in timed} >= {"size", "samples", "bound"}, timed
    for d in timed:  # every whole precompute and ray-casting row says how many rays it cast
        per_vertex = d["rays"] / d["vertices"]
        assert 0.95 * d["samples"] < per_vertex < 1.05 * d["samples"], d
    shares = [r["data"]["share"] for r in rows(run, "precompute") if "share" in r["data"]]
    assert all(0 <= s <= 1 for s in shares) and math.isclose(sum(shares), 1.0, abs_tol=1e-6)


def test_mitsuba_comparison_errors_are_finite(run: dict[str, Any]) -> None:
    peer = run["json"]["extra"].get("peer")
    if peer is None:
        skipped = [r for r in rows(run, "peer") if r["skipped"]]
        pytest.skip(skipped[0]["skipped"] if skipped else "no peer data")
    assert set(peer["materials"]) == {"Lambert 0.8", "GGX metal a=0.3"}
    for res in peer["materials"].values():
        for key in ("judge_floor", "oracle_envpaint", "oracle_mitsuba"):
            assert all(math.isfinite(v) for v in res[key].values()), key
        assert set(res["cases"]) == {"10", "100"}
        for case in res["cases"].values():
            ours, theirs = case["envpaint"]["scores"], case["mitsuba"]["final"]
            for scores in (ours, theirs):
                assert 0 < scores["target_rmse"] < 1 and 0 < scores["held_rmse"] < 1, scores
                assert math.isfinite(scores["target_psnr"]) and math.isfinite(
                    scores["held_psnr"])
            assert case["envpaint"]["bad_strokes"] == 0
            runs = case["mitsuba"]["runs"]
            assert runs and all(len(x["clock"]) == len(x["held_rmse"]) >= 2 for x in runs)
            assert all(b > a for x in runs for a, b in itertools.pairwise(x["clock"]))


def test_document_states_machine_date_load_and_links_its_plots(run: dict[str, Any]) -> None:
    text = run["text"]
    assert text.startswith("# envpaint benchmarks")
    for needle in ("## The machine", "- date: ", "- load average", "- cpu: ",
                   "## The three biggest costs", "## Target matching and the Mitsuba 3 peer",
                   "a few minutes", "24 h"):
        assert needle in text, needle
    costs = text.split("## The three biggest costs", 1)[1].split("\n## ", 1)[0]
    assert [line[:3] for line in costs.splitlines() if line[:2] in ("1.", "2.", "3.")] == \
        ["1. ", "2. ", "3. "]
    links = [line.split("](", 1)[1].rstrip(")") for line in text.splitlines()
             if line.startswith("![")]
    assert len(links) >= 4
    for link in links:
        path = run["doc"].parent / link
        with Image.open(path) as img:
            assert img.format == "PNG" and img.width > 300 and img.height > 150
    assert run["stdout"].rstrip().endswith(text.rstrip().splitlines()[-1])
