"""The command line's argument checks, shared by ``envpaint.cli`` and ``envpaint.composite.cli``.

Every option is checked while the command line is parsed, before any work: a bad one
exits 2 with one line on stderr (``Parser.error``), never a traceback. ``Parser`` is the
argparse parser of every (sub)command; the ``type=`` functions below refuse bad values
with a message naming the value; ``writable_file`` and ``writable_folder`` try the output
place at once, so a command does not precompute for a minute and then fail to save.
"""

from __future__ import annotations

import argparse
import math
import os
import socket
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import NoReturn

from envpaint.errors import InputError


class Usage(Exception):
    """Options that do not go together: reported as the subcommand's usage error."""


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line: ``envpaint CMD: error: ...``."""

    def error(self, message: str) -> NoReturn:
        text = " ".join(message.split())
        self.exit(2, f"{self.prog}: error: {text} (see {self.prog} --help)\n")


def whole(low: int, high: int, note: str = "") -> Callable[[str], int]:
    """A ``type=`` for a whole number from ``low`` to ``high``."""

    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if not low <= n <= high:
            raise argparse.ArgumentTypeError(f"{n} is not from {low} to {high}{note}")
        return n

    parse.__name__ = "whole number"
    return parse


def _number(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return x


def finite(text: str) -> float:
    """A ``type=`` for any finite number (exposures)."""
    return _number(text)


def positive_megabytes(text: str) -> float:
    """A ``type=`` for a size in MiB: more than 0, at least one byte."""
    x = _number(text)
    if x * 2**20 < 1:
        raise argparse.ArgumentTypeError(f"{text} is not more than 0")
    return x


def port(text: str) -> int:
    """A ``type=`` for a TCP port: 0 (any free port) to 65535."""
    return whole(0, 65535, " (0: a free one)")(text)


def host(text: str) -> str:
    """A ``type=`` for an address to listen on: a name or IP this machine can resolve."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty address (use 0.0.0.0 for every interface)")
    try:
        socket.getaddrinfo(text, None)
    except (OSError, UnicodeError) as exc:
        reason = getattr(exc, "strerror", None) or "not a valid address"
        raise argparse.ArgumentTypeError(f"cannot resolve {text!r}: {reason}") from None
    return text


def folder(text: str) -> str:
    """A ``type=`` for a folder that exists."""
    if not Path(text).is_dir():
        raise argparse.ArgumentTypeError(f"{text}: not a folder")
    return text


def suffixes(allowed: Iterable[str]) -> Callable[[str], str]:
    """A ``type=`` for a file name ending in one of ``allowed`` (".exr", ...)."""
    allowed = tuple(allowed)

    def parse(text: str) -> str:
        if Path(text).suffix.lower() not in allowed:
            raise argparse.ArgumentTypeError(f"{text}: the name must end in {_either(allowed)}")
        return text

    parse.__name__ = "file name"
    return parse


def _either(words: tuple[str, ...]) -> str:
    return words[0] if len(words) == 1 else f"{', '.join(words[:-1])} or {words[-1]}"


def readable_file(text: str) -> str:
    """A ``type=`` for a file that exists and can be read."""
    path = Path(text)
    if not path.is_file():
        raise argparse.ArgumentTypeError(
            f"{text}: {'a folder, not a file' if path.is_dir() else 'no such file'}")
    if not os.access(path, os.R_OK):
        raise argparse.ArgumentTypeError(f"{text}: cannot read: permission denied")
    return text


def _try_write_in(directory: Path, target: Path, verb: str = "write") -> None:
    """Create and remove a temporary file in ``directory``; InputError naming ``target``,
    "cannot <verb>: reason"."""
    if not directory.is_dir():
        where = "is not a folder" if directory.exists() else "does not exist"
        raise InputError(f"cannot {verb}: the folder {directory} {where}", target)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise InputError(f"cannot {verb}: {exc.strerror or type(exc).__name__}",
                         target) from None


def writable_file(path: str | os.PathLike[str]) -> None:
    """Refuse (InputError, "FILE: cannot write: reason") a file that could not be written."""
    target = Path(path)
    if target.is_dir():
        raise InputError("cannot write: a folder is there", target)
    _try_write_in(target.parent if str(target.parent) else Path("."), target)


def writable_folder(path: str | os.PathLike[str]) -> None:
    """Refuse an output folder that could not be made or written into (its nearest existing
    ancestor must be a folder we can write in)."""
    target = Path(path)
    probe = target
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise InputError(f"cannot create the folder: {probe} is a file", target)
    _try_write_in(probe, target, "write" if probe == target else "create the folder")


def make_folder(path: Path) -> None:
    """``mkdir -p``, its OSError as "FOLDER: cannot create the folder: reason"."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the folder: {exc.strerror or exc}", path) from None


def os_error_message(exc: OSError) -> str:
    """An OSError as "FILE: reason" (no "[Errno N]", no repr of an object)."""
    reason = exc.strerror or type(exc).__name__
    return f"{exc.filename}: {reason}" if exc.filename else reason
