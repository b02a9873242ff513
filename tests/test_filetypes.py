"""The one table of file types (envpaint/data/filetypes.json): the engine's loaders, the
server's uploads and the command line take their endings from it, and no module lists
them by hand."""

from __future__ import annotations

import json
import re
from importlib import resources
from pathlib import Path

import pytest
import trimesh

from envpaint import filetypes
from envpaint.document import workspace
from envpaint.io.images import LOAD_TYPES
from envpaint.io.mesh import MESH_TYPES, parse_mesh
from envpaint.server.files import UPLOADS, upload_name

ENGINE = Path(__file__).resolve().parents[1] / "envpaint"


def table() -> dict[str, dict[str, object]]:
    text = resources.files("envpaint").joinpath("data/filetypes.json").read_text("utf-8")
    return {k: v for k, v in json.loads(text).items() if not k.startswith("$")}


def test_the_table_is_well_formed() -> None:
    for kind, row in table().items():
        assert set(row) == {"what", "names", "folder", "endings"}, kind
        endings = row["endings"]
        assert isinstance(endings, list) and endings, kind
        assert all(re.fullmatch(r"\.[a-z0-9]+", e) for e in endings), kind
        assert len(set(endings)) == len(endings), kind
    assert set(table()["gltf"]["endings"]) <= set(table()["mesh"]["endings"])  # type: ignore[arg-type]


def test_the_engine_and_the_server_use_the_table() -> None:
    rows = table()
    assert MESH_TYPES == tuple(e.lstrip(".") for e in rows["mesh"]["endings"])  # type: ignore[union-attr]
    assert LOAD_TYPES == tuple(rows["image"]["endings"])  # type: ignore[arg-type]
    assert workspace.MESH_SUFFIXES == tuple(rows["mesh"]["endings"])  # type: ignore[arg-type]
    for kind, (folder, endings, _loader) in UPLOADS.items():
        assert (folder, list(endings)) == (rows[kind]["folder"], rows[kind]["endings"]), kind


@pytest.mark.parametrize("ending", filetypes.MESH.endings)
def test_every_mesh_ending_loads(ending: str) -> None:
    """The table claims no ending the mesh loader cannot read (a box in each format)."""
    box = trimesh.creation.box()
    if ending == ".gltf":  # one file: its buffers embedded (an upload is one file)
        data: bytes = trimesh.exchange.gltf.export_gltf(box, embed_buffers=True)["model.gltf"]
    else:
        exported = box.export(file_type=ending.lstrip("."))
        data = exported if isinstance(exported, bytes) else exported.encode()
    mesh = parse_mesh(data, ending, "box")
    assert len(mesh.faces) == 12


def test_a_gltf_upload_is_a_mesh() -> None:
    """The page offers .gltf (it imports the table): the upload takes it too."""
    _stem, ending = upload_name("Box.GLTF")
    assert ending in UPLOADS["mesh"][1] and filetypes.MESH.accepts("Box.GLTF")
    assert filetypes.GLTF.accepts("a/duck.glb") and not filetypes.GLTF.accepts("a/duck.obj")


def test_no_module_lists_mesh_endings_by_hand() -> None:
    """Two quoted mesh endings side by side, outside the table, are a second copy that will
    drift (as the mesh list did: .gltf on the page, not in the upload). Image endings are
    left out: the formats written (.exr, .hdr, .png) are a list of their own."""
    kinds = [filetypes.MESH, filetypes.GLTF]
    offenders = []
    for path in ENGINE.rglob("*.py"):
        text = path.read_text("utf-8")
        for t in kinds:
            quoted = "|".join(re.escape(e) for e in t.endings)
            if re.search(rf"""["']({quoted})["']\s*,\s*["']({quoted})["']""", text):
                offenders.append(f"{path.relative_to(ENGINE.parent)}: {t.kind}")
    assert offenders == []

