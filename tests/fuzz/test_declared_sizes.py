"""Files whose headers declare absurd sizes are refused at once, before allocating.

Each case runs under tracemalloc (which sees numpy's buffers whether touched or not)
and a clock: refused with the parser's error, within a second, having allocated less
than a few MiB. Pillow allocates outside tracemalloc's view, so the image cases also
check that no pixel was decoded.
"""

from __future__ import annotations

import json
import re
import struct
import time
import zlib
from collections.abc import Callable

import numpy as np
import pytest
import trimesh
from PIL import ImageFile

from envpaint.errors import ImageError, InputError, MeshError, ProjectError
from envpaint.io.exr import parse_exr
from envpaint.io.hdr import parse_hdr
from envpaint.io.images import parse_image
from envpaint.io.mesh import parse_mesh
from envpaint.materials.merl import BRDFError, parse_merl
from envpaint.project import parse_project
from tests.fuzz.support import CaseCounter, check_case
from tests.fuzz.test_exr_fuzz import SEEDS as EXR_SEEDS
from tests.fuzz.test_images_fuzz import JPEGS, PNGS, jpeg_with_size, png_with_size
from tests.fuzz.test_mesh_fuzz import SEEDS as MESH_SEEDS
from tests.fuzz.test_mesh_fuzz import _glb, _glb_parts

SOURCE = "huge-file"
MAX_SECONDS = 1.0
MAX_BYTES = 4 * 2**20


def refused(parse: Callable[[], object], error: type[InputError], cases: CaseCounter,
            parser: str) -> str:
    start = time.perf_counter()
    result = check_case(parse, error, SOURCE, cases, parser, trace_memory=True,
                        max_bytes=MAX_BYTES)
    took = time.perf_counter() - start
    assert isinstance(result, error), f"{parser}: accepted"
    assert took < MAX_SECONDS, f"{parser}: took {took:.2f} s to refuse"
    return str(result)


def _exr_window(seed: bytes, x1: int, y1: int) -> bytes:
    at = seed.index(b"dataWindow\0box2i\0") + len(b"dataWindow\0box2i\0") + 4
    return seed[:at] + struct.pack("<4i", 0, 0, x1, y1) + seed[at + 16:]


HDR_HEADER = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n"


@pytest.mark.parametrize(("resolution", "message"), [
    (b"-Y 32768 +X 32768", "truncated"), (b"-Y 999999999 +X 999999999", "too large"),
    (b"-Y 1 +X 32768", "truncated")])
def test_hdr(cases: CaseCounter, resolution: bytes, message: str) -> None:
    data = HDR_HEADER + resolution + b"\n" + bytes(100)
    assert message in refused(lambda: parse_hdr(data, SOURCE), ImageError, cases, "hdr")


@pytest.mark.parametrize(("x1", "y1", "message"), [
    (32767, 32767, "too large"), (2**31 - 2, 0, "too large"), (16383, 8191, "cannot hold"),
    (4095, 4095, "cannot hold"), (99, 4095, "truncated: the header declares")])
def test_exr(cases: CaseCounter, x1: int, y1: int, message: str) -> None:
    data = _exr_window(EXR_SEEDS[3], x1, y1)  # a ZIP-compressed RGB FLOAT file
    assert message in refused(lambda: parse_exr(data, SOURCE), ImageError, cases, "exr")


def test_exr_second_part(cases: CaseCounter) -> None:
    """The bindings allocate every part: a huge second part is refused too."""
    seed = EXR_SEEDS[-1]  # two parts
    key = b"dataWindow\0box2i\0"
    at = seed.index(key, seed.index(key) + 1) + len(key) + 4
    data = seed[:at] + struct.pack("<4i", 0, 0, 16383, 8191) + seed[at + 16:]
    assert "cannot hold" in refused(lambda: parse_exr(data, SOURCE), ImageError, cases, "exr")


def test_merl(cases: CaseCounter) -> None:
    data = struct.pack("<3i", 90, 90, 180) + bytes(1000)
    assert "truncated" in refused(lambda: parse_merl(data, SOURCE), BRDFError, cases, "merl")


def _ply(ascii_or_binary: int, vertices: int, faces: int) -> bytes:
    seed = MESH_SEEDS["ply"][ascii_or_binary]
    seed = re.sub(rb"element vertex \d+", b"element vertex %d" % vertices, seed, count=1)
    return re.sub(rb"element face \d+", b"element face %d" % faces, seed, count=1)


def _glb_count(count: int) -> bytes:
    document, binary = _glb_parts(MESH_SEEDS["glb"][0])
    for accessor in document["accessors"]:
        accessor["count"] = count
    return _glb(document, binary)


