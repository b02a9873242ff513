"""Shared fixtures: one precomputed default scene per session, cached in a temp folder."""

from __future__ import annotations

import numpy as np
import pytest

from envpaint.design import Design
from envpaint.materials.brdf import GGX
from envpaint.precompute.cache import ArrayCache
from envpaint.scene import default_scene

EYE = np.array([0.0, 1.2, 3.2])


@pytest.fixture(scope="session")
def cache(tmp_path_factory) -> ArrayCache:
    return ArrayCache(tmp_path_factory.mktemp("cache"))


@pytest.fixture(scope="session")
def lambert_transfer(cache):
    return Design(default_scene(), cache=cache).transfer


@pytest.fixture(scope="session")
def glossy_transfer(cache):
    return Design(default_scene(GGX(alpha=0.3, kind="metal")), cache=cache).transfer


@pytest.fixture
def lambert_design(lambert_transfer) -> Design:
    return Design(lambert_transfer.scene, transfer=lambert_transfer)


@pytest.fixture
def glossy_design(glossy_transfer) -> Design:
    return Design(glossy_transfer.scene, transfer=glossy_transfer)
