"""Measured isotropic BRDFs in the MERL binary format (Matusik et al. 2003).

File layout (little-endian), exactly 34,992,012 bytes:

    dims     3 x int32   (90, 90, 180) = (theta_h, theta_d, phi_d) bins
    samples  3 x 1,458,000 float64, channel-planar: all R, then all G, then all B;
             index = phi_d + 180 theta_d + 16200 theta_h; scaled by SCALES on reading
             (R 1/1500, G 1.15/1500, B 1.66/1500). Negative samples mean "no data".

In memory a table is (3, 90, 90, 180) float32 [channel, theta_h, theta_d, phi_d] holding
the full BRDF f_r (1/sr), not f_r cos(theta_i).

Angles are Rusinkiewicz's (1998) half/difference coordinates in the local shading frame
(z = normal): h = normalize(w_i + w_o) has angles (theta_h, phi_h); d is w_i rotated by
-phi_h about z and then by -theta_h about y, with angles (theta_d, phi_d). Bins, as in
MERL's ``BRDFRead.cpp``:

- theta_h: i = floor(sqrt(theta_h / (pi/2)) * 90), finer near the specular peak;
- theta_d: j = floor(theta_d / (pi/2) * 90);
- phi_d:   k = floor(phi_d' / pi * 180), phi_d' = phi_d folded into [0, pi), since
  phi_d and phi_d + pi are the same configuration (reciprocity swaps w_i and w_o).

A sample sits at its bin's centre, (i + 0.5, j + 0.5, k + 0.5) in those index units:
``tabulate`` evaluates there and ``MeasuredBRDF`` interpolates between centres
("trilinear", the default) or takes the bin's sample ("nearest", MERL's own lookup).

``parse_merl(bytes)`` is the loader and ``load_merl(path)`` a thin wrapper; every error is
a :class:`BRDFError` whose message starts with ``MERL:`` and names the file.
"""

from __future__ import annotations

import hashlib
import os
import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from envpaint.errors import InputError
from envpaint.io.atomic import write_atomic
from envpaint.materials.brdf import RGB, Material

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
Source = str | Path | None

N_TH, N_TD, N_PD = 90, 90, 180
SHAPE = (3, N_TH, N_TD, N_PD)
N_SAMPLES = N_TH * N_TD * N_PD  # 1,458,000 per channel
HEADER_BYTES = 12
FILE_BYTES = HEADER_BYTES + 3 * 8 * N_SAMPLES  # 34,992,012
MAX_FILE_BYTES = 64 * 2**20
"""``load_merl`` refuses larger files before reading them."""

SCALES = np.array([1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0])
"""File value times SCALES[channel] = BRDF value (1/sr)."""

_CHUNK = 1 << 14  # pairs per lookup block: keeps the temporaries in cache


class BRDFError(InputError):
    """A measured BRDF file or table is malformed. ``source`` names the file."""


# -- file format ---------------------------------------------------------------------------
def parse_merl(data: bytes, source: Source = None) -> F32:
    """Decode a MERL ``.binary`` file: (3, 90, 90, 180) float32 BRDF values, >= 0.

    Negative ("no data") samples become 0. Raises BRDFError on a wrong header or length
    and on NaN or infinite samples.
    """
    if not isinstance(data, bytes | bytearray | memoryview):
        raise BRDFError(f"MERL: expected bytes, got {type(data).__name__}", source)
    view = memoryview(data)
    buf = view.cast("B") if view.c_contiguous else memoryview(view.tobytes())
    if len(buf) < HEADER_BYTES:
        raise BRDFError(f"MERL: truncated: {len(buf):,} bytes, expected {FILE_BYTES:,}", source)
    dims = struct.unpack_from("<3i", buf, 0)
    if dims != (N_TH, N_TD, N_PD):
        raise BRDFError(f"MERL: bad header: expected {N_TH} {N_TD} {N_PD}, "
                        f"got {dims[0]} {dims[1]} {dims[2]}", source)
    if len(buf) < FILE_BYTES:
        raise BRDFError(f"MERL: truncated: {len(buf):,} bytes, expected {FILE_BYTES:,}", source)
    if len(buf) > FILE_BYTES:
        raise BRDFError(f"MERL: trailing data: {len(buf):,} bytes, expected {FILE_BYTES:,}",
                        source)
    raw = np.frombuffer(buf, dtype="<f8", count=3 * N_SAMPLES, offset=HEADER_BYTES)
    raw = raw.reshape(SHAPE)
    finite = np.isfinite(raw)
    if not finite.all():
        bad = np.argwhere(~finite)[0]
        raise BRDFError(f"MERL: non-finite sample {raw[tuple(bad)]} at (channel, theta_h, "
                        f"theta_d, phi_d) = {tuple(int(i) for i in bad)}", source)
    table = np.empty(SHAPE, dtype=np.float32)
    with np.errstate(over="ignore"):  # overflow to float32 inf is reported below
        for c in range(3):  # per channel: no float64 copy of the whole file
            np.multiply(np.maximum(raw[c], 0.0), SCALES[c], out=table[c], casting="same_kind")
    if not np.isfinite(table).all():
        raise BRDFError("MERL: sample too large for float32", source)
    return table


