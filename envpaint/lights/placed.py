"""Lights as a design holds them: named, hideable, matched or fixed, in the environment's
frame. ``match``: the solve finds the light's radiance (lights/matching.py); else it is
fixed and the strokes solve for the rest.

A design's rotation R turns the whole map, placed lights included, so a light is kept at
R^T of where it shows; ``rotated`` is that rigid turn of a light (centre and roll).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from envpaint.lights.shapes import Light

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class PlacedLight:
    light: Light  # in the environment's frame
    name: str = ""
    hidden: bool = False
    match: bool = False


def rotated(light: Light, rotation: F64) -> Light:
    """The light turned rigidly by ``rotation`` (3, 3): its centre R c, and the roll that
    keeps its width axis R e1 (Light.frame measures the roll from the horizon)."""
    r = np.asarray(rotation, np.float64)
    e1 = r @ light.frame()[0]
    x, y, z = (float(v) for v in r @ np.asarray(light.centre))
    moved = replace(light, centre=(x, y, z), rotation=0.0)
    f0 = moved.frame()  # the frame at the new centre with no roll
    return replace(moved, rotation=math.atan2(float(e1 @ f0[1]), float(e1 @ f0[0])))
