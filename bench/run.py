"""envpaint's benchmarks: ``python bench/run.py [--quick] [--write [PATH]] [--json PATH]``.

Prints the machine and a markdown table; ``--write`` also writes the document (by default
docs/benchmarks.md) and its plots (docs/bench/*.png). Every figure is the median of repeated
``time.perf_counter`` runs, and every comparison a ratio of figures from the same run.
See bench/README.md for what each row measures.
"""

from __future__ import annotations

import argparse
import json
import pickle
import sys
import tempfile
import time
import traceback
from collections.abc import Callable
from pathlib import Path

import numpy as np

# Measure the checkout this file lives in, whatever `pip install -e` currently points at.
ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

# ruff: noqa: E402
from bench import base, browser, output, peer, precompute, refine, report, solve, tables
from bench.common import Results, log, machine_facts
from envpaint.design import Design
from envpaint.materials.brdf import GGX
from envpaint.precompute.cache import ArrayCache
from envpaint.scene import default_scene

SECTIONS = ("limits", "precompute", "tables", "solve", "stroke", "refine", "rotation",
            "forward", "export", "base", "composite", "peer")
# tables: the precompute's breakdown already times the one table quick mode uses;
# base: 4k and 8k exports (tests/base/test_bench_base.py runs it small); refine: the first
# fine glossy table is built in a fresh cache (16 s)
QUICK_SKIPS = {"tables", "base", "refine"}
DEFAULT_DOC = ROOT / "docs" / "benchmarks.md"


def run(quick: bool, only: set[str], tmp: Path) -> Results:
    results = Results()
    results.mark_load("start")
    cache = ArrayCache(tmp / "cache")
    fast = 7 if quick else 15  # repeats of fast things
    rng = np.random.default_rng(0)
    timings: dict[str, float] = {}
    results.extra["section_seconds"] = timings

    def section(name: str) -> bool:
        if name not in only:
            return False
        log(f"== {name}")
        timings[name] = time.perf_counter()
        return True

    def done(name: str) -> None:
        timings[name] = time.perf_counter() - timings[name]
        results.mark_load(f"after {name}")

    def guarded(name: str, fn: Callable[[], object]) -> None:
        """Run one section; a failure becomes a row saying so, and the run goes on."""
        if not section(name):
            return
        try:
            fn()
        except Exception as exc:  # reported in the table and on stderr
            traceback.print_exc()
            results.skip(name, f"{name} section", f"failed: {type(exc).__name__}: {exc}")
        done(name)

    guarded("limits", lambda: output.run_limits(results, fast))
    guarded("precompute", lambda: precompute.run_precompute(results, quick))
    guarded("tables", lambda: tables.run_tables(results, quick))

    designs: dict[int, Design] = {}
    sizes = {162} if only & {"solve", "stroke", "rotation", "forward", "export", "base",
                             "composite"} else set()
    if not quick:
        sizes |= {642} if only & {"solve", "stroke", "rotation", "forward"} else set()
        sizes |= {2562} if "solve" in only else set()
    for n in sorted(sizes):
        log(f"precomputing the {n}-light design (default_scene, cached in {tmp})")
        designs[n] = Design(default_scene(), basis_size=n, cache=cache)
    guarded("solve", lambda: solve.run_solve(results, designs, (100, 1000, 10_000)))

    def strokes() -> None:
        for n in (162,) if quick else (162, 642):
            solve.run_stroke(results, designs[n], fast, 0.010 if n == 162 else 0.050, rng)

    def rotation() -> None:
        solve.run_rotation(results, designs[162], 3 * fast, 2 if quick else 5, 0.002, rng)
        if not quick:
            solve.run_rotation(results, designs[642], fast, 0, None, rng)

    def forward() -> None:
        for n, d in designs.items():
            if n <= 642:
                output.run_forward(results, d, "Lambert bunny", fast)
        glossy = Design(default_scene(GGX(alpha=0.3, kind="metal")), basis_size=162,
                        cache=cache)
        glossy.add_stroke(solve.new_strokes(glossy, rng, 1)[0])
        output.run_forward(results, glossy, "GGX(0.3) metal bunny", 1 if quick else 5)
        output.glossy_split(results, glossy)
        # SwiftShader takes ~25 s for one glossy frame: a few of those, none in quick mode
        browser.run_browser(results, [("Lambert bunny", designs[162], 5 if quick else 30)]
                            + ([] if quick else [("GGX(0.3) metal bunny", glossy, 3)]))

    guarded("stroke", strokes)
    guarded("refine", lambda: refine.run_refine(results, cache, fast, ArrayCache(tmp / "fresh"),
                                                rng))
    guarded("rotation", rotation)
    guarded("forward", forward)
    guarded("export", lambda: output.run_export(results, designs[162], tmp, (1024, 2048)
                                                if quick else (1024, 2048, 4096),
                                                2 if quick else 5))
    guarded("base", lambda: base.run_base(results, designs[162], tmp, quick=quick, rng=rng))
    guarded("composite", lambda: output.run_composite(
        results, designs[162], ((480, 320),) if quick else ((960, 540), (1920, 1080)),
        2 if quick else 3))
    guarded("peer", lambda: peer.run_peer(results, peer.QUICK if quick else peer.FULL, cache))
    return results


