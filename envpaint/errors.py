"""envpaint's exception types. The library raises these, never a bare Exception.

Every message names what was wrong and, where there is one, the file it came from,
so the CLI and the server can show it to the user as a single line.
"""

from __future__ import annotations

from pathlib import Path


class EnvpaintError(Exception):
    """Base of every error envpaint raises on bad input or a failed operation."""


class InputError(EnvpaintError):
    """A file or value given to envpaint is malformed. ``source`` names it."""

    def __init__(self, message: str, source: str | Path | None = None) -> None:
        self.source = None if source is None else str(source)
        super().__init__(f"{self.source}: {message}" if self.source else message)


class MeshError(InputError):
    """A mesh file cannot be loaded or is unusable (empty, NaN, degenerate)."""


class ImageError(InputError):
    """An HDR/EXR/PNG image cannot be read or written."""


class ProjectError(InputError):
    """A project file is invalid. The message names the offending field."""


class StrokeError(InputError):
    """A stroke is invalid (unknown brush, negative radius, NaN colour, ...)."""


class CacheError(EnvpaintError):
    """A precompute cache file is corrupt or from another format version."""
