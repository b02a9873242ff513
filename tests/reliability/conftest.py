"""Fixtures for the reliability tests: a stand-in page and a small, quick scene (a
Lambertian ball, no ground, 162 lights) precomputed into a temporary cache."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import trimesh

from envpaint.document import fit_transform
from envpaint.project import MaterialSpec, ObjectSpec, Project, SceneSpec, save_project

EYE = [0.0, 1.2, 3.2]
CENTRE, RADIUS = np.array([0.0, 0.5, 0.0]), 0.5  # the ball after its fit transform


@pytest.fixture(scope="session")
def dist(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("dist")
    (d / "index.html").write_text("<!doctype html><title>envpaint test page</title>\n")
    return d


def ball_project(folder: Path, name: str = "design.json", subdivisions: int = 4) -> Path:
    """A project on an icosphere (2,562 vertices at 4 subdivisions) fitted to unit size."""
    folder.mkdir(parents=True, exist_ok=True)
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions)
    (folder / "ball.ply").write_bytes(sphere.export(file_type="ply"))
    scene = SceneSpec((ObjectSpec("ball", "ball.ply", MaterialSpec.lambert((0.7, 0.7, 0.7)),
                                  fit_transform(np.asarray(sphere.vertices))),), None)
    path = folder / name
    save_project(path, dataclasses.replace(Project(scene=scene), path=path))
    return path


def ball_stroke(rng: np.random.Generator, points: int = 2) -> dict:
    """A random stroke on the ball's side that faces the eye."""
    towards = (np.array(EYE) - CENTRE) / np.linalg.norm(np.array(EYE) - CENTRE)
    out = []
    while len(out) < points:
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        if d @ towards > 0.6:
            out.append([float(v) for v in CENTRE + RADIUS * d])
    return {"brush": "diffuse", "color": [float(c) for c in rng.uniform(0.05, 1.0, 3)],
            "points": out, "radius": float(rng.uniform(0.05, 0.2)), "eye": EYE}
