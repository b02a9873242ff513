"""A warm launcher of `envpaint serve` for the crash tests: it imports everything once and
then forks one fresh server per request, so that a test can SIGKILL and restart the server
dozens of times a minute. Each child runs ``envpaint.cli.main`` exactly as the command line
does (argument parsing, document, precompute or cache, listening); only the imports are
shared with the parent.

Requests on stdin, one JSON line each: ``["serve", "design.json", "--ready-file", ...]``;
the answer on stdout is ``pid N``. A child's stdout and stderr go to the file named by the
``ENVPAINT_FORK_LOG`` variable; it announces its URL through ``--ready-file``.
"""

from __future__ import annotations

import json
import os
import signal
import sys

import aiohttp  # noqa: F401  (imported here once, so every child starts warm)
import embreex.rtcore  # noqa: F401
import jsonschema  # noqa: F401
import scipy.spatial  # noqa: F401
import trimesh  # noqa: F401

import envpaint.cli
import envpaint.server.app
import envpaint.server.files


def child(argv: list[str]) -> None:
    signal.signal(signal.SIGCHLD, signal.SIG_DFL)
    log = os.open(os.environ["ENVPAINT_FORK_LOG"], os.O_WRONLY | os.O_CREAT | os.O_APPEND)
    os.dup2(log, 1)
    os.dup2(log, 2)
    code = 1
    try:
        code = envpaint.cli.main(argv)
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)


def main() -> None:
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)  # the kernel reaps the children
    print("ready", flush=True)
    for line in sys.stdin:
        argv = json.loads(line)
        pid = os.fork()
        if pid == 0:
            child(argv)
        print(f"pid {pid}", flush=True)


if __name__ == "__main__":
    main()
