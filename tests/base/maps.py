"""Real-looking HDRIs for the base-map tests: a sunset, a studio and an overcast sky.

Each map is a closed-form function of the world direction (+Y up, envpaint's frame), so
any preset and any size rasterise the same scene: ``image(name, width, height, preset)``.
The detail (clouds, ground texture) is a fixed-seed sum of plane waves on the sphere, so
every map is deterministic. Nothing here imports the code under test beyond the preset
layouts (envpaint/io/envmap.py) and the EXR writer.

- sunset: a sun of 3 degrees' diameter (peak 5e4, about 90 % of the power) 6 degrees above
  the horizon, a warm-to-blue sky gradient with broken clouds and a darker textured ground;
- studio: three rectangular softboxes with crisp edges and a strip light over dark grey;
- overcast: the CIE overcast sky (Moon and Spencer's 1 + 2 cos theta law) with soft cloud
  banks, over a grey ground.
"""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from envpaint.io.envmap import preset_directions, preset_solid_angles
from envpaint.io.exr import save_exr

F64 = NDArray[np.float64]
F32 = NDArray[np.float32]


def _unit(v: tuple[float, float, float]) -> F64:
    a = np.asarray(v, dtype=np.float64)
    return a / np.linalg.norm(a)


def _from_angles(azimuth_deg: float, elevation_deg: float) -> F64:
    """The unit direction at an azimuth (from -Z towards +X) and elevation (degrees)."""
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    return np.array([np.sin(az) * np.cos(el), np.sin(el), -np.cos(az) * np.cos(el)])


def _noise(dirs: F64, seed: int, octaves: int = 5, base: float = 3.0) -> F64:
    """Fractal value in about [-1, 1] on the sphere: plane waves of random directions,
    frequency doubling and amplitude halving per octave (deterministic in ``seed``)."""
    rng = np.random.default_rng(seed)
    d32 = dirs.astype(np.float32)  # float32: detail, not precision; 2x faster at 8k
    out = np.zeros(dirs.shape[:-1], np.float32)
    total = 0.0
    for octave in range(octaves):
        waves = rng.standard_normal((6, 3))
        waves /= np.linalg.norm(waves, axis=1, keepdims=True)
        phases = rng.uniform(0.0, 2.0 * np.pi, 6).astype(np.float32)
        freq, amp = base * 2.0**octave, 0.5**octave
        arg = d32 @ (freq * waves.T).astype(np.float32) + phases
        out += np.float32(amp / np.sqrt(3.0)) * np.sin(arg, out=arg).sum(axis=-1)
        total += amp
    return out.astype(np.float64) / total


