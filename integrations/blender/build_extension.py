"""Build the add-on's extension zip, the file an artist installs from disk in Blender
(Preferences > Get Extensions > Install from Disk).

    python integrations/blender/build_extension.py [OUT_DIR]   # default integrations/blender/dist

Downloads the websocket-client wheel the manifest names (the version locks/blender.txt pins)
into envpaint_link/wheels/, then zips envpaint_link/ with blender_manifest.toml at the top,
as ``blender --command extension build`` would.
"""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import tomllib

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "envpaint_link"
sys.path.insert(0, str(HERE))
from bpy_venv import locked  # noqa: E402


def wheels() -> list[Path]:
    """The wheels the manifest lists, downloaded if missing."""
    manifest = tomllib.loads((SOURCE / "blender_manifest.toml").read_text())
    out = []
    for rel in manifest.get("wheels", []):
        path = (SOURCE / rel).resolve()
        name, version = path.name.split("-")[:2]
        pinned = locked(name.replace("_", "-"))
        if version != pinned:
            raise SystemExit(f"error: blender_manifest.toml names {path.name} but "
                             f"locks/blender.txt pins {name} {pinned}")
        if not path.is_file():
            subprocess.run([sys.executable, "-m", "pip", "download", "--quiet", "--no-deps",
                            "--only-binary=:all:", "--disable-pip-version-check",
                            f"{name.replace('_', '-')}=={pinned}", "-d", str(path.parent)],
                           check=True)
        out.append(path)
    return out


def build(out_dir: Path = HERE / "dist") -> Path:
    manifest = tomllib.loads((SOURCE / "blender_manifest.toml").read_text())
    wheel_files = wheels()
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{manifest['id']}-{manifest['version']}.zip"
    files = sorted(p for p in SOURCE.glob("*") if p.is_file() and p.suffix in (".py", ".toml"))
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in [*files, *wheel_files]:
            zf.write(path, path.relative_to(SOURCE).as_posix())
    return target


if __name__ == "__main__":
    print(build(  # noqa: T201
        Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / "dist"))
