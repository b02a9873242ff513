"""Make the virtualenv that runs Blender as a Python module (the PyPI ``bpy`` wheel), apart
from envpaint's own (bpy pins its own numpy), from locks/blender.txt.

    python3.11 integrations/blender/bpy_venv.py [VENV]
        # default: $ENVPAINT_BLENDER_VENV, else .venv-blender in the repository

Prints the venv's python. Does nothing when the venv is newer than the lock. websocket-client
is pinned there for the extension's bundled wheel (build_extension.py) and not installed: the
add-on must work with its own. bpy 4.5 is built for Python 3.11 only: the venv is made with
``$ENVPAINT_BLENDER_PYTHON``, else ``python3.11`` on the PATH.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LOCK = ROOT / "locks" / "blender.txt"
DEFAULT_VENV = Path(os.environ.get("ENVPAINT_BLENDER_VENV") or ROOT / ".venv-blender")
STAMP = ".envpaint-bpy"


def locked(name: str) -> str:
    """The version locks/blender.txt pins for ``name``."""
    for line in LOCK.read_text().splitlines():
        if line.lower().startswith(name.lower() + "=="):
            return line.split("==", 1)[1].strip()
    raise SystemExit(f"error: {LOCK}: no pin for {name}")


def interpreter() -> str | None:
    named = os.environ.get("ENVPAINT_BLENDER_PYTHON")
    if named:
        return named
    if sys.version_info[:2] == (3, 11):
        return sys.executable
    return shutil.which("python3.11")


def ensure(venv: Path = DEFAULT_VENV) -> Path:
    """The venv's python, after installing the lock into it if it is missing or older."""
    python = venv / "bin" / "python"
    stamp = venv / STAMP
    if python.is_file() and stamp.is_file() and stamp.stat().st_mtime >= LOCK.stat().st_mtime:
        return python
    base = interpreter()
    if base is None:
        raise SystemExit("error: bpy (Blender as a module) needs Python 3.11: install python3.11 "
                         "or name one in ENVPAINT_BLENDER_PYTHON")
    if not python.is_file():
        subprocess.run([base, "-m", "venv", str(venv)], check=True)
    # bpy and what it needs, at the locked versions; websocket-client is only pinned there
    # (the add-on brings its own wheel), so it is not installed
    subprocess.run([str(python), "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
                    "-c", str(LOCK), f"bpy=={locked('bpy')}"], check=True)
    stamp.touch()
    return python


if __name__ == "__main__":
    print(ensure(  # noqa: T201
        Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_VENV))
