"""Environment maps out of a design: lat-long rasters in a host's layout, written as EXR/HDR."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from envpaint.base.image import BaseMap
from envpaint.errors import ImageError
from envpaint.io.envmap import PRESETS, preset_directions
from envpaint.maths.blas import single_threaded
from envpaint.maths.srbf import SRBFBasis
from envpaint.precompute.raycast import default_threads

F32 = NDArray[np.float32]
ENV_FORMATS = (".exr", ".hdr")


def lobe_factors(basis: SRBFBasis, width: int, height: int, preset: str = "mitsuba"
                 ) -> tuple[F32, F32]:
    """The two factors of every lobe's exponent at every pixel of a lat-long raster:
    rows (d, 1) of the pixel directions, (w h, 4), and (lam xi, -lam), (4, n), float32.
    Their product is lam (d . xi - 1); exp of it is G_j at each pixel."""
    dirs = np.ones((width * height, 4), np.float32)
    dirs[:, :3] = preset_directions(preset, width, height).reshape(-1, 3)
    lam = basis.sharpness
    exponent = np.vstack([lam * basis.centres.T, np.full((1, basis.size), -lam)])
    return dirs, exponent.astype(np.float32)


def environment_image(basis: SRBFBasis, coeffs: NDArray, width: int, height: int | None = None,
                      preset: str = "mitsuba", *, base: BaseMap | None = None,
                      rotation: NDArray | None = None,
                      lobes: tuple[NDArray, float, NDArray] | None = None) -> F32:
    """(height, width, 3) float32 radiance of sum_j l_j G_j in ``preset``'s lat-long layout,
    plus, with a ``base``, the base image rotated by ``rotation`` (3, 3) at every pixel
    (then ``coeffs`` are the painted change, which is signed: base/layer.py), plus the
    refined ``lobes`` (world axes (e, 3), sharpness, coefficients (e, 3)) at full resolution.

    Negative sums (a rotated projection leaves them at the 1e-3 level; a change that
    darkens more than the base holds) are clamped to 0.
    """
    if preset not in PRESETS:
        raise ImageError(f"unknown orientation preset {preset!r} (use {', '.join(PRESETS)})")
    height = height or width // 2
    if not (2 <= width <= 16384 and 2 <= height <= 8192):
        raise ImageError(f"environment size {width}x{height} is out of range")
    dirs, exponent = lobe_factors(basis, width, height, preset)
    lights = np.asarray(coeffs, dtype=np.float32)
    out = np.empty((len(dirs), 3), np.float32)
    step = 8192

    def rows(s: int) -> None:
        g = dirs[s : s + step] @ exponent
        np.exp(g, out=g)
        np.matmul(g, lights, out=out[s : s + step])
        if base is not None:
            out[s : s + step] += base.evaluate(dirs[s : s + step, :3], rotation)

    # Our threads split the rows; BLAS threads on top of them would only contend.
    with single_threaded(), ThreadPoolExecutor(default_threads()) as pool:
        list(pool.map(rows, range(0, len(dirs), step)))
    image = out.reshape(height, width, 3)
    if lobes is not None:
        add_lobes(image, preset, lobes[0], lobes[1], lobes[2])
    np.maximum(image, 0.0, out=image)
    return image


def add_lobes(image: F32, preset: str, axes: NDArray, sharpness: float, coeffs: NDArray
              ) -> None:
    """Add sum_f l_f exp(lam (d . xi_f - 1)) into ``image`` (H, W, 3) in ``preset``'s layout,
    in place, at full resolution: each lobe (world axis xi_f (e, 3), coefficients (e, 3)) only
    over the pixels of its cap where it exceeds exp(-30), as lights/raster.py bounds a light
    (the refined lights, envpaint/refine). The negative clamp is the caller's."""
    import math

    from envpaint.lights.raster import Grid, cap_windows

    axes, coeffs = np.asarray(axes, np.float64), np.asarray(coeffs, np.float64)
    if len(axes) == 0:
        return
    height, width = image.shape[:2]
    grid = Grid(preset, width, height)
    radius = math.acos(max(-1.0, 1.0 - 30.0 / sharpness)) + max(grid.dtheta, grid.dphi)
    for xi, colour in zip(axes, coeffs, strict=True):
        if not np.any(colour):
            continue
        for block, cols in cap_windows(grid, xi, radius):
            g = np.exp(sharpness * (grid.dots(block, cols, xi) - 1.0))
            run = slice(int(cols[0]), int(cols[-1]) + 1)
            image[block, run] += (g[..., None] * colour).astype(image.dtype)


def save_environment(path: str | Path, image: F32, *, half: bool = False) -> Path:
    """Write a lat-long image as .exr (float32, or half) or .hdr (RGBE). Atomic."""
    from envpaint.io.exr import save_exr
    from envpaint.io.hdr import save_hdr

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".exr":
        save_exr(path, image, half=half)
    elif suffix == ".hdr":
        save_hdr(path, image)
    else:
        raise ImageError(f"environment maps are written as {' or '.join(ENV_FORMATS)}", path)
    return path
