"""The envpaint command line: serve, demo, precompute, solve, render, export, composite.

Every command exits 0 on success and 2 with one line on stderr for bad input; every
argument is checked before any work (envpaint.cliargs), and nothing a command writes is
left half-written (all writes are atomic).
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from envpaint import cliargs
from envpaint.cliargs import Parser, finite, whole
from envpaint.errors import EnvpaintError
from envpaint.filetypes import ENVIRONMENT, MESH
from envpaint.io.envmap import PRESETS
from envpaint.io.history import DEFAULT_KEEP
from envpaint.io.images import LOAD_TYPES, SAVE_TYPES
from envpaint.precompute.progress import Progress, progress_bar

log = logging.getLogger("envpaint")

DESCRIPTION = ("Paint colours onto a 3D model and get the HDR environment map that lights it "
               "that way (the Illumination Brush).")
EPILOG = ("bench and test are not envpaint commands: the benchmarks run with ./run bench "
          "(bench/run.py) and the tests with ./run test. ./run alone opens the designer "
          "(envpaint serve) and ./run demo is envpaint demo. Exit status: 0, or 2 with one "
          "line on stderr for bad input.")
ENV_WIDTH = whole(2, 16384)
WIDTH_HELP = "lat-long width in pixels, 2 to 16384; height = W/2 (default 2048)"
PRESET_HELP = "orientation: mitsuba (also threejs, glTF; Y-up) or blender (Z-up)"


def _progress(args: argparse.Namespace, unit: str | None = "vertices") -> Progress | None:
    return progress_bar("precompute", enabled=not args.quiet and sys.stderr.isatty(),
                        unit=unit)


def _load(args: argparse.Namespace):
    from envpaint.project import load_project
    from envpaint.workflow import design_from_project, example_project_path

    project = load_project(args.project or example_project_path())
    if getattr(args, "bounces", None) is not None:
        lighting = dataclasses.replace(project.lighting, bounces=args.bounces)
        project = dataclasses.replace(project, lighting=lighting)
    if getattr(args, "refine", None):
        project = dataclasses.replace(
            project, lighting=dataclasses.replace(project.lighting, refine=True))
    design = design_from_project(project, progress=_progress(args))
    if getattr(args, "base_map", None) is not None:  # --base: the strokes on this HDRI
        design.set_base(args.base_map)
    return project, design


def cmd_precompute(args: argparse.Namespace) -> int:
    _, design = _load(args)
    print(f"precomputed {design.scene.n_vertices} vertices x {design.basis.size} lights "
          f"({design.samples} samples per hemisphere, {design.bounces} bounces); cached")
    return 0


def _write_env(design, out: Path, width: int, preset: str, half: bool) -> Path:
    from envpaint.export import save_environment

    image = design.environment(width, preset=preset)
    return save_environment(out, image, half=half)


def _print_attainment(design) -> None:
    from envpaint.attainment import attainment

    print(attainment(design).table())


def _check_base(args: argparse.Namespace) -> None:
    """--base loaded now: a bad HDRI is refused before the precompute."""
    if args.base_preset is not None and args.base is None:
        raise cliargs.Usage(f"--base-preset {args.base_preset} applies to --base, which is "
                            "not given")
    if args.base is not None:
        from envpaint.base.image import BaseMap

        args.base_map = BaseMap.load(args.base, args.base_preset or "mitsuba")


def check_solve(args: argparse.Namespace) -> None:
    if args.half and Path(args.output).suffix.lower() != ".exr":
        raise cliargs.Usage("--half applies to an .exr output only")
    cliargs.writable_file(args.output)
    _check_base(args)


def cmd_solve(args: argparse.Namespace) -> int:
    _, design = _load(args)
    path = _write_env(design, Path(args.output), args.width, args.preset, args.half)
    print(f"environment map ({args.width}x{args.width // 2}, {args.preset}): {path}")
    _print_attainment(design)
    return 0


def check_render(args: argparse.Namespace) -> None:
    if args.env_preset is not None and args.env is None:
        raise cliargs.Usage(f"--env-preset {args.env_preset} applies to --env, which is not given")
    if args.exposure is not None and Path(args.output).suffix.lower() != ".png":
        raise cliargs.Usage("--exposure applies to a .png output only")
    cliargs.writable_file(args.output)
    if args.env is not None:
        from envpaint.io.images import load_image

        args.env_image = load_image(args.env)  # a bad file is refused before the precompute


def cmd_render(args: argparse.Namespace) -> int:
    from envpaint.io.images import save_image
    from envpaint.render.preview import render_project

    project, design = _load(args)
    env = getattr(args, "env_image", None)
    image = render_project(project, design, environment=env,
                           env_preset=args.env_preset or "mitsuba")
    save_image(args.output, image, exposure=args.exposure or 0.0)
    print(f"render ({image.shape[1]}x{image.shape[0]}): {args.output}")
    _print_attainment(design)
    return 0


def check_export(args: argparse.Namespace) -> None:
    if args.half and "exr" not in args.formats:
        raise cliargs.Usage("--half applies to the exr format, which --formats leaves out")
    cliargs.writable_folder(args.output)
    _check_base(args)


def cmd_export(args: argparse.Namespace) -> int:
    from envpaint.io.images import save_image
    from envpaint.render.preview import render_project

    project, design = _load(args)
    out = Path(args.output)
    cliargs.make_folder(out)
    for fmt in dict.fromkeys(args.formats):
        path = _write_env(design, out / f"env.{fmt}", args.width, args.preset, args.half)
        print(f"environment map: {path}")
    preview = out / "preview.png"
    save_image(preview, render_project(project, design), exposure=args.exposure)
    print(f"preview: {preview}")
    return 0


def check_serve(args: argparse.Namespace) -> None:
    if args.example and args.target is not None:
        raise cliargs.Usage("--example opens the bundled example: give no PROJECT.json or "
                            "MESH with it")
    if args.ready_file is not None:
        cliargs.writable_file(args.ready_file)
    if args.folder is not None:
        cliargs.writable_folder(args.folder)


def cmd_serve(args: argparse.Namespace) -> int:
    from envpaint.server.app import serve

    return serve(args.target, port=args.port, host=args.host, browser=not args.no_browser,
                 folder=args.folder, ready_file=args.ready_file, upload_mb=args.max_upload_mb,
                 allow_folders=args.allow_folder, keep_versions=args.keep_versions,
                 progress=_progress(args, unit=None), example=args.example)


def _env_options(s: argparse.ArgumentParser) -> None:
    s.add_argument("--width", type=ENV_WIDTH, default=2048, metavar="W", help=WIDTH_HELP)
    s.add_argument("--preset", default="mitsuba", choices=PRESETS, help=PRESET_HELP)
    s.add_argument("--half", action="store_true", help="half-float EXR (smaller file)")


def _base_options(s: argparse.ArgumentParser) -> None:
    s.add_argument("--base", metavar="HDRI", type=cliargs.suffixes(ENVIRONMENT.endings),
                   help="start from this HDR environment map (.exr or .hdr, lat-long) instead "
                   "of the project's prior: kept at full resolution, the strokes paint on it")
    s.add_argument("--base-preset", choices=PRESETS,
                   help="layout of --base: mitsuba (default), threejs or blender")


def _add_commands(sub: argparse._SubParsersAction) -> None:
    def command(name: str, help_: str, fn: Callable, check: Callable | None = None,
                project: str | None = "required") -> argparse.ArgumentParser:
        s = sub.add_parser(name, help=help_, description=help_[0].upper() + help_[1:] + ".")
        if project is not None:
            s.add_argument("project", nargs="?" if project == "optional" else None,
                           type=cliargs.readable_file, metavar="PROJECT.json",
                           help="project file" + (" (default: the bundled example)"
                                                  if project == "optional" else ""))
            s.add_argument("--bounces", type=whole(0, 8), metavar="B",
                           help="interreflected bounces of diffuse light, 0 to 8 (default: "
                           "the project's lighting.bounces, 3 unless set; 0: direct only)")
            s.add_argument("--refine", action="store_true", default=None,
                           help="fine lobes for specular strokes on sharp materials, as the "
                           "project's lighting.refine (exports and render carry them)")
        s.set_defaults(fn=fn, check=check, parser=s)
        return s

    command("precompute", "precompute and cache the scene's light transfer", cmd_precompute)
    s = command("solve", "solve the strokes and write the environment map", cmd_solve,
                check_solve)
    s.add_argument("-o", "--output", required=True, metavar="OUT",
                   type=cliargs.suffixes((".exr", ".hdr")), help="OUT.exr or OUT.hdr")
    _env_options(s)
    _base_options(s)
    s = command("render", "render the project's camera view", cmd_render, check_render)
    s.add_argument("-o", "--output", required=True, metavar="OUT",
                   type=cliargs.suffixes(SAVE_TYPES), help="OUT.png, OUT.exr or OUT.hdr")
    s.add_argument("--env", metavar="ENV", type=cliargs.suffixes(LOAD_TYPES),
                   help="light with this lat-long image (.exr, .hdr, .png, .jpg) instead of "
                   "the design's lights")
    s.add_argument("--env-preset", choices=PRESETS,
                   help="orientation of --env: mitsuba (default), threejs or blender")
    s.add_argument("--exposure", type=finite, metavar="STOPS",
                   help="exposure in stops (.png output only; default 0)")
    s = command("export", "write env.exr, env.hdr and preview.png into a folder", cmd_export,
                check_export)
    _export_options(s, default=None)
    s.add_argument("--formats", nargs="+", default=["exr", "hdr"], choices=["exr", "hdr"],
                   help="environment map formats to write (default: exr hdr)")
    _env_options(s)
    _base_options(s)
    s = command("demo", "solve the bundled example and write env.exr and preview.png",
                cmd_export, check_export, project=None)
    _export_options(s, default="envpaint-demo")
    s.add_argument("--width", type=ENV_WIDTH, default=2048, metavar="W", help=WIDTH_HELP)
    s.set_defaults(project=None, formats=["exr"], half=False, preset="mitsuba", base=None,
                   base_preset=None)
    _add_serve(sub)


def _export_options(s: argparse.ArgumentParser, default: str | None) -> None:
    """-o DIR (required when there is no default) and --exposure."""
    s.add_argument("-o", "--output", required=default is None, default=default, metavar="DIR",
                   help="output folder, made if needed" +
                   (f" (default {default})" if default else ""))
    s.add_argument("--exposure", type=finite, default=0.0, metavar="STOPS",
                   help="exposure of preview.png in stops (default 0)")


def _add_serve(sub: argparse._SubParsersAction) -> None:
    s = sub.add_parser("serve", help="open the designer (a local web page) on a design",
                       description="Open the designer in the browser. With no argument: the "
                       "workspace's last design ($ENVPAINT_HOME/untitled.json, by default "
                       "~/.local/share/envpaint/untitled.json, empty at first); with "
                       "--example: the bundled showcase; with a PROJECT.json: that "
                       "file, autosaved in place; with a mesh: a new project <stem>.json "
                       "beside it.")
    s.add_argument("target", nargs="?", metavar="PROJECT.json | MESH",
                   help=f"project file, or a mesh ({', '.join(MESH.endings)}) to start a design on")
    s.add_argument("--port", type=cliargs.port, default=0,
                   help="port, 0 to 65535 (default 0: a free one)")
    s.add_argument("--host", type=cliargs.host, default="127.0.0.1",
                   help="address to listen on (default: 127.0.0.1, this machine only)")
    s.add_argument("--no-browser", action="store_true", help="do not open a browser")
    s.add_argument("--folder", metavar="DIR",
                   help="workspace folder for a new design or a mesh's project")
    s.add_argument("--example", action="store_true",
                   help="open a fresh copy of the bundled showcase example (example.json in "
                   "the workspace folder; an earlier one is kept as a version)")
    s.add_argument("--ready-file", metavar="FILE",
                   help="write the URL to this file once listening")
    s.add_argument("--max-upload-mb", type=cliargs.positive_megabytes, default=200.0,
                   metavar="MB", help="largest upload in MiB, more than 0 (default 200)")
    s.add_argument("--allow-folder", action="append", default=[], metavar="DIR",
                   type=cliargs.folder,
                   help="a folder outside the project's that its meshes, BRDFs and photos may "
                   "come from (repeatable; also $ENVPAINT_ALLOW_FOLDERS)")
    s.add_argument("--keep-versions", type=whole(1, 1000), default=DEFAULT_KEEP, metavar="N",
                   help=f"earlier versions of the project file kept beside it, 1 to 1000 "
                   f"(default {DEFAULT_KEEP})")
    s.set_defaults(fn=cmd_serve, check=check_serve, parser=s)


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="envpaint", description=DESCRIPTION, epilog=EPILOG)
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND",
                           title="commands")
    _add_commands(sub)
    from envpaint.composite.cli import add_parser as add_composite

    add_composite(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:  # named by the subcommand's parser, whose --help lists what it knows
        getattr(args, "parser", parser).error(f"unrecognized arguments: {' '.join(extra)}")
    logging.basicConfig(level=logging.DEBUG if args.debug else logging.WARNING,
                        format="envpaint: %(message)s")
    try:
        if args.check is not None:
            args.check(args)
        return int(args.fn(args))
    except cliargs.Usage as exc:
        command: Parser = args.parser
        command.error(str(exc))
    except EnvpaintError as exc:
        if args.debug:
            raise
        print(f"envpaint: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("envpaint: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        if args.debug:
            raise
        print(f"envpaint: error: {cliargs.os_error_message(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
