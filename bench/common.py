"""What every benchmark section shares: timing, rows of the table, memory and machine facts."""

from __future__ import annotations

import datetime
import math
import os
import platform
import re
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

EYE = np.array([0.0, 1.2, 3.2])  # the eye of tests/reference and of every stroke here


def log(msg: str) -> None:
    print(f"[bench {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def times(fn: Callable[[], object], repeats: int, *, warmup: int = 0,
          setup: Callable[[], object] | None = None) -> list[float]:
    """Wall seconds of ``fn()`` for each of ``repeats`` runs (``setup`` is not timed)."""
    for _ in range(warmup):
        if setup:
            setup()
        fn()
    out = []
    for _ in range(repeats):
        if setup:
            setup()
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


def batched(fn: Callable[[], object], repeats: int, batch: int, *, warmup: int = 1
            ) -> list[float]:
    """Seconds per call, each sample the mean of ``batch`` calls (for sub-millisecond work)."""
    def many() -> None:
        for _ in range(batch):
            fn()
    return [t / batch for t in times(many, repeats, warmup=warmup)]


def med(xs: list[float]) -> float:
    return float(statistics.median(xs))


def fmt_s(s: float) -> str:
    if not math.isfinite(s):
        return str(s)
    if s >= 1:
        return f"{s:.2f} s"
    if s >= 1e-3:
        return f"{s * 1e3:.2f} ms"
    return f"{s * 1e6:.1f} µs"


@dataclass
class Row:
    """One line of the table. ``seconds`` holds every timed sample; the figure is their median.

    A row that could not be measured has no samples and says why in ``skipped``.
    """

    section: str
    what: str
    seconds: list[float] = field(default_factory=list)
    repeats: str = ""
    value: str = ""  # shown instead of the median when set (a rate, a ratio, an error)
    target_s: float | None = None
    notes: str = ""
    skipped: str = ""
    data: dict[str, Any] = field(default_factory=dict)  # figures for plots and tests

    @property
    def median(self) -> float:
        return med(self.seconds) if self.seconds else float("nan")

    @property
    def status(self) -> str:
        if self.skipped:
            return "not measured"
        if self.target_s is None or not self.seconds:
            return "info"
        return "PASS" if self.median <= self.target_s else "MISS"

    def shown(self) -> str:
        if self.skipped:
            return f"not measured: {self.skipped}"
        return self.value or fmt_s(self.median)

    def as_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["median"] = None if not self.seconds else self.median
        out["status"] = self.status
        return out


class Results:
    """The rows of one run, in the order they were measured, plus the sections' raw data."""

    def __init__(self) -> None:
        self.rows: list[Row] = []
        self.extra: dict[str, Any] = {}
        self.loads: list[tuple[str, tuple[float, float, float]]] = []

    def add(self, section: str, what: str, seconds: list[float] | None = None, *,
            repeats: int | str | None = None, **kw: Any) -> Row:
        seconds = list(seconds or [])
        rep = str(repeats if repeats is not None else len(seconds))
        row = Row(section, what, seconds, rep, **kw)
        self.rows.append(row)
        target = f" [{row.status}]" if row.target_s is not None else ""
        log(f"{section} | {what}: {row.shown()}{target} {row.notes}")
        return row

    def skip(self, section: str, what: str, reason: str, **kw: Any) -> Row:
        return self.add(section, what, skipped=reason, **kw)

    def mark_load(self, label: str) -> None:
        self.loads.append((label, os.getloadavg()))

    def section(self, name: str) -> list[Row]:
        return [r for r in self.rows if r.section == name]


# -- memory ----------------------------------------------------------------------------------
def _status_kib(field_name: str) -> int | None:
    try:
        text = Path("/proc/self/status").read_text()
    except OSError:
        return None
    m = re.search(rf"^{field_name}:\s+(\d+)\s+kB", text, re.M)
    return int(m.group(1)) if m else None


class PeakMemory:
    """Peak resident memory of this process during a block, above what it held at the start.

    Linux resets the high-water mark (VmHWM) when "5" is written to /proc/self/clear_refs,
    so each block sees its own peak, native allocations (Embree's BVH) included.
    """

    def __enter__(self) -> PeakMemory:
        self.ok = _status_kib("VmHWM") is not None
        try:
            Path("/proc/self/clear_refs").write_text("5")
        except OSError:
            self.ok = False
        self.start = _status_kib("VmRSS") or 0
        self.peak_bytes = float("nan")
        return self

    def __exit__(self, *exc: object) -> None:
        hwm = _status_kib("VmHWM")
        if self.ok and hwm is not None:
            self.peak_bytes = float(max(hwm - self.start, 0) * 1024)


# -- the machine ----------------------------------------------------------------------------
def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "?"


def machine_facts() -> dict[str, str]:
    import scipy
    import trimesh

    import envpaint

    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else "?"
    mem = _meminfo_gib()
    facts = {
        "cpu": f"{cpu_model()}; os.cpu_count()={os.cpu_count()}, usable {usable}",
        "memory": f"{mem:.1f} GiB" if mem else "?",
        "os": f"{platform.system()} {platform.release()} ({platform.machine()})",
        "python": f"{platform.python_version()}, numpy {np.__version__}, "
                  f"scipy {scipy.__version__}, trimesh {trimesh.__version__}",
        "envpaint": f"{Path(envpaint.__file__).parent} ({git_revision()})",
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
    }
    try:
        import mitsuba

        facts["mitsuba"] = str(mitsuba.__version__)
    except ImportError:
        facts["mitsuba"] = "not installed"
    return facts


def _meminfo_gib() -> float | None:
    try:
        m = re.search(r"MemTotal:\s+(\d+)", Path("/proc/meminfo").read_text())
    except OSError:
        return None
    return int(m.group(1)) / 2**20 if m else None


def git_revision() -> str:
    import subprocess

    root = Path(__file__).resolve().parent.parent
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, timeout=10, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return "no git"
    return out.stdout.strip() or "no git"
