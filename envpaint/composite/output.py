"""Writing a composite: the image as 8-bit sRGB PNG and/or linear EXR at the plate's size,
and the environment map that made it.

Every target is checked (type, folder, not the plate itself) and every file encoded before
the first one is written, and each write is atomic (``envpaint.io.atomic``): bad input
leaves no file behind, partial or whole.
"""

from __future__ import annotations

import io
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image

from envpaint.errors import ImageError
from envpaint.io.atomic import write_atomic
from envpaint.io.envmap import PRESETS
from envpaint.io.exr import encode_exr
from envpaint.io.hdr import encode_hdr
from envpaint.io.images import to_srgb8

IMAGE_TYPES = (".png", ".exr")
ENV_TYPES = (".exr", ".hdr")


@dataclass(frozen=True)
class EnvRequest:
    """Write the design's environment map to ``path`` (.exr or .hdr), ``width`` x width/2,
    in a host's ``preset`` layout."""

    path: Path
    width: int = 2048
    preset: str = "mitsuba"


def check_targets(images: Iterable[str | Path], env: EnvRequest | None,
                  keep: Iterable[str | Path] = ()) -> list[Path]:
    """The composite's output paths, checked; ImageError naming the first bad one.

    keep : files that must not be overwritten (the plate, the project)."""
    paths = [Path(p) for p in images]
    if not paths:
        raise ImageError("composite: give at least one output (-o OUT.png or -o OUT.exr)")
    protected = {Path(p).resolve() for p in keep}
    targets = [(p, IMAGE_TYPES) for p in paths]
    if env is not None:
        targets.append((Path(env.path), ENV_TYPES))
        if env.preset not in PRESETS:
            raise ImageError(f"unknown orientation preset {env.preset!r} (use "
                             f"{', '.join(PRESETS)})", env.path)
        if not 2 <= env.width <= 16384:
            raise ImageError(f"environment width {env.width} is out of range (2 to 16384)",
                             env.path)
    seen: set[Path] = set()
    for path, types in targets:
        if path.suffix.lower() not in types:
            raise ImageError(f"cannot write {path.suffix or '(no extension)'!r} here: use "
                             f"{' or '.join(types)}", path)
        if not path.parent.is_dir():
            raise ImageError("cannot write: the folder does not exist", path)
        if path.is_dir():
            raise ImageError("cannot write: it is a folder", path)
        real = path.resolve()
        if real in protected:
            raise ImageError("refusing to overwrite an input of the composite", path)
        if real in seen:
            raise ImageError("the same output is given twice", path)
        seen.add(real)
    return paths


def encode_composite(path: Path, image: NDArray, exposure: float = 0.0) -> bytes:
    """The file bytes of the composite for ``path``'s type: PNG (to_srgb8, 8-bit sRGB) or
    EXR (float32, linear, exact)."""
    if path.suffix.lower() == ".exr":
        return encode_exr(image, source=path)
    stream = io.BytesIO()
    Image.fromarray(to_srgb8(np.asarray(image), exposure)).save(stream, format="PNG")
    return stream.getvalue()


def write_composite(images: Iterable[Path], image: NDArray, *, exposure: float = 0.0,
                    env: EnvRequest | None = None, env_image: NDArray | None = None) -> None:
    """Encode every output, then write each atomically."""
    files = [(p, encode_composite(p, image, exposure)) for p in images]
    if env is not None:
        if env_image is None:
            raise ImageError("composite: no environment image to write", env.path)
        suffix = env.path.suffix.lower()
        data = encode_exr(env_image, source=env.path) if suffix == ".exr" else \
            encode_hdr(env_image, source=env.path)
        files.append((env.path, data))
    for path, data in files:
        write_atomic(path, data, error=ImageError)
