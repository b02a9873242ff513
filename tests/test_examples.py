"""Every script in examples/ runs as a user runs it (``python examples/X.py OUT_DIR``),
writes what its docstring promises, and the colours it reports as painted are met."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from envpaint.io.images import load_image

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
WRITES = {  # script: the files it must write, each a finite, non-negative, non-black image
    "paint_and_export.py": ["env.exr", "env.hdr", "preview.png"],
    "hdri_paint_render.py": ["sky.hdr", "before.png", "after.png", "env.exr"],
    "composite_photo.py": ["plate.png", "composite.png", "composite.exr", "env.exr"],
}


def test_every_example_is_tested():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(WRITES)


@pytest.mark.parametrize("script", sorted(WRITES))
def test_example_runs(script, tmp_path, cache):
    out = tmp_path / "out"
    env = dict(os.environ, ENVPAINT_CACHE=str(cache.root))  # tests/conftest.py's
    result = subprocess.run([sys.executable, str(EXAMPLES / script), str(out)], cwd=tmp_path,
                            capture_output=True, text=True, timeout=300, env=env)
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in out.iterdir() if p.suffix != ".ply" and p.suffix != ".json") \
        == sorted(WRITES[script])
    for name in WRITES[script]:
        image = load_image(out / name)
        assert np.isfinite(image).all() and image.min() >= 0 and image.mean() > 0.01, name
    for line in result.stdout.splitlines():  # "NAME: ... painted [r g b], lit [r g b]"
        if m := PAINTED.search(line):
            painted, lit = (np.array(g.split(), float) for g in m.groups())
            assert np.abs(lit - painted).max() < 0.05 * painted.max(), line


PAINTED = re.compile(r"painted \[([^\]]*)\], lit \[([^\]]*)\]")
