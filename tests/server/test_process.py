"""`envpaint serve` as a user runs it (a subprocess): who may talk to it, restarts, the
workspace, a mesh argument, a missing page, Ctrl+C."""

from __future__ import annotations

import json
import os
import signal
import subprocess

import aiohttp
import numpy as np
import trimesh

from envpaint.project import load_project
from tests.tolerance import close

from .client import Client, cookie_jar
from .conftest import SURFACE, new_project, run, serve_command, start_process, stroke


async def _status(base: str, path: str = "/", **kwargs) -> int:
    async with aiohttp.ClientSession(cookie_jar=cookie_jar()) as http:
        async with http.get(base + path, allow_redirects=False, **kwargs) as r:
            return r.status


async def _ws_status(base: str, query: str = "", **kwargs) -> int:
    async with aiohttp.ClientSession() as http:
        try:
            ws = await http.ws_connect(base.replace("http", "ws", 1) + "/ws" + query, **kwargs)
        except aiohttp.WSServerHandshakeError as exc:
            return exc.status
        await ws.close()
        return 101


def test_http_needs_the_token_and_this_servers_host(server_process):
    s = server_process
    host = {"Host": f"127.0.0.1:{s.port}"}

    async def go():
        return {
            "no token": await _status(s.base),
            "wrong token": await _status(s.base, "/?token=" + "x" * len(s.token)),
            "non-ascii token": await _status(s.base, "/?token=é"),
            "token": await _status(s.base, f"/?token={s.token}"),
            "asset, no token": await _status(s.base, "/assets/app.js"),
            "asset, header": await _status(s.base, "/assets/app.js",
                                           headers={"X-Envpaint-Token": s.token}),
            "export, no token": await _status(s.base, "/api/export?format=exr&width=64"),
            "localhost": await _status(s.base, f"/?token={s.token}",
                                       headers={"Host": f"localhost:{s.port}"}),
            "foreign host": await _status(s.base, f"/?token={s.token}",
                                          headers={"Host": f"evil.example:{s.port}"}),
            "other port": await _status(s.base, f"/?token={s.token}",
                                        headers={"Host": f"127.0.0.1:{s.port + 1}"}),
            "foreign origin": await _status(s.base, "/api/export?format=exr&width=64",
                                            headers={**host, "Origin": "http://127.0.0.1:1",
                                                     "X-Envpaint-Token": s.token}),
            "cross-site": await _status(s.base, f"/?token={s.token}",
                                        headers={"Sec-Fetch-Site": "same-site"}),
        }

    got = run(go())
    assert got == {"no token": 403, "wrong token": 403, "non-ascii token": 403, "token": 200,
                   "asset, no token": 403, "asset, header": 200, "export, no token": 403,
                   "localhost": 200, "foreign host": 403, "other port": 403,
                   "foreign origin": 403, "cross-site": 403}


def test_the_page_sets_an_httponly_strict_cookie_that_then_suffices(server_process):
    s = server_process

    async def go():
        async with aiohttp.ClientSession(cookie_jar=cookie_jar()) as http:
            async with http.get(f"{s.base}/?token={s.token}") as r:
                cookie = "\n".join(r.headers.getall("Set-Cookie", []))
                policy = r.headers.get("Referrer-Policy")
            async with http.get(f"{s.base}/assets/app.js") as r:
                asset = r.status
            ws = await http.ws_connect(f"{s.base.replace('http', 'ws')}/ws", origin=s.base,
                                       max_msg_size=0)  # the cookie alone
            c = Client(ws)
            _, state, _ = await c.hello()
            await c.close()
            return cookie, policy, asset, state

    cookie, policy, asset, state = run(go())
    assert f"envpaint_token={s.token}" in cookie and "HttpOnly" in cookie
    assert f"envpaint_token_{s.port}={s.token}" in cookie
    assert "SameSite=Strict" in cookie and policy == "no-referrer"
    assert asset == 200 and state["type"] == "state"


def test_the_websocket_needs_the_token_and_this_servers_origin(server_process):
    s = server_process

    async def go():
        return {
            "no token": await _ws_status(s.base, origin=s.base),
            "wrong token": await _ws_status(s.base, "?token=nope", origin=s.base),
            "no origin": await _ws_status(s.base, f"?token={s.token}"),
            "foreign origin": await _ws_status(s.base, f"?token={s.token}",
                                               origin="http://evil.example"),
            "other port": await _ws_status(s.base, f"?token={s.token}",
                                           origin=f"http://127.0.0.1:{s.port + 1}"),
            "localhost": await _ws_status(s.base, f"?token={s.token}",
                                          origin=f"http://localhost:{s.port}"),
            "good": await _ws_status(s.base, f"?token={s.token}", origin=s.base),
        }

    assert run(go()) == {"no token": 403, "wrong token": 403, "no origin": 403,
                         "foreign origin": 403, "other port": 403, "localhost": 101,
                         "good": 101}


def test_an_oversized_frame_is_refused_and_the_server_carries_on(server_process):
    s = server_process

    async def go():
        async with aiohttp.ClientSession() as http:
            ws = await http.ws_connect(f"{s.base.replace('http', 'ws')}/ws?token={s.token}",
                                       origin=s.base, max_msg_size=0)
            try:  # the server may hang up while the frame is still being sent
                await ws.send_str(json.dumps({"type": "hello", "seq": 1, "pad": "x" * (5 << 20)}))
                closed = (await ws.receive(timeout=30)).type
            except ConnectionError:
                closed = aiohttp.WSMsgType.CLOSED
            c = await Client.connect(http, s.base, s.token)
            _, state, _ = await c.hello()
            await c.close()
            return closed, state

    closed, state = run(go())
    assert closed in (aiohttp.WSMsgType.CLOSE, aiohttp.WSMsgType.CLOSED,
                           aiohttp.WSMsgType.CLOSING, aiohttp.WSMsgType.ERROR)
    assert state["type"] == "state"


