"""Orientation presets, each checked against its host: Mitsuba itself, and Cycles' and
three.js's lookup formulas written out independently of envpaint's code."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from envpaint.errors import InputError
from envpaint.io.envmap import (
    PRESETS,
    directions_to_preset_uv,
    environment_samples,
    load_environment,
    preset_directions,
    preset_solid_angles,
    resample_to_preset,
    sample_preset,
)
from envpaint.io.exr import save_exr
from envpaint.io.hdr import save_hdr
from envpaint.maths.sphere import sample_equirect
from tests.tolerance import close

W, H = 64, 32


def _smooth(d: np.ndarray) -> np.ndarray:
    """Positive, smooth and asymmetric in every axis, so flips and shifts show."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack([1.2 + 0.6 * x + 0.2 * y * z, 1.0 + 0.5 * y, 1.1 - 0.4 * z + 0.3 * x * y],
                    axis=-1)


def _directions(n: int, seed: int) -> np.ndarray:
    d = np.random.default_rng(seed).normal(size=(n, 3))
    extra = [[1, 0, 0], [-1, 0, 0], [0, 0, 1], [0, 0, -1], [0, 1, 0], [0, -1, 0],
             [1e-7, 0.2, -1.0]]  # the axes, the poles and the seam behind -Z
    d = np.vstack([d, extra])
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _off_the_cap(d: np.ndarray, height: int) -> np.ndarray:
    """Directions outside the polar caps above the first and below the last texel
    centre, where a centred-row host clamps and the value depends on its azimuth."""
    return d[np.abs(d[:, 1]) < np.cos(np.pi / (2 * height))]


def _close(actual: np.ndarray, expected: np.ndarray, *, atol: float) -> None:
    close(np.asarray(actual, float), np.asarray(expected, float), rtol=0, atol=atol)


def _bilinear_texture(texture: np.ndarray, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """A GPU/Cycles-style LINEAR lookup: texel centres at (i + 0.5) / size, texture
    coordinate t = 0 at row 0 of ``texture``, periodic in s, clamped in t."""
    h, w = texture.shape[:2]
    x = s * w - 0.5
    y = np.clip(t * h - 0.5, 0, h - 1)
    x0, y0 = np.floor(x).astype(int), np.minimum(np.floor(y).astype(int), h - 2)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]
    c = lambda yy, xx: texture[yy, xx % w]  # noqa: E731
    return ((c(y0, x0) * (1 - fx) + c(y0, x0 + 1) * fx) * (1 - fy)
            + (c(y0 + 1, x0) * (1 - fx) + c(y0 + 1, x0 + 1) * fx) * fy)


# --- generic properties ------------------------------------------------------------


@pytest.mark.parametrize("preset", PRESETS)
def test_pixel_directions_are_unit_and_their_uv_inverts(preset: str) -> None:
    dirs = preset_directions(preset, W, H)
    assert dirs.shape == (H, W, 3)
    _close(np.linalg.norm(dirs, axis=-1), np.ones((H, W)), atol=1e-12)
    u, t = directions_to_preset_uv(preset, dirs)
    inner = slice(1, -1) if preset == "mitsuba" else slice(None)  # its rows 0, H-1 are poles
    _close(u[inner], np.broadcast_to((np.arange(W) + 0.5) / W, (H, W))[inner], atol=1e-12)
    rows = np.arange(H)[:, None]
    _close(t, np.broadcast_to((rows + 0.5) / H if preset != "mitsuba" else rows / (H - 1),
                              (H, W)), atol=1e-9)


@pytest.mark.parametrize("preset", PRESETS)
def test_row_zero_is_up(preset: str) -> None:
    dirs = preset_directions(preset, W, H)
    assert np.all(dirs[0, :, 1] > 0.99) and np.all(dirs[-1, :, 1] < -0.99)


