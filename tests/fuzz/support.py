"""What every fuzz case checks, and the byte mutations the fuzzers share.

A parser given any bytes must either return a valid result or raise the one envpaint
error type it documents, whose message is one line that starts with the file's name.
Nothing else may escape, each case must end within ``HANG_SECONDS`` (a SIGALRM stops a
hang in Python code) and must not raise the process's peak memory by more than
``MAX_CASE_BYTES`` (``getrusage``: cheap, so every case checks it). Cases that must not
even reserve memory (headers that declare huge sizes) use ``trace_memory=True``:
tracemalloc sees every numpy buffer, touched or not, but slows Python code tenfold.
"""

from __future__ import annotations

import contextlib
import datetime
import os
import resource
import signal
import struct
import threading
import tracemalloc
from collections import Counter
from collections.abc import Callable, Iterator
from typing import Any

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from envpaint.errors import InputError

PROFILE = os.environ.get("ENVPAINT_FUZZ_PROFILE", "ci")
if PROFILE not in ("ci", "deep"):
    raise RuntimeError(f"ENVPAINT_FUZZ_PROFILE must be 'ci' or 'deep', not {PROFILE!r}")
DEEP_FACTOR = 50  # the deep profile tries this many times the ci cases
HANG_SECONDS = 20.0
MAX_CASE_BYTES = 256 * 2**20

_SUPPRESS = [HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much,
             HealthCheck.function_scoped_fixture]
settings.register_profile(
    "envpaint-fuzz-ci", deadline=datetime.timedelta(seconds=5), derandomize=True,
    suppress_health_check=_SUPPRESS, print_blob=True)
settings.register_profile(
    "envpaint-fuzz-deep", deadline=datetime.timedelta(seconds=10),
    suppress_health_check=_SUPPRESS, print_blob=True)
_BASE = settings.get_profile(f"envpaint-fuzz-{PROFILE}")


def fuzz_settings(examples: int) -> settings:
    """Settings for a fuzz test: ``examples`` cases in the ci profile, 50 times more in deep."""
    n = examples * (DEEP_FACTOR if PROFILE == "deep" else 1)
    return settings(_BASE, max_examples=n)


class CaseCounter(Counter[str]):
    """Cases tried per parser, and how many of them parsed ("<parser> (parsed)"); the
    ``cases`` fixture reports them."""


class CaseTimeout(BaseException):
    """A case ran past HANG_SECONDS (a BaseException: parsers must not swallow it)."""


@contextlib.contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def on_alarm(signum: int, frame: object) -> None:
        raise CaseTimeout(f"the case ran for more than {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def check_case(parse: Callable[[], Any], error: type[InputError], source: str,
               counter: CaseCounter, parser: str, *,
               valid: Callable[[Any], None] | None = None,
               trace_memory: bool = False, max_bytes: int = MAX_CASE_BYTES) -> Any:
    """Run one case: ``parse()`` returns (checked by ``valid``) or raises ``error`` naming
    ``source`` in a one-line message. Returns the result, or the error raised."""
    counter[parser] += 1
    started = trace_memory and not tracemalloc.is_tracing()
    if started:
        tracemalloc.start()
    if trace_memory:
        tracemalloc.reset_peak()
        before = tracemalloc.get_traced_memory()[0]
    else:
        before = _peak_rss()
    try:
        with time_limit(HANG_SECONDS):
            result = parse()
    except error as exc:
        check_message(exc, source)
        return exc
    finally:
        grew = tracemalloc.get_traced_memory()[1] - before if trace_memory else (
            _peak_rss() - before)
        if started:
            tracemalloc.stop()
        assert grew <= max_bytes, f"{parser}: the case allocated {grew / 2**20:.0f} MiB"
    if valid is not None:
        valid(result)
    counter[f"{parser} (parsed)"] += 1
    return result


def _peak_rss() -> int:
    """The process's peak resident memory so far, in bytes (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def check_message(exc: InputError, source: str) -> None:
    text = str(exc)
    assert exc.source == source, f"the error does not name the file: {text!r}"
    assert text.startswith(f"{source}: "), text
    assert "\n" not in text and "\r" not in text, f"not one line: {text!r}"
    assert len(text) <= 500, f"too long ({len(text)} characters): {text[:200]!r}..."


# --- byte mutations ----------------------------------------------------------------------

INTERESTING_INTS = (0, 1, -1, 2, 127, 128, 255, 256, 0x7FFF, 0x8000, 0xFFFF, 0x10000,
                    2**31 - 1, -(2**31), 2**32 - 1, 10**9)
_INT_BYTES = st.sampled_from([struct.pack("<I", v & 0xFFFFFFFF) for v in INTERESTING_INTS]
                             + [struct.pack(">I", v & 0xFFFFFFFF) for v in INTERESTING_INTS])

Edit = tuple[str, int, bytes]
edits = st.lists(st.tuples(
    st.sampled_from(["flip", "set", "insert", "delete", "truncate", "int", "repeat"]),
    st.integers(0, 2**31), st.binary(min_size=1, max_size=16) | _INT_BYTES,
), min_size=1, max_size=6)


def mutate(data: bytes, changes: list[Edit], *, focus: int | None = None) -> bytes:
    """Apply edits to ``data``; positions wrap around the length, or around the first
    ``focus`` bytes (a header) when given."""
    buf = bytearray(data)
    for kind, where, payload in changes:
        span = min(len(buf), focus) if focus else len(buf)
        pos = where % span if span else 0
        if kind == "flip" and buf:
            buf[pos] ^= 1 << (where % 8)
        elif kind == "set":
            buf[pos:pos + 1] = payload[:1]
        elif kind == "insert":
            buf[pos:pos] = payload
        elif kind == "delete":
            del buf[pos:pos + 1 + where % 64]
        elif kind == "truncate":
            del buf[pos:]
        elif kind == "int":
            buf[pos:pos + 4] = payload[:4].ljust(4, b"\0")
        elif kind == "repeat":
            buf[pos:pos] = bytes(buf[pos:pos + 1 + where % 32]) * (1 + where % 5)
    return bytes(buf)
