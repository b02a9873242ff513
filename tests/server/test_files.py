"""Uploads, exports and paths: nothing outside the project folder can be read or written, and
a file that does not load changes nothing."""

from __future__ import annotations

import aiohttp
import OpenEXR
import pytest

from envpaint.document import Document
from envpaint.export import environment_image
from envpaint.io.hdr import encode_hdr, parse_hdr
from tests.tolerance import close, exact

from .client import cookie_jar
from .conftest import new_project, run, served

TRIANGLES = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n"
BROKEN_PLY = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n"


@pytest.fixture(scope="module")
def editor(tmp_path_factory) -> Document:
    return Document.open(new_project(tmp_path_factory.mktemp("files") / "project"))


@pytest.fixture(scope="module")
def outside(tmp_path_factory):
    """A folder beside the project that no request may reach."""
    folder = tmp_path_factory.mktemp("outside")
    (folder / "tetra.obj").write_bytes(TRIANGLES)
    return folder


def _files(folder) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


async def _upload(srv, kind: str, name: str, body: bytes | object, **headers):
    async with srv.http.post(f"{srv.base}/api/upload", params={"kind": kind, "name": name},
                             data=body, headers={"X-Envpaint-Token": srv.token, **headers}
                             ) as r:
        return r.status, await r.json()


def test_an_upload_is_parsed_stored_under_a_fresh_name_and_returned(editor, dist):
    async def go():
        async with served(editor, dist) as srv:
            return [await _upload(srv, "mesh", "Tetra Mesh!.obj", TRIANGLES),
                    await _upload(srv, "mesh", "Tetra Mesh!.obj", TRIANGLES)]

    (s1, first), (s2, second) = run(go())
    assert (s1, s2) == (200, 200)
    assert first["path"] == "meshes/Tetra_Mesh.obj" and second["path"] == "meshes/Tetra_Mesh-2.obj"
    for answer in (first, second):
        assert (editor.folder / answer["path"]).read_bytes() == TRIANGLES
    assert not [p for p in (editor.folder / "meshes").iterdir() if p.name.startswith(".")]


def test_bad_uploads_are_refused_and_store_nothing(editor, dist, outside):
    big = b"v 0 0 0\n" * 20_000  # 160 kB

    async def chunks():
        for _ in range(40):
            yield b"v 0 0 0\n" * 1000

    async def go():
        before = _files(editor.folder), _files(outside), editor.revision
        async with served(editor, dist, upload_limit=64 * 1024) as srv:
            answers = {
                "traversal": await _upload(srv, "mesh", "../../x.obj", TRIANGLES),
                "absolute": await _upload(srv, "mesh", str(outside / "y.obj"), TRIANGLES),
                "hidden": await _upload(srv, "mesh", ".bashrc.obj", TRIANGLES),
                "type": await _upload(srv, "mesh", "notes.txt", TRIANGLES),
                "image as mesh": await _upload(srv, "mesh", "photo.png", TRIANGLES),
                "kind": await _upload(srv, "script", "x.obj", TRIANGLES),
                "broken mesh": await _upload(srv, "mesh", "broken.ply", BROKEN_PLY),
                "broken brdf": await _upload(srv, "brdf", "metal.binary", b"\0" * 100),
                "broken image": await _upload(srv, "image", "sky.hdr", b"#?RADIANCE\n"),
                "too big": await _upload(srv, "mesh", "big.obj", big),
                "too big, streamed": await _upload(srv, "mesh", "stream.obj", chunks()),
            }
        return before, answers

    before, answers = run(go())
    status = {k: s for k, (s, _) in answers.items()}
    assert status == {"traversal": 400, "absolute": 400, "hidden": 400, "type": 415,
                      "image as mesh": 415, "kind": 400, "broken mesh": 400, "broken brdf": 400,
                      "broken image": 400, "too big": 413, "too big, streamed": 413}
    assert (_files(editor.folder), _files(outside), editor.revision) == before
    message = answers["broken mesh"][1]["error"]
    assert message.startswith("broken.ply: ") and ".upload" not in message and "\n" not in message
    assert "MERL" in answers["broken brdf"][1]["error"]


def test_a_broken_upload_leaves_the_design_untouched(editor, dist):
    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            _, state, lighting = await c.hello()
            status, _ = await _upload(srv, "mesh", "broken.ply", BROKEN_PLY)
            _, state2, lighting2 = await c.hello()
            return status, state, lighting, state2, lighting2

    status, state, lighting, state2, lighting2 = run(go())
    assert status == 400
    assert {k: v for k, v in state.items() if k != "_t"} == {
        k: v for k, v in state2.items() if k != "_t"}
    exact(lighting["_arrays"]["coeffs"], lighting2["_arrays"]["coeffs"])


def test_a_meshes_folder_that_leads_outside_is_refused(tmp_path, dist, outside):
    ed = Document.open(new_project(tmp_path / "p"))
    (tmp_path / "p" / "meshes").symlink_to(outside, target_is_directory=True)

    async def go():
        async with served(ed, dist) as srv:
            return await _upload(srv, "mesh", "z.obj", TRIANGLES)

    before = _files(outside)
    status, answer = run(go())
    assert status == 400 and "leaves the project folder" in answer["error"]
    assert _files(outside) == before