def _smoothstep(x: F64, lo: float, hi: float) -> F64:
    t = np.clip((x - lo) / (hi - lo), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


# -- the sunset ------------------------------------------------------------------------
SUN_DIRECTION = _from_angles(40.0, 6.0)
SUN_DIAMETER_DEG = 3.0
SUN_PEAK = 5.0e4
SUN_COLOUR = np.array([1.0, 0.78, 0.52])  # max channel 1: the peak is SUN_PEAK in red


def sunset_radiance(dirs: F64) -> F64:
    """Linear RGB (..., 3) of the sunset from unit directions (..., 3)."""
    d = np.asarray(dirs, dtype=np.float64)
    y = d[..., 1]
    cos_sun = np.clip(d @ SUN_DIRECTION, -1.0, 1.0)
    toward_sun = (1.0 + cos_sun)[..., None] / 2.0
    up = np.clip(y, 0.0, 1.0)[..., None]
    zenith, horizon_cool, horizon_warm = (np.array([0.10, 0.16, 0.42]),
                                          np.array([0.55, 0.40, 0.45]),
                                          np.array([2.6, 1.3, 0.45]))
    horizon = horizon_cool + (horizon_warm - horizon_cool) * toward_sun**4
    sky = zenith + (horizon - zenith) * (1.0 - up) ** 4
    glow = 25.0 * np.exp(-(1.0 - cos_sun) * 120.0)[..., None] * SUN_COLOUR  # the aureole
    cover = _smoothstep(_noise(d, seed=11, base=6.0), 0.0, 0.3)[..., None]
    cover = cover * _smoothstep(y, 0.02, 0.12)[..., None]  # clouds above the horizon haze
    lit_edge = 0.4 + 2.0 * toward_sun**6  # clouds lit from below, bright near the sun
    cloud = np.array([0.55, 0.42, 0.40]) * lit_edge
    sky = sky * (1.0 - 0.85 * cover) + cloud * cover + glow
    ground = np.array([0.06, 0.045, 0.035]) * (1.0 + 0.5 * _noise(d, seed=12, base=8.0))[
        ..., None]
    above = _smoothstep(y, -0.01, 0.01)[..., None]
    out = above * sky + (1.0 - above) * ground
    # the disc with a little limb darkening, its edge over the last 0.1 degree
    angle = np.degrees(np.arccos(cos_sun))
    radius = SUN_DIAMETER_DEG / 2.0
    disc = _smoothstep(radius - angle, 0.0, 0.1)
    limb = 1.0 - 0.3 * (np.clip(angle / radius, 0.0, 1.0)) ** 2
    return out + (SUN_PEAK * disc * limb)[..., None] * SUN_COLOUR


# -- the studio ------------------------------------------------------------------------
#: (radiance, azimuth range, elevation range) in degrees; crisp (one-sample) edges
SOFTBOXES = (
    (np.array([30.0, 29.0, 27.0]), (25.0, 55.0), (15.0, 50.0)),  # key, front right
    (np.array([9.0, 9.5, 10.0]), (-75.0, -45.0), (5.0, 35.0)),  # fill, front left
    (np.array([18.0, 18.0, 18.0]), (160.0, 200.0), (30.0, 60.0)),  # rim, behind
)
STRIP = (np.array([40.0, 40.0, 40.0]), (-3.0, 3.0), (-10.0, 70.0), 100.0)  # tall, at 100 deg
BACKGROUND = np.array([0.035, 0.035, 0.035])
FLOOR = np.array([0.02, 0.02, 0.02])


def _azimuth_elevation(d: F64) -> tuple[F64, F64]:
    az = np.degrees(np.arctan2(d[..., 0], -d[..., 2]))
    el = np.degrees(np.arcsin(np.clip(d[..., 1], -1.0, 1.0)))
    return az, el


def _inside(az: F64, el: F64, az_range: tuple[float, float], el_range: tuple[float, float]
            ) -> F64:
    width = (az_range[1] - az_range[0]) % 360.0
    past = (az - az_range[0]) % 360.0
    return ((past <= width) & (el >= el_range[0]) & (el <= el_range[1])).astype(np.float64)


def studio_radiance(dirs: F64) -> F64:
    d = np.asarray(dirs, dtype=np.float64)
    az, el = _azimuth_elevation(d)
    out = np.where((d[..., 1] >= 0.0)[..., None], BACKGROUND, FLOOR)
    out = out * (1.0 + 0.6 * np.clip(d[..., 1], 0.0, 1.0))[..., None]  # a lighter ceiling
    for colour, az_range, el_range in SOFTBOXES:
        out = out + _inside(az, el, az_range, el_range)[..., None] * colour
    colour, (a0, a1), el_range, centre = STRIP
    out = out + _inside(az, el, (centre + a0, centre + a1), el_range)[..., None] * colour
    return out


# -- the overcast sky ------------------------------------------------------------------
def overcast_radiance(dirs: F64) -> F64:
    d = np.asarray(dirs, dtype=np.float64)
    y = d[..., 1]
    cie = (1.0 + 2.0 * np.clip(y, 0.0, 1.0)) / 3.0  # Moon & Spencer (1942), the CIE overcast
    banks = 1.0 + 0.25 * _noise(d, seed=21, octaves=4, base=2.0)
    sky = (2.2 * cie * banks)[..., None] * np.array([0.95, 0.98, 1.0])
    ground = np.array([0.25, 0.24, 0.22]) * (1.0 + 0.2 * _noise(d, seed=22, base=6.0))[
        ..., None]
    above = _smoothstep(y, -0.01, 0.01)[..., None]
    return above * sky + (1.0 - above) * ground


RADIANCE: dict[str, Callable[[F64], F64]] = {
    "sunset": sunset_radiance, "studio": studio_radiance, "overcast": overcast_radiance}
NAMES = tuple(RADIANCE)


def image(name: str, width: int, height: int | None = None, preset: str = "mitsuba") -> F32:
    """The map ``name`` as a (height, width, 3) float32 raster in ``preset``'s layout."""
    height = height or width // 2
    fn = RADIANCE[name]
    out = np.empty((height, width, 3), np.float32)
    rows = max(1, (1 << 20) // width)  # bound the float64 temporaries at 8k
    dirs = preset_directions(preset, width, height)
    for r0 in range(0, height, rows):
        out[r0:r0 + rows] = fn(dirs[r0:r0 + rows])
    return out


def write(path: str | os.PathLike[str], name: str, width: int, height: int | None = None,
          preset: str = "mitsuba") -> F32:
    """Write the map to a float32 EXR at ``path``; returns the raster written."""
    img = image(name, width, height, preset)
    save_exr(path, img)
    return img


def power(img: F32, preset: str) -> F64:
    """Integrated radiance per channel (3,): sum over pixels of radiance x solid angle."""
    h, w = img.shape[:2]
    return np.einsum("hw,hwc->c", preset_solid_angles(preset, w, h), img.astype(np.float64))


def sun_share(width: int = 2048, preset: str = "mitsuba") -> float:
    """The share of the sunset's power (luminance) within 2 degrees of the sun's centre."""
    img = image("sunset", width, preset=preset)
    h, w = img.shape[:2]
    near = preset_directions(preset, w, h) @ SUN_DIRECTION > np.cos(np.radians(2.0))
    lum = img.astype(np.float64) @ np.array([0.2126, 0.7152, 0.0722])
    omega = preset_solid_angles(preset, w, h)
    return float((omega * lum)[near].sum() / (omega * lum).sum())