@pytest.mark.parametrize("preset", PRESETS)
def test_solid_angles_sum_to_the_sphere_and_integrate(preset: str) -> None:
    omega = preset_solid_angles(preset, 256, 128)
    assert omega.min() > 0
    assert omega.sum() == pytest.approx(4 * np.pi, rel=1e-12)
    d = preset_directions(preset, 256, 128)
    a = np.array([0.3, -0.8, 0.5])
    # ∫ (d·a)² dω = 4π|a|²/3; the cell rule is second order (error ~ 1/H²)
    assert np.sum(omega * (d @ a) ** 2) == pytest.approx(4 * np.pi / 3 * a @ a, rel=2e-4)


@pytest.mark.parametrize("preset", PRESETS)
def test_sample_preset_reproduces_pixels_and_smooth_functions(preset: str) -> None:
    img = resample_to_preset(_smooth, preset, W, H)
    _close(sample_preset(img, preset, preset_directions(preset, W, H)), img, atol=1e-6)
    d = _directions(300, seed=1)
    d = d if preset == "mitsuba" else _off_the_cap(d, H)
    # bilinear error of a smooth field at 64 x 32: (pixel ≈ 0.1 rad)² / 8 ≈ 2e-3
    _close(sample_preset(img, preset, d), _smooth(d), atol=4e-3)


def test_unknown_preset_and_bad_sizes() -> None:
    with pytest.raises(InputError, match="unknown environment preset 'unity'"):
        preset_directions("unity", W, H)
    with pytest.raises(InputError, match="out of range"):
        preset_directions("mitsuba", 1, 8)
    with pytest.raises(InputError, match="out of range"):
        preset_solid_angles("blender", 8, 2)
    with pytest.raises(InputError, match=r"returned shape \(32, 64\)"):
        resample_to_preset(lambda d: d[..., 0], "threejs", W, H)


# --- mitsuba: Mitsuba 3's envmap plugin is the reference -----------------------------


def _mitsuba_eval(emitter: object, dirs: np.ndarray) -> np.ndarray:
    """Radiance Mitsuba's envmap shows in each world direction.

    Its eval() looks up -si.wi: wi points back along the escaping ray, so wi = -d.
    """
    import mitsuba as mi

    si = mi.SurfaceInteraction3f()
    out = []
    for d in dirs:
        si.wi = mi.Vector3f(*(-d))
        out.append(np.array(emitter.eval(si)))  # type: ignore[attr-defined]
    return np.array(out)


@pytest.fixture(scope="module")
def mi() -> object:
    mitsuba = pytest.importorskip("mitsuba")
    mitsuba.set_variant("scalar_rgb")
    return mitsuba


@pytest.mark.slow
def test_mitsuba_preset_matches_mitsuba_envmap(mi: object) -> None:
    img = resample_to_preset(_smooth, "mitsuba", W, H)
    emitter = mi.load_dict({"type": "envmap", "bitmap": mi.Bitmap(img)})  # type: ignore[attr-defined]
    d = _directions(300, seed=2)
    seen = _mitsuba_eval(emitter, d)
    # Same texels, same bilinear weights: only float32 rounding differs.
    _close(seen, sample_preset(img, "mitsuba", d), atol=2e-6)
    _close(seen, _smooth(d), atol=4e-3)
    # The sign of wi matters: the opposite direction sees something else.
    assert np.abs(_mitsuba_eval(emitter, -d) - seen).max() > 0.5


@pytest.mark.slow
@pytest.mark.parametrize(("suffix", "atol"), [(".exr", 2e-6), (".hdr", 1.6e-2)])
def test_mitsuba_reads_our_files_the_same_way(mi: object, tmp_path: Path, suffix: str,
                                              atol: float) -> None:
    img = resample_to_preset(_smooth, "mitsuba", W, H)
    path = tmp_path / f"env{suffix}"
    (save_exr if suffix == ".exr" else save_hdr)(path, img)
    emitter = mi.load_dict({"type": "envmap", "filename": str(path)})  # type: ignore[attr-defined]
    d = _directions(100, seed=3)
    # .hdr: RGBE keeps 8 bits under a shared exponent, |error| <= peak/256 ≈ 0.01 here
    _close(_mitsuba_eval(emitter, d), sample_preset(img, "mitsuba", d), atol=atol)


