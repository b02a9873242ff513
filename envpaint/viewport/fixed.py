"""The fixed layer (a base HDRI at full resolution, issue 14) as the viewport's data.

``fixed_payload(design)`` gives the 'fixed' frame's meta and arrays for ``design.fixed``
(envpaint/base/shading.py, FixedShading, at the design's rotation), or (None, {}) without
a base. The shader adds, per vertex x (docs/viewport.md, "The fixed layer"):

    fixedDiffuse[x] + sum_p colour_p a_p(n.w_o) S_p
    S_p = Btilde_p(r) v_p(x, w_o)  a narrow component (a map of B): r the mirror of w_o about
                                   n, v_p (per channel) the open share of sum_k f_p(w_k, w_o)
                                   cos_k P_k over the precompute's directions above the
                                   horizon, P_k = fixedDirectionPower (row 1 for a sampled
                                   component), f_p at the object's ``level``
    S_p = fixedIrradiance[x] / pi  a broad one (map -1), I(B) / pi

and it changes the lobes' glossy part: their direct glossy light is shaded with the
coefficients L - q (q = fixedLobes, the lobes' share of B the maps now hold), and the glossy
bounce reads every vertex's diffuse radiance with the layer's, albedo / pi (D L) +
fixedDiffuse (version 3; the engine's FixedShading.radiance is this sum less the lobes').

Arrays:

    fixedDiffuse (N, 3) f32          FixedShading.diffuse: albedo / pi I(F_R), bounces in
    fixedIrradiance (N, 3) f32       FixedShading.base_irradiance: I(B), B's own direct
                                     irradiance, which a broad component reads
    fixedLobes (n, 3) f32            q, the layer's lobe coefficients (FixedShading.layer.lobes,
                                     at the frame's rotation, as the lighting's coefficients)
    fixedDirectionPower (2, 2K, 4) f32  B's power nearest each precompute direction
                                     (FixedShading.direction_power): row 0 with the peaks,
                                     row 1 without them (a sampled component's)
    fixedShadowed (N,) u8            1 on a catching ground's vertex the layer shadows
    fixedGlossy.K (rows, w, 4) u16   object K's distinct blurred maps Ftilde as half floats,
                                     Mitsuba layout, stacked down the rows
    fixedAlbedo.K (64, 4) f32        directional albedo a_p at cos theta_o = (i + 0.5) / 64,
                                     the components in the channels
    fixedPeaks (2, P, 4) f32         the light-sampled peaks (FixedShading.peaks): row 0 the
                                     world directions d_s, row 1 the power P_s (RGB)
    fixedPeakBlocked (N, W) u32      W = ceil(P / 32) words a vertex: bit s % 32 (value
                                     1 << (s % 32)) of word s // 32 set when d_s is blocked

Filtered (version 4; meta objects[K].filtered, null without; base/fis.py, Colbert and
Krivanek 2007): a component flagged in filtered.components replaces a_p Btilde_p(r) by

    (1 / M) sum_s B_(lod_s)(w_s) f_p(w_s, w_o) cos_s / pdf_s

over M = filtered.samples Hammersley samples of GGX's visible normals (roughness
filtered.alpha; the samples' frame: z = n, x along w_o's tangent part), its map index the
first of filtered.levels maps: level 0 B (without the peaks for a sampled component), level
l B blurred by 2 pi / width 2^(l - 1); lod_s of the blur filtered.footprint
sqrt(1 / (M pdf_s) / 2 pi), linear in it below the first level's width, in log2 above.

A sampled component c (meta objects[K].sampled[c]) adds, where n.w_o > 0,

    colour_c sum_s (1 - blocked_xs) f_c(d_s, w_o) cos P_s

with f_c the BRDF of the object's level ``level`` (the engine's middle one) and its map the
blur of F_R without the peaks. Meta ``peaks`` is null (and the two arrays absent) when
nothing is light-sampled.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from envpaint.base import fis
from envpaint.design import Design
from envpaint.errors import InputError
from envpaint.viewport.payload import ground_arrays
from envpaint.viewport.tables import MAX_COMPONENTS

VERSION = 4
#: bins of a directional albedo table over cos theta_o
ALBEDO_BINS = 64
#: most light-sampled peaks a frame carries (the page's texture width, its loop)
MAX_PEAKS = 1024


def fixed_payload(design: Design, fixed: Any = None
                  ) -> tuple[dict[str, Any] | None, dict[str, np.ndarray]]:
    """(meta, arrays) of the 'fixed' frame for ``fixed`` (default ``design.fixed``, a
    FixedShading); (None, {}) when there is none (no base)."""
    fixed = design.fixed if fixed is None else fixed
    if fixed is None:
        return None, {}
    scene = design.scene
    arrays: dict[str, np.ndarray] = {}
    # the broad components see B like a diffuse surface: its direct irradiance
    for name, value in (("fixedDiffuse", fixed.diffuse),
                        ("fixedIrradiance", fixed.base_irradiance)):
        a = np.asarray(value, np.float32)
        if a.shape != (scene.n_vertices, 3) or not np.isfinite(a).all():
            raise InputError(f"the fixed layer's {name} has shape {a.shape}, expected finite "
                             f"({scene.n_vertices}, 3)")
        arrays[name] = np.ascontiguousarray(a)
    lobes = np.asarray(fixed.layer.lobes, np.float32)
    if lobes.shape != (design.basis.size, 3) or not np.isfinite(lobes).all():
        raise InputError(f"the fixed layer's lobes have shape {lobes.shape}, expected finite "
                         f"({design.basis.size}, 3)")
    arrays["fixedLobes"] = np.ascontiguousarray(lobes)
    arrays["fixedDirectionPower"] = _direction_power(fixed, len(design.transfer.directions))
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
        if (maps.ndim != 4 or len(maps) != comps or maps.shape[3] != 3 or maps.shape[1] < 2
                or table.shape != (comps, ALBEDO_BINS) or narrow.shape != (comps,)
                or comps > MAX_COMPONENTS):
            raise InputError(f"the fixed layer of {obj.name!r}: maps {maps.shape}, albedo "
                             f"{table.shape}, narrow {narrow.shape} for {comps} glossy "
                             "components")
        distinct: list[NDArray[np.float32]] = []
        index = []
        sampled = _sampled(fixed, k, comps, obj.name)
        filtered = _filtered(fixed, k, narrow, sampled)
        for c in range(comps):
            if not narrow[c]:
                index.append(-1)
                continue
            if filtered is not None and filtered[1][c]:
                index.append(-2)  # its level stack, below
                continue
            same = [i for i, m in enumerate(distinct) if np.array_equal(m, maps[c])]
            index.append(same[0] if same else len(distinct))
            if not same:
                distinct.append(maps[c])
        h, w = maps.shape[1:3]
        fis_meta = None
        if filtered is not None:
            stacks, flags = filtered
            for c in range(comps):
                if flags[c]:
                    stack = stacks[bool(sampled[c])]
                    same = [i for i in range(len(distinct) - len(stack) + 1)
                            if all(np.array_equal(distinct[i + lv], stack[lv])
                                   for lv in range(len(stack)))]
                    index[c] = same[0] if same else len(distinct)
                    if not same:
                        distinct.extend(stack)
            fis_meta = {"alpha": float(fixed.fis_alpha[k]), "samples": fis.SAMPLES,
                        "levels": fis.LEVELS, "footprint": float(fis.FOOTPRINT),
                        "components": [bool(x) for x in flags]}
            if any(stack.shape[1:3] != (h, w) for stack in stacks.values()):
                raise InputError(f"the fixed layer of {obj.name!r}: its level stacks are not "
                                 f"{h} x {w}")
        image = np.zeros((max(1, len(distinct)) * h, w, 4), np.float16)
        for i, m in enumerate(distinct):
            image[i * h : (i + 1) * h, :, :3] = m
        albedo = np.zeros((ALBEDO_BINS, 4), np.float32)
        albedo[:, :comps] = table.T
        arrays[f"fixedGlossy.{k}"] = np.ascontiguousarray(image.view(np.uint16))
        arrays[f"fixedAlbedo.{k}"] = albedo
        objects.append({"glossyArray": f"fixedGlossy.{k}", "albedoArray": f"fixedAlbedo.{k}",
                        "width": w, "height": h, "level": _middle_level(obj.material),
                        "sampled": sampled, "filtered": fis_meta,
                        "components": [{"map": i} for i in index]})
    without, arrays["fixedShadowed"] = _ground_without(design, fixed, arrays["fixedDiffuse"])
    peaks = None
    if any(o is not None and any(o["sampled"]) for o in objects):
        peaks = _peak_arrays(fixed, scene.n_vertices, arrays)
    meta = {"version": VERSION, "vertices": scene.n_vertices, "albedoBins": ALBEDO_BINS,
            "objects": objects, "groundWithout": without, "peaks": peaks}
    return meta, arrays


def _filtered(fixed: Any, k: int, narrow: NDArray[np.bool_], sampled: list[bool]
              ) -> tuple[dict[bool, NDArray[np.float32]], NDArray[np.bool_]] | None:
    """Object k's level stacks by kind (sampled or not) and its filtered components'
    flags (narrow, with a stack of its kind: FixedShading._kinds), or None when its narrow
    components take the split-sum."""
    alpha = getattr(fixed, "fis_alpha", None)
    if alpha is None or alpha[k] is None:
        return None
    stacks = {kind: np.asarray(fixed.fis_levels[kind], np.float32)
              for kind in fixed.fis_levels}
    for stack in stacks.values():
        if stack.ndim != 4 or len(stack) != fis.LEVELS or stack.shape[3] != 3:
            raise InputError(f"the fixed layer's level stack has shape {stack.shape}, "
                             f"expected ({fis.LEVELS}, h, w, 3)")
    flags = np.array([bool(c) and s in stacks for c, s in zip(narrow, sampled, strict=True)])
    return (stacks, flags) if flags.any() else None


def _direction_power(fixed: Any, directions: int) -> NDArray[np.float32]:
    """(2, 2K, 4): B's power nearest each precompute direction, with the peaks (row 0)
    and without (row 1), the weights of a narrow component's visible fraction."""
    out = np.zeros((2, directions, 4), np.float32)
    for row, without_peaks in enumerate((False, True)):
        power = np.asarray(fixed.direction_power[without_peaks], np.float64)
        if power.shape != (directions, 3) or not np.isfinite(power).all():
            raise InputError(f"the fixed layer's direction power has shape {power.shape}, "
                             f"expected finite ({directions}, 3)")
        out[row, :, :3] = power
    return out


