"""A pytest plugin: under ENVPAINT_REQUIRE_REFERENCE=1 (set by ./run test, so by CI) a Mitsuba
reference test that skips is a failure, so a missing Mitsuba or libLLVM cannot pass silently.

Reference tests are those under tests/reference, those marked ``reference``, and any test
whose skip reason names Mitsuba, Dr.Jit or LLVM (``pytest.importorskip("mitsuba")``).
Loaded from pyproject.toml's addopts (``-p tests.require``).
"""

from __future__ import annotations

import os

import pytest

FLAG = "ENVPAINT_REQUIRE_REFERENCE"
WORDS = ("mitsuba", "drjit", "llvm", "blender")


def _reason(longrepr: object) -> str:
    if isinstance(longrepr, tuple) and len(longrepr) == 3:
        return str(longrepr[2])
    return str(longrepr)


def _is_reference(nodeid: str, reason: str, marked: bool) -> bool:
    return marked or nodeid.startswith("tests/reference/") or any(
        w in reason.lower() for w in WORDS)


def _fail(report: pytest.CollectReport | pytest.TestReport, reason: str) -> None:
    report.outcome = "failed"
    report.longrepr = (f"{report.nodeid}: a reference test was skipped under {FLAG}=1 "
                       f"({reason})")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "reference: compares against Mitsuba 3; may not skip "
                            f"under {FLAG}=1")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]):
    outcome = yield
    report = outcome.get_result()
    if report.skipped and os.environ.get(FLAG) and not hasattr(report, "wasxfail"):
        reason = _reason(report.longrepr)
        marked = item.get_closest_marker("reference") is not None
        if _is_reference(item.nodeid, reason, marked):
            _fail(report, reason)


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector: pytest.Collector):
    outcome = yield
    report = outcome.get_result()
    if report.skipped and os.environ.get(FLAG):
        reason = _reason(report.longrepr)
        if _is_reference(report.nodeid, reason, False):
            _fail(report, reason)
