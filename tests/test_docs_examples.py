"""Every example in docs/*.md runs.

The convention: an example is a fenced block whose info string is ``<language> example``
(GitHub still highlights it by the first word):

- ``python example``: run with ``exec`` in a fresh namespace;
- ``sh example``: each line that is not blank or a comment is an ``envpaint ...`` command,
  run as ``python -m envpaint.cli --quiet ...``, which must exit 0;
- ``json example``: a whole project file, which ``parse_project`` must accept.

Every example runs in its own empty folder holding ``design.json`` (a small project: a
ball on a ground, with ``"composite"`` settings whose plate is ``photo.jpg``) and
``photo.jpg`` (480 x 320). ``ENVPAINT_CACHE`` is the session's cache (tests/conftest.py),
so the default scene is precomputed once for these and the other tests. A ``python``
block that is not marked as an example fails the test: show Python that cannot run as an
indented block instead.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"
FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```$", re.M | re.S)


@dataclass(frozen=True)
class Block:
    doc: str
    line: int
    language: str
    example: bool
    code: str

    @property
    def name(self) -> str:
        return f"{self.doc}:{self.line}"


def _blocks() -> list[Block]:
    out = []
    for path in sorted(DOCS.glob("*.md")):
        text = path.read_text(encoding="utf-8")
        for m in FENCE.finditer(text):
            words = m.group(1).split()
            out.append(Block(path.name, text.count("\n", 0, m.start()) + 1,
                             words[0] if words else "", words[1:] == ["example"], m.group(2)))
    return out


BLOCKS = _blocks()
EXAMPLES = [b for b in BLOCKS if b.example]


@pytest.fixture
def sandbox(tmp_path, cache, monkeypatch) -> Path:
    """The folder an example runs in: design.json and photo.jpg, and the session's cache."""
    import numpy as np
    from PIL import Image

    from tests.composite.conftest import gradient_plate, write_small_project

    write_small_project(tmp_path, {"plate": "photo.jpg", "antialias": 1})
    (tmp_path / "project.json").rename(tmp_path / "design.json")
    srgb = np.round(255 * np.clip(gradient_plate(480, 320), 0, 1) ** (1 / 2.2))
    Image.fromarray(srgb.astype(np.uint8)).save(tmp_path / "photo.jpg", quality=90)
    monkeypatch.setenv("ENVPAINT_CACHE", str(cache.root))  # tests/conftest.py's, shared
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_the_docs_have_examples_and_every_python_block_is_one():
    assert len(EXAMPLES) >= 6, [b.name for b in EXAMPLES]
    assert {b.doc for b in EXAMPLES} >= {"api.md", "compositing.md", "materials.md",
                                         "project-format.md"}
    unmarked = [b.name for b in BLOCKS if b.language == "python" and not b.example]
    assert not unmarked, f"python blocks not marked 'python example': {unmarked}"
    assert all(b.language in ("python", "sh", "json") for b in EXAMPLES)


@pytest.mark.parametrize("block", EXAMPLES, ids=[b.name for b in EXAMPLES])
def test_example_runs(block: Block, sandbox: Path):
    if block.language == "python":
        code = compile(block.code, f"docs/{block.name}", "exec")
        exec(code, {"__name__": f"docs_example_{block.doc}"})
    elif block.language == "json":
        from envpaint.project import parse_project

        parse_project(block.code, source=f"docs/{block.name}")
    else:
        for line in block.code.splitlines():
            if not line.strip() or line.lstrip().startswith("#"):
                continue
            words = shlex.split(line, comments=True)
            assert words[0] == "envpaint", f"docs/{block.name}: not an envpaint command: {line}"
            result = subprocess.run([sys.executable, "-m", "envpaint.cli", "--quiet",
                                     *words[1:]], capture_output=True, text=True,
                                    timeout=300, env=dict(os.environ))
            assert result.returncode == 0, f"docs/{block.name}: {line}\n{result.stderr}"