@pytest.mark.slow
def test_sphere_sample_equirect_matches_mitsuba(mi: object) -> None:
    from envpaint.maths.sphere import equirect_directions

    img = _smooth(equirect_directions(W, H)).astype(np.float32)
    emitter = mi.load_dict({"type": "envmap", "bitmap": mi.Bitmap(img)})  # type: ignore[attr-defined]
    d = _directions(300, seed=4)
    _close(_mitsuba_eval(emitter, d), sample_equirect(img, d), atol=1e-4)


# --- blender: Cycles' lookup, written out from intern/cycles/kernel/camera/projection.h -


def _gltf_to_blender(d: np.ndarray) -> np.ndarray:
    """glTF-Blender-IO's import axis change: Y-up (x, y, z) -> Blender Z-up (x, -z, y)."""
    return np.stack([d[..., 0], -d[..., 2], d[..., 1]], axis=-1)


def _blender_to_gltf(b: np.ndarray) -> np.ndarray:
    return np.stack([b[..., 0], b[..., 2], -b[..., 1]], axis=-1)


def _cycles_uv(b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """direction_to_equirectangular: range (-2π, π, -π, π)."""
    u = (np.arctan2(b[..., 1], b[..., 0]) - np.pi) / (-2 * np.pi)
    v = (np.arccos(b[..., 2] / np.linalg.norm(b, axis=-1)) - np.pi) / (-np.pi)
    return np.mod(u, 1.0), v


def _cycles_direction(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """equirectangular_to_direction: phi = -2πu + π, theta = -πv + π, spherical_to_direction."""
    phi, theta = -2 * np.pi * u + np.pi, -np.pi * v + np.pi
    return np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)],
                    axis=-1)


def _blender_reads(img_file_order: np.ndarray, world_dirs: np.ndarray) -> np.ndarray:
    """What a Blender world Environment Texture shows: Blender keeps images bottom row
    first (texture v = 0 is the last row of the file) and samples texel centres."""
    u, v = _cycles_uv(_gltf_to_blender(world_dirs))
    return _bilinear_texture(img_file_order[::-1], u, v)


def test_blender_preset_feature_lands_on_the_pixel_cycles_reads() -> None:
    width, height = 128, 64
    rng = np.random.default_rng(5)
    rows, cols = rng.integers(0, height, 12), rng.integers(0, width, 12)
    for row, col in zip(rows, cols, strict=True):
        # the world direction Cycles associates with the centre of file pixel (row, col)
        u, v = (col + 0.5) / width, 1.0 - (row + 0.5) / height
        target = _blender_to_gltf(_cycles_direction(np.array(u), np.array(v)))
        img = resample_to_preset(lambda d, c=target: np.exp(4000.0 * (d @ c - 1.0))[..., None]
                                 .repeat(3, axis=-1), "blender", width, height)
        assert np.unravel_index(np.argmax(img[..., 0]), img.shape[:2]) == (row, col)


def test_blender_preset_known_axes() -> None:
    """Cycles puts Blender +X at the image centre and +Z (up) on the top row."""
    width, height = 8, 4
    dirs = preset_directions("blender", width, height)
    u, v = _cycles_uv(_gltf_to_blender(dirs))
    _close(u, np.broadcast_to((np.arange(width) + 0.5) / width, (height, width)), atol=1e-12)
    _close(v, np.broadcast_to(1 - (np.arange(height)[:, None] + 0.5) / height,
                              (height, width)), atol=1e-12)
    centre = _gltf_to_blender(np.array([1.0, 0.0, 0.0]))  # world +X is Blender +X
    assert _cycles_uv(centre)[0] == pytest.approx(0.5)


def test_blender_reads_what_we_rasterised() -> None:
    img = resample_to_preset(_smooth, "blender", W, H)
    d = _off_the_cap(_directions(300, seed=6), H)
    seen = _blender_reads(img, d)
    _close(seen, sample_preset(img, "blender", d), atol=1e-9)
    _close(seen, _smooth(d), atol=4e-3)


# --- threejs: equirectUv in src/renderers/shaders/ShaderChunk/common.glsl.js ---------


