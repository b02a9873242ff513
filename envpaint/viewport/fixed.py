"""The fixed layer (a base HDRI at full resolution, issue 14) as the viewport's data.

``fixed_payload(design)`` gives the 'fixed' frame's meta and arrays for ``design.fixed``
(envpaint/base/shading.py, FixedShading, at the design's rotation), or (None, {}) without
a base. The shader adds, per vertex x (docs/viewport.md, "The fixed layer"):

    fixedDiffuse[x] + sum_p colour_p a_p(n.w_o) S_p
    S_p = Ftilde_p(r) v_p(x, r)    a narrow component (a map): r the mirror of w_o about n,
                                   v_p the visible fraction of exp(lam_p (w.r - 1)) over the
                                   precompute's directions and the vertex's blocked bits
    S_p = fixedIrradiance[x] / pi  a broad one (map -1)

Arrays:

    fixedDiffuse (N, 3) f32, fixedIrradiance (N, 3) f32   FixedShading.diffuse, .irradiance
    fixedShadowed (N,) u8            1 on a catching ground's vertex the layer shadows
    fixedGlossy.K (rows, w, 4) u16   object K's distinct blurred maps Ftilde as half floats,
                                     Mitsuba layout, stacked down the rows
    fixedAlbedo.K (64, 4) f32        directional albedo a_p at cos theta_o = (i + 0.5) / 64,
                                     the components in the channels
"""

from __future__ import annotations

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
    fixed = design.fixed if fixed is None else fixed
    if fixed is None:
        return None, {}
    scene = design.scene
    arrays: dict[str, np.ndarray] = {}
    for name, value in (("fixedDiffuse", fixed.diffuse), ("fixedIrradiance", fixed.irradiance)):
        a = np.asarray(value, np.float32)
        if a.shape != (scene.n_vertices, 3) or not np.isfinite(a).all():
            raise InputError(f"the fixed layer's {name} has shape {a.shape}, expected finite "
                             f"({scene.n_vertices}, 3)")
        arrays[name] = np.ascontiguousarray(a)
    objects: list[dict[str, Any] | None] = []
    for k, obj in enumerate(scene.objects):
        maps = fixed.glossy_maps[k]
        if maps is None or not obj.material.glossy:
            objects.append(None)
            continue
        comps = len(obj.material.lobe_colours)
        maps = np.asarray(maps, np.float32)
        table = np.asarray(fixed.albedo_tables[k], np.float32)
        narrow = np.asarray(fixed.narrow[k], bool)
        lam = np.asarray(fixed.vis_sharpness[k], np.float64)
        if (maps.ndim != 4 or len(maps) != comps or maps.shape[3] != 3 or maps.shape[1] < 2
                or table.shape != (comps, ALBEDO_BINS) or narrow.shape != (comps,)
                or lam.shape != (comps,) or comps > MAX_COMPONENTS):
            raise InputError(f"the fixed layer of {obj.name!r}: maps {maps.shape}, albedo "
                             f"{table.shape}, narrow {narrow.shape}, lam_v {lam.shape} for "
                             f"{comps} glossy components")
        distinct: list[NDArray[np.float32]] = []
        index = []
        for c in range(comps):
            if not narrow[c]:
                index.append(-1)
                continue
            same = [i for i, m in enumerate(distinct) if np.array_equal(m, maps[c])]
            index.append(same[0] if same else len(distinct))
            if not same:
                distinct.append(maps[c])
        h, w = maps.shape[1:3]
        image = np.zeros((max(1, len(distinct)) * h, w, 4), np.float16)
        for i, m in enumerate(distinct):
            image[i * h : (i + 1) * h, :, :3] = m
        albedo = np.zeros((ALBEDO_BINS, 4), np.float32)
        albedo[:, :comps] = table.T
        arrays[f"fixedGlossy.{k}"] = np.ascontiguousarray(image.view(np.uint16))
        arrays[f"fixedAlbedo.{k}"] = albedo
        objects.append({"glossyArray": f"fixedGlossy.{k}", "albedoArray": f"fixedAlbedo.{k}",
                        "width": w, "height": h,
                        "components": [{"map": i, "lamV": float(x)}
                                       for i, x in zip(index, lam, strict=True)]})
    without, arrays["fixedShadowed"] = _ground_without(design, fixed, arrays["fixedDiffuse"])
    meta = {"version": VERSION, "vertices": scene.n_vertices, "albedoBins": ALBEDO_BINS,
            "objects": objects, "groundWithout": without}
    return meta, arrays


def _ground_without(design: Design, fixed: Any, diffuse: NDArray[np.float32]
                    ) -> tuple[list[float] | None, NDArray[np.uint8]]:
    """The shadow catcher's fixed 'without' and ``fixedShadowed`` (N,): the flat ground's
    fixed diffuse radiance with nothing above it, albedo / pi E(n) with E the unoccluded
    irradiance of F_R as FixedShading integrates it (float32, same quadrature), and 1 on
    the ground vertices whose fixed diffuse radiance differs from it (the layer's own
    occlusion rays, along its bright directions, found the object: a sun's sharp shadow
    the precompute's directions may miss). (None, zeros) without such a ground."""
    ground, _, _ = ground_arrays(design)
    flags = np.zeros(design.scene.n_vertices, np.uint8)
    if ground is None:
        return None, flags
    irradiance = fixed.unoccluded_at(np.asarray(ground["normal"], np.float64))[0]
    k = ground["object"]
    albedo = np.asarray(design.scene.objects[k].material.albedo, np.float32)
    without = (albedo / np.float32(np.pi) * irradiance).astype(np.float32)
    lo, hi = int(design.scene.offsets[k]), int(design.scene.offsets[k + 1])
    tol = 1e-5 * float(np.abs(without).max()) + 1e-30
    flags[lo:hi] = (np.abs(diffuse[lo:hi] - without) > tol).any(axis=1)
    return [float(v) for v in without], flags
