"""libFuzzer targets for envpaint's parsers, through atheris (coverage-guided).

    python fuzz/targets.py <parser> [corpus folder] [libFuzzer flags, e.g. -runs=100000]
    python fuzz/targets.py <parser> --seeds <folder>   # write valid seed files there

<parser> is one of hdr, exr, merl, project, mesh, image. A target fails (libFuzzer
reports a crash and saves the input) when anything but the parser's own InputError
subclass escapes, or when its message does not name the file on one line.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import atheris

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

with atheris.instrument_imports(include=["envpaint", "trimesh", "jsonschema"]):
    from envpaint.errors import ImageError, InputError, MeshError, ProjectError
    from envpaint.io.exr import parse_exr
    from envpaint.io.hdr import parse_hdr
    from envpaint.io.images import parse_image
    from envpaint.io.mesh import MESH_TYPES, parse_mesh
    from envpaint.materials.merl import BRDFError, parse_merl
    from envpaint.project import parse_project

SOURCE = "fuzzed-file"
_IMAGE_TYPES = ("png", "jpg")


def _mesh(data: bytes) -> object:
    """The first byte picks the mesh type, the rest is the file."""
    if not data:
        return None
    return parse_mesh(data[1:], MESH_TYPES[data[0] % len(MESH_TYPES)], SOURCE)


def _image(data: bytes) -> object:
    if not data:
        return None
    return parse_image(data[1:], _IMAGE_TYPES[data[0] % 2], SOURCE)


TARGETS: dict[str, tuple[Callable[[bytes], object], type[InputError]]] = {
    "hdr": (lambda d: parse_hdr(d, SOURCE), ImageError),
    "exr": (lambda d: parse_exr(d, SOURCE), ImageError),
    "merl": (lambda d: parse_merl(d, SOURCE), BRDFError),
    "project": (lambda d: parse_project(d, SOURCE), ProjectError),
    "mesh": (_mesh, MeshError),
    "image": (_image, ImageError),
}


def seeds(parser: str) -> list[bytes]:
    """Valid files to start from (the ones the Hypothesis fuzzers mutate)."""
    from envpaint.project import Project, dump_project
    from tests.fuzz import (
        test_exr_fuzz,
        test_hdr_fuzz,
        test_images_fuzz,
        test_mesh_fuzz,
    )

    if parser == "hdr":
        return list(test_hdr_fuzz.SEEDS)
    if parser == "exr":
        return list(test_exr_fuzz.SEEDS)
    if parser == "project":
        return [dump_project(Project.default()).encode()]
    if parser == "mesh":
        return [bytes([MESH_TYPES.index(kind)]) + seed for kind, seed in test_mesh_fuzz.ALL]
    if parser == "image":
        return [bytes([_IMAGE_TYPES.index("jpg" if kind == "jpg" else "png")]) + seed
                for kind, seed in test_images_fuzz.SEEDS]
    return [b"\x5a\x00\x00\x00\x5a\x00\x00\x00\xb4\x00\x00\x00"]  # merl: a header


def main() -> None:
    if len(sys.argv) < 2 or sys.argv[1] not in TARGETS:
        sys.exit(f"usage: {sys.argv[0]} {{{','.join(TARGETS)}}} [corpus] [libFuzzer flags]")
    parser = sys.argv.pop(1)
    if len(sys.argv) == 3 and sys.argv[1] == "--seeds":
        folder = Path(sys.argv[2])
        folder.mkdir(parents=True, exist_ok=True)
        for i, data in enumerate(seeds(parser)):
            (folder / f"seed-{i:03d}").write_bytes(data)
        return
    parse, error = TARGETS[parser]

    def one_input(data: bytes) -> None:
        try:
            parse(data)
        except error as exc:
            text = str(exc)
            if exc.source != SOURCE or not text.startswith(SOURCE + ": ") or "\n" in text:
                raise AssertionError(f"badly formed message: {text[:300]!r}") from exc

    atheris.Setup(sys.argv, one_input)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
