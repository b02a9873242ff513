"""Mitsuba 3's ``roughplastic`` BSDF (GGX), reproduced exactly in envpaint's material form.

Mitsuba's eval (src/bsdfs/roughplastic.cpp), with w_i the light and w_o the view direction in
envpaint's naming (Mitsuba calls them wo and si.wi), h = normalize(w_i + w_o):

    f cos_i = s F(w_i . h; eta) D(h) G1(w_i, h) G1(w_o, h) / (4 cos_o)                 [specular]
            + k / pi * eta^-2 * cos_i * T(cos_i) * T(cos_o)                          [diffuse]

    k = rho / (1 - R_int)            (nonlinear = false, the default)
    k = rho / (1 - rho R_int)        (nonlinear = true)

with s = ``specular_reflectance``, rho = ``diffuse_reflectance``, eta = int_ior / ext_ior, F the
exact unpolarised dielectric Fresnel, D the GGX distribution and G1 Smith's masking. T is the
"external transmittance": the fraction of light arriving at cos(theta) that the rough
interface transmits into the layer, tabulated by Mitsuba at 64 cosines mu_k = k / 63 (mu_0 =
1e-6) and linearly interpolated. R_int is the internal reflectance: the rough reflectance
seen from inside (relative ior 1 / eta), cosine-averaged over the same 64 cosines,
2 mean_k(R(mu_k) mu_k). Mitsuba computes both as expectations over visible-normal (VNDF)
samples on an n x n Gauss-Legendre grid of the unit square (n = 32 for eta > 1, 128 for
eta < 1; include/mitsuba/render/microfacet.h: eval_transmittance, eval_reflectance), and so do
we, with the same sampling routine, so the tables agree with Mitsuba's to float32 precision.

Both terms are glossy components in envpaint's sense (the diffuse one depends on the view
through T(cos_o), so it is not Lambertian): component 0 is the diffuse term without k, mixed
by k (RGB); component 1 is the specular term without s, mixed by s. The Lambertian ``albedo``
is (0, 0, 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from envpaint.errors import InputError
from envpaint.materials.brdf import F64, RGB, Material

#: Mitsuba's MI_ROUGH_TRANSMITTANCE_RES: cosines in the transmittance table
TRANSMITTANCE_RES = 64


# -- Mitsuba's microfacet building blocks (GGX, isotropic), local frame z = normal ----------
def fresnel_dielectric(cos_i: F64, eta: float) -> tuple[F64, F64, F64]:
    """Mitsuba's ``fresnel``: reflectance, signed cos(theta_t) and eta_ti for cos_i (signed)."""
    cos_i = np.asarray(cos_i, dtype=np.float64)
    outside = cos_i >= 0.0
    eta_it = np.where(outside, eta, 1.0 / eta)
    eta_ti = np.where(outside, 1.0 / eta, eta)
    cos_t2 = 1.0 - (1.0 - cos_i * cos_i) * eta_ti * eta_ti
    ci = np.abs(cos_i)
    ct = np.sqrt(np.maximum(cos_t2, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        a_s = (ci - eta_it * ct) / (ci + eta_it * ct)
        a_p = (ct - eta_it * ci) / (ct + eta_it * ci)
        r = 0.5 * (a_s * a_s + a_p * a_p)
    r = np.where(eta == 1.0, 0.0, np.where(ci == 0.0, 1.0, r))
    return r, np.where(cos_i >= 0, -ct, ct), eta_ti


def ggx_d(m: F64, alpha: float) -> F64:
    """GGX normal distribution D(m) (Mitsuba's ``MicrofacetDistribution::eval``)."""
    a2 = alpha * alpha
    x2 = (m[..., 0] ** 2 + m[..., 1] ** 2) / a2
    with np.errstate(divide="ignore"):
        d = 1.0 / (np.pi * a2 * (x2 + m[..., 2] ** 2) ** 2)
    return np.where(d * m[..., 2] > 1e-20, d, 0.0)


def ggx_g1(v: F64, m: F64, alpha: float) -> F64:
    """Smith's masking G1(v, m) for GGX (Mitsuba's ``smith_g1``)."""
    xy = alpha * alpha * (v[..., 0] ** 2 + v[..., 1] ** 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = 2.0 / (1.0 + np.sqrt(1.0 + xy / (v[..., 2] ** 2)))
    g = np.where(xy == 0.0, 1.0, g)
    return np.where(np.sum(v * m, axis=-1) * v[..., 2] <= 0.0, 0.0, g)


def _concentric_disk(u: F64, v: F64) -> tuple[F64, F64]:
    """Mitsuba's ``square_to_uniform_disk_concentric``."""
    x, y = 2.0 * u - 1.0, 2.0 * v - 1.0
    q13 = np.abs(x) < np.abs(y)
    r = np.where(q13, y, x)
    rp = np.where(q13, x, y)
    with np.errstate(divide="ignore", invalid="ignore"):
        phi = 0.25 * np.pi * rp / r
    phi = np.where(q13, 0.5 * np.pi - phi, phi)
    phi = np.where((x == 0) & (y == 0), 0.0, phi)
    return r * np.cos(phi), r * np.sin(phi)


def ggx_sample_visible(wi: F64, u: F64, v: F64, alpha: float) -> F64:
    """Mitsuba's visible-normal sampling of GGX: microfacet normals (..., 3) for wi (..., 3)
    above the surface and sample points (u, v) in the unit square (broadcast)."""
    wp = np.stack([alpha * wi[..., 0], alpha * wi[..., 1], wi[..., 2]], axis=-1)
    wp = wp / np.linalg.norm(wp, axis=-1, keepdims=True)
    sin2 = 1.0 - wp[..., 2] ** 2
    inv_sin = 1.0 / np.sqrt(np.maximum(sin2, 1e-300))
    small = np.abs(sin2) <= 4.0 * np.finfo(np.float32).eps
    cos_phi = np.where(small, 1.0, np.clip(wp[..., 0] * inv_sin, -1.0, 1.0))
    sin_phi = np.where(small, 0.0, np.clip(wp[..., 1] * inv_sin, -1.0, 1.0))
    cos_t = wp[..., 2]
    # sample_visible_11 (GGX branch)
    px, py = _concentric_disk(u, v)
    s = 0.5 * (1.0 + cos_t)
    top = np.sqrt(np.maximum(1.0 - px * px, 0.0))
    py = top + (py - top) * s
    pz = np.sqrt(np.maximum(1.0 - px * px - py * py, 0.0))
    sin_t = np.sqrt(np.maximum(1.0 - cos_t * cos_t, 0.0))
    norm = 1.0 / (sin_t * py + cos_t * pz)
    sx, sy = (cos_t * py - sin_t * pz) * norm, px * norm
    # rotate and unstretch
    sx, sy = (cos_phi * sx - sin_phi * sy) * alpha, (sin_phi * sx + cos_phi * sy) * alpha
    m = np.stack(np.broadcast_arrays(-sx, -sy, np.ones_like(sx)), axis=-1)
    return m / np.linalg.norm(m, axis=-1, keepdims=True)


def _vndf_grid(eta: float) -> tuple[F64, F64, F64]:
    """The Gauss-Legendre grid on [0, 1]^2 Mitsuba integrates over: u, v, weights (n * n,)."""
    n = 32 if eta > 1 else 128
    x, w = np.polynomial.legendre.leggauss(n)
    nx, ny = np.meshgrid(x, x)
    wx, wy = np.meshgrid(w, w)
    return (0.5 * nx.ravel() + 0.5, 0.5 * ny.ravel() + 0.5, 0.25 * (wx * wy).ravel())


def _cosine_directions(mu: F64) -> F64:
    return np.stack([np.sqrt(1.0 - mu * mu), np.zeros_like(mu), mu], axis=-1)


def rough_reflectance(mu: F64, alpha: float, eta: float) -> F64:
    """Albedo of rough dielectric reflection at cos(theta) = mu (Mitsuba's ``eval_reflectance``)."""
    wi = _cosine_directions(np.asarray(mu, dtype=np.float64))[:, None, :]
    u, v, w = _vndf_grid(eta)
    m = ggx_sample_visible(wi, u[None], v[None], alpha)
    dot = np.sum(wi * m, axis=-1)
    wo = 2.0 * dot[..., None] * m - wi
    f = fresnel_dielectric(dot, eta)[0]
    smith = ggx_g1(wo, m, alpha) * f
    smith = np.where((wo[..., 2] <= 0) | (wi[..., 2] <= 0), 0.0, smith)
    return smith @ w


def rough_transmittance(mu: F64, alpha: float, eta: float) -> F64:
    """Transmittance of a rough dielectric at cos(theta) = mu (``eval_transmittance``)."""
    wi = _cosine_directions(np.asarray(mu, dtype=np.float64))[:, None, :]
    u, v, w = _vndf_grid(eta)
    m = ggx_sample_visible(wi, u[None], v[None], alpha)
    dot = np.sum(wi * m, axis=-1)
    f, cos_t, eta_ti = fresnel_dielectric(dot, eta)
    wo = m * (dot * eta_ti + cos_t)[..., None] - wi * eta_ti[..., None]
    smith = ggx_g1(wo, m, alpha) * (1.0 - f)
    smith = np.where(wo[..., 2] * wi[..., 2] >= 0, 0.0, smith)
    return smith @ w


@lru_cache(maxsize=32)
def plastic_tables(alpha: float, eta: float) -> tuple[F64, float]:
    """Mitsuba's precomputed (external transmittance table (64,), internal reflectance)."""
    mu = np.maximum(1e-6, np.linspace(0.0, 1.0, TRANSMITTANCE_RES))
    transmittance = rough_transmittance(mu, alpha, eta)
    internal = float(np.mean(rough_reflectance(mu, alpha, 1.0 / eta) * mu) * 2.0)
    transmittance.setflags(write=False)
    return transmittance, internal


def _check_rgb(name: str, value: Any) -> RGB:
    try:
        rgb = tuple(float(c) for c in value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be three numbers, got {value!r}") from exc
    if len(rgb) != 3 or not all(np.isfinite(c) and 0.0 <= c <= 1.0 for c in rgb):
        raise InputError(f"{name} must be three values in [0, 1], got {value!r}")
    return rgb


@dataclass(frozen=True)
class RoughPlastic(Material):
    """Mitsuba 3's ``roughplastic`` with ``distribution: 'ggx'`` (defaults as Mitsuba's:
    diffuse 0.5, alpha 0.1, int_ior 1.49 (polypropylene), ext_ior 1.000277 (air),
    specular_reflectance 1, nonlinear false)."""

    albedo: RGB = field(default=(0.0, 0.0, 0.0), init=False)
    diffuse_reflectance: RGB = (0.5, 0.5, 0.5)
    alpha: float = 0.1
    int_ior: float = 1.49
    ext_ior: float = 1.000277
    specular_reflectance: RGB = (1.0, 1.0, 1.0)
    nonlinear: bool = False
    _table: F64 = field(init=False, repr=False, compare=False)
    _internal: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        try:
            alpha, int_ior, ext_ior = float(self.alpha), float(self.int_ior), float(self.ext_ior)
        except (TypeError, ValueError) as exc:
            raise InputError(f"RoughPlastic alpha and iors must be numbers: {exc}") from exc
        if not (np.isfinite(alpha) and 0.0 < alpha <= 1.0):
            raise InputError(f"RoughPlastic alpha must be in (0, 1], got {self.alpha}")
        for name, ior in (("int_ior", int_ior), ("ext_ior", ext_ior)):
            if not (np.isfinite(ior) and ior > 0.0):
                raise InputError(f"RoughPlastic {name} must be a positive number, got {ior}")
        if int_ior == ext_ior:
            raise InputError(f"RoughPlastic int_ior and ext_ior must differ, both are {int_ior}")
        if not isinstance(self.nonlinear, (bool, np.bool_)):
            raise InputError(f"RoughPlastic nonlinear must be a bool, got {self.nonlinear!r}")
        set_ = object.__setattr__
        set_(self, "diffuse_reflectance",
             _check_rgb("RoughPlastic diffuse_reflectance", self.diffuse_reflectance))
        set_(self, "specular_reflectance",
             _check_rgb("RoughPlastic specular_reflectance", self.specular_reflectance))
        set_(self, "alpha", alpha)
        set_(self, "int_ior", int_ior)
        set_(self, "ext_ior", ext_ior)
        set_(self, "nonlinear", bool(self.nonlinear))
        set_(self, "albedo", (0.0, 0.0, 0.0))
        table, internal = plastic_tables(alpha, self.eta)
        set_(self, "_table", table)
        set_(self, "_internal", internal)

    @property
    def eta(self) -> float:
        return self.int_ior / self.ext_ior

    @property
    def internal_reflectance(self) -> float:
        """Mitsuba's ``m_internal_reflectance``."""
        return self._internal

    def external_transmittance(self, cos_theta: F64) -> F64:
        """Mitsuba's ``lerp_gather`` of its external transmittance table, for cos in [0, 1]."""
        grid = np.linspace(0.0, 1.0, TRANSMITTANCE_RES)
        return np.interp(np.clip(cos_theta, 0.0, 1.0), grid, self._table)

    @property
    def diffuse_colour(self) -> F64:
        """k: the RGB factor of the diffuse component."""
        rho = np.asarray(self.diffuse_reflectance, dtype=np.float64)
        return rho / (1.0 - (rho * self._internal if self.nonlinear else self._internal))

    @property
    def lobe_colours(self) -> F64:
        return np.stack([self.diffuse_colour, np.asarray(self.specular_reflectance, float)])

    def glossy_parts(self, wi: F64, wo: F64) -> F64:
        wi, wo = np.broadcast_arrays(np.asarray(wi, float), np.asarray(wo, float))
        cos_i, cos_o = wi[..., 2], wo[..., 2]
        above = (cos_i > 0) & (cos_o > 0)
        t_i = self.external_transmittance(cos_i)
        t_o = self.external_transmittance(cos_o)
        diffuse = cos_i * t_i * t_o / (np.pi * self.eta**2)

        h = wi + wo
        h = h / np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), 1e-30)
        f = fresnel_dielectric(np.sum(wi * h, axis=-1), self.eta)[0]
        g = ggx_g1(wi, h, self.alpha) * ggx_g1(wo, h, self.alpha)
        with np.errstate(divide="ignore", invalid="ignore"):
            specular = f * ggx_d(h, self.alpha) * g / (4.0 * cos_o)
        return np.where(above[..., None], np.stack([diffuse, specular], axis=-1), 0.0)

    def angular_width(self) -> float | None:
        return 1.4 * self.alpha

    def key(self) -> dict[str, Any]:
        # the components depend on these only; the colours (and nonlinear) enter lobe_colours
        return {"type": "RoughPlastic", "alpha": self.alpha, "int_ior": self.int_ior,
                "ext_ior": self.ext_ior}


def schlick_weight(cos: F64) -> F64:
    """(1 - cos)^5, clamped (Mitsuba's principledhelpers.h ``schlick_weight``)."""
    m = np.clip(1.0 - cos, 0.0, 1.0)
    return (m * m) * (m * m) * m


@dataclass(frozen=True)
class Principled(Material):
    """Mitsuba 3's ``principled`` BSDF restricted to ``base_color``, ``metallic``, ``roughness``
    and ``specular`` (no anisotropy, spec_tint, sheen, clearcoat, spec_trans or flatness).

    Mitsuba's eval for this subset (src/bsdfs/principled.cpp and principledhelpers.h), front
    side only, w_i the light and w_o the view, h = normalize(w_i + w_o), alpha = max(0.001,
    roughness^2), eta = 2 / (1 - sqrt(0.08 specular)) - 1, F_d the exact dielectric Fresnel
    F(w_i . h; eta), w = (1 - w_i . h)^5 and DG/4 = D(h) G1(w_i, h) G1(w_o, h) / (4 cos_o):

        f cos_i = [(1 - metallic) F_d + metallic (c (1 - w) + w)] DG/4       (if F_d > 0)
                + (1 - metallic) c / pi cos_i (f_diff + f_retro)             (if metallic < 1)

    with f_diff = (1 - F_i / 2)(1 - F_o / 2), F_i, F_o = (1 - cos)^5 of the two directions, and
    f_retro = R (F_i + F_o + F_i F_o (R - 1)), R = 2 roughness (w_i . h)^2. The metallic Fresnel
    is Schlick's with F0 = base colour, which is linear in the colour, so three glossy
    components with colour-free tables reproduce it exactly:

        0: cos_i / pi (f_diff + f_retro)              mixed by (1 - metallic) c
        1: (1 - w) DG/4                               mixed by metallic c
        2: [(1 - metallic) F_d + metallic w] DG/4     mixed by white
    """

    albedo: RGB = field(default=(0.0, 0.0, 0.0), init=False)
    base_color: RGB = (0.5, 0.5, 0.5)
    metallic: float = 0.0
    roughness: float = 0.5
    specular: float = 0.5

    def __post_init__(self) -> None:
        values = {}
        for name in ("metallic", "roughness", "specular"):
            try:
                v = float(getattr(self, name))
            except (TypeError, ValueError) as exc:
                raise InputError(f"Principled {name} must be a number: {exc}") from exc
            if not (np.isfinite(v) and 0.0 <= v <= 1.0):
                raise InputError(f"Principled {name} must be in [0, 1], got {v}")
            values[name] = v
        for name, v in values.items():
            object.__setattr__(self, name, v)
        object.__setattr__(self, "base_color",
                           _check_rgb("Principled base_color", self.base_color))
        object.__setattr__(self, "albedo", (0.0, 0.0, 0.0))

    @property
    def alpha(self) -> float:
        return max(0.001, self.roughness**2)

    @property
    def eta(self) -> float:
        return 2.0 / (1.0 - np.sqrt(0.08 * self.specular)) - 1.0

    @property
    def lobe_colours(self) -> F64:
        c = np.asarray(self.base_color, dtype=np.float64)
        return np.stack([(1.0 - self.metallic) * c, self.metallic * c, np.ones(3)])

    def glossy_parts(self, wi: F64, wo: F64) -> F64:
        wi, wo = np.broadcast_arrays(np.asarray(wi, float), np.asarray(wo, float))
        cos_i, cos_o = wi[..., 2], wo[..., 2]
        above = (cos_i > 0) & (cos_o > 0)
        h = wi + wo
        h = h / np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), 1e-30)
        cos_d = np.sum(wi * h, axis=-1)

        f_i, f_o = schlick_weight(np.abs(cos_i)), schlick_weight(np.abs(cos_o))
        rr = 2.0 * self.roughness * cos_d * cos_d
        lobe = (1.0 - 0.5 * f_i) * (1.0 - 0.5 * f_o) + rr * (f_i + f_o + f_i * f_o * (rr - 1.0))
        diffuse = cos_i / np.pi * lobe * (self.metallic < 1.0)

        f_d = fresnel_dielectric(cos_d, self.eta)[0]
        w = schlick_weight(np.abs(cos_d))
        a = self.alpha
        with np.errstate(divide="ignore", invalid="ignore"):
            dg = ggx_d(h, a) * ggx_g1(wi, h, a) * ggx_g1(wo, h, a) / (4.0 * np.abs(cos_o))
        dg = np.where(f_d > 0, dg, 0.0)
        tinted = (1.0 - w) * dg
        white = ((1.0 - self.metallic) * f_d + self.metallic * w) * dg
        return np.where(above[..., None], np.stack([diffuse, tinted, white], axis=-1), 0.0)

    def angular_width(self) -> float | None:
        return 1.4 * max(0.001, self.roughness**2)

    def key(self) -> dict[str, Any]:
        return {"type": "Principled", "roughness": self.roughness, "metallic": self.metallic,
                "specular": self.specular}
