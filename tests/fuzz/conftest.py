"""Fuzz profiles and the per-parser case counts.

``ENVPAINT_FUZZ_PROFILE=ci`` (the default) keeps the whole fuzz suite within about a
minute on two cores; ``deep`` tries many more cases per parser, for a run done once in a
while and reported. Each fuzz test records the cases it tried (``fuzz_cases`` user
properties, which pytest-xdist carries to the controller); the totals are printed at the
end of the run and, with ``ENVPAINT_FUZZ_REPORT=<file>``, written there as JSON.
"""

from __future__ import annotations

import json
import os
from collections import Counter

import pytest

from tests.fuzz.support import CaseCounter


@pytest.fixture
def cases(request: pytest.FixtureRequest):
    """A CaseCounter for the test; its totals go into the test's report."""
    counter = CaseCounter()
    yield counter
    for parser, n in counter.items():
        request.node.user_properties.append(("fuzz_cases", (parser, n)))


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:  # type: ignore[no-untyped-def]
    totals: Counter[str] = Counter()
    for reports in terminalreporter.stats.values():
        for report in reports:
            if getattr(report, "when", None) != "teardown":
                continue
            for key, value in getattr(report, "user_properties", ()):
                if key == "fuzz_cases":
                    parser, n = value
                    totals[parser] += n
    if not totals:
        return
    profile = os.environ.get("ENVPAINT_FUZZ_PROFILE", "ci")
    terminalreporter.section(f"fuzz cases tried per parser (profile {profile})")
    for parser, n in sorted(totals.items()):
        terminalreporter.write_line(f"{parser:>12}: {n:,}")
    terminalreporter.write_line(f"{'total':>12}: {sum(totals.values()):,}")
    report = os.environ.get("ENVPAINT_FUZZ_REPORT")
    if report:
        with open(report, "w", encoding="utf-8") as fh:
            json.dump({"profile": profile, "cases": dict(sorted(totals.items()))}, fh, indent=2)
