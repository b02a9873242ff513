"""Placed lights: shaped emitters (rectangle, strip, disc) on the sphere of directions,
their radiance, their sharp rasterisation into lat-long maps, and where a click places them
(Reflection, Illumination, Rim). Pure maths and files: no scene, transfer or UI here."""

from envpaint.lights.field import coverage, radiance
from envpaint.lights.placement import (
    METHODS,
    facing_direction,
    map_position,
    place,
    reflected_direction,
    rim_direction,
    view_direction,
)
from envpaint.lights.raster import add_lights, rasterise
from envpaint.lights.shapes import SHAPES, Light, lights_from_json, lights_to_json, make_light

__all__ = [
    "METHODS",
    "SHAPES",
    "Light",
    "add_lights",
    "coverage",
    "facing_direction",
    "lights_from_json",
    "lights_to_json",
    "make_light",
    "map_position",
    "place",
    "radiance",
    "rasterise",
    "reflected_direction",
    "rim_direction",
    "view_direction",
]
