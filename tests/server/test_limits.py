"""Resource limits: a precompute's estimate (time from the measured ray rate, memory from D's
size), a refusal above the free memory, a confirmation above the thresholds, for uploads
and for scene changes."""

from __future__ import annotations

import struct

import numpy as np
import pytest
import trimesh

from envpaint.document import Document, limits
from envpaint.document.building import transfer_cached
from envpaint.precompute.cache import ArrayCache
from tests.reliability.conftest import ball_project

from .conftest import run, served

GB = 10**9
LAMBERT = {"type": "lambert", "albedo": [0.7, 0.7, 0.7]}


def _big_ply(vertices: int, faces: int) -> bytes:
    """A binary PLY of a vertices x 1 strip: the header counts are real, so is the data."""
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {vertices}\n"
              "property float x\nproperty float y\nproperty float z\n"
              f"element face {faces}\nproperty list uchar int vertex_indices\nend_header\n")
    xyz = np.zeros((vertices, 3), np.float32)
    xyz[:, 0] = np.arange(vertices) % 2237
    xyz[:, 1] = np.arange(vertices) // 2237
    tri = np.zeros(faces, dtype=[("n", "u1"), ("i", "<i4", 3)])
    tri["n"] = 3
    k = np.arange(faces) % (vertices - 2)
    tri["i"] = np.stack([k, k + 1, k + 2], axis=1)
    return header.encode() + xyz.tobytes() + tri.tobytes()


def test_the_estimate_grows_with_the_scene_and_decides_by_the_free_memory():
    per_ray, per_entry = limits.measured_rates(162, 256)
    assert 1e-9 < per_ray < 1e-3 and 0 < per_entry < 1e-3  # measured, so plausible
    small = limits.estimate(1000, 2000, 162, 256, available=16 * GB)
    big = limits.estimate(5_000_000, 10_000_000, 162, 256, available=16 * GB)
    wide = limits.estimate(5_000_000, 10_000_000, 642, 256, available=16 * GB)
    assert small.verdict == "ok" and small.seconds < 30
    assert big.bytes >= 5_000_000 * 162 * 4 and wide.bytes >= 5_000_000 * 642 * 4
    assert wide.bytes > big.bytes > small.bytes and wide.seconds > big.seconds
    assert big.seconds == pytest.approx(5_000_000 * 256 * per_ray
                                        + 5_000_000 * 162 * per_entry, rel=1e-9)
    assert big.verdict == "refuse" and "refused" in big.message() and "5,000,000" in big.message()
    roomy = limits.estimate(5_000_000, 10_000_000, 162, 256, available=1000 * GB)
    assert roomy.verdict == "confirm"  # fits, but takes long: ask first
    assert limits.estimate(5_000_000, 10_000_000, 162, 256, cached=True,
                           available=1000 * GB).seconds < roomy.seconds


def test_header_counts_read_ply_and_binary_stl_without_decoding():
    assert limits.header_counts(_big_ply(10, 4), ".ply") == (10, 4)
    stl = b"\0" * 80 + struct.pack("<I", 6) + b"\0" * 50 * 6
    assert limits.header_counts(stl, ".stl") == (3, 6)
    assert limits.header_counts(b"solid x\n", ".stl") is None
    assert limits.header_counts(b"v 0 0 0\n", ".obj") is None


@pytest.fixture
def editor(tmp_path) -> Document:
    return Document.open(ball_project(tmp_path / "p"), cache=ArrayCache(tmp_path / "cache"))


def test_a_five_million_vertex_upload_is_refused_with_its_estimate(editor, dist, monkeypatch):
    monkeypatch.setattr(limits, "available_memory", lambda: 8 * GB)
    body = _big_ply(5_000_000, 10_000_000)  # 190 MB: under the 200 MB upload limit
    meshes = editor.folder / "meshes"

    async def go():
        async with served(editor, dist, upload_limit=200 * 2**20) as srv:
            async with srv.http.post(f"{srv.base}/api/upload", data=body,
                                     params={"kind": "mesh", "name": "huge.ply"},
                                     headers={"X-Envpaint-Token": srv.token}) as r:
                return r.status, await r.json()

    status, answer = run(go())
    estimate = answer["estimate"]
    print(f"\n5M-vertex upload: {answer['error']}")
    assert status == 413 and estimate["verdict"] == "refuse"
    assert estimate["vertices"] == 5_000_000 and estimate["faces"] == 10_000_000
    assert estimate["bytes"] >= 5_000_000 * 162 * 4 and estimate["available"] == 8 * GB
    assert "5,000,000 vertices" in answer["error"] and "8.0 GB free" in answer["error"]
    assert not meshes.exists() or not list(meshes.iterdir())  # nothing stored


def test_a_long_precompute_asks_for_confirmation_first(editor, dist, monkeypatch):
    (editor.folder / "meshes").mkdir(exist_ok=True)
    (editor.folder / "meshes" / "finer.ply").write_bytes(
        trimesh.creation.icosphere(subdivisions=5).export(file_type="ply"))
    monkeypatch.setattr(limits, "CONFIRM_SECONDS", 0.0)  # every precompute is "long"
    scene = {"objects": [{"name": "finer", "mesh": "meshes/finer.ply", "material": LAMBERT}],
             "ground": False, "basis": 162}

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            revision, saved = editor.revision, editor.path.read_bytes()
            seq = await c.send({"type": "scene.set", "scene": scene})
            asked = (await c.until(lambda m: m.get("seq") == seq
                                   and m["type"] in ("confirm", "ack", "error")))[-1]
            unchanged = (editor.revision, editor.path.read_bytes()) == (revision, saved)
            done = await c.change({"type": "scene.set", "scene": scene, "confirm": True})
            return asked, unchanged, done

    asked, unchanged, done = run(go())
    assert asked["type"] == "confirm" and asked["request"] == "scene.set" and unchanged
    assert asked["estimate"]["vertices"] == 10242 and asked["estimate"]["verdict"] == "confirm"
    assert "confirm" in asked["message"] and "10,242 vertices" in asked["message"]
    assert done["ack"] and done["state"]["scene"]["objects"][0]["mesh"] == "meshes/finer.ply"
    assert transfer_cached(editor.design.scene, 162, 256, editor.cache)


def test_a_scene_too_large_for_the_free_memory_is_refused(editor, dist, monkeypatch):
    monkeypatch.setattr(limits, "available_memory", lambda: 10**6)  # 1 MB free
    scene = {"objects": [{"name": "ball", "mesh": "ball.ply", "material": LAMBERT}],
             "ground": True, "basis": 642}

    async def go():
        async with served(editor, dist) as srv:
            c = await srv.client()
            return await c.expect_error({"type": "scene.set", "scene": scene, "confirm": True})

    error = run(go())
    assert "refused" in error["message"] and "1 MB free" in error["message"]
    assert editor.design.basis.size == 162