def _middle_level(material: Any) -> int:
    """The roughness level the fixed layer shades with (base/shading.py: the level of the
    largest mean weight), 0 without levels."""
    levels = material.levels()
    return 0 if levels is None else int(np.argmax(np.asarray(levels[1]).mean(axis=0)))


def _sampled(fixed: Any, k: int, comps: int, name: str) -> list[bool]:
    """Object k's per-component 'light-samples the peaks' flags (all False without)."""
    flags = getattr(fixed, "sampled", None)
    mine = None if flags is None else flags[k]
    if mine is None:
        return [False] * comps
    mine = np.asarray(mine)
    if mine.shape != (comps,) or mine.dtype != np.bool_:
        raise InputError(f"the fixed layer of {name!r}: sampled flags {mine.shape} "
                         f"{mine.dtype}, expected ({comps},) bool")
    if mine.any() and getattr(fixed, "peaks", None) is None:
        raise InputError(f"the fixed layer of {name!r} samples peaks it does not have")
    return [bool(x) for x in mine]


def _peak_arrays(fixed: Any, vertices: int, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """``fixedPeaks`` and ``fixedPeakBlocked`` into ``arrays``; the meta's ``peaks``."""
    peaks = fixed.peaks
    dirs = np.asarray(peaks.directions, np.float64)
    power = np.asarray(peaks.power, np.float64)
    blocked = np.asarray(peaks.blocked)
    count = len(dirs)
    bytes_ = (count + 7) // 8
    if (dirs.shape != (count, 3) or power.shape != (count, 3) or not 0 < count <= MAX_PEAKS
            or blocked.shape != (vertices, bytes_) or blocked.dtype != np.uint8
            or not (np.isfinite(dirs).all() and np.isfinite(power).all())):
        raise InputError(f"the fixed layer's peaks: directions {dirs.shape}, power "
                         f"{power.shape}, blocked {blocked.shape} {blocked.dtype}; expected "
                         f"(P, 3), (P, 3), ({vertices}, ceil(P / 8)) uint8, 0 < P <= "
                         f"{MAX_PEAKS}, finite")
    table = np.zeros((2, count, 4), np.float32)
    table[0, :, :3], table[1, :, :3] = dirs, power
    words = (count + 31) // 32
    bits = np.zeros((vertices, words * 32), np.uint32)
    bits[:, :count] = np.unpackbits(blocked, axis=1, count=count)
    packed = (bits.reshape(vertices, words, 32) << np.arange(32, dtype=np.uint32)).sum(
        axis=2, dtype=np.uint32)
    arrays["fixedPeaks"] = table
    arrays["fixedPeakBlocked"] = np.ascontiguousarray(packed)
    return {"count": count, "words": words, "directionsArray": "fixedPeaks",
            "blockedArray": "fixedPeakBlocked"}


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
