"""Shared composite fixtures: a key-lit design on the cached default scene, a small project."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from envpaint.design import Design, constant_prior
from envpaint.maths.srbf import SRBFBasis
from envpaint.render.camera import Camera

KEY = np.array([-0.6, 0.7, 0.4]) / np.linalg.norm([-0.6, 0.7, 0.4])  # from the left, front
WARM = np.array([1.0, 0.7, 0.4])
SKY = (0.06, 0.08, 0.12)


def key_lights(basis: SRBFBasis, strength: float = 6.0) -> np.ndarray:
    """A dim blue sky plus a warm key: the three lights nearest KEY, weighted by closeness."""
    coeffs = constant_prior(basis, SKY)
    near = np.argsort(-(basis.centres @ KEY))[:3]
    weights = np.exp(basis.sharpness * (basis.centres[near] @ KEY - 1))
    coeffs[near] += strength * (weights / weights.sum())[:, None] * WARM
    return coeffs


def small_camera(width: int = 240, height: int = 180) -> Camera:
    return Camera(width=width, height=height)


@pytest.fixture(scope="module")
def key_design(lambert_transfer) -> Design:
    """The default bunny on its ground under the warm key (no strokes: lighting = prior)."""
    design = Design(lambert_transfer.scene, transfer=lambert_transfer)
    design.set_prior(key_lights(design.basis))
    return design


def gradient_plate(width: int, height: int) -> np.ndarray:
    """A procedural photo (H, W, 3) float32: warm on the left, cool on the right, with a
    little high-frequency texture so a copy cannot pass for a recomputation."""
    x = np.linspace(0, 1, width)[None, :, None]
    y = np.linspace(0, 1, height)[:, None, None]
    warm, cool = np.array([0.7, 0.45, 0.25]), np.array([0.2, 0.3, 0.45])
    base = (1 - x) * warm + x * cool
    rng = np.random.default_rng(7)
    texture = 1 + 0.2 * rng.random((height, width, 1))
    return ((0.6 + 0.4 * y) * base * texture).astype(np.float32)


def write_small_project(folder: Path, composite: dict | None, *, plate: np.ndarray | None = None,
                        plate_name: str = "plate.png") -> Path:
    """A project with an icosphere on a 21 x 21 ground (precomputes in well under a second)
    and, if given, a plate image, in ``folder``. Returns the project file's path."""
    from envpaint.io.images import save_image

    folder.mkdir(parents=True, exist_ok=True)
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.5)
    sphere.apply_translation([0, 0.5, 0])
    sphere.export(folder / "ball.ply")
    doc = {
        "format": "envpaint-project", "version": 1,
        "scene": {"objects": [{"name": "ball", "mesh": "ball.ply"}],
                  "ground": {"size": 4.0, "resolution": 21, "albedo": [0.8, 0.8, 0.8]}},
        "camera": {"eye": [0.0, 1.2, 3.2], "target": [0.0, 0.45, 0.0], "fov_y": 40.0},
        "strokes": [{"id": "warm", "brush": "diffuse", "color": [0.9, 0.6, 0.3],
                     "points": [[-0.35, 0.85, 0.2]], "radius": 0.3,
                     "eye": [0.0, 1.2, 3.2]}],
    }
    if composite is not None:
        doc["composite"] = composite
    if plate is not None:
        save_image(folder / plate_name, plate)
    path = folder / "project.json"
    path.write_text(json.dumps(doc, indent=1))
    return path
