"""The fixed layer (a base HDRI at full resolution, issue 14) as the viewport's data.

``fixed_payload(design)`` gives the 'fixed' frame's meta and arrays for ``design.fixed``
(envpaint/base/shading.py, FixedShading, at the design's rotation), or (None, {}) without
a base. The shader adds, per vertex x (docs/viewport.md, "The fixed layer"):

    fixed diffuse   fixedDiffuse[x]                      (view-independent, interreflected)
    fixed glossy    sum_level w_level (sum_p a_p(n.w_o) colour_p) * Ftilde(r) * v(x, r)

with r the mirror of w_o about n and v the visible fraction of a lobe of sharpness lam_v
about r over the precompute's directions and the vertex's blocked bits. Arrays:

    fixedDiffuse (N, 3) f32            the fixed layer's diffuse radiance at each vertex
    fixedGlossy.K (rows, w, 4) u16     object K's blurred maps Ftilde as half floats, in the
                                       Mitsuba layout, its levels stacked down the rows
    fixedAlbedo.K (levels, 64, 4) f32  directional albedo a_p at cos theta_o = (i + 0.5) / 64,
                                       the components in the channels
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from envpaint.design import Design
from envpaint.errors import InputError
from envpaint.viewport.payload import ground_arrays
from envpaint.viewport.tables import MAX_COMPONENTS

VERSION = 1
#: bins of a directional albedo table over cos theta_o
ALBEDO_BINS = 64


def fixed_payload(design: Design, fixed: Any = None
                  ) -> tuple[dict[str, Any] | None, dict[str, np.ndarray]]:
    """(meta, arrays) of the 'fixed' frame for ``fixed`` (default ``design.fixed``, a
    FixedShading); (None, {}) when there is none (no base)."""
    fixed = getattr(design, "fixed", None) if fixed is None else fixed
    if fixed is None:
        return None, {}
    scene = design.scene
    diffuse = np.asarray(fixed.diffuse, np.float32)
    if diffuse.shape != (scene.n_vertices, 3) or not np.isfinite(diffuse).all():
        raise InputError(f"the fixed layer's diffuse radiance has shape {diffuse.shape}, "
                         f"expected finite ({scene.n_vertices}, 3)")
    arrays: dict[str, np.ndarray] = {"fixedDiffuse": np.ascontiguousarray(diffuse)}
    objects: list[dict[str, Any] | None] = []
    for k, obj in enumerate(scene.objects):
        maps = fixed.glossy_maps[k]
        if maps is None or not obj.material.glossy:
            objects.append(None)
            continue
        levels = obj.material.levels()
        n_levels = 1 if levels is None else len(levels[0])
        maps = _per_level(maps, 3, n_levels, f"{obj.name!r}: glossy maps")
        tables = _per_level(fixed.albedo_tables[k], 2, n_levels, f"{obj.name!r}: albedo tables")
        lam = fixed.vis_sharpness[k]
        lams = [float(x) for x in (lam if isinstance(lam, Sequence) else [lam] * n_levels)]
        image, placed = _stack_maps(maps)
        arrays[f"fixedGlossy.{k}"] = image
        arrays[f"fixedAlbedo.{k}"] = _albedo_volume(tables, len(obj.material.lobe_colours))
        objects.append({"glossyArray": f"fixedGlossy.{k}", "albedoArray": f"fixedAlbedo.{k}",
                        "levels": [{**p, "lamV": lv} for p, lv in zip(placed, lams, strict=True)]})
    meta = {"version": VERSION, "vertices": scene.n_vertices, "albedoBins": ALBEDO_BINS,
            "objects": objects, "groundWithout": _ground_without(design, diffuse)}
    return meta, arrays


def _per_level(value: Any, ndim: int, n_levels: int, what: str) -> list[NDArray[np.float32]]:
    """One array per roughness level: ``value`` is one (the level of a plain material), a
    stack of them or a list."""
    items = [value] if np.ndim(value) == ndim else list(value)
    out = [np.asarray(v, np.float32) for v in items]
    if len(out) != n_levels or any(a.ndim != ndim or not np.isfinite(a).all() for a in out):
        raise InputError(f"the fixed layer of {what}: expected {n_levels} finite arrays of "
                         f"{ndim} axes, got {[a.shape for a in out]}")
    return out


def _stack_maps(maps: list[NDArray[np.float32]]) -> tuple[NDArray[np.uint16], list[dict]]:
    """The levels' (h, w, 3) maps as half-float RGBA rows, one below the other."""
    width = max(m.shape[1] for m in maps)
    height = sum(m.shape[0] for m in maps)
    out = np.zeros((height, width, 4), np.float16)
    placed, y = [], 0
    for m in maps:
        h, w = m.shape[:2]
        if m.shape[2] != 3 or h < 2 or w < 1:
            raise InputError(f"a fixed glossy map must be (h >= 2, w, 3), got {m.shape}")
        out[y : y + h, :w, :3] = m
        placed.append({"width": w, "height": h, "y": y})
        y += h
    return np.ascontiguousarray(out.view(np.uint16)), placed


def _albedo_volume(tables: list[NDArray[np.float32]], components: int) -> NDArray[np.float32]:
    out = np.zeros((len(tables), ALBEDO_BINS, 4), np.float32)
    for i, t in enumerate(tables):
        if t.shape != (components, ALBEDO_BINS) or components > MAX_COMPONENTS:
            raise InputError(f"a directional albedo table must be ({components}, "
                             f"{ALBEDO_BINS}), got {t.shape}")
        out[i, :, :components] = t.T
    return out


def _ground_without(design: Design, diffuse: NDArray[np.float32]) -> list[float] | None:
    """The shadow catcher's fixed 'without': the fixed diffuse radiance of the flat ground
    where the object blocks nothing (no shadow, nothing bounced: the unoccluded value, the
    same at every such vertex). None without a catching ground or such a vertex."""
    ground, shadowed, _ = ground_arrays(design)
    if ground is None:
        return None
    k = ground["object"]
    lo, hi = int(design.scene.offsets[k]), int(design.scene.offsets[k + 1])
    open_ids = lo + np.flatnonzero(shadowed[lo:hi] == 0)
    if len(open_ids) == 0:
        return None
    return [float(v) for v in np.median(diffuse[open_ids], axis=0)]
