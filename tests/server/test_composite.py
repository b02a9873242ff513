"""Compositing in the designer: composite.set, the state's composite, plate.pick, plate
uploads, GET /api/plate and GET /api/composite, against the engine (envpaint.composite)."""

from __future__ import annotations

import asyncio
import copy
import io
import json
import struct
import time
import zipfile
import zlib

import numpy as np
import pytest
from PIL import Image

from envpaint.composite.plate import load_plate, pick_colour
from envpaint.composite.render import plate_camera, render_composite
from envpaint.document import Document
from envpaint.export import environment_image
from envpaint.io.exr import encode_exr
from envpaint.io.images import load_image, to_srgb8
from envpaint.project import composite_from_json
from envpaint.server import files
from envpaint.workflow import camera_from_project
from tests.tolerance import close, exact

from .conftest import new_project, run, served, stroke

W, H = 96, 64  # a small plate: the composite renders in about a second


def png_bytes(pixels: np.ndarray) -> bytes:
    out = io.BytesIO()
    Image.fromarray(pixels).save(out, format="PNG")
    return out.getvalue()


def photo(width: int = W, height: int = H, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (height, width, 3), dtype=np.uint8)


def huge_header_png(width: int, height: int) -> bytes:
    """A PNG whose header claims width x height, with one row of data: a decoder that
    trusted it would try to allocate width x height x 3 bytes."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(
            ">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr)
            + chunk(b"IDAT", zlib.compress(b"\0" * (3 * 64))) + chunk(b"IEND", b""))


@pytest.fixture(scope="module")
def editor(tmp_path_factory) -> Document:
    folder = tmp_path_factory.mktemp("composite") / "project"
    path = new_project(folder)
    (folder / "plates").mkdir()
    (folder / "plates" / "photo.png").write_bytes(png_bytes(photo()))
    (folder / "plates" / "broken.png").write_bytes(png_bytes(photo())[:200])
    clear = np.dstack([photo(), np.full((H, W), 255, np.uint8)])
    clear[3, 4, 3] = 0
    (folder / "plates" / "clear.png").write_bytes(png_bytes(clear))
    (folder.parent / "outside.png").write_bytes(png_bytes(photo()))
    return Document.open(path)


def _settings(**extra):
    return {"plate": "plates/photo.png", "fov_y": 35.0, "tilt": 12.0, "antialias": 1, **extra}


async def _set(client, composite):
    seq = await client.send({"type": "composite.set", "composite": composite})
    got = await client.until(lambda m: m.get("seq") == seq and m["type"] in ("ack", "error"))
    if got[-1]["type"] == "error":
        return got[-1], None
    state = await client.until(lambda m: m["type"] == "state")
    return got[-1], state[-1]


def _expected_camera(editor: Document, settings: dict) -> dict:
    spec = composite_from_json(settings)
    cam = plate_camera(spec, camera_from_project(editor.project), W, H)
    return {"eye": list(cam.eye), "target": list(cam.target), "fov_y": cam.fov_y}


def test_composite_set_saves_keeps_the_design_and_matches_the_camera(editor, dist):
    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            await c.send({"type": "stroke.add", "stroke": stroke()})
            await c.until(lambda m: m["type"] == "state")
            before = editor.design.coefficients.copy(), editor.project.strokes, editor.can_undo
            ack, state = await _set(c, _settings())
            after = editor.design.coefficients.copy(), editor.project.strokes, editor.can_undo
            orbit = await c.send({"type": "camera.set", "eye": [1.0, 1.0, 3.0],
                                  "target": [0.0, 0.4, 0.0], "fov_y": 50.0})
            await c.until(lambda m: m.get("seq") == orbit)
            orbited = (await c.until(lambda m: m["type"] == "state"))[-1]
            return before, after, ack, state, orbited

    before, after, ack, state, orbited = run(go())
    assert ack["type"] == "ack"
    exact(before[0], after[0])
    assert before[1] == after[1] and before[2] == after[2]  # strokes kept, no undo step
    comp = state["composite"]
    assert comp["settings"] == _settings(shadow_catcher=True)
    assert (comp["width"], comp["height"], comp["shadowCatcher"]) == (W, H, True)
    assert orbited["composite"]["camera"] == _expected_camera(editor, _settings())
    assert orbited["composite"]["camera"] != comp["camera"]  # orbiting moved the match
    assert orbited["camera"]["eye"] == [1.0, 1.0, 3.0]
    saved = json.loads(editor.path.read_text())
    assert saved["composite"] == _settings(shadow_catcher=True)


def test_bad_composites_are_refused_and_change_nothing(editor, dist, tmp_path):
    cases = {
        "outside": (_settings(plate="../outside.png"), "composite.plate"),
        "missing": (_settings(plate="plates/nothing.png"), "nothing.png"),
        "corrupt": (_settings(plate="plates/broken.png"), "broken.png"),
        "transparent": (_settings(plate="plates/clear.png"), "transparent"),
        "field": (_settings(tilt=95.0), "composite.tilt"),
        "both": (_settings(horizon=0.4), "tilt or horizon"),
    }

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            await _set(c, _settings())
            file, coeffs, revision = editor.path.read_bytes(), editor.design.coefficients, \
                editor.revision
            out = {name: (await _set(c, doc))[0] for name, (doc, _) in cases.items()}
            return out, (file, coeffs, revision)

    out, (file, coeffs, revision) = run(go())
    for name, (_, words) in cases.items():
        msg = out[name]
        assert msg["type"] == "error", name
        assert words in msg["message"], (name, msg["message"])
        assert "\n" not in msg["message"] and "Traceback" not in msg["message"]
    assert "clear.png" in out["transparent"]["message"]
    assert editor.path.read_bytes() == file and editor.revision == revision
    exact(editor.design.coefficients, coeffs)
    assert editor.project.composite == composite_from_json(_settings())


def test_a_shadow_catcher_needs_a_ground(tmp_path, dist):
    path = new_project(tmp_path / "flat")
    doc = json.loads(path.read_text())
    doc["scene"]["ground"] = None
    path.write_text(json.dumps(doc))
    (tmp_path / "flat" / "p.png").write_bytes(png_bytes(photo()))
    ed = Document.open(path)

    async def go():
        async with served(ed, dist) as srv:
            c = await srv.client()
            refused = (await _set(c, {"plate": "p.png"}))[0]
            _, state = await _set(c, {"plate": "p.png", "shadow_catcher": False})
            return refused, state

    refused, state = run(go())
    assert refused["type"] == "error" and "no ground" in refused["message"]
    assert "shadow_catcher" in refused["message"]
    assert state["composite"]["shadowCatcher"] is False


def test_undo_redo_and_restart_keep_the_composite(editor, dist):
    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            await c.send({"type": "stroke.add", "stroke": stroke(color=(0.2, 0.4, 0.9))})
            await c.until(lambda m: m["type"] == "state")
            _, state = await _set(c, _settings(tilt=8.0))
            states = []
            for kind in ("undo", "redo"):
                await c.send({"type": kind})
                states.append((await c.until(lambda m: m["type"] == "state"))[-1])
            return state, states

    state, states = run(go())
    for s in states:
        assert s["composite"] == state["composite"]
    assert len(states[0]["strokes"]) == len(state["strokes"]) - 1  # the undo did undo

    reopened = Document.open(editor.path)

    async def again():
        async with served(reopened, dist) as srv:
            return (await (await srv.client(hello=False)).hello())[1]

    assert run(again())["composite"] == state["composite"]


def test_plate_pick_is_the_engines_eyedropper(editor, dist):
    plate = load_plate(editor.folder / "plates" / "photo.png")
    points = [(10.0, 12.0, 2.0), (0.0, 0.0, 0.0), (95.4, 63.2, 5.0), (-3.0, 200.0, 1.5)]

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            await _set(c, _settings())
            out = []
            for x, y, r in points:
                seq = await c.send({"type": "plate.pick", "x": x, "y": y, "radius": r})
                out.append((await c.until(lambda m, s=seq: m.get("seq") == s))[-1])
            return out

    for (x, y, r), msg in zip(points, run(go()), strict=True):
        assert msg["type"] == "plate.colour"
        assert msg["color"] == [float(v) for v in pick_colour(plate, x, y, r)]


def test_plate_pick_without_a_plate_is_an_error(tmp_path, dist):
    ed = Document.open(new_project(tmp_path / "bare"))

    async def go():
        async with served(ed, dist) as srv:
            c = await srv.client()
            seq = await c.send({"type": "plate.pick", "x": 1, "y": 1})
            msg = (await c.until(lambda m: m.get("seq") == seq))[-1]
            async with srv.http.get(f"{srv.base}/api/plate",
                                    headers={"X-Envpaint-Token": srv.token}) as r:
                plate = r.status, await r.json()
            async with srv.http.get(f"{srv.base}/api/composite",
                                    headers={"X-Envpaint-Token": srv.token}) as r:
                comp = r.status, await r.json()
            return msg, plate, comp

    msg, plate, comp = run(go())
    assert msg["type"] == "error" and "no plate" in msg["message"]
    assert plate[0] == 404 and "no plate" in plate[1]["error"]
    assert comp[0] == 400 and "no plate" in comp[1]["error"]


async def _upload(srv, name: str, body: bytes):
    async with srv.http.post(f"{srv.base}/api/upload", params={"kind": "plate", "name": name},
                             data=body, headers={"X-Envpaint-Token": srv.token}) as r:
        return r.status, await r.json()


def test_plate_uploads(tmp_path, dist, monkeypatch):
    ed = Document.open(new_project(tmp_path / "up"))
    decoded = []
    real_loader = files.UPLOADS["plate"][2]

    def spy(path):
        decoded.append(path)
        return real_loader(path)

    monkeypatch.setitem(files.UPLOADS, "plate", (*files.UPLOADS["plate"][:2], spy))
    clear = np.dstack([photo(), np.full((H, W), 128, np.uint8)])
    bad = {
        "corrupt": ("holiday.png", png_bytes(photo())[:300], 400, "holiday.png: "),
        "not an image": ("notes.png", b"these are my notes, not a photo" * 40, 400, "notes.png"),
        "huge": ("huge.png", huge_header_png(100_000, 100_000), 413, "too large"),
        "transparent": ("clear.png", png_bytes(clear), 400, "transparent pixels"),
        "tiny": ("tiny.png", png_bytes(photo(7, 5)), 400, "7x5 pixels"),
        "thin": ("thin.png", png_bytes(photo(200, 16)), 400, "aspect ratio"),
        "type": ("photo.tiff", b"II*\0", 415, "photo.tiff"),
    }

    async def go():
        async with served(ed, dist) as srv:
            out = {k: await _upload(srv, name, body) for k, (name, body, _, _) in bad.items()}
            return out, await _upload(srv, "Beach Photo.png", png_bytes(photo(seed=3)))

    refused, (status, good) = run(go())
    for key, (name, _, code, words) in bad.items():
        assert refused[key][0] == code, (key, refused[key])
        assert words in refused[key][1]["error"] and refused[key][1]["error"].startswith(name)
        assert ".upload-" not in refused[key][1]["error"], refused[key]  # no temporary path
    # decoded: the corrupt, the transparent and the good one; the huge, tiny and thin ones
    # were refused from their headers
    assert len(decoded) == 3
    assert status == 200 and good == {"path": "plates/Beach_Photo.png", "width": W, "height": H}
    assert sorted(p.name for p in (ed.folder / "plates").iterdir()) == ["Beach_Photo.png"]
    assert ed.project.composite is None  # an upload alone changes no setting


def test_upload_then_composite_set(tmp_path, dist):
    ed = Document.open(new_project(tmp_path / "flow"))
    exr = np.random.default_rng(5).uniform(0, 4, (H, W, 3)).astype(np.float32)

    async def go():
        async with served(ed, dist) as srv:
            _, answer = await _upload(srv, "sky.exr", encode_exr(exr))
            c = await srv.client()
            _, state = await _set(c, {"plate": answer["path"]})
            async with srv.http.get(f"{srv.base}/api/plate",
                                    headers={"X-Envpaint-Token": srv.token}) as r:
                return answer, state, r.status, r.content_type, await r.read()

    answer, state, status, kind, data = run(go())
    assert answer == {"path": "plates/sky.exr", "width": W, "height": H}
    assert state["composite"]["width"] == W
    assert (status, kind) == (200, "image/png")
    exact(np.asarray(Image.open(io.BytesIO(data))), to_srgb8(exr))


def test_plate_display_png(editor, dist):
    wide = photo(4200, 600, seed=1)
    (editor.folder / "plates" / "wide.png").write_bytes(png_bytes(wide))

    async def get(srv):
        async with srv.http.get(f"{srv.base}/api/plate",
                                headers={"X-Envpaint-Token": srv.token}) as r:
            assert r.status == 200 and r.content_type == "image/png"
            return np.asarray(Image.open(io.BytesIO(await r.read())))

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            await _set(c, _settings())
            small = await get(srv)
            _, state = await _set(c, _settings(plate="plates/wide.png"))
            big = await get(srv)
            await _set(c, _settings())
            return small, state, big

    small, state, big = run(go())
    exact(small, photo())  # a PNG plate: its own sRGB pixels
    assert (state["composite"]["width"], state["composite"]["height"]) == (4200, 600)
    assert big.shape == (585, 4096, 3)  # longest side 4096, the aspect kept
    assert abs(float(big.mean()) - float(wide.mean())) < 1.0


def _read_exr(data: bytes, tmp_path, name="x.exr") -> np.ndarray:
    path = tmp_path / name
    path.write_bytes(data)
    return load_image(path)


def test_composite_downloads_are_the_engines(editor, dist, tmp_path):
    async def fetch(srv, **params):
        async with srv.http.get(f"{srv.base}/api/composite", params=params,
                                headers={"X-Envpaint-Token": srv.token}) as r:
            return r.status, r.headers.get("Content-Disposition", ""), await r.read()

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            await _set(c, _settings(antialias=2))
            return {fmt: await fetch(srv, format=fmt) for fmt in ("exr", "png", "zip")}, \
                [await fetch(srv, format="tiff"), await fetch(srv, format="png", exposure="-1")]

    got, wrong = run(go())
    spec = editor.project.composite
    plate = load_plate(editor.folder / spec.plate)
    camera = plate_camera(spec, camera_from_project(editor.project), W, H)
    expected = render_composite(editor.design, camera, plate, shadow_catcher=True,
                                antialias=spec.antialias).image
    stem = editor.path.stem
    status, disposition, data = got["exr"]
    assert status == 200 and f'filename="{stem}-composite.exr"' in disposition
    image = _read_exr(data, tmp_path)
    assert image.dtype == np.float32 and image.shape == (H, W, 3)
    exact(image, expected)  # bit for bit
    assert (image != plate).any(axis=2).mean() > 0.05  # the bunny and its shadow are in it
    status, disposition, data = got["png"]
    assert status == 200 and f"{stem}-composite.png" in disposition
    exact(np.asarray(Image.open(io.BytesIO(data))), to_srgb8(expected))  # the photo's exposure
    status, disposition, data = got["zip"]
    assert status == 200 and f"{stem}-composite.zip" in disposition
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        names = sorted(z.namelist())
        assert names == sorted(f"{stem}-{n}" for n in
                               ("composite.png", "composite.exr", "environment.exr"))
        exact(_read_exr(z.read(f"{stem}-composite.exr"), tmp_path), expected)
        env = _read_exr(z.read(f"{stem}-environment.exr"), tmp_path, "env.exr")
        png = np.asarray(Image.open(io.BytesIO(z.read(f"{stem}-composite.png"))))
    exact(png, to_srgb8(expected))
    assert env.shape == (1024, 2048, 3)
    exact(env, environment_image(editor.design.basis, editor.design.lighting, 2048))
    assert wrong[0][0] == 400 and b"format" in wrong[0][2]
    # the view's exposure is no part of a composite: one asked for is refused, not ignored
    assert wrong[1][0] == 400 and b"photo's own exposure" in wrong[1][2]


def test_edits_go_on_while_a_composite_renders(editor, dist):
    """The render runs off the worker: a stroke added meanwhile is answered before it ends,
    and the composite is of the design as it was when it was asked for."""
    (editor.folder / "plates" / "big.png").write_bytes(png_bytes(photo(480, 320, seed=2)))

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            await _set(c, _settings(plate="plates/big.png", antialias=3))
            lights = editor.design.lighting.copy()
            t0 = time.perf_counter()

            async def composite():
                async with srv.http.get(f"{srv.base}/api/composite", params={"format": "exr"},
                                        headers={"X-Envpaint-Token": srv.token}) as r:
                    body = await r.read()
                return body, time.perf_counter() - t0

            task = asyncio.create_task(composite())
            await asyncio.sleep(0.2)
            seq = await c.send({"type": "stroke.add", "stroke": stroke(color=(0.9, 0.1, 0.1))})
            await c.until(lambda m: m.get("seq") == seq and m["type"] == "ack")
            acked = time.perf_counter() - t0
            body, done = await task
            await _set(c, _settings())
            return lights, acked, body, done

    lights, acked, body, done = run(go())
    print(f"stroke acked after {acked:.2f} s, composite done after {done:.2f} s")
    assert acked < done, (acked, done)
    frozen = copy.copy(editor.design)
    frozen.coefficients, frozen.rotation = lights, np.zeros(3)
    assert not np.array_equal(frozen.lighting, editor.design.lighting)  # the stroke moved them
    spec = composite_from_json(_settings(plate="plates/big.png", antialias=3))
    plate = load_plate(editor.folder / spec.plate)
    camera = plate_camera(spec, camera_from_project(editor.project), 480, 320)
    expected = render_composite(frozen, camera, plate, antialias=3)
    got = _read_exr(body, editor.folder, "race.exr")
    # the design as it was: the stroke added meanwhile moves pixels by percents; a render in
    # another process-state may differ by one float32 step (30 of 460,800 values seen in CI)
    close(got, expected.image, rtol=1e-6, atol=1e-7)
    exact(got[expected.plate_exact], expected.image[expected.plate_exact])


def test_the_new_endpoints_need_the_token(editor, dist):
    async def go():
        async with served(editor, dist) as srv:
            out = []
            for method, url in (("GET", "/api/plate"), ("GET", "/api/composite"),
                                ("POST", "/api/upload?kind=plate&name=p.png")):
                async with srv.http.request(method, srv.base + url,
                                            data=png_bytes(photo()) if method == "POST"
                                            else None) as r:
                    out.append(r.status)
            return out

    assert run(go()) == [403, 403, 403]
    assert not (editor.folder / "plates" / "p.png").exists()


def test_history_restore_keeps_it_and_project_open_reads_its_own(editor, dist):
    other = json.loads(editor.path.read_text())
    other["composite"] = {"plate": "plates/photo.png", "horizon": 0.3, "shadow_catcher": False}
    other["strokes"] = []
    (editor.folder / "other.json").write_text(json.dumps(other))
    plain = {k: v for k, v in other.items() if k != "composite"}
    (editor.folder / "plain.json").write_text(json.dumps(plain))
    name = editor.path.stem

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            _, state = await _set(c, _settings(tilt=5.0))
            await c.send({"type": "history.list"})
            listing = (await c.until(lambda m: m["type"] == "history.listing"))[-1]
            oldest = listing["versions"][-1]["number"]
            restored = await c.change({"type": "history.restore", "version": oldest})
            opened = await c.change({"type": "project.open", "name": "other"})
            bare = await c.change({"type": "project.open", "name": "plain"})
            back = await c.change({"type": "project.open", "name": name})
            return state, restored, opened, bare, back

    state, restored, opened, bare, back = run(go())
    assert "ack" in restored and restored["state"]["composite"] == state["composite"]
    assert opened["state"]["composite"]["settings"] == {**other["composite"], "antialias": 2}
    assert opened["state"]["composite"]["shadowCatcher"] is False
    assert bare["state"]["composite"] is None
    assert back["state"]["composite"] == state["composite"]


def test_plates_are_decoded_once_per_file_version(tmp_path, monkeypatch):
    from envpaint.document import plates as composite
    from envpaint.errors import EnvpaintError

    calls = []
    real = composite.load_plate
    monkeypatch.setattr(composite, "load_plate", lambda p: calls.append(p) or real(p))
    path = tmp_path / "p.png"
    path.write_bytes(png_bytes(photo()))
    plates = composite.Plates()
    first = plates.load(path)
    assert plates.load(path) is first and plates.size(path) == (W, H)
    assert plates.display(path) == plates.display(path) and len(calls) == 1
    assert not first.flags.writeable
    path.write_bytes(png_bytes(photo(W, H + 8, seed=9)))  # another size, so another version
    assert plates.size(path) == (W, H + 8) and plates.load(path).shape == (H + 8, W, 3)
    assert len(calls) == 2
    path.unlink()
    with pytest.raises(EnvpaintError, match=r"p\.png"):
        plates.load(path)