def load_merl(path: str | os.PathLike[str]) -> F32:
    """Read a MERL ``.binary`` file: (3, 90, 90, 180) float32. Files over 64 MiB are refused
    before they are read."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise BRDFError(f"MERL: file too large: {size:,} bytes, expected {FILE_BYTES:,}",
                            path)
        with path.open("rb") as fh:
            data = fh.read(MAX_FILE_BYTES + 1)  # the file may grow after the stat
    except OSError as exc:
        raise BRDFError(f"MERL: cannot read file: {exc.strerror or exc}", path) from None
    if len(data) > MAX_FILE_BYTES:
        raise BRDFError(f"MERL: file too large: over {MAX_FILE_BYTES:,} bytes", path)
    return parse_merl(data, path)


def encode_merl(brdf_rgb: ArrayLike) -> bytes:
    """The MERL file of a (3, 90, 90, 180) BRDF table (negative values = no data)."""
    table = np.asarray(brdf_rgb, dtype=np.float64)
    if table.shape != SHAPE:
        raise BRDFError(f"MERL: table shape must be {SHAPE}, got {table.shape}")
    if not np.isfinite(table).all():
        raise BRDFError("MERL: table has NaN or infinite values")
    raw = (table / SCALES[:, None, None, None]).astype("<f8")
    return struct.pack("<3i", N_TH, N_TD, N_PD) + raw.tobytes()


def save_merl(path: str | os.PathLike[str], table: ArrayLike) -> None:
    """Write a MERL file atomically (temporary file, fsync, rename)."""
    write_atomic(path, encode_merl(table), error=BRDFError, prefix="MERL: ")


def half_diff(wi: F64, wo: F64) -> tuple[F64, F64, F64]:
    """(theta_h, theta_d, phi_d) of local unit direction pairs (..., 3); phi_d in (-pi, pi].

    Undefined (returned as 0) where w_i = -w_o.
    """
    wi, wo = np.broadcast_arrays(np.asarray(wi, np.float64), np.asarray(wo, np.float64))
    hx, hy, hz = (wi[..., a] + wo[..., a] for a in range(3))
    rho = np.hypot(hx, hy)
    norm = np.hypot(rho, hz)
    theta_h = np.arctan2(rho, hz)
    # rotate w_i by -phi_h about z, then by -theta_h about y
    flat = rho <= 1e-12 * norm  # h on the normal: phi_h is arbitrary, take 0
    safe_rho = np.where(flat, 1.0, rho)
    c, s = np.where(flat, 1.0, hx / safe_rho), np.where(flat, 0.0, hy / safe_rho)
    safe_norm = np.where(norm > 0, norm, 1.0)
    cos_t, sin_t = np.where(norm > 0, hz / safe_norm, 1.0), rho / safe_norm
    x, y, z = wi[..., 0], wi[..., 1], wi[..., 2]
    tx, ty = c * x + s * y, c * y - s * x
    dx, dz = tx * cos_t - z * sin_t, tx * sin_t + z * cos_t
    theta_d: F64 = np.arctan2(np.hypot(dx, ty), dz)
    phi_d: F64 = np.arctan2(ty, dx)
    return theta_h, theta_d, phi_d


def std_coords(theta_h: F64, theta_d: F64, phi_d: F64, phi_h: F64 | float = 0.0
               ) -> tuple[F64, F64]:
    """The inverse of ``half_diff``: local unit (w_i, w_o), each (..., 3)."""
    theta_h, theta_d, phi_d, phi_h = np.broadcast_arrays(theta_h, theta_d, phi_d, phi_h)
    st_d = np.sin(theta_d)
    d = np.stack([st_d * np.cos(phi_d), st_d * np.sin(phi_d), np.cos(theta_d)], axis=-1)
    ch, sh, cp, sp = np.cos(theta_h), np.sin(theta_h), np.cos(phi_h), np.sin(phi_h)
    x = d[..., 0] * ch + d[..., 2] * sh  # by +theta_h about y, then by +phi_h about z
    z = d[..., 2] * ch - d[..., 0] * sh
    wi = np.stack([x * cp - d[..., 1] * sp, x * sp + d[..., 1] * cp, z], axis=-1)
    h = np.stack([sh * cp, sh * sp, ch], axis=-1)
    wo = 2.0 * np.sum(wi * h, axis=-1, keepdims=True) * h - wi
    return wi, wo


def bin_centres() -> tuple[F64, F64, F64]:
    """Angles of the sample centres: theta_h (90,), theta_d (90,), phi_d (180,)."""
    u = (np.arange(N_TH) + 0.5) / N_TH
    theta_h = np.asarray(u * u * (np.pi / 2), dtype=np.float64)
    theta_d = np.asarray((np.arange(N_TD) + 0.5) * (np.pi / 2 / N_TD), dtype=np.float64)
    phi_d = np.asarray((np.arange(N_PD) + 0.5) * (np.pi / N_PD), dtype=np.float64)
    return theta_h, theta_d, phi_d


def index_coords(wi: F64, wo: F64) -> tuple[F64, F64, F64]:
    """Continuous bin coordinates (theta_h, theta_d, phi_d in [-0.5, 179.5)) of direction
    pairs, with sample centres at integers. The float64 reference of the fast lookup."""
    theta_h, theta_d, phi_d = half_diff(wi, wo)
    fh: F64 = np.sqrt(theta_h * (2.0 / np.pi)) * N_TH - 0.5
    fd: F64 = theta_d * (2.0 * N_TD / np.pi) - 0.5
    fp: F64 = np.where(phi_d < 0.0, phi_d + np.pi, phi_d) * (N_PD / np.pi) - 0.5
    return fh, fd, fp


BRDFCos = Callable[[F64, F64], F64]


def tabulate(brdf: Material | BRDFCos, *, horizon: float = 1e-3) -> F32:
    """The full BRDF f_r (3, 90, 90, 180) float32 of a Material or of a function
    ``brdf_cos(w_i, w_o) -> (..., 3)`` = f_r cos(theta_i), at each bin's centre pair.

    Where a centre pair has a direction at or below the horizon the BRDF is undefined;
    there the table holds f_r at the pair with its low directions lifted to elevation
    ``horizon`` (radians), so that interpolating near grazing angles does not blend in
    zeros.
    """
    fn = brdf.brdf_cos if isinstance(brdf, Material) else brdf
    theta_h, theta_d, phi_d = bin_centres()
    min_z = np.sin(horizon)
    out = np.empty(SHAPE, dtype=np.float32)
    for i, th in enumerate(theta_h):
        wi, wo = std_coords(th, theta_d[:, None], phi_d[None, :])  # (90, 180, 3)
        invalid = (wi[..., 2] <= 0) | (wo[..., 2] <= 0)
        wi, wo = _lift(wi, min_z, invalid), _lift(wo, min_z, invalid)
        value = np.asarray(fn(wi, wo), dtype=np.float64) / wi[..., 2:3]
        if value.shape != (N_TD, N_PD, 3) or not np.isfinite(value).all():
            raise BRDFError(f"tabulate: brdf_cos gave shape {value.shape} or non-finite values")
        out[:, i] = np.moveaxis(value, -1, 0)
    return out


def _lift(w: F64, min_z: float, where: NDArray[np.bool_]) -> F64:
    """Directions ``where`` with z < min_z moved up to z = min_z, keeping their azimuth."""
    low = where & (w[..., 2] < min_z)
    if not low.any():
        return w
    w = w.copy()
    rho = np.sqrt(w[low, 0] ** 2 + w[low, 1] ** 2)
    scale = np.sqrt(1.0 - min_z * min_z) / np.maximum(rho, 1e-300)
    w[low, 0] *= scale
    w[low, 1] *= scale
    w[low, 2] = min_z
    return w


def _fast_coords(wi: F64, wo: F64) -> tuple[F32, F32, F32]:
    """``index_coords`` in float32 for flat unit pairs (m, 3), with phi_d folded into
    [0, pi]. NaN where w_i = -w_o. Float32 is enough: theta_h comes from atan2 (no
    cancellation near the peak) and the coordinates are within 1e-3 bin of float64's."""
    x, y, z = (wi[:, a].astype(np.float32) for a in range(3))
    # h summed in float64: at grazing theta_d, w_i + w_o cancels
    hx, hy, hz = ((wi[:, a] + wo[:, a]).astype(np.float32) for a in range(3))
    rho2 = hx * hx + hy * hy
    norm = np.sqrt(rho2 + hz * hz)
    fh = np.sqrt(np.arctan2(np.sqrt(rho2), hz)) * np.float32(N_TH * np.sqrt(2 / np.pi))
    fh -= np.float32(0.5)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos_d = (x * hx + y * hy + z * hz) / norm
    fd = np.arccos(np.clip(cos_d, -1.0, 1.0)) * np.float32(2 * N_TD / np.pi) - np.float32(0.5)
    # d's azimuth, both coordinates scaled by rho * |h| > 0 (atan2 does not mind)
    dy = (hx * y - hy * x) * norm
    dx = (hx * x + hy * y) * hz - z * rho2
    dx *= np.sign(dy) + (dy == 0)  # fold (dx, dy) -> (-dx, -dy) when dy < 0
    fp = np.arctan2(np.abs(dy), dx) * np.float32(N_PD / np.pi) - np.float32(0.5)
    return fh, fd, fp


