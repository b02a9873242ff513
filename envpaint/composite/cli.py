"""``envpaint composite PROJECT -o OUT.(png|exr) [--env env.exr]``: the object in the photo.

Hooked into ``envpaint.cli`` by ``add_parser(subparsers)``; ``run(args)`` returns 0, or 2
with one line on stderr for bad input, and then no output file has been written.
Standalone: ``python -m envpaint.composite.cli PROJECT -o OUT.png``.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from envpaint.errors import EnvpaintError

HELP = "composite the design into its background photo (the project's \"composite\" settings)"


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``composite`` subcommand; its handler is ``args.fn`` (= :func:`run`)."""
    s = subparsers.add_parser("composite", help=HELP, description=HELP)
    s.add_argument("project", help="project file (.json) with a \"composite\" object")
    s.add_argument("-o", "--output", action="append", required=True, metavar="OUT",
                   help="OUT.png (8-bit sRGB) or OUT.exr (linear float); may be repeated")
    s.add_argument("--env", help="also write the environment map that lights it (.exr/.hdr)")
    s.add_argument("--env-width", type=int, default=2048, help="lat-long width (height = w/2)")
    s.add_argument("--preset", default="mitsuba",
                   help="environment orientation: mitsuba (also three.js, glTF) or blender")
    s.add_argument("--exposure", type=float, default=0.0, help="stops (PNG only)")
    s.add_argument("--antialias", type=int, default=None,
                   help="rays per pixel along each side (default: the project's, else 2)")
    s.set_defaults(fn=run)
    return s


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
    from envpaint.errors import InputError
    from envpaint.project import MAX_ANTIALIAS

    start = time.perf_counter()
    project, spec = load_composite_project(args.project)
    if args.antialias is not None and not 1 <= args.antialias <= MAX_ANTIALIAS:
        raise InputError(f"--antialias must be from 1 to {MAX_ANTIALIAS} (got {args.antialias})")
    env = None if args.env is None else EnvRequest(Path(args.env), args.env_width, args.preset)
    plate = plate_path(project, spec)
    outputs = check_targets(args.output, env, keep=(plate, Path(args.project)))
    progress = None if getattr(args, "quiet", False) else _progress()
    result, design = composite_project(project, spec, progress=progress,
                                       antialias=args.antialias)
    env_image = None
    if env is not None:
        from envpaint.export import environment_image

        env_image = environment_image(design.basis, design.lighting, env.width,
                                      preset=env.preset)
    write_composite(outputs, result.image, exposure=args.exposure, env=env, env_image=env_image)
    h, w = result.image.shape[:2]
    names = ", ".join(str(p) for p in outputs)
    sys.stdout.write(f"composite ({w}x{h}, {result.object.mean():.1%} object, "
                     f"{result.shadow.mean():.1%} shadow, {time.perf_counter() - start:.1f} s): "
                     f"{names}\n")
    if env is not None:
        sys.stdout.write(f"environment map ({env.width}x{env.width // 2}, {env.preset}): "
                         f"{env.path}\n")
    return 0


def _progress() -> Callable[[int, int], None] | None:
    if not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    bar: list[tqdm] = []

    def update(done: int, total: int) -> None:
        if not bar:
            bar.append(tqdm(total=total, desc="precompute", unit="vtx", file=sys.stderr,
                            leave=False))
        bar[0].n = done
        bar[0].refresh()
        if done >= total:
            bar[0].close()

    return update


def main(argv: Sequence[str] | None = None) -> int:
    """Standalone entry point, until ``envpaint.cli`` registers the subcommand."""
    parser = argparse.ArgumentParser(prog="envpaint")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    add_parser(parser.add_subparsers(dest="command", required=True))
    argv = list(sys.argv[1:] if argv is None else argv)
    flags = [a for a in argv if a in ("--quiet", "--debug")]
    args = parser.parse_args([*flags, "composite", *(a for a in argv if a not in flags)])
    return int(args.fn(args))


if __name__ == "__main__":
    sys.exit(main())
