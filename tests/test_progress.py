"""The precompute's progress tells the truth: a cache hit says "cached", and the rate is
the ray casting's (the clock starts before the first chunk, not at the first report)."""

from __future__ import annotations

import re
import time

import trimesh

from envpaint.materials.brdf import Lambert
from envpaint.maths.srbf import SRBFBasis
from envpaint.precompute.cache import ArrayCache
from envpaint.precompute.pipeline import precompute
from envpaint.precompute.progress import progress_bar
from envpaint.scene import Scene, SceneObject

RATE = re.compile(r"([\d.]+)([kMG]?) vertices/s")


def _small_scene() -> Scene:
    ball = trimesh.creation.icosphere(subdivisions=2)
    return Scene((SceneObject.from_mesh("ball", ball, Lambert((0.5, 0.5, 0.5))),))


def test_precompute_reports_its_start_and_a_cache_hit_alone(tmp_path):
    scene, basis, cache = _small_scene(), SRBFBasis.icosahedral(42), ArrayCache(tmp_path)
    n = scene.n_vertices
    work: list[tuple[int, int]] = []
    precompute(scene, basis, samples=32, cache=cache, progress=lambda d, t: work.append((d, t)))
    assert work[0] == (0, n) and work[-1] == (n, n) and len(work) >= 2
    hit: list[tuple[int, int]] = []
    precompute(scene, basis, samples=32, cache=cache, progress=lambda d, t: hit.append((d, t)))
    assert hit == [(n, n)]


def test_a_cache_hit_says_cached_and_shows_no_rate(capsys):
    bar = progress_bar("precompute")
    assert bar is not None
    bar(39595, 39595)
    err = capsys.readouterr().err
    assert err == "precompute: cached (39,595 vertices)\n"


def test_the_rate_counts_the_work_from_its_start(capsys):
    bar = progress_bar("precompute")
    assert bar is not None
    bar(0, 1000)
    time.sleep(0.3)
    bar(500, 1000)
    bar(1000, 1000)
    err = capsys.readouterr().err
    assert "cached" not in err
    rates = [float(x) * {"": 1, "k": 1e3, "M": 1e6, "G": 1e9}[k] for x, k in RATE.findall(err)]
    assert rates and max(rates) < 500 / 0.3 * 1.5, err  # at most ~1.7 k/s, never 4.9 G/s


def test_a_fraction_bar_shows_no_rate(capsys):
    bar = progress_bar("precompute", unit=None)
    assert bar is not None
    bar(0, 1000)
    time.sleep(0.15)
    bar(1000, 1000)
    err = capsys.readouterr().err
    assert "/s" not in err and "%" in err


def test_disabled_is_none():
    assert progress_bar(enabled=False) is None