MESHES = {
    "ply binary, 10^9 vertices": ("ply", _ply(1, 10**9, 12)),
    "ply binary, 10^9 faces": ("ply", _ply(1, 8, 10**9)),
    "ply ascii, 10^9 vertices": ("ply", _ply(0, 10**9, 10**9)),
    "stl binary, 2^32-1 triangles": (
        "stl", MESH_SEEDS["stl"][1][:80] + struct.pack("<I", 2**32 - 1)
        + MESH_SEEDS["stl"][1][84:]),
    "glb, 10^9 per accessor": ("glb", _glb_count(10**9)),
    "off, 10^9 vertices and faces": (
        "off", MESH_SEEDS["off"][0].replace(b"8 12 0", b"1000000000 1000000000 0", 1)),
    "obj, a face on vertex 10^9": ("obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 1000000000\n"),
}


@pytest.mark.parametrize("name", list(MESHES))
def test_meshes(cases: CaseCounter, name: str) -> None:
    kind, data = MESHES[name]
    parse_mesh(MESH_SEEDS[kind][0], kind)  # trimesh's importers are loaded first
    refused(lambda: parse_mesh(data, kind, SOURCE), MeshError, cases, f"mesh {kind}")


@pytest.fixture
def no_decoding(monkeypatch: pytest.MonkeyPatch) -> list[object]:
    """Pillow's pixel decoding, watched: the list holds a call per image decoded."""
    calls: list[object] = []
    real = ImageFile.ImageFile.load

    def load(self: ImageFile.ImageFile) -> object:
        calls.append(self)
        return real(self)

    monkeypatch.setattr(ImageFile.ImageFile, "load", load)
    return calls


def _bomb_png(width: int, height: int) -> bytes:
    """A real 1-bit PNG of width x height zero pixels: a few dozen KiB of zlib."""
    ihdr = struct.pack(">IIBBBBB", width, height, 1, 0, 0, 0, 0)
    idat = zlib.compress(bytes((1 + -(-width // 8)) * height), 9)

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(
            ">I", zlib.crc32(kind + body))

    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(
        b"IEND", b"")


IMAGES = {
    "png bomb, 20000 x 20000": ("png", _bomb_png(20000, 20000), "too large"),
    "png, 100000 x 100000 declared": ("png", png_with_size(PNGS[0], 100000, 100000),
                                      "too large"),
    "png, 8192 x 4096 declared in a tiny file": ("png", png_with_size(PNGS[1], 8192, 4096),
                                                 "cannot hold"),
    "jpeg, 65535 x 65535 declared": ("jpg", jpeg_with_size(JPEGS[0], 65535, 65535),
                                     "too large"),
    "jpeg, 8000 x 4000 declared in a tiny file": ("jpg", jpeg_with_size(JPEGS[0], 8000, 4000),
                                                  "cannot hold"),
}


@pytest.mark.parametrize("name", list(IMAGES))
def test_images(cases: CaseCounter, no_decoding: list[object], name: str) -> None:
    kind, data, message = IMAGES[name]
    assert message in refused(lambda: parse_image(data, kind, SOURCE), ImageError, cases,
                              f"image {kind}")
    assert no_decoding == []


def test_a_real_large_png_within_the_limits_decodes(no_decoding: list[object]) -> None:
    """The checks above refuse nothing real: a flat 8192 x 4096 1-bit PNG (4 KiB) loads."""
    data = _bomb_png(8192, 4096)
    image = parse_image(data, "png", SOURCE)
    assert image.shape == (4096, 8192, 3) and len({id(im) for im in no_decoding}) == 1
    assert not image.any()


@pytest.mark.parametrize("text", ["[" * 10**6, '{"a":' * 10**6, "1" * 10**6])
def test_projects(cases: CaseCounter, text: str) -> None:
    refused(lambda: parse_project(text, SOURCE), ProjectError, cases, "project")


def test_a_project_of_many_bad_strokes_is_refused_at_the_first(cases: CaseCounter) -> None:
    text = json.dumps({"format": "envpaint-project", "version": 1,
                       "strokes": [[[[]]]] * 10**5})
    start = time.perf_counter()
    message = str(check_case(lambda: parse_project(text, SOURCE), ProjectError, SOURCE, cases,
                             "project"))
    assert "strokes[0]: must be an object" in message  # the old check reported the last
    assert time.perf_counter() - start < 30  # a hang guard: the old check took 17 s


def test_the_checks_can_fail(cases: CaseCounter) -> None:
    """A parser that allocates from a header is caught by the memory bound."""
    with pytest.raises(AssertionError, match="allocated"):
        refused(lambda: np.ones(2**24), ImageError, cases, "self-test")
    assert trimesh  # imported for the importers' warm-up above
