"""Fuzzed mesh uploads (OBJ, PLY ascii and binary, STL ascii and binary, GLB, OFF):
only MeshError, naming the file, ever escapes parse_mesh."""

from __future__ import annotations

import json
import re
import struct

import numpy as np
import trimesh
from hypothesis import given
from hypothesis import strategies as st

from envpaint.errors import MeshError
from envpaint.io.mesh import parse_mesh
from tests.fuzz.support import CaseCounter, check_case, edits, fuzz_settings, mutate

SOURCE = "fuzz-upload"


def _export(mesh: trimesh.Trimesh, file_type: str, **options: object) -> bytes:
    out = mesh.export(file_type=file_type, **options)
    return out.encode() if isinstance(out, str) else out


_BOX = trimesh.creation.box()
_BALL = trimesh.creation.icosphere(1)
SEEDS: dict[str, list[bytes]] = {
    "obj": [_export(_BOX, "obj"), _export(_BALL, "obj"),
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvn 0 0 1\n"
            b"f 1/1/1 2/1/1 3/1/1\nf -1 -2 -3\nf 1 2 3 4\ng part\nusemtl red\nf 2 3 4\n"],
    "ply": [_export(_BOX, "ply", encoding="ascii"), _export(_BOX, "ply", encoding="binary"),
            _export(_BALL, "ply", encoding="binary")],
    "stl": [_export(_BOX, "stl_ascii"), _export(_BOX, "stl"), _export(_BALL, "stl")],
    "glb": [_export(_BOX, "glb"), _export(_BALL, "glb")],
    "off": [_export(_BOX, "off")],
}
ALL = [(kind, seed) for kind, seeds in SEEDS.items() for seed in seeds]


def valid(mesh: trimesh.Trimesh) -> None:
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    assert len(v) and len(f) and f.shape[1] == 3
    assert np.isfinite(v).all() and f.min() >= 0 and f.max() < len(v)
    assert mesh.area > 0


def parse(data: bytes, kind: str, cases: CaseCounter) -> None:
    check_case(lambda: parse_mesh(data, kind, SOURCE), MeshError, SOURCE, cases,
               f"mesh {kind}", valid=valid)


@fuzz_settings(150)
@given(seed=st.sampled_from(ALL), changes=edits)
def test_mutated_files(cases: CaseCounter, seed: tuple[str, bytes], changes: list) -> None:
    kind, data = seed
    parse(mutate(data, changes), kind, cases)


def _header_end(kind: str, data: bytes) -> int:
    if kind == "ply":
        return data.index(b"end_header") + 11
    if kind == "glb":
        return 20 + struct.unpack_from("<I", data, 12)[0]
    return min(len(data), 120)


@fuzz_settings(150)
@given(seed=st.sampled_from(ALL), changes=edits)
def test_mutated_headers(cases: CaseCounter, seed: tuple[str, bytes], changes: list) -> None:
    kind, data = seed
    parse(mutate(data, changes, focus=_header_end(kind, data)), kind, cases)


_NUMBER = re.compile(rb"-?\d+(\.\d+)?(e[-+]?\d+)?")
_ODD_NUMBERS = st.sampled_from([b"nan", b"inf", b"-inf", b"1e999", b"-0", b"0",
                                b"4294967296", b"99999999999999999999", b"-99999999",
                                b"1e-999", b"0x10", b"", b"1.5.5", b"1000000000"])


@fuzz_settings(150)
@given(seed=st.sampled_from([(k, s) for k, s in ALL if s.isascii()]),
       picks=st.lists(st.tuples(st.integers(0, 10**6), _ODD_NUMBERS), min_size=1,
                      max_size=5))
def test_odd_numbers_in_text_files(cases: CaseCounter, seed: tuple[str, bytes],
                                   picks: list[tuple[int, bytes]]) -> None:
    """OBJ, ASCII PLY/STL and OFF with numbers (coordinates, indices, counts) swapped for
    NaN, infinities, huge and out-of-range values."""
    kind, data = seed
    for pick, literal in picks:
        spans = [m.span() for m in _NUMBER.finditer(data)]
        start, end = spans[pick % len(spans)]
        data = data[:start] + literal + data[end:]
    parse(data, kind, cases)


_COUNTS = st.sampled_from([0, 1, 2, 3, 7, 2**16, 2**31 - 1, 2**32 - 1, 10**9, 10**12])


@fuzz_settings(60)
@given(seed=st.sampled_from(SEEDS["ply"]), vertices=_COUNTS, faces=_COUNTS)
def test_ply_declared_counts(cases: CaseCounter, seed: bytes, vertices: int,
                             faces: int) -> None:
    data = re.sub(rb"element vertex \d+", b"element vertex %d" % vertices, seed, count=1)
    data = re.sub(rb"element face \d+", b"element face %d" % faces, data, count=1)
    parse(data, "ply", cases)


@fuzz_settings(40)
@given(seed=st.sampled_from(SEEDS["stl"][1:]), count=_COUNTS)
def test_binary_stl_declared_counts(cases: CaseCounter, seed: bytes, count: int) -> None:
    parse(seed[:80] + struct.pack("<I", count & 0xFFFFFFFF) + seed[84:], "stl", cases)


def _glb(document: dict, binary: bytes) -> bytes:
    text = json.dumps(document).encode()
    text += b" " * (-len(text) % 4)
    binary += b"\0" * (-len(binary) % 4)
    chunks = (struct.pack("<I", len(text)) + b"JSON" + text
              + struct.pack("<I", len(binary)) + b"BIN\0" + binary)
    return b"glTF" + struct.pack("<II", 2, 12 + len(chunks)) + chunks


def _glb_parts(data: bytes) -> tuple[dict, bytes]:
    n = struct.unpack_from("<I", data, 12)[0]
    document = json.loads(data[20:20 + n])
    return document, data[28 + n:]


@fuzz_settings(100)
@given(seed=st.sampled_from(SEEDS["glb"]), data=st.data())
def test_glb_declared_sizes(cases: CaseCounter, seed: bytes, data: st.DataObject) -> None:
    """glTF accessors and buffer views that declare absurd counts, offsets and lengths."""
    document, binary = _glb_parts(seed)
    for _ in range(data.draw(st.integers(1, 3))):
        group = data.draw(st.sampled_from(["accessors", "bufferViews", "buffers", "meshes"]))
        items = document.get(group) or [{}]
        item = items[data.draw(st.integers(0, len(items) - 1))]
        key = data.draw(st.sampled_from(
            ["count", "byteOffset", "byteLength", "byteStride", "componentType", "type",
             "bufferView", "buffer", "primitives", "min", "max", "indices", "uri"]))
        item[key] = data.draw(_COUNTS | st.sampled_from(
            [-1, 5126, 5125, 5123, 5121, "VEC3", "SCALAR", "MAT4", None, [], {}, "a.bin",
             "data:application/octet-stream;base64,AAAA", 1.5]))
    parse(_glb(document, binary), "glb", cases)


@fuzz_settings(50)
@given(kind=st.sampled_from(list(SEEDS)), data=st.binary(max_size=400))
def test_random_bytes(cases: CaseCounter, kind: str, data: bytes) -> None:
    parse(data, kind, cases)
