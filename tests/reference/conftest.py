"""Fixtures shared by the Mitsuba 3 reference tests."""

from __future__ import annotations

import numpy as np
import pytest

from envpaint.precompute.cache import ArrayCache


@pytest.fixture(scope="session")
def variant() -> str:
    mi = pytest.importorskip("mitsuba")
    from tests.reference import mitsuba_scene as ms

    name = ms.set_variant()
    print(f"\n[mitsuba] {mi.__version__} variant {name}")
    return name


@pytest.fixture(scope="session")
def vectorised(variant: str) -> None:
    from tests.reference import mitsuba_scene as ms

    if not ms.is_vectorised():
        pytest.skip(f"{variant}: hundreds of vertices x 8192 samples need the llvm variant "
                    "to run in minutes")


@pytest.fixture(scope="session")
def ref_cache(tmp_path_factory: pytest.TempPathFactory) -> ArrayCache:
    return ArrayCache(tmp_path_factory.mktemp("reference-cache"))


@pytest.fixture(scope="session")
def lights() -> np.ndarray:
    """The random non-negative lights every reference comparison uses (162 lights)."""
    return np.random.default_rng(2024).uniform(0.0, 1.0, (162, 3))
