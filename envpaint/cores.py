"""How many threads envpaint's own thread pools use: the cores this process may run on."""

from __future__ import annotations

import os


def default_threads() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