def _blocks(shape: tuple[int, ...], size: int) -> Iterator[tuple[int | slice, ...]]:
    """Index tuples that cover an array of ``shape`` in C order, about ``size`` items each."""
    if not shape:
        yield (Ellipsis,)  # type: ignore[misc]
        return
    if 0 in shape:
        return
    k, inner = len(shape) - 1, 1  # split along axis k, whose inner blocks are small enough
    while k > 0 and inner * shape[k] <= size:
        inner *= shape[k]
        k -= 1
    step = max(1, size // inner)
    for outer in np.ndindex(*shape[:k]):
        for s in range(0, shape[k], step):
            yield (*outer, slice(s, s + step))


# -- the material --------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class MeasuredBRDF(Material):
    """A tabulated isotropic RGB BRDF; the whole of it is the glossy part (C = 3).

    table : (3, 90, 90, 180) float32 f_r [channel, theta_h, theta_d, phi_d], >= 0.
    interpolation : "trilinear" between sample centres (default) or "nearest" (MERL's).
    """

    table: F32
    name: str = "measured"
    interpolation: Literal["trilinear", "nearest"] = "trilinear"
    albedo: RGB = field(default=(0.0, 0.0, 0.0), init=False)
    _padded: F32 = field(init=False, repr=False)
    _digest: str = field(init=False, repr=False)

    def __post_init__(self) -> None:
        table = np.asarray(self.table)
        if table.shape != SHAPE:
            raise BRDFError(f"MERL: table shape must be {SHAPE}, got {table.shape}", self.name)
        if self.interpolation not in ("trilinear", "nearest"):
            raise BRDFError(f"MERL: unknown interpolation {self.interpolation!r}", self.name)
        table = np.ascontiguousarray(table, dtype=np.float32)
        if not np.isfinite(table).all() or (table < 0).any():
            raise BRDFError("MERL: table has negative, NaN or infinite values", self.name)
        digest = hashlib.sha256(table.tobytes()).hexdigest()[:16]
        # [theta_h, theta_d, phi_d, RGB + 0]: 16-byte rows, which numpy gathers fastest.
        # One more theta_h and theta_d row repeats the last one (clamp), and the phi_d
        # columns wrap around (phi_d is pi-periodic): column 0 is bin 179, 1..180 are bins
        # 0..179 and 181 is bin 0. A trilinear lookup then never needs a bounds check.
        padded = np.zeros((N_TH + 1, N_TD + 1, N_PD + 2, 4), dtype=np.float32)
        padded[:N_TH, :N_TD, 1 : N_PD + 1, :3] = np.moveaxis(table, 0, -1)
        padded[:, :, 0], padded[:, :, N_PD + 1] = padded[:, :, N_PD], padded[:, :, 1]
        padded[:N_TH, N_TD] = padded[:N_TH, N_TD - 1]
        padded[N_TH] = padded[N_TH - 1]
        padded.flags.writeable = False
        object.__setattr__(self, "_padded", padded)
        object.__setattr__(self, "_digest", digest)
        # the public table is a read-only view of the padded one: no second copy in memory
        object.__setattr__(self, "table",
                           np.moveaxis(padded[:N_TH, :N_TD, 1 : N_PD + 1, :3], -1, 0))

    @classmethod
    def from_file(cls, path: str | os.PathLike[str], **options: Any) -> MeasuredBRDF:
        return cls(load_merl(path), name=options.pop("name", Path(path).stem), **options)

    @property
    def lobe_colours(self) -> F64:
        return np.eye(3)

    @property
    def nbytes(self) -> int:
        return int(self._padded.nbytes)

    def key(self) -> dict[str, Any]:
        return {"type": "MeasuredBRDF", "sha256": self._digest,
                "interpolation": self.interpolation}

    def lookup(self, wi: F64, wo: F64, *, cosine: bool = False) -> F64:
        """f_r (..., 3) float64 of local unit direction pairs broadcast to (..., 3); times
        cos(theta_i) if ``cosine``. Zero where either direction is below the horizon."""
        wi, wo = np.broadcast_arrays(np.asarray(wi), np.asarray(wo))
        out = np.empty(wi.shape, dtype=np.float64)
        # blocks of about _CHUNK pairs, copied out of the broadcast views one at a time
        for block in _blocks(wi.shape[:-1], _CHUNK):
            a, b = wi[block].reshape(-1, 3), wo[block].reshape(-1, 3)
            weight = np.maximum(a[:, 2], 0.0) if cosine else (a[:, 2] > 0).astype(np.float64)
            weight *= b[:, 2] > 0
            value = self._lookup_flat(a, b)  # (3, m)
            value *= weight
            out[block] = value.T.reshape(out[block].shape)
        return out

    def _lookup_flat(self, wi: F64, wo: F64) -> F32:
        """f_r (3, m) float32, channel-planar, of flat pairs (m, 3); some finite value where
        a pair is invalid (fmin/fmax also send NaN coordinates to a bin in the table)."""
        fh, fd, fp = _fast_coords(wi, wo)
        _, n_d, n_p, _ = self._padded.shape
        sh, sd = n_d * n_p, n_p
        rows = self._padded.reshape(-1).view(np.complex128)  # one 16-byte item per row
        if self.interpolation == "nearest":
            ih = np.fmin(np.fmax(fh + 0.5, 0), N_TH - 1).astype(np.intp)
            idd = np.fmin(np.fmax(fd + 0.5, 0), N_TD - 1).astype(np.intp)
            ip = np.fmin(np.fmax(fp + 1.5, 1), N_PD + 1).astype(np.intp)  # padded column
            g = np.take(rows, ih * sh + idd * sd + ip).view(np.float32).reshape(-1, 4)
            return np.ascontiguousarray(g[:, :3].T)
        fh = np.fmin(np.fmax(fh, np.float32(0)), np.float32(N_TH - 1))
        fd = np.fmin(np.fmax(fd, np.float32(0)), np.float32(N_TD - 1))
        fp = np.fmin(np.fmax(fp, np.float32(-0.5)), np.float32(N_PD - 0.5)) + np.float32(1)
        lh, ld, lp = np.floor(fh), np.floor(fd), np.floor(fp)
        th, td, tp = fh - lh, fd - ld, fp - lp  # float32 weights
        ih, idd, ip = lh.astype(np.intp), ld.astype(np.intp), lp.astype(np.intp)
        one = np.float32(1)
        w = (np.stack([one - th, th])[:, None, None] * np.stack([one - td, td])[None, :, None]
             * np.stack([one - tp, tp])[None, None, :]).reshape(8, 1, -1)
        corners = np.take(rows, (ih * sh + idd * sd + ip) + self._offsets)  # (8, m)
        g = np.ascontiguousarray(corners.view(np.float32).reshape(8, -1, 4)
                                 .transpose(0, 2, 1)[:, :3])  # (8, 3, m)
        g *= w
        return g.sum(axis=0)

    @property
    def _offsets(self) -> NDArray[np.intp]:
        """(8, 1) row offsets of the corners (+0/1 theta_h, theta_d, phi_d) of a cell."""
        _, n_d, n_p, _ = self._padded.shape
        return np.array([a * n_d * n_p + b * n_p + c
                         for a in (0, 1) for b in (0, 1) for c in (0, 1)])[:, None]

    def glossy_parts(self, wi: F64, wo: F64) -> F64:
        """f_r cos(theta_i) (..., 3), zero where either direction is below the horizon."""
        return self.lookup(wi, wo, cosine=True)
