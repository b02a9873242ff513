"""The one table of the files envpaint reads, by kind (``envpaint/data/filetypes.json``).

The engine's loaders, the server's uploads and the page (which imports the JSON when it is
built) all take their file endings from it, so a file one of them accepts the others do
too. ``MESH.accepts(name)`` says whether a name has one of a kind's endings (in any case).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import PurePath


@dataclass(frozen=True)
class FileType:
    """One kind of file: ``endings`` lower case with the dot; ``folder`` is where an
    upload of it goes in the project folder; ``what`` and ``names`` are for messages."""

    kind: str
    what: str
    names: str
    folder: str
    endings: tuple[str, ...]

    def accepts(self, name: str | PurePath) -> bool:
        return str(name).lower().endswith(self.endings)


def _load() -> dict[str, FileType]:
    text = resources.files("envpaint").joinpath("data/filetypes.json").read_text("utf-8")
    table = json.loads(text)
    return {kind: FileType(kind, row["what"], row["names"], row["folder"], tuple(row["endings"]))
            for kind, row in table.items() if not kind.startswith("$")}


TYPES = _load()
MESH, GLTF, BRDF, IMAGE, PLATE, PROJECT, ENVIRONMENT = (TYPES[k] for k in (
    "mesh", "gltf", "brdf", "image", "plate", "project", "environment"))

