"""The numbers that pin the page's TypeScript ports to the Python they port.

``build()`` runs the Python implementations on fixed inputs; ``tests/fixtures/ports.json`` is
its output, committed. tests/test_port_fixtures.py checks that the file is what the Python
gives now (Python drift fails) and web/tests/ports.test.ts that the TypeScript gives the same
numbers from the same inputs (TypeScript drift fails). After a deliberate change to the
Python, rewrite the file with

    .venv/bin/python -m tests.port_fixtures

Ported here: the matched plate camera (web/src/view/plateCamera.ts <- composite/render.py),
the lobe table (web/src/prt/lights.ts lobeTable <- maths/srbf.py SRBFBasis.evaluate), the
ground's radiance without the object (lights.ts groundWithout <- composite/shadow.py) and the
display encoding (web/src/colour.ts <- io/images.py).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from envpaint.composite.render import pitch_of, plate_camera
from envpaint.composite.shadow import GroundTransfer
from envpaint.errors import ProjectError
from envpaint.io.images import srgb_to_linear, to_srgb8
from envpaint.maths.sphere import fibonacci_sphere
from envpaint.maths.srbf import SRBFBasis
from envpaint.project import CompositeSpec
from envpaint.render.camera import Camera

FIXTURE = Path(__file__).resolve().parent / "fixtures" / "ports.json"

BASE = {"eye": [0.3, 1.2, 3.2], "target": [0.1, 0.45, -0.2], "fov_y": 40.0}
PLATE_SETTINGS: list[dict[str, Any]] = [
    {"plate": "p.png"},
    {"plate": "p.png", "tilt": 12},
    {"plate": "p.png", "horizon": 0.35, "fov_y": 55},
    {"plate": "p.png", "tilt": -20, "eye": [1, 0.5, 2], "target": [0, 0.3, 0], "fov_y": 30},
    {"plate": "p.png", "horizon": 0.8},
    {"plate": "p.png", "horizon": 0.05, "fov_y": 90, "target": [2.0, 0.2, 1.0]},
]
PLATE_REFUSED: list[dict[str, Any]] = [
    {"settings": {"plate": "p.png"}, "camera": {"eye": [0, 2, 0], "target": [0, 0, 0],
                                                 "fov_y": 40.0}},
    {"settings": {"plate": "p.png", "fov_y": 180}, "camera": BASE},
]


def _spec(settings: dict[str, Any]) -> CompositeSpec:
    def vec(v: Any) -> Any:
        return None if v is None else tuple(float(x) for x in v)

    return CompositeSpec(plate=settings["plate"], fov_y=settings.get("fov_y"),
                         tilt=settings.get("tilt"), horizon=settings.get("horizon"),
                         eye=vec(settings.get("eye")), target=vec(settings.get("target")))


def _camera(base: dict[str, Any]) -> Camera:
    return Camera(tuple(base["eye"]), tuple(base["target"]), fov_y=float(base["fov_y"]))


def plate_cameras() -> dict[str, Any]:
    cases = []
    for settings in PLATE_SETTINGS:
        spec = _spec(settings)
        cam = plate_camera(spec, _camera(BASE), 64, 48)
        cases.append({"settings": settings, "pitch": pitch_of(spec, cam.fov_y),
                      "eye": list(cam.eye), "target": list(cam.target), "fov_y": cam.fov_y})
    refused = []
    for case in PLATE_REFUSED:
        try:
            plate_camera(_spec(case["settings"]), _camera(case["camera"]), 64, 48)
        except ProjectError as e:
            refused.append({**case, "message": str(e)})
        else:
            raise AssertionError(f"plate_camera accepted {case}")
    return {"base": BASE, "cases": cases, "refused": refused}


def _float32(a: np.ndarray) -> np.ndarray:
    """Inputs the page holds as Float32Array: both sides start from the same floats."""
    return np.asarray(a, np.float32).astype(np.float64)


def lobe_table() -> dict[str, Any]:
    basis = SRBFBasis.icosahedral(162)
    centres = _float32(basis.centres)
    directions = _float32(fibonacci_sphere(16))
    values = SRBFBasis(centres, basis.sharpness).evaluate(directions)  # (directions, lights)
    return {"sharpness": basis.sharpness, "centres": centres.tolist(),
            "directions": directions.tolist(), "values": values.tolist()}


def ground_without() -> dict[str, Any]:
    rng = np.random.default_rng(17)
    cases = []
    for n in (1, 5, 42):
        row = _float32(rng.uniform(0.0, 2.0, n))
        coeffs = _float32(rng.uniform(0.0, 3.0, (n, 3)))
        albedo = _float32(rng.uniform(0.1, 0.9, 3))
        ground = GroundTransfer(ids=np.zeros(1, np.int64), with_object=row[None].astype(np.float32),
                                without_object=row[None].astype(np.float32),
                                shadowed=np.zeros(1, bool), albedo=albedo)
        _, without = ground.radiance(coeffs)
        cases.append({"unoccluded": row.tolist(), "coeffs": coeffs.tolist(),
                      "albedo": albedo.tolist(), "without": without[0].tolist()})
    return {"cases": cases}


def display() -> dict[str, Any]:
    encoded = [0.0, 0.01, 0.04045, 0.0405, 0.2, 0.5, 0.731, 1.0]
    linear = [0.0, 1e-4, 0.0031308, 0.0032, 0.05, 0.18, 0.5, 0.9, 1.0, 3.5]
    exposures = [0.0, -1.5, 2.0]
    return {"encoded": encoded, "linear": srgb_to_linear(encoded).tolist(),
            "display": [{"linear": linear, "exposure": e,
                         "bytes": to_srgb8(linear, e).astype(int).tolist()} for e in exposures]}


def build() -> dict[str, Any]:
    return {"_about": "written by `python -m tests.port_fixtures` (tests/port_fixtures.py); "
                      "do not edit by hand",
            "plate_camera": plate_cameras(), "lobe_table": lobe_table(),
            "ground_without": ground_without(), "display": display()}


def numbers_close(a: Any, b: Any, rtol: float, path: str = "") -> list[str]:
    """Where two JSON trees differ: structure and non-floats exactly, floats to ``rtol``."""
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return [f"{path}: keys {sorted(a)} != {sorted(b)}"]
        return [d for k in a for d in numbers_close(a[k], b[k], rtol, f"{path}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} items != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True))
                for d in numbers_close(x, y, rtol, f"{path}[{i}]")]
    if isinstance(a, float) or isinstance(b, float):
        if isinstance(a, bool | str | None) or isinstance(b, bool | str | None):
            return [f"{path}: {a!r} != {b!r}"]
        ok = math.isfinite(a) and math.isfinite(b) and abs(a - b) <= rtol * abs(b)
        return [] if ok else [f"{path}: {a!r} != {b!r}"]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


def main() -> None:
    FIXTURE.parent.mkdir(exist_ok=True)
    FIXTURE.write_text(json.dumps(build(), indent=1) + "\n")
    print(f"wrote {FIXTURE}")


if __name__ == "__main__":
    main()
