"""glTF 2.0 metallic-roughness materials, sampled per vertex from a GLB/glTF file.

The glTF BRDF (spec appendix B) with Schlick Fresnel F = F0 + (1 - F0) s, s = (1 - |v.h|)^5:

    f = c_diff (1 - F) / pi  +  F D V,   c_diff = base (1 - metallic),
    F0 = lerp(0.04, base, metallic),     alpha = roughness^2.

Since 1 - F = (1 - F0)(1 - s) and F = F0 (1 - s) + s, it is three glossy components mixed by
per-vertex colours: D V (1 - s) by F0, D V s by white, and (1 - s) / pi by c_diff (1 - F0).
Base colour (sRGB texture, linear factor), metallic (texture B) and roughness (texture G) are
sampled per vertex at its UV. Roughness that varies over the object is handled with a few
roughness levels and per-vertex linear weights between the two nearest.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from numpy.typing import NDArray

from envpaint.errors import InputError, MeshError
from envpaint.materials.brdf import GGX, Material

F64 = NDArray[np.float64]
DIELECTRIC_F0 = 0.04
#: at most this many roughness levels per object (tables are built for each)
MAX_LEVELS = 4


@dataclass(frozen=True)
class GltfLobe(Material):
    """The three roughness-dependent components of the glTF BRDF at one roughness."""

    roughness: float = 0.5

    def __post_init__(self) -> None:
        if not (np.isfinite(self.roughness) and 0.0 < self.roughness <= 1.0):
            raise InputError(f"glTF roughness must be in (0, 1], got {self.roughness}")
        object.__setattr__(self, "albedo", (0.0, 0.0, 0.0))

    @property
    def lobe_colours(self) -> F64:
        return np.stack([np.full(3, DIELECTRIC_F0), np.ones(3), np.full(3, 0.8)])  # typical mix

    def glossy_parts(self, wi: F64, wo: F64) -> F64:
        ggx = GGX(alpha=max(self.roughness**2, 1e-3), kind="metal")
        spec = ggx.glossy_parts(wi, wo)  # (..., 2): D G (1 - s), D G s  (times cos_i)
        h = wi + wo
        h = h / np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), 1e-12)
        s = (1.0 - np.clip(np.sum(wi * h, axis=-1), 0.0, 1.0)) ** 5
        above = (wi[..., 2] > 0) & (wo[..., 2] > 0)
        diffuse = np.where(above, (1.0 - s) / np.pi * wi[..., 2], 0.0)
        return np.concatenate([spec, diffuse[..., None]], axis=-1)

    def angular_width(self) -> float | None:
        return 1.4 * self.roughness**2

    def key(self) -> dict[str, Any]:
        return {"type": "GltfLobe", "roughness": self.roughness}


@dataclass(frozen=True, eq=False)
class GltfPBR(Material):
    """Per-vertex glTF parameters of one object: base (N, 3) linear, metallic, roughness (N,)."""

    base: F64 = None  # type: ignore[assignment]
    metallic: F64 = None  # type: ignore[assignment]
    roughness: F64 = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        for name in ("base", "metallic", "roughness"):
            a = np.asarray(getattr(self, name), dtype=np.float64)
            if not np.isfinite(a).all() or a.min() < 0 or a.max() > 1:
                raise InputError(f"glTF {name} must be in [0, 1]")
            object.__setattr__(self, name, a)
        object.__setattr__(self, "albedo", (0.0, 0.0, 0.0))
        lo, hi = float(self.roughness.min()), float(self.roughness.max())
        count = 1 if hi - lo < 0.02 else MAX_LEVELS
        object.__setattr__(self, "_levels", np.linspace(max(lo, 0.02), max(hi, 0.02), count))

    @property
    def lobe_colours(self) -> F64:
        return self.vertex_colours()[1].mean(axis=0)

    def glossy_parts(self, wi: F64, wo: F64) -> F64:
        """The components at the object's mean roughness (for tools that want one BRDF)."""
        return GltfLobe(roughness=float(np.clip(self.roughness.mean(), 0.02, 1.0))).glossy_parts(
            wi, wo)

    def vertex_colours(self) -> tuple[F64, F64]:
        m = self.metallic[:, None]
        f0 = DIELECTRIC_F0 * (1 - m) + self.base * m
        c_diff = self.base * (1 - m)
        colours = np.stack([f0, np.ones_like(f0), c_diff * (1 - f0)], axis=1)  # (N, 3, 3)
        return np.zeros_like(self.base), colours

    def levels(self) -> tuple[list[Material], F64]:
        lv: F64 = self._levels  # type: ignore[attr-defined]
        mats: list[Material] = [GltfLobe(roughness=float(r)) for r in lv]
        if len(lv) == 1:
            return mats, np.ones((len(self.roughness), 1))
        r = np.clip(self.roughness, lv[0], lv[-1])
        i = np.clip(np.searchsorted(lv, r) - 1, 0, len(lv) - 2)
        t = (r - lv[i]) / (lv[i + 1] - lv[i])
        weights = np.zeros((len(r), len(lv)))
        weights[np.arange(len(r)), i] = 1 - t
        weights[np.arange(len(r)), i + 1] = t
        return mats, weights

    def key(self) -> dict[str, Any]:
        return {"type": "GltfPBR", "levels": [round(float(x), 6) for x in self._levels]}  # type: ignore[attr-defined]


