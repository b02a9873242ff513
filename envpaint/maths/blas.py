"""One BLAS thread for small dense algebra.

OpenBLAS's threads cost more than they save on the 162-642 square systems of the solve
(a 162 x 162 Cholesky measured 0.6 ms with two threads, 0.2 ms with one), and where
envpaint parallelises itself (precompute, export) BLAS threads on top only contend.
The controller is built once: entering ``single_threaded()`` then costs ~30 us.
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from functools import lru_cache
from typing import Any

from threadpoolctl import ThreadpoolController


@lru_cache(maxsize=1)
def _controller() -> ThreadpoolController:
    return ThreadpoolController()


def single_threaded() -> AbstractContextManager[Any]:
    """A context in which every BLAS library runs on one thread."""
    return _controller().limit(limits=1, user_api="blas")
