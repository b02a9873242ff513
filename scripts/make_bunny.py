"""Rebuild envpaint/data/bunny.ply from the npm package ``bunny`` (public domain).

Run once by a maintainer, not at install time:
    npm pack bunny && tar xzf bunny-1.0.1.tgz
    node -e "require('fs').writeFileSync('bunny.json', JSON.stringify(require('./package')))"
    python scripts/make_bunny.py bunny.json
The mesh is Loop-subdivided twice (1,839 -> 29,394 vertices), then scaled to unit height
with its feet at y = 0 and centred on the Y axis.
"""

import json
import sys
from pathlib import Path

import numpy as np
import trimesh


def main(src: str) -> None:
    data = json.loads(Path(src).read_text())
    mesh = trimesh.Trimesh(np.array(data["positions"]), np.array(data["cells"]), process=True)
    v, f = trimesh.remesh.subdivide_loop(mesh.vertices, mesh.faces, iterations=2)
    lo, hi = v.min(axis=0), v.max(axis=0)
    v = (v - [(lo[0] + hi[0]) / 2, lo[1], (lo[2] + hi[2]) / 2]) / (hi[1] - lo[1])
    out = Path(__file__).parents[1] / "envpaint" / "data" / "bunny.ply"
    trimesh.Trimesh(v.astype(np.float32), f, process=False).export(out, encoding="binary")


if __name__ == "__main__":
    main(sys.argv[1])