def _texture(image: Any, uv: F64) -> F64:
    """Bilinear lookup (N, C) in [0, 1] of a PIL image at glTF UVs (v = 0 at the top), wrapping."""
    a = np.asarray(image.convert("RGBA"), dtype=np.float64) / 255.0
    h, w = a.shape[:2]
    x = np.mod(uv[:, 0], 1.0) * w - 0.5
    y = np.mod(uv[:, 1], 1.0) * h - 0.5  # glTF's UV origin is the image's top-left
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    px = lambda yy, xx: a[np.mod(yy, h), np.mod(xx, w)]  # noqa: E731
    top = px(y0, x0) * (1 - fx) + px(y0, x0 + 1) * fx
    bottom = px(y0 + 1, x0) * (1 - fx) + px(y0 + 1, x0 + 1) * fx
    return top * (1 - fy) + bottom * fy


def _srgb_to_linear(c: F64) -> F64:
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _factor(value: Any, size: int, default: float) -> F64:
    if value is None:
        return np.full(size, default)
    v = np.asarray(value, dtype=np.float64).ravel()[:size]
    return v / 255.0 if v.max(initial=0) > 1.0 else v  # trimesh stores some factors as uint8


def pbr_parameters(mesh: trimesh.Trimesh) -> tuple[F64, F64, F64]:
    """Per-vertex (base (N, 3) linear, metallic (N,), roughness (N,)) of a textured mesh."""
    n = len(mesh.vertices)
    visual = mesh.visual
    mat = getattr(visual, "material", None)
    uv = getattr(visual, "uv", None)
    if mat is None:
        return np.full((n, 3), 0.8), np.zeros(n), np.full(n, 0.5)
    if not isinstance(mat, trimesh.visual.material.PBRMaterial):
        mat = mat.to_pbr()
    base = np.broadcast_to(_factor(mat.baseColorFactor, 3, 1.0), (n, 3)).copy()
    metallic = np.full(n, float(_factor(mat.metallicFactor, 1, 1.0)[0]))
    roughness = np.full(n, float(_factor(mat.roughnessFactor, 1, 1.0)[0]))
    if uv is not None and len(uv) == n:
        uv = np.asarray(uv, dtype=np.float64)
        uv = np.stack([uv[:, 0], 1.0 - uv[:, 1]], axis=1)  # trimesh flips v on import
        if mat.baseColorTexture is not None:
            base *= _srgb_to_linear(_texture(mat.baseColorTexture, uv)[:, :3])
        if mat.metallicRoughnessTexture is not None:
            mr = _texture(mat.metallicRoughnessTexture, uv)
            metallic *= mr[:, 2]
            roughness *= mr[:, 1]
    return np.clip(base, 0, 1), np.clip(metallic, 0, 1), np.clip(roughness, 0, 1)


def _weld_mean(values: F64, inverse: NDArray[np.intp]) -> F64:
    """Mean of per-vertex values (N, C) over the vertices welded into each unique vertex."""
    total = np.zeros((int(inverse.max()) + 1, values.shape[1]))
    np.add.at(total, inverse, values)
    return total / np.bincount(inverse)[:, None]


def load_gltf_meshes(path: str | Path) -> list[tuple[str, trimesh.Trimesh, GltfPBR]]:
    """Every textured primitive of a GLB/glTF, in world space, with its per-vertex material.

    Vertices that share a position (UV seams) are welded, averaging their parameters, so the
    shading normals stay smooth across seams.
    """
    path = Path(path)
    try:
        scene: Any = trimesh.load(path, force="scene", process=False)
    except Exception as exc:  # trimesh raises many kinds; all mean "cannot read this file"
        raise MeshError(f"cannot read glTF: {exc}", path) from None
    out = []
    for node in scene.graph.nodes_geometry:
        transform, geometry_name = scene.graph[node]
        geom = scene.geometry[geometry_name]
        if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
            continue
        base, metallic, roughness = pbr_parameters(geom)
        v = trimesh.transform_points(np.asarray(geom.vertices, dtype=np.float64), transform)
        if not np.isfinite(v).all():
            raise MeshError("vertices are NaN or infinite", path)
        _, first, inverse = np.unique(np.round(v, 9), axis=0, return_index=True,
                                      return_inverse=True)
        inverse = inverse.ravel()
        welded = trimesh.Trimesh(v[first], inverse[geom.faces], process=False)
        material = GltfPBR(base=_weld_mean(base, inverse),
                           metallic=_weld_mean(metallic[:, None], inverse)[:, 0],
                           roughness=_weld_mean(roughness[:, None], inverse)[:, 0])
        out.append((str(node), welded, material))
    if not out:
        raise MeshError("the glTF file holds no triangle mesh", path)
    return out
