"""A placed light dragged live (issue 15): light.drag shows the light at the cursor at once
(a preview lighting frame whose lobes carry P(new) - P(old) over the committed 'fixed'
layer, document/lights.py LIVE_DRAG), records nothing, and only the newest position is
shown; the release's light.update is today's exact change (solved, shaded in a new 'fixed'
frame, after which the lights come again without the stand-in) and one undo step."""

from __future__ import annotations

import asyncio
import json
import math
import statistics
import time

import numpy as np
import pytest

from envpaint.document import Document
from envpaint.io.envmap import directions_to_preset_uv
from tests.tolerance import exact

from .conftest import EYE, ON_BUNNY, new_project, run, served

LUMINANCE = np.array([0.2126, 0.7152, 0.0722])
TURN = math.radians(35.0)  # the drag carries the light this far about +Y


@pytest.fixture(scope="module")
def lit(tmp_path_factory) -> tuple[Document, str]:
    path = new_project(tmp_path_factory.mktemp("drag"))
    doc = json.loads(path.read_text())
    doc["strokes"] = doc["strokes"][:1]
    path.write_text(json.dumps(doc))
    editor = Document.open(path)
    d = editor.design
    normal = d.scene.normals[d.nearest_vertex(np.array(ON_BUNNY))].tolist()
    lid = editor.add_light("reflection", ON_BUNNY, normal, EYE, shape="rectangle",
                           size=0.5, softness=0.02, intensity=20.0)
    return editor, lid


def turned(c, angle: float) -> list[float]:
    """c turned by ``angle`` about +Y."""
    x, y, z = c
    cos, sin = math.cos(angle), math.sin(angle)
    return [cos * x + sin * z, y, -sin * x + cos * z]


def mirrors(editor: Document, centre, degrees: float = 12.0) -> np.ndarray:
    """The bunny's vertices that mirror the eye into ``centre`` (within ``degrees``)."""
    d = editor.design
    p, n = d.scene.vertices, d.scene.normals
    v = np.asarray(EYE) - p
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    r = 2 * np.sum(n * v, axis=1, keepdims=True) * n - v
    facing = np.sum(n * v, axis=1) > 0.2
    return np.nonzero(facing & (r @ np.asarray(centre) > math.cos(math.radians(degrees))))[0]


def shading(editor: Document, coeffs: np.ndarray, ids: np.ndarray) -> float:
    """Mean luminance the lobes ``coeffs`` give the vertices ``ids`` towards the eye."""
    rgb = editor.design.transfer.radiance(np.asarray(coeffs, np.float64), np.asarray(EYE), ids)
    return float((rgb @ LUMINANCE).mean())


def _pixel(env: np.ndarray, centre) -> float:
    h, w, _ = env.shape
    u, t = directions_to_preset_uv("mitsuba", np.asarray(centre, np.float64))
    return float(env[min(int(t * h), h - 1), int(u * w) % w] @ LUMINANCE)