def test_a_restart_brings_back_the_same_design(tmp_path, dist):
    project = new_project(tmp_path / "p")
    s = start_process([str(project)], dist=dist, home=tmp_path / "home", log=tmp_path / "log")

    async def edit(base, token):
        async with aiohttp.ClientSession() as http:
            c = await Client.connect(http, base, token)
            await c.hello()
            for k, point in enumerate(SURFACE[:2]):
                await c.change({"type": "stroke.add",
                                "stroke": stroke((0.3 + 0.5 * k, 0.6, 0.9 - 0.4 * k), point)})
            await c.change({"type": "rotation.set", "rotation": [0.1, -0.4, 0.05]})
            await c.change({"type": "prior.set", "color": [0.3, 0.35, 0.45]})
            _, state, lighting = await c.hello()
            await c.close()
            return state, lighting

    async def look(base, token):
        async with aiohttp.ClientSession() as http:
            c = await Client.connect(http, base, token)
            _, state, lighting = await c.hello()
            await c.close()
            return state, lighting

    try:
        state, lighting = run(edit(s.base, s.token))
    finally:
        assert s.stop(signal.SIGINT) == 0
    assert "stopped" in (tmp_path / "log").read_text()
    again = start_process([str(project), "--port", str(s.port)], dist=dist,
                          home=tmp_path / "home", log=tmp_path / "log")
    try:
        assert again.port == s.port and again.token != s.token  # a new token every session
        state2, lighting2 = run(look(again.base, again.token))
    finally:
        again.stop()
    for key in ("strokes", "rotation", "prior", "scene", "camera"):
        assert state2[key] == state[key], key
    close(lighting2["_arrays"]["coeffs"], lighting["_arrays"]["coeffs"], rtol=1e-5, atol=1e-7)
    assert len(load_project(project).strokes) == len(state["strokes"])


def test_no_argument_opens_the_workspace_design(tmp_path, dist):
    home = tmp_path / "home"
    ready = tmp_path / "ready.txt"
    s = start_process(["--ready-file", str(ready)], dist=dist, home=home, log=tmp_path / "log")
    try:
        url = ready.read_text().strip()
        assert url == f"{s.base}/?token={s.token}"

        async def go():
            async with aiohttp.ClientSession() as http:
                c = await Client.connect(http, s.base, s.token)
                _, state, _ = await c.hello()
                await c.close()
                return state

        state = run(go())
    finally:
        assert s.stop(signal.SIGTERM) == 0
    assert state["project"] == {"name": "untitled", "folder": str(home.resolve())}
    assert (home / "untitled.json").is_file()
    assert [s["id"] for s in state["strokes"]] == [
        s.id for s in load_project(home / "untitled.json").strokes]


def test_a_mesh_argument_makes_a_project_beside_it(tmp_path, dist):
    mesh = tmp_path / "models" / "pebble.stl"
    mesh.parent.mkdir()
    sphere = trimesh.creation.icosphere(subdivisions=2)
    sphere.apply_scale(40.0)  # millimetres, say
    mesh.write_bytes(sphere.export(file_type="stl"))
    s = start_process([str(mesh)], dist=dist, home=tmp_path / "home", log=tmp_path / "log",
                      env={"ENVPAINT_CACHE": str(tmp_path / "cache")})
    s.stop()
    project = load_project(mesh.with_suffix(".json"))
    (obj,) = project.scene.objects
    assert obj.mesh == "pebble.stl" and obj.material.type == "lambert"
    assert project.scene.ground is not None and obj.transform is not None
    assert np.isclose(obj.transform[0], 1 / 80.0)  # unit size


def test_a_missing_page_is_one_clear_line(tmp_path):
    result = subprocess.run(serve_command(str(new_project(tmp_path / "p"))),
                            capture_output=True, text=True, timeout=120,
                            env=dict(os.environ, ENVPAINT_WEB_DIST=str(tmp_path / "nothing")))
    assert result.returncode == 2 and result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "./run" in lines[0] and "Traceback" not in result.stderr


def test_a_non_loopback_host_warns(tmp_path, dist):
    s = start_process([str(new_project(tmp_path / "p")), "--host", "0.0.0.0"], dist=dist,
                      home=tmp_path / "home", log=tmp_path / "log")
    try:
        assert run(_status(s.base, f"/?token={s.token}")) == 200
    finally:
        s.stop()
    log = (tmp_path / "log").read_text()
    assert "warning: listening on 0.0.0.0, not only on this machine" in log


def test_by_default_it_listens_on_127_0_0_1_only(server_process):
    import socket

    import psutil

    s = server_process
    listening = [c.laddr for c in psutil.Process(s.process.pid).net_connections(kind="inet")
                 if c.status == psutil.CONN_LISTEN]
    assert [(a.ip, a.port) for a in listening] == [("127.0.0.1", s.port)]
    with socket.socket() as other:  # another loopback address of this machine: nobody there
        other.settimeout(5)
        assert other.connect_ex(("127.0.0.2", s.port)) != 0