def _threejs_equirect_uv(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    u = np.arctan2(d[..., 2], d[..., 0]) / (2 * np.pi) + 0.5
    v = np.arcsin(np.clip(d[..., 1], -1, 1)) / np.pi + 0.5
    return u, v


def _threejs_reads(img_file_order: np.ndarray, world_dirs: np.ndarray) -> np.ndarray:
    """HDRLoader sets flipY = true and EXRLoader stores rows bottom-up, so texture
    v = 0 is the last row of the file; WebGL LINEAR filtering samples texel centres."""
    u, v = _threejs_equirect_uv(world_dirs)
    return _bilinear_texture(img_file_order[::-1], u, v)


def test_threejs_preset_feature_lands_on_the_pixel_threejs_reads() -> None:
    width, height = 128, 64
    rng = np.random.default_rng(7)
    for row, col in zip(rng.integers(0, height, 12), rng.integers(0, width, 12), strict=True):
        u, v = (col + 0.5) / width, 1.0 - (row + 0.5) / height
        azimuth, elevation = 2 * np.pi * (u - 0.5), np.pi * (v - 0.5)  # equirectUv inverted
        target = np.array([np.cos(elevation) * np.cos(azimuth), np.sin(elevation),
                           np.cos(elevation) * np.sin(azimuth)])
        img = resample_to_preset(lambda d, c=target: np.exp(4000.0 * (d @ c - 1.0))[..., None]
                                 .repeat(3, axis=-1), "threejs", width, height)
        assert np.unravel_index(np.argmax(img[..., 0]), img.shape[:2]) == (row, col)


def test_threejs_reads_what_we_rasterised() -> None:
    img = resample_to_preset(_smooth, "threejs", W, H)
    d = _off_the_cap(_directions(300, seed=8), H)
    seen = _threejs_reads(img, d)
    _close(seen, sample_preset(img, "threejs", d), atol=1e-9)
    _close(seen, _smooth(d), atol=4e-3)


def test_threejs_is_not_the_mitsuba_layout() -> None:
    """three.js differs from Mitsuba by a quarter turn: the identity preset would be wrong."""
    img = resample_to_preset(_smooth, "mitsuba", W, H)
    d = _directions(300, seed=9)
    assert np.abs(_threejs_reads(img, d) - _smooth(d)).max() > 0.3


# --- load_environment ----------------------------------------------------------------


@pytest.mark.parametrize("preset", PRESETS)
def test_load_environment_gives_world_quadrature(tmp_path: Path, preset: str) -> None:
    width, height = 128, 64
    a = np.array([0.2, 0.9, -0.4])
    field: Callable[[np.ndarray], np.ndarray] = lambda d: np.stack(  # noqa: E731
        [(d @ a) ** 2, 1.0 + d[..., 1], np.full(d.shape[:-1], 2.0)], axis=-1)
    save_exr(tmp_path / "env.exr", resample_to_preset(field, preset, width, height))
    dirs, omega, values = load_environment(tmp_path / "env.exr", preset)
    assert dirs.shape == (width * height, 3) and omega.shape == (width * height,)
    assert values.shape == (width * height, 3) and values.dtype == np.float32
    _close(values, field(dirs), atol=1e-6)
    integral = omega @ values
    # ∫(d·a)² = 4π|a|²/3, ∫(1 + y) = 4π, ∫2 = 8π; the cell rule is second order
    close(integral, [4 * np.pi / 3 * a @ a, 4 * np.pi, 8 * np.pi], rtol=1e-3)


def test_load_environment_reads_hdr_and_checks_the_preset(tmp_path: Path) -> None:
    save_hdr(tmp_path / "env.hdr", np.ones((16, 32, 3)))
    _, omega, values = load_environment(tmp_path / "env.hdr", "blender")
    assert omega.sum() == pytest.approx(4 * np.pi)
    _close(values, np.ones_like(values), atol=1 / 256)
    with pytest.raises(InputError, match="unknown environment preset"):
        load_environment(tmp_path / "env.hdr", "maya")


def test_environment_samples_refuses_unusable_images() -> None:
    with pytest.raises(InputError, match="not a usable lat-long map"):
        environment_samples(np.ones((2, 4, 3)), "mitsuba")
    with pytest.raises(InputError, match=r"\(H, W, 3\)"):
        environment_samples(np.ones((8, 16)), "mitsuba")
