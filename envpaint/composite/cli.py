"""``envpaint composite PROJECT -o OUT.(png|exr) [--env env.exr]``: the object in the photo.

Hooked into ``envpaint.cli`` by ``add_parser(subparsers)``; ``run(args)`` returns 0, or 2
with one line on stderr for bad input, and then no output file has been written.
Standalone: ``python -m envpaint.composite.cli PROJECT -o OUT.png``.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from envpaint import cliargs
from envpaint.cliargs import Parser, finite, whole
from envpaint.composite.output import ENV_TYPES, IMAGE_TYPES
from envpaint.errors import EnvpaintError
from envpaint.io.envmap import PRESETS
from envpaint.precompute.progress import progress_bar
from envpaint.project import MAX_ANTIALIAS

HELP = "composite the design into its background photo (the project's \"composite\" settings)"


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``composite`` subcommand; its handler is ``args.fn`` (= :func:`run`)."""
    s = subparsers.add_parser("composite", help=HELP, description=HELP[0].upper() + HELP[1:])
    s.add_argument("project", type=cliargs.readable_file, metavar="PROJECT.json",
                   help="project file with a \"composite\" object")
    s.add_argument("-o", "--output", action="append", required=True, metavar="OUT",
                   type=cliargs.suffixes(IMAGE_TYPES),
                   help="OUT.png (8-bit sRGB) or OUT.exr (linear float); may be repeated")
    s.add_argument("--env", metavar="ENV", type=cliargs.suffixes(ENV_TYPES),
                   help="also write the environment map that lights it (.exr or .hdr)")
    s.add_argument("--env-width", type=whole(2, 16384), metavar="W",
                   help="width of --env in pixels, 2 to 16384; height = W/2 (default 2048)")
    s.add_argument("--preset", choices=PRESETS,
                   help="orientation of --env: mitsuba (default; also three.js, glTF) or "
                   "blender")
    s.add_argument("--exposure", type=finite, metavar="STOPS",
                   help="exposure in stops of the .png outputs (default 0)")
    s.add_argument("--antialias", type=whole(1, MAX_ANTIALIAS), default=None, metavar="N",
                   help=f"rays per pixel along each side, 1 to {MAX_ANTIALIAS} (default: the "
                   "project's, else 2)")
    s.set_defaults(fn=run, check=check, parser=s)
    return s


def check(args: argparse.Namespace) -> None:
    """Options that only make sense with others; raises cliargs.Usage."""
    for name in ("env_width", "preset"):
        if getattr(args, name) is not None and args.env is None:
            raise cliargs.Usage(f"--{name.replace('_', '-')} applies to --env, which is not "
                                "given")
    if args.exposure is not None and not any(o.lower().endswith(".png") for o in args.output):
        raise cliargs.Usage("--exposure applies to .png outputs, and none is given")


def run(args: argparse.Namespace) -> int:
    """The subcommand: 0 on success, 2 with a one-line message on bad input."""
    try:
        return _run(args)
    except (EnvpaintError, OSError) as exc:
        if getattr(args, "debug", False):
            raise
        sys.stderr.write(f"envpaint: error: {' '.join(str(exc).split())}\n")
        return 2


def _run(args: argparse.Namespace) -> int:
    from envpaint.composite.output import EnvRequest, check_targets, write_composite
    from envpaint.composite.render import composite_project, plate_path
    from envpaint.composite.spec import load_composite_project

    start = time.perf_counter()
    project, spec = load_composite_project(args.project)
    env = None if args.env is None else EnvRequest(Path(args.env), args.env_width or 2048,
                                                   args.preset or "mitsuba")
    plate = plate_path(project, spec)
    outputs = check_targets(args.output, env, keep=(plate, Path(args.project)))
    for target in [*outputs, *([env.path] if env else [])]:
        cliargs.writable_file(target)
    progress = progress_bar("precompute", enabled=not getattr(args, "quiet", False)
                            and sys.stderr.isatty())
    result, design = composite_project(project, spec, progress=progress,
                                       antialias=args.antialias)
    env_image = None
    if env is not None:
        env_image = design.environment(env.width, preset=env.preset)
    write_composite(outputs, result.image, exposure=args.exposure or 0.0, env=env,
                    env_image=env_image)
    h, w = result.image.shape[:2]
    names = ", ".join(str(p) for p in outputs)
    sys.stdout.write(f"composite ({w}x{h}, {result.object.mean():.1%} object, "
                     f"{result.shadow.mean():.1%} shadow, {time.perf_counter() - start:.1f} s): "
                     f"{names}\n")
    if env is not None:
        sys.stdout.write(f"environment map ({env.width}x{env.width // 2}, {env.preset}): "
                         f"{env.path}\n")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Standalone entry point, until ``envpaint.cli`` registers the subcommand."""
    parser = Parser(prog="envpaint")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    add_parser(parser.add_subparsers(dest="command", required=True))
    argv = list(sys.argv[1:] if argv is None else argv)
    flags = [a for a in argv if a in ("--quiet", "--debug")]
    args = parser.parse_args([*flags, "composite", *(a for a in argv if a not in flags)])
    try:
        check(args)
    except cliargs.Usage as exc:
        args.parser.error(str(exc))
    return int(args.fn(args))


if __name__ == "__main__":
    sys.exit(main())