def merge(results: Results, again: Results, facts: dict[str, str],
          facts2: dict[str, str]) -> None:
    """Replace the sections ``again`` measured, and say so among the machine facts."""
    redone = {r.section for r in again.rows}
    results.rows = [r for r in results.rows if r.section not in redone] + again.rows
    results.loads += [(f"second run {label}", load) for label, load in again.loads]
    results.extra.setdefault("section_seconds", {}).update(
        {k: v for k, v in again.extra.get("section_seconds", {}).items() if k in redone})
    facts["second run"] = (f"section(s) {', '.join(s for s in SECTIONS if s in redone)} "
                           f"measured again on {facts2['date']} (envpaint {facts2['envpaint']})")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="CI mode: small scenes and sweeps, few repeats and iterations")
    ap.add_argument("--write", nargs="?", const=str(DEFAULT_DOC), metavar="PATH",
                    help="write the document and its plots (default docs/benchmarks.md; plots "
                         "go to bench/ beside it)")
    ap.add_argument("--json", metavar="PATH", help="write every row and sample as JSON")
    ap.add_argument("--raw", metavar="PATH", help="also pickle the raw results (for --from-raw)")
    ap.add_argument("--from-raw", metavar="PATH",
                    help="write the document from a --raw pickle instead of measuring")
    ap.add_argument("--merge-raw", metavar="PATH", action="append", default=[],
                    help="with --from-raw: take the sections measured in this later --raw "
                         "pickle from it instead")
    ap.add_argument("--only", metavar="SECTIONS",
                    help=f"comma-separated subset of {','.join(SECTIONS)}")
    args = ap.parse_args(argv)
    only = set(args.only.split(",")) if args.only else \
        set(SECTIONS) - (QUICK_SKIPS if args.quick else set())
    if only - set(SECTIONS):
        ap.error(f"unknown sections: {', '.join(sorted(only - set(SECTIONS)))}")
    if args.from_raw:
        with open(args.from_raw, "rb") as f:
            facts, mode, elapsed, results = pickle.load(f)
        for extra in args.merge_raw:
            with open(extra, "rb") as f:
                facts2, _, _, again = pickle.load(f)
            merge(results, again, facts, facts2)
    else:
        facts = machine_facts()
        for k, v in facts.items():
            print(f"- {k}: {v}", flush=True)
        start = time.perf_counter()
        with tempfile.TemporaryDirectory(prefix="envpaint-bench-") as tmp:
            results = run(args.quick, only, Path(tmp))
        elapsed = time.perf_counter() - start
        mode = "quick" if args.quick else "full"
        if args.raw:
            with open(args.raw, "wb") as f:
                pickle.dump((facts, mode, elapsed, results), f)
    doc = Path(args.write) if args.write else None
    plots = report.plots(results, doc.parent / "bench") if doc else {}
    text = report.markdown(results, facts, mode, elapsed, plots, doc)
    print()
    print(text)
    if doc:
        doc.parent.mkdir(parents=True, exist_ok=True)
        doc.write_text(text)
        log(f"wrote {doc} and {len(plots)} plots")
    if args.json:
        payload = {"mode": mode, "facts": facts, "elapsed": elapsed, "loads": results.loads,
                   "rows": [r.as_json() for r in results.rows],
                   "extra": report.jsonable(results.extra)}
        Path(args.json).write_text(json.dumps(payload, indent=1, allow_nan=True))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
