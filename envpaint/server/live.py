"""``/api/live-map``: an environment in a host's layout, fast enough to follow every solve
(the Blender add-on's live link, integrations/blender).

``GET`` renders the committed lights; ``POST`` renders the lights its body gives, the
``coeffs`` array of a lighting frame as it came (n x 3 little-endian float32 of the
design's basis), so a client can follow a change as soon as its lights are solved, before
the change's save and full frame.

``/api/export`` evaluates every lobe at every pixel: 0.3 s at 512 x 256 with 162 lights and
5 s at 1024 x 512 with 642 on this machine. The live map keeps, per basis, size and layout,
each lobe's values where they exceed ``CUT`` of its peak, as a sparse matrix (about 9 M
entries at 512 x 256 for any basis: sharper lobes are smaller), so a map is one sparse
product. What the cut leaves out is below ``CUT`` times the largest light, per lobe.
A GET's answer names the design's revision in ``X-Envpaint-Revision``.
"""

from __future__ import annotations

import asyncio
import threading
from collections import OrderedDict

import numpy as np
import scipy.sparse
from aiohttp import web
from numpy.typing import NDArray

from envpaint.errors import EnvpaintError
from envpaint.export import lobe_factors
from envpaint.io.envmap import PRESETS
from envpaint.maths.srbf import SRBFBasis
from envpaint.server.session import Session

CUT = 1e-6
WIDTHS = (64, 1024)
DEFAULT_WIDTH = 512
KEPT_TABLES = 1  # one design per server; 70 MB at 512 x 256, 280 MB at 1024
_ROWS = 8192


class LobeTables:
    """Sparse (pixels, lights) lobe values per (basis, width, height, preset), the newest
    ``KEPT_TABLES`` kept. Thread-safe."""

    def __init__(self) -> None:
        self._tables: OrderedDict[tuple, scipy.sparse.csr_matrix] = OrderedDict()
        self._lock = threading.Lock()

    def table(self, basis: SRBFBasis, width: int, height: int, preset: str
              ) -> scipy.sparse.csr_matrix:
        key = (basis.centres.tobytes(), basis.sharpness, width, height, preset)
        with self._lock:
            if key in self._tables:
                self._tables.move_to_end(key)
                return self._tables[key]
            table = _sparse_lobes(basis, width, height, preset)
            self._tables[key] = table
            while len(self._tables) > KEPT_TABLES:
                self._tables.popitem(last=False)
            return table

    def image(self, basis: SRBFBasis, lights: NDArray, width: int, preset: str
              ) -> NDArray[np.float32]:
        """(width / 2, width, 3) float32 radiance, negatives clamped to 0 (as the export)."""
        height = width // 2
        out = self.table(basis, width, height, preset) @ np.asarray(lights, np.float32)
        np.maximum(out, 0.0, out=out)
        return out.reshape(height, width, 3).astype(np.float32, copy=False)


def _sparse_lobes(basis: SRBFBasis, width: int, height: int, preset: str
                  ) -> scipy.sparse.csr_matrix:
    dirs, exponent = lobe_factors(basis, width, height, preset)
    floor = np.float32(np.log(CUT))
    values, columns, counts = [], [], []
    for start in range(0, len(dirs), _ROWS):
        g = dirs[start:start + _ROWS] @ exponent  # lam (d . xi - 1) <= 0
        keep = g >= floor
        rows, cols = np.nonzero(keep)  # row-major: each row's columns in order
        values.append(np.exp(g[rows, cols]))
        columns.append(cols.astype(np.int32))
        counts.append(keep.sum(axis=1))
    indptr = np.concatenate([[0], np.cumsum(np.concatenate(counts))])
    return scipy.sparse.csr_matrix((np.concatenate(values), np.concatenate(columns), indptr),
                                   shape=(len(dirs), basis.size))


def _fail(status: int, message: str) -> web.Response:
    return web.json_response({"error": message}, status=status,
                             headers={"Cache-Control": "no-store"})


async def _posted_lights(request: web.Request, size: int) -> NDArray[np.float32] | str:
    """The body's (size, 3) float32 lights, or why they are not."""
    want = size * 3 * 4
    if request.content_length is not None and request.content_length != want:
        return f"the body must be the {size} x 3 float32 lights of the design's basis"
    body = await request.content.read(want + 1)
    if len(body) != want:
        return f"the body must be the {size} x 3 float32 lights of the design's basis"
    lights = np.frombuffer(body, "<f4").reshape(size, 3)
    if not np.isfinite(lights).all() or np.abs(lights).max() > 1e9:
        return "the lights must be finite numbers"
    return lights


async def live_map(request: web.Request, session: Session, lock: asyncio.Lock,
                   tables: LobeTables) -> web.Response:
    """EXR (float32, or half with ``half=1``) at ``width`` (even, 64..1024, default 512) in
    ``preset``'s layout (default blender): of the committed lights (GET) or the posted ones."""
    from envpaint.io.exr import encode_exr

    q = request.query
    preset = q.get("preset", "blender")
    if preset not in PRESETS:
        return _fail(400, f"preset must be one of {', '.join(PRESETS)}")
    try:
        width = int(q.get("width", str(DEFAULT_WIDTH)))
    except ValueError:
        return _fail(400, "width must be an integer")
    if not WIDTHS[0] <= width <= WIDTHS[1] or width % 2:
        return _fail(400, f"width must be an even number from {WIDTHS[0]} to {WIDTHS[1]}")
    half = q.get("half", "") in ("1", "true")
    view = session.view  # the committed design, never a preview
    lights: NDArray = view.lighting.lights
    if request.method == "POST":
        posted = await _posted_lights(request, view.basis.size)
        if isinstance(posted, str):
            return _fail(400, posted)
        lights = posted

    layered = view.lighting.layered

    def render() -> bytes:
        if layered is not None:  # a base HDRI or placed lights: the export's own map
            return encode_exr(layered(np.asarray(lights, np.float64))(width, preset), half=half)
        return encode_exr(tables.image(view.basis, lights, width, preset), half=half)

    try:
        async with lock:
            data = await asyncio.to_thread(render)
    except EnvpaintError as exc:
        return _fail(400, str(exc))
    headers = {"Cache-Control": "no-store"}
    if request.method == "GET":
        headers["X-Envpaint-Revision"] = str(view.lighting.header.get("revision", -1))
    return web.Response(body=data, content_type="image/x-exr", headers=headers)


def add_live_map(app: web.Application, session: Session, lock: asyncio.Lock) -> None:
    """Route GET and POST /api/live-map (before the page's catch-all route)."""
    tables = LobeTables()

    async def handler(request: web.Request) -> web.Response:
        return await live_map(request, session, lock, tables)

    app.router.add_get("/api/live-map", handler)
    app.router.add_post("/api/live-map", handler)
