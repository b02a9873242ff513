"""/api/live-map (envpaint/server/live.py): the map the Blender link loads, the export's image
within the lobe cut: GET of the committed design after each change, POST of given lights."""

from __future__ import annotations

import aiohttp
import numpy as np
import OpenEXR
import pytest

from envpaint.document import Document
from envpaint.export import environment_image
from envpaint.maths.srbf import SRBFBasis
from envpaint.server.live import CUT, LobeTables
from tests.tolerance import close

from .conftest import new_project, run, served, stroke


def _bound(lights: np.ndarray) -> np.ndarray:
    """What the cut may leave out at a pixel: CUT times each lobe's |light|, summed."""
    return CUT * np.abs(np.asarray(lights)).sum(axis=0) + 1e-7


@pytest.mark.parametrize("size", [162, 2562])
def test_the_sparse_lobes_give_the_exported_image(size):
    basis = SRBFBasis.icosahedral(size)
    lights = np.random.default_rng(size).normal(0.5, 0.5, (size, 3))
    got = LobeTables().image(basis, lights, 128, "blender")
    close(got, environment_image(basis, lights, 128, preset="blender"), rtol=1e-5,
          atol=_bound(lights))


def _exr(data: bytes, tmp_path) -> np.ndarray:
    path = tmp_path / "live.exr"
    path.write_bytes(data)
    with OpenEXR.File(str(path)) as f:
        return f.channels()["RGB"].pixels


def test_the_live_map_is_the_committed_design_after_each_change(tmp_path, dist):
    doc = Document.open(new_project(tmp_path / "project"))

    async def live(srv, **params) -> tuple[int, str, bytes]:
        async with srv.http.get(f"{srv.base}/api/live-map", params=params,
                                headers={"X-Envpaint-Token": srv.token}) as r:
            return r.status, r.headers.get("X-Envpaint-Revision", ""), await r.read()

    async def go():
        async with served(doc, dist) as srv:
            before = await live(srv, width="256")
            lights_before = doc.design.lighting.copy()
            client = await srv.client()
            await client.change({"type": "stroke.add", "stroke": stroke((1.5, 0.2, 0.1))})
            after = await live(srv, width="256", preset="blender")
            posted_lights = np.random.default_rng(1).uniform(0, 2, (basis.size, 3))
            async with srv.http.post(f"{srv.base}/api/live-map", params={"width": "128"},
                                     data=posted_lights.astype("<f4").tobytes(),
                                     headers={"X-Envpaint-Token": srv.token}) as r:
                posted = (r.status, await r.read())
            refused_bodies = []
            for body in (b"", b"\0" * 12, np.full((basis.size, 3), np.nan, "<f4").tobytes()):
                async with srv.http.post(f"{srv.base}/api/live-map", data=body,
                                         headers={"X-Envpaint-Token": srv.token}) as r:
                    refused_bodies.append(r.status)
            bad = [(await live(srv, **p))[0] for p in (
                {"width": "32"}, {"width": "2048"}, {"width": "257"}, {"width": "x"},
                {"preset": "maya"})]
            async with aiohttp.ClientSession() as anonymous:
                async with anonymous.get(f"{srv.base}/api/live-map") as r:
                    refused = r.status
            await client.close()
            return before, lights_before, after, bad, refused, posted_lights, posted, \
                refused_bodies

    basis = doc.design.basis
    before, lights_before, after, bad, refused, posted_lights, posted, refused_bodies = \
        run(go())
    for (status, _revision, data), lights in ((before, lights_before),
                                              (after, doc.design.lighting)):
        assert status == 200
        close(_exr(data, tmp_path), environment_image(basis, lights, 256, preset="blender"),
              rtol=1e-5, atol=_bound(lights))
    assert int(after[1]) > int(before[1])
    assert posted[0] == 200  # the lights a lighting frame carries, before their save
    lights32 = posted_lights.astype(np.float32)
    close(_exr(posted[1], tmp_path), environment_image(basis, lights32, 128, preset="blender"),
          rtol=1e-5, atol=_bound(lights32))
    assert refused_bodies == [400] * 3
    assert bad == [400] * 5 and refused == 403
