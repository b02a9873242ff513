"""Where ``envpaint serve`` finds the designer's built page.

``$ENVPAINT_WEB_DIST`` if set; else the copy inside the installed package,
``envpaint/web_dist/`` (a wheel's build puts it there: setup.py); else ``web/dist`` of the
source tree (./run builds it).
"""

from __future__ import annotations

import os
from pathlib import Path

from envpaint.errors import InputError

PACKAGE_PAGE = Path(__file__).resolve().parents[1] / "web_dist"
SOURCE_PAGE = Path(__file__).resolve().parents[2] / "web" / "dist"


def built_page() -> Path:
    """The folder holding the page's index.html, or InputError saying how to build it."""
    env = os.environ.get("ENVPAINT_WEB_DIST")
    candidates = [Path(env)] if env else [PACKAGE_PAGE, SOURCE_PAGE]
    for dist in candidates:
        if (dist / "index.html").is_file():
            return dist
    raise InputError("the designer's page is not built: run ./run (it builds web/dist)",
                     candidates[-1] / "index.html")
