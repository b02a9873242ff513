"""The server is the top layer: nothing in the engine imports it (the CLI starts it), and it
imports exactly the engine modules docs/architecture.md lists."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ENGINE = ROOT / "envpaint"


def _imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and not node.level:
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
    return {m for m in out if m == "envpaint" or m.startswith("envpaint.")}


def documented_server_imports() -> set[str]:
    text = (ROOT / "docs" / "architecture.md").read_text()
    block = text.split("<!-- server-imports -->")[1].split("<!-- /server-imports -->")[0]
    return set(re.findall(r"`(envpaint\.[a-z_.]+)`", block))


def test_the_server_imports_the_engine_modules_the_architecture_lists():
    used = set()
    for path in (ENGINE / "server").glob("*.py"):
        used |= {m for m in _imports(path) if not m.startswith("envpaint.server")}
    assert used == documented_server_imports()


def test_nothing_below_the_server_imports_it():
    for path in ENGINE.rglob("*.py"):
        if path.is_relative_to(ENGINE / "server") or path == ENGINE / "cli.py":
            continue
        below = {m for m in _imports(path) if m.startswith("envpaint.server")}
        assert not below, f"{path.relative_to(ROOT)} imports {sorted(below)}"