def test_scene_paths_outside_the_project_folder_are_refused(editor, dist, outside):
    (editor.folder / "meshes").mkdir(exist_ok=True)
    link = editor.folder / "meshes" / "link.obj"
    if not link.exists():
        link.symlink_to(outside / "tetra.obj")
    (editor.folder / "meshes" / "bad.ply").write_bytes(BROKEN_PLY)
    lambert = {"type": "lambert", "albedo": [0.8, 0.8, 0.8]}

    def scene(mesh: str) -> dict:
        return {"type": "scene.set", "scene": {"objects": [
            {"name": "thing", "mesh": mesh, "material": lambert}], "ground": True,
            "basis": 162}}

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            saved, revision = editor.path.read_bytes(), editor.revision
            errors = {mesh: await c.expect_error(scene(mesh)) for mesh in [
                "../outside/tetra.obj", str(outside / "tetra.obj"), "meshes/link.obj",
                "meshes/missing.obj", "meshes/bad.ply", "builtin:teapot"]}
            merl = await c.expect_error({"type": "scene.set", "scene": {"objects": [
                {"name": "b", "mesh": "builtin:bunny",
                 "material": {"type": "merl", "path": str(outside / "x.binary")}}],
                "ground": False, "basis": 162}})
            return saved, revision, errors, merl

    saved, revision, errors, merl = run(go())
    assert editor.path.read_bytes() == saved and editor.revision == revision
    words = ["leaves the project folder", "absolute paths are refused",
             "leaves the project folder", "missing.obj", "bad.ply", "teapot"]
    for (mesh, error), word in zip(errors.items(), words, strict=True):
        assert word in error["message"], (mesh, error)
    assert "absolute" in merl["message"]


def test_export_is_the_committed_environment_as_exr_and_hdr(editor, dist, tmp_path):
    async def go():
        async with served(editor, dist) as srv:
            got = {}
            for fmt in ("exr", "hdr"):
                async with srv.http.get(f"{srv.base}/api/export", params={
                        "format": fmt, "width": "256", "preset": "blender"},
                        headers={"X-Envpaint-Token": srv.token}) as r:
                    got[fmt] = (r.status, r.headers.get("Content-Disposition", ""),
                                await r.read())
            bad = []
            for params in ({"format": "png"}, {"width": "32"}, {"width": "9000"},
                           {"width": "abc"}, {"preset": "maya"}):
                async with srv.http.get(f"{srv.base}/api/export", params=params,
                                        headers={"X-Envpaint-Token": srv.token}) as r:
                    bad.append(r.status)
            return got, bad

    got, bad = run(go())
    expected = environment_image(editor.design.basis, editor.design.lighting, 256,
                                 preset="blender")
    status, disposition, data = got["exr"]
    assert status == 200 and "attachment" in disposition and ".exr" in disposition
    path = tmp_path / "env.exr"
    path.write_bytes(data)
    with OpenEXR.File(str(path)) as f:
        pixels = f.channels()["RGB"].pixels
    assert pixels.shape == (128, 256, 3)
    close(pixels, expected, rtol=1e-6, atol=1e-7)
    status, disposition, data = got["hdr"]
    assert status == 200 and ".hdr" in disposition
    exact(parse_hdr(data), parse_hdr(encode_hdr(expected)))
    assert bad == [400] * 5


def test_static_files_stay_inside_the_page_folder(editor, dist):
    async def go():
        async with served(editor, dist) as srv:
            out = {}
            for path in ["/assets/app.js", "/assets/leak.txt", "/../../etc/passwd",
                         "/assets/%2e%2e/%2e%2e/etc/passwd", "/assets/..%2f..%2fetc%2fpasswd",
                         "/.hidden", "/missing.js"]:
                async with srv.http.get(srv.base + path, headers={"X-Envpaint-Token": srv.token},
                                        allow_redirects=False) as r:
                    out[path] = (r.status, await r.text())
            return out

    out = run(go())
    assert out.pop("/assets/app.js")[0] == 200
    for path, (status, text) in out.items():
        assert status in (403, 404), path
        assert "not for the page" not in text and "root:" not in text, path


def test_two_designers_in_one_browser_keep_their_own_cookies(editor, dist):
    """Cookies ignore ports: the second server's cookie must not lock the first one out."""
    async def go():
        async with served(editor, dist) as a, served(editor, dist) as b:
            async with aiohttp.ClientSession(cookie_jar=cookie_jar()) as browser:
                for srv in (a, b):
                    async with browser.get(f"{srv.base}/?token={srv.token}") as r:
                        assert r.status == 200
                statuses = []
                for srv in (a, b):
                    async with browser.get(f"{srv.base}/assets/app.js") as r:
                        statuses.append(r.status)
                return statuses

    assert run(go()) == [200, 200]
