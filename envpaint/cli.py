"""The ``envpaint`` command line: serve, demo, precompute, solve, render, export, composite.

Every command exits 0 on success and 2 with one line on stderr for bad input; nothing it
writes is left half-written (all writes are atomic).
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from envpaint.errors import EnvpaintError
from envpaint.io.history import DEFAULT_KEEP

log = logging.getLogger("envpaint")


def _progress(label: str, quiet: bool) -> Callable[[int, int], None] | None:
    if quiet:
        return None
    from tqdm import tqdm

    bar: dict[str, tqdm] = {}

    def update(done: int, total: int) -> None:
        if "bar" not in bar:
            bar["bar"] = tqdm(total=total, desc=label, unit="vtx", file=sys.stderr, leave=False)
        bar["bar"].n = done
        bar["bar"].refresh()
        if done >= total:
            bar["bar"].close()

    return update


def _versions(text: str) -> int:
    """--keep-versions: a whole number of versions, 1 to 1000."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if not 1 <= n <= 1000:
        raise argparse.ArgumentTypeError(f"{n} is not from 1 to 1000")
    return n


def _load(args: argparse.Namespace):
    from envpaint.project import load_project
    from envpaint.workflow import design_from_project, example_project_path

    project = load_project(args.project or example_project_path())
    design = design_from_project(project, progress=_progress("precompute", args.quiet))
    return project, design


def cmd_precompute(args: argparse.Namespace) -> int:
    _, design = _load(args)
    print(f"precomputed {design.scene.n_vertices} vertices x {design.basis.size} lights "
          f"({design.samples} samples per hemisphere); cached")
    return 0


def _write_env(design, out: Path, width: int, preset: str, half: bool) -> Path:
    from envpaint.export import environment_image, save_environment

    image = environment_image(design.basis, design.lighting, width, preset=preset)
    return save_environment(out, image, half=half)


def cmd_solve(args: argparse.Namespace) -> int:
    _, design = _load(args)
    path = _write_env(design, Path(args.output), args.width, args.preset, args.half)
    print(f"environment map ({args.width}x{args.width // 2}, {args.preset}): {path}")
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    from envpaint.io.images import load_image, save_image
    from envpaint.render.preview import render_project

    project, design = _load(args)
    env = load_image(args.env) if args.env else None
    image = render_project(project, design, environment=env, env_preset=args.env_preset)
    save_image(args.output, image, exposure=args.exposure)
    print(f"render ({image.shape[1]}x{image.shape[0]}): {args.output}")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from envpaint.io.images import save_image
    from envpaint.render.preview import render_project

    project, design = _load(args)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    for fmt in args.formats:
        path = _write_env(design, out / f"env.{fmt}", args.width, args.preset, args.half)
        print(f"environment map: {path}")
    preview = out / "preview.png"
    save_image(preview, render_project(project, design), exposure=args.exposure)
    print(f"preview: {preview}")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    args.project = None
    args.formats = ["exr"]
    args.half = False
    args.preset = "mitsuba"
    return cmd_export(args)


def cmd_serve(args: argparse.Namespace) -> int:
    from envpaint.server.app import serve

    return serve(args.target, port=args.port, host=args.host, browser=not args.no_browser,
                 folder=args.folder, ready_file=args.ready_file, upload_mb=args.max_upload_mb,
                 allow_folders=args.allow_folder, keep_versions=args.keep_versions,
                 progress=_progress("precompute", args.quiet))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="envpaint", description=__doc__.splitlines()[0])
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = p.add_subparsers(dest="command", required=True)

    def project_cmd(name: str, help_: str, fn: Callable, optional: bool = False):
        s = sub.add_parser(name, help=help_, description=help_)
        s.add_argument("project", nargs="?" if optional else None,
                       help="project file (.json)" + (" (default: the bundled example)"
                                                      if optional else ""))
        s.set_defaults(fn=fn)
        return s

    def env_options(s: argparse.ArgumentParser) -> None:
        s.add_argument("--width", type=int, default=2048, help="lat-long width (height = w/2)")
        s.add_argument("--preset", default="mitsuba",
                       help="orientation: mitsuba (also three.js, glTF; Y-up) or blender (Z-up)")
        s.add_argument("--half", action="store_true", help="half-float EXR")

    project_cmd("precompute", "precompute and cache the scene's light transfer", cmd_precompute)
    s = project_cmd("solve", "solve the strokes and write the environment map", cmd_solve)
    s.add_argument("-o", "--output", required=True, help="OUT.exr or OUT.hdr")
    env_options(s)
    s = project_cmd("render", "render the project's camera view", cmd_render)
    s.add_argument("-o", "--output", required=True, help="OUT.png or OUT.exr")
    s.add_argument("--env", help="light with this lat-long .exr/.hdr instead of the design")
    s.add_argument("--env-preset", default="mitsuba", help="orientation of --env")
    s.add_argument("--exposure", type=float, default=0.0, help="stops (PNG only)")
    s = project_cmd("export", "write env.exr/env.hdr and preview.png to a folder", cmd_export)
    s.add_argument("-o", "--output", required=True, help="output folder")
    s.add_argument("--formats", nargs="+", default=["exr", "hdr"], choices=["exr", "hdr"])
    s.add_argument("--exposure", type=float, default=0.0)
    env_options(s)
    s = sub.add_parser("demo", help="solve the bundled example and write env.exr + preview.png")
    s.add_argument("-o", "--output", default="envpaint-demo", help="output folder")
    s.add_argument("--width", type=int, default=2048)
    s.add_argument("--exposure", type=float, default=0.0)
    s.set_defaults(fn=cmd_demo)
    s = sub.add_parser("serve", help="open the designer (a local web page) on a design",
                       description="Open the designer in the browser. With no argument: the "
                       "workspace's last design ($ENVPAINT_HOME/untitled.json); with a "
                       "PROJECT.json: that file, autosaved in place; with a mesh: a new "
                       "project <stem>.json beside it.")
    s.add_argument("target", nargs="?", metavar="PROJECT.json | MESH",
                   help="project file, or a mesh (.obj, .ply, .stl, .glb) to start a design on")
    s.add_argument("--port", type=int, default=0, help="port (default: a free one)")
    s.add_argument("--host", default="127.0.0.1", help="address to listen on (default: "
                   "127.0.0.1, this machine only)")
    s.add_argument("--no-browser", action="store_true", help="do not open a browser")
    s.add_argument("--folder", help="workspace folder for a new design or a mesh's project")
    s.add_argument("--ready-file", help="write the URL to this file once listening")
    s.add_argument("--max-upload-mb", type=float, default=200.0, help="upload size limit")
    s.add_argument("--allow-folder", action="append", default=[], metavar="DIR",
                   help="a folder outside the project's that its meshes, BRDFs and photos may "
                   "come from (repeatable; also $ENVPAINT_ALLOW_FOLDERS)")
    s.add_argument("--keep-versions", type=_versions, default=DEFAULT_KEEP, metavar="N",
                   help=f"earlier versions of the project file kept beside it (default "
                   f"{DEFAULT_KEEP})")
    s.set_defaults(fn=cmd_serve)
    from envpaint.composite.cli import add_parser as add_composite

    add_composite(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.debug else logging.WARNING,
                        format="envpaint: %(message)s")
    try:
        return int(args.fn(args))
    except EnvpaintError as exc:
        if args.debug:
            raise
        print(f"envpaint: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("envpaint: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        if args.debug:
            raise
        print(f"envpaint: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
