"""The wheel carries the designer's built page.

The metadata is pyproject.toml's; this file only adds a build step: ``build_py`` runs npm in
``web/`` (``npm ci`` when node_modules is missing or older than the lock, then
``npm run build``) and copies ``web/dist`` into the package as ``envpaint/web_dist/``, where
``envpaint serve`` looks first (envpaint/server/page.py). Editable installs (``pip install
-e .``, as ./run does) skip it: they serve ``web/dist`` from the tree.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

WEB = Path(__file__).resolve().parent / "web"
PAGE_PACKAGE = ("envpaint", "web_dist")


def _npm(*args: str) -> None:
    npm = shutil.which("npm")
    if npm is None:
        sys.exit("error: building envpaint's wheel needs npm (Node.js 20 or newer) to build "
                 "the designer's page in web/; install nodejs and npm, then build again")
    sys.stderr.write(f"envpaint: npm {' '.join(args)} (in {WEB})\n")
    subprocess.run([npm, *args], cwd=WEB, check=True)


def build_page() -> Path:
    """web/dist, built from the locked npm packages."""
    if not (WEB / "package.json").is_file():
        sys.exit(f"error: {WEB / 'package.json'} is missing: the designer's sources must be "
                 "beside setup.py to build the wheel")
    modules = WEB / "node_modules" / ".package-lock.json"
    if not modules.is_file() or modules.stat().st_mtime < (WEB / "package-lock.json").stat(
            ).st_mtime:
        _npm("ci", "--no-audit", "--no-fund", "--loglevel=error")
    _npm("run", "--silent", "build")
    dist = WEB / "dist"
    if not (dist / "index.html").is_file():
        sys.exit(f"error: npm run build made no {dist / 'index.html'}")
    return dist


class BuildPyWithPage(build_py):
    """build_py, then the built page into build_lib/envpaint/web_dist (not for editables)."""

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return
        target = Path(self.build_lib).joinpath(*PAGE_PACKAGE)
        if target.exists():
            shutil.rmtree(target)
        shutil.copytree(build_page(), target)


setup(cmdclass={"build_py": BuildPyWithPage})
