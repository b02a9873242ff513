"""BRDFs in the local shading frame (z = normal).

A material is a Lambertian part (RGB ``albedo``, BRDF albedo / pi) plus an optional glossy
part written as C scalar components mixed into RGB by a fixed (C, 3) matrix:

    f_glossy(w_i, w_o) = sum_p f_p(w_i, w_o) lobe_colours[p]

Each component is tabulated once (materials/tables.py), so a material with an RGB tint
costs C scalar tables, not one table per colour. GGX with Schlick Fresnel, which is linear
in F0, has C = 2: f_a = D G (1 - s) / (4 cos_i cos_o) mixed by F0 and f_b = D G s / (...)
mixed by white, with s = (1 - w_i . h)^5. A measured RGB BRDF has C = 3 and the identity.
D is GGX (Trowbridge-Reitz) and G the separable Smith shadowing G1(w_i) G1(w_o), as in
Mitsuba 3's ``roughconductor``. ``alpha`` is Mitsuba's roughness.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from envpaint.errors import InputError

F64 = NDArray[np.float64]
RGB = tuple[float, float, float]


@dataclass(frozen=True)
class Material:
    """Base: Lambertian with RGB ``albedo`` and no glossy lobe."""

    albedo: RGB = (0.8, 0.8, 0.8)

    @property
    def glossy(self) -> bool:
        return len(self.lobe_colours) > 0

    @property
    def lobe_colours(self) -> F64:
        """(C, 3): the RGB colour each glossy component is mixed with. C = 0: Lambertian."""
        return np.zeros((0, 3))

    def glossy_parts(self, wi: F64, wo: F64) -> F64:
        """f_p(w_i, w_o) cos(theta_i): (..., C) for local unit directions broadcast to (..., 3).

        Zero where either direction is below the horizon.
        """
        return np.zeros((*np.broadcast_shapes(wi.shape, wo.shape)[:-1], 0))

    def brdf_cos(self, wi: F64, wo: F64) -> F64:
        """Full BRDF times cos(theta_i): (..., 3) RGB, zero below either horizon."""
        cos_i, cos_o = wi[..., 2], wo[..., 2]
        above = ((cos_i > 0) & (cos_o > 0))[..., None]
        diffuse = np.asarray(self.albedo) / np.pi * np.maximum(cos_i, 0.0)[..., None]
        return np.where(above, diffuse + self.glossy_parts(wi, wo) @ self.lobe_colours, 0.0)

    def key(self) -> dict[str, Any]:
        """What the transfer tables depend on (for cache keys)."""
        return {"type": type(self).__name__}

    def angular_width(self) -> float | None:
        """Rough angular standard deviation (radians) of the glossy lobe in w_i, so that the
        tables sample lobes sharper than the lights finely enough; None: not sharp/unknown."""
        return None

    # Textured materials (glTF) vary per vertex; uniform ones return None from both.
    def vertex_colours(self) -> tuple[F64, F64] | None:
        """Per-vertex Lambertian albedo (N, 3) and lobe colours (N, C, 3) of the object."""
        return None

    def levels(self) -> tuple[list[Material], F64] | None:
        """Materials at a few roughness levels and each vertex's weights (N, L) among them;
        the vertex's glossy components are the weighted sum of the levels' components."""
        return None


def colours_at(material: Material, local: NDArray[np.int64]) -> tuple[F64, F64]:
    """The Lambertian albedo (m, 3) and lobe colours (m, C, 3) at an object's vertices
    ``local`` (their indices within the object): per vertex for a textured material."""
    per_vertex = material.vertex_colours()
    if per_vertex is not None:
        return per_vertex[0][local], per_vertex[1][local]
    albedo = np.broadcast_to(np.asarray(material.albedo, np.float64), (len(local), 3))
    lobes = material.lobe_colours
    return albedo, np.broadcast_to(lobes, (len(local), *lobes.shape))


@dataclass(frozen=True)
class Lambert(Material):
    pass


@dataclass(frozen=True)
class GGX(Material):
    """GGX microfacet reflection with Smith shadowing and Schlick Fresnel.

    kind "metal": no diffuse part (albedo is ignored), F0 = ``specular`` (RGB).
    kind "dielectric": F0 = ((ior - 1) / (ior + 1))^2, plus a diffuse base of colour
    ``albedo`` under the coat, seen through it on the way in and out:
    albedo / pi (1 - F(cos_i)) (1 - F(cos_o)), with F Schlick's. A third glossy component,
    so the light the coat reflects is not also reflected by the base (a constant
    albedo (1 - F0) base gained up to 24% energy at grazing views).
    """

    alpha: float = 0.3
    kind: Literal["metal", "dielectric"] = "dielectric"
    ior: float = 1.5
    specular: RGB = (1.0, 1.0, 1.0)
    _f0: F64 = field(init=False, repr=False, compare=False)
    _base: F64 = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.alpha) and 0.0 < self.alpha <= 1.0):
            raise InputError(f"GGX alpha must be in (0, 1], got {self.alpha}")
        if self.kind not in ("metal", "dielectric"):
            raise InputError(f"GGX kind must be 'metal' or 'dielectric', got {self.kind!r}")
        if self.kind == "metal":
            f0 = np.asarray(self.specular, dtype=np.float64)
            base = np.zeros(0)
        else:
            if not self.ior > 1.0:
                raise InputError(f"GGX ior must be > 1, got {self.ior}")
            f0 = np.full(3, ((self.ior - 1.0) / (self.ior + 1.0)) ** 2)
            base = np.asarray(self.albedo, dtype=np.float64)
        object.__setattr__(self, "albedo", (0.0, 0.0, 0.0))  # all of it is in the components
        object.__setattr__(self, "_f0", f0)
        object.__setattr__(self, "_base", base)

    @property
    def f0(self) -> F64:
        return self._f0

    @property
    def base(self) -> F64:
        """The dielectric's diffuse base colour (empty for a metal)."""
        return self._base

    @property
    def lobe_colours(self) -> F64:
        rows = [self._f0, np.ones(3)]
        return np.stack(rows if self.kind == "metal" else [*rows, self._base])

    def glossy_parts(self, wi: F64, wo: F64) -> F64:
        a2 = self.alpha**2
        cos_i, cos_o = wi[..., 2], wo[..., 2]
        h = wi + wo
        h = h / np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), 1e-12)
        cos_h = h[..., 2]
        d = a2 / (np.pi * ((cos_h * cos_h) * (a2 - 1.0) + 1.0) ** 2)

        def g1(c: F64) -> F64:
            c = np.maximum(c, 1e-9)
            return 2.0 * c / (c + np.sqrt(a2 + (1.0 - a2) * c * c))

        valid = (cos_i > 0) & (cos_o > 0) & (cos_h > 0)
        common = np.where(valid, d * g1(cos_i) * g1(cos_o) / (4.0 * np.maximum(cos_o, 1e-9)), 0.0)
        s = (1.0 - np.clip(np.sum(wi * h, axis=-1), 0.0, 1.0)) ** 5
        parts = [common * (1.0 - s), common * s]
        if self.kind == "dielectric":
            f0 = float(self._f0[0])
            through = lambda c: (1.0 - f0) * (1.0 - (1.0 - np.clip(c, 0, 1)) ** 5)  # noqa: E731
            parts.append(np.where((cos_i > 0) & (cos_o > 0),
                                  through(cos_i) * through(cos_o) * cos_i / np.pi, 0.0))
        return np.stack(parts, axis=-1)

    def angular_width(self) -> float | None:
        return 1.4 * self.alpha  # the GGX half-vector spread ~alpha, doubled on reflection

    def key(self) -> dict[str, Any]:
        if self.kind == "metal":
            return {"type": "GGX", "alpha": self.alpha}
        return {"type": "GGX", "alpha": self.alpha, "coat_f0": float(self._f0[0])}