def test_a_drag_shows_the_light_live_and_its_release_is_one_exact_change(lit, dist):
    editor, lid = lit
    start = editor.shown_light(lid).centre
    steps = [turned(start, TURN * k / 6) for k in range(1, 7)]
    end = steps[-1]

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client(hello=False)
            out: dict = {"hello": await c.hello()}
            out["fixed"] = (await c.until(lambda m: m["type"] == "fixed", 60))[-1]
            await c.quiet(0.5)
            session = srv.running.session
            solved = session.stats.previews_solved
            seqs = [await c.send({"type": "light.drag", "id": lid, "centre": s}) for s in steps]
            out["frames"] = await c.until(lambda m: m["type"] == "lighting"
                                          and m["seq"] == seqs[-1], 60)
            out["shown"] = session.stats.previews_solved - solved
            out["quiet"] = await c.quiet(1.0)
            out["release"] = await c.change({"type": "light.update", "id": lid, "centre": end})
            after = await c.until(lambda m: m["type"] == "fixed", 120)
            out["after"] = after + await c.quiet(2.0)  # the lighting without the stand-in
            out["committed"] = editor.design.lighting.astype(np.float32)
            out["undo"] = await c.change({"type": "undo"})
            # the latency after an idle spell: from a light.drag sent to its frame back
            waits = []
            for k in range(5):
                await c.quiet(1.0)
                t0 = time.perf_counter()
                seq = await c.send({"type": "light.drag", "id": lid,
                                    "centre": turned(start, TURN * (k + 1) / 5)})
                got = await c.until(lambda m, s=seq: m["type"] == "lighting" and m["seq"] == s)
                waits.append(got[-1]["_t"] - t0)
            await c.send({"type": "preview.drop"})
            await c.quiet(0.5)
            out["waits"] = waits
            return out

    before = editor.committed_lights()
    out = run(go())
    _, state0, lighting0 = out["hello"]
    committed0 = lighting0["_arrays"]["coeffs"]
    previews = [m for m in out["frames"] if m["type"] == "lighting"]
    assert previews and all(m["preview"] for m in previews)
    assert not [m for m in out["frames"] if m["type"] in ("state", "ack")]  # nothing recorded
    assert 1 <= out["shown"] <= len(steps)  # the newest position wins; none is queued
    last = previews[-1]["_arrays"]
    # the view's lobes: brighter where the bunny mirrors the new place, darker at the old
    new_ids, old_ids = mirrors(editor, end), mirrors(editor, start)
    assert len(new_ids) > 10 and len(old_ids) > 10
    gain_new = shading(editor, last["coeffs"], new_ids) - shading(editor, committed0, new_ids)
    gain_old = shading(editor, last["coeffs"], old_ids) - shading(editor, committed0, old_ids)
    print(f"\nlobes during the drag: {gain_new:+.3f} at the new place, {gain_old:+.3f} at the old")
    assert gain_new > 0.05 and gain_old < -0.05
    # the map canvas's image has the light at the cursor, not where it was
    assert _pixel(last["env"], end) > 15.0 > 5.0 > _pixel(last["env"], start)
    assert state0["lights"][0]["centre"] == pytest.approx(list(start))
    # the release: one change, exact; once its layer is shaded the lights come without stand-in
    release = out["release"]
    assert release["ack"]["revision"] == state0["revision"] + 1
    assert release["state"]["lights"][0]["centre"] == pytest.approx(end)
    fixed_at = next(k for k, m in enumerate(out["after"]) if m["type"] == "fixed")
    [relit] = [m for m in out["after"][fixed_at:] if m["type"] == "lighting"]
    assert relit["seq"] == -1 and not relit["preview"]
    exact(relit["_arrays"]["coeffs"], out["committed"])
    assert not exact_equal(release["lighting"]["_arrays"]["coeffs"], out["committed"])
    # undo: the committed lights before the drag, bit for bit
    assert out["undo"]["state"]["lights"] == state0["lights"]
    exact(editor.committed_lights(), before)
    median = statistics.median(out["waits"])
    print(f"light.drag to its lighting frame after 1 s idle: median {median * 1e3:.0f} ms "
          f"({', '.join(f'{w * 1e3:.0f}' for w in out['waits'])})")
    assert median < 2.0


def exact_equal(a, b) -> bool:
    return bool(np.array_equal(np.asarray(a), np.asarray(b)))


def test_the_release_is_todays_update(lit):
    """A drag's release gives the same design as the same light.update with no drag."""
    editor, lid = lit
    start = editor.shown_light(lid).centre
    end = turned(start, -TURN)
    revision, redo = editor.revision, editor.can_redo
    editor.preview_light(lid, centre=turned(start, -TURN / 2))
    assert editor.previewing and (editor.revision, editor.can_redo) == (revision, redo)
    editor.update_light(lid, centre=end)
    dragged = editor.design.coefficients.copy(), editor.project.lighting.lights
    editor.undo()
    assert not editor.previewing
    editor.update_light(lid, centre=end)
    exact(editor.design.coefficients, dragged[0])
    assert editor.project.lighting.lights == dragged[1]
    editor.undo()


def test_bad_drags_are_one_line_errors(lit, dist):
    editor, lid = lit

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            both = await c.expect_error({"type": "light.drag", "id": lid, "centre": [0, 1, 0],
                                         "place": {"method": "reflection", "point": ON_BUNNY,
                                                   "normal": [0, 0, 1], "eye": EYE}})
            unknown = await c.expect_error({"type": "light.drag", "id": "l99",
                                            "centre": [0, 1, 0]})
            await asyncio.sleep(0)
            return both, unknown

    both, unknown = run(go())
    assert "centre or place" in both["message"]
    assert "no light with id 'l99'" in unknown["message"]
