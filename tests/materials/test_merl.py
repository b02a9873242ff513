"""MERL measured BRDFs: the file format and its errors, the half/difference angles, the
table lookup, and a render of a tabulated GGX against the analytic one."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from envpaint.design import Design
from envpaint.errors import InputError
from envpaint.materials.brdf import GGX
from envpaint.materials.merl import (
    FILE_BYTES,
    SCALES,
    SHAPE,
    BRDFError,
    MeasuredBRDF,
    _fast_coords,
    bin_centres,
    encode_merl,
    half_diff,
    index_coords,
    load_merl,
    parse_merl,
    save_merl,
    std_coords,
    tabulate,
)
from envpaint.scene import default_scene
from tests.conftest import EYE
from tests.tolerance import close, exact

METAL = GGX(alpha=0.3, kind="metal")


@pytest.fixture(scope="module")
def ggx_table() -> np.ndarray:
    return tabulate(METAL)


@pytest.fixture(scope="module")
def ggx_file(ggx_table) -> bytes:
    return encode_merl(ggx_table)


@pytest.fixture(scope="module")
def measured(ggx_table) -> MeasuredBRDF:
    return MeasuredBRDF(ggx_table)


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def upper(rng: np.random.Generator, n: int) -> np.ndarray:
    """n random unit directions strictly above the horizon."""
    v = unit(rng.normal(size=(n, 3)))
    v[:, 2] = np.abs(v[:, 2]) + 1e-6
    return unit(v)


def centre_pairs() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(w_i, w_o) at every bin centre, (90, 90, 180, 3) each, and where both are above."""
    th, td, pd = bin_centres()
    wi, wo = std_coords(th[:, None, None], td[None, :, None], pd[None, None, :])
    return wi, wo, (wi[..., 2] > 0) & (wo[..., 2] > 0)


# -- file format ---------------------------------------------------------------------------
def test_file_layout_is_merls(ggx_table, ggx_file):
    """Header (90, 90, 180) int32, then channel-planar float64, index phi + 180 td + 16200 th,
    divided by the channel scale."""
    assert len(ggx_file) == FILE_BYTES == 34_992_012
    assert struct.unpack_from("<3i", ggx_file) == (90, 90, 180)
    c, i, j, k = 2, 17, 45, 99
    offset = 12 + 8 * (c * 1_458_000 + k + 180 * j + 16200 * i)
    (raw,) = struct.unpack_from("<d", ggx_file, offset)
    assert raw * (1.66 / 1500) == pytest.approx(float(ggx_table[c, i, j, k]), rel=1e-7)
    exact(SCALES, [1 / 1500, 1.15 / 1500, 1.66 / 1500])


def test_encode_parse_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    table = rng.lognormal(-2.0, 2.0, SHAPE).astype(np.float32)
    back = parse_merl(encode_merl(table))
    assert back.dtype == np.float32 and back.shape == SHAPE
    # float32 -> float64 / scale -> * scale -> float32 rounds back to the same float32
    # except when the float64 product lands on a rounding tie: allow one float32 ulp
    close(back, table, rtol=1.2e-7)
    save_merl(tmp_path / "x.binary", table)
    close(load_merl(tmp_path / "x.binary"), table, rtol=1.2e-7)


def test_negative_samples_mean_no_data_and_read_as_zero():
    table = np.full(SHAPE, 0.25, dtype=np.float32)
    table[0, 3, 4, 5] = -1.0 / 1500  # the file value -1, MERL's marker
    table[2, 89, 89, :] = -1e-3
    back = parse_merl(encode_merl(table))
    assert back[0, 3, 4, 5] == 0.0 and (back[2, 89, 89] == 0.0).all()
    assert (back >= 0).all() and np.count_nonzero(back == 0) == 1 + 180


def _with_header(data: bytes, dims: tuple[int, int, int]) -> bytes:
    return struct.pack("<3i", *dims) + data[12:]


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: _with_header(d, (90, 90, 360)),
         "MERL: bad header: expected 90 90 180, got 90 90 360"),
        (lambda d: _with_header(d, (180, 90, 90)),
         "MERL: bad header: expected 90 90 180, got 180 90 90"),
        (lambda d: d[::-1], "MERL: bad header"),
        (lambda d: d[:1234], "MERL: truncated: 1,234 bytes, expected 34,992,012"),
        (lambda d: d[:5], "MERL: truncated: 5 bytes, expected 34,992,012"),
        (lambda d: d[:-8], "MERL: truncated: 34,992,004 bytes, expected 34,992,012"),
        (lambda d: d + b"\0", "MERL: trailing data: 34,992,013 bytes, expected 34,992,012"),
        (lambda d: d[:100] + struct.pack("<d", float("nan")) + d[108:],
         "MERL: non-finite sample nan at (channel, theta_h, theta_d, phi_d) = (0, 0, 0, 11)"),
        (lambda d: d[:-8] + struct.pack("<d", float("-inf")), "MERL: non-finite sample -inf"),
        (lambda d: d[:-8] + struct.pack("<d", 1e300), "MERL: sample too large for float32"),
    ],
)
def test_malformed_files_name_the_file_and_the_problem(ggx_file, tmp_path, mutate, message):
    path = tmp_path / "bad.binary"
    path.write_bytes(mutate(ggx_file))
    with pytest.raises(BRDFError) as info:
        load_merl(path)
    assert str(info.value).startswith(f"{path}: {message}")
    assert info.value.source == str(path) and isinstance(info.value, InputError)


def test_garbage_and_wrong_types():
    rng = np.random.default_rng(3)
    for n in (0, 11, 12, 4096, FILE_BYTES):
        with pytest.raises(BRDFError, match=r"^MERL: (truncated|bad header)"):
            parse_merl(rng.bytes(n))
    with pytest.raises(BRDFError, match=r"^MERL: expected bytes, got str"):
        parse_merl("not bytes")  # type: ignore[arg-type]


def test_oversize_files_are_refused_before_reading(tmp_path, monkeypatch):
    path = tmp_path / "huge.binary"
    with path.open("wb") as f:
        f.truncate(64 * 2**20 + 1)  # sparse: nothing is written
    monkeypatch.setattr(Path, "open", lambda *a, **k: pytest.fail("the file was opened"))
    with pytest.raises(BRDFError, match="MERL: file too large: 67,108,865 bytes"):
        load_merl(path)


def test_missing_file_names_it(tmp_path):
    with pytest.raises(BRDFError, match=r"nope\.binary: MERL: cannot read file"):
        load_merl(tmp_path / "nope.binary")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(length=st.integers(0, 4096), header=st.binary(min_size=12, max_size=12))
def test_fuzzed_prefixes_raise_only_brdf_error(ggx_file, length, header):
    """A truncated file with any header: always BRDFError, never anything else."""
    with pytest.raises(BRDFError, match=r"^MERL: (truncated|bad header)"):
        parse_merl((header + ggx_file[12:])[:length])


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow,
          HealthCheck.function_scoped_fixture])
@given(header=st.binary(min_size=12, max_size=12) | st.sampled_from([
    struct.pack("<3i", 90, 90, 180), struct.pack("<3i", 90, 90, -180),
    struct.pack("<3i", 2**31 - 1, 0, 0)]), offset=st.integers(12, FILE_BYTES - 1),
    byte=st.integers(0, 255))
def test_fuzzed_headers_and_bytes_parse_or_raise_brdf_error(ggx_file, header, offset, byte):
    data = bytearray(ggx_file)
    data[:12] = header
    data[offset] = byte  # may make a NaN, an inf, a huge or a negative sample
    try:
        table = parse_merl(bytes(data))
    except BRDFError as exc:
        assert str(exc).startswith("MERL: ")
    else:
        assert header == struct.pack("<3i", 90, 90, 180)
        assert table.shape == SHAPE and np.isfinite(table).all() and (table >= 0).all()


# -- coordinates ---------------------------------------------------------------------------
def test_half_diff_closed_forms_and_inverse():
    rng = np.random.default_rng(4)
    wi, wo = upper(rng, 5000), upper(rng, 5000)
    th, td, pd = half_diff(wi, wo)
    h = unit(wi + wo)
    close(np.cos(th), h[:, 2], rtol=1e-12, atol=1e-12)  # theta_h: angle(h, n)
    close(np.cos(td), np.sum(wi * h, axis=1), rtol=1e-12, atol=1e-12)  # theta_d: angle(wi, h)
    phi_h = np.arctan2(h[:, 1], h[:, 0])
    wi2, wo2 = std_coords(th, td, pd, phi_h)
    close(wi2, wi, rtol=0, atol=1e-12)
    close(wo2, wo, rtol=0, atol=1e-12)
    # reciprocity: swapping w_i and w_o turns phi_d by pi
    _, td_r, pd_r = half_diff(wo, wi)
    close(td_r, td, rtol=0, atol=1e-12)
    close(np.cos(pd_r - pd), -np.ones(len(pd)), rtol=0, atol=1e-9)


def test_normal_incidence_mirror_pair():
    """h on the normal: theta_h = 0, theta_d = the incidence angle."""
    t = 0.4
    th, td, _ = half_diff(np.array([np.sin(t), 0, np.cos(t)]), np.array([-np.sin(t), 0, np.cos(t)]))
    assert th == pytest.approx(0.0, abs=1e-12) and td == pytest.approx(t, rel=1e-12)


def test_fast_float32_coordinates_match_float64():
    rng = np.random.default_rng(9)
    wi, wo = upper(rng, 100_000), upper(rng, 100_000)
    wo[:1000] = wi[:1000] * [-1, -1, 1]  # mirror pairs: theta_h = 0
    wo[1000:2000] = unit(wi[1000:2000] * [1, 1, -1] + 1e-3)  # near grazing theta_d
    fast, ref = _fast_coords(wi, wo), index_coords(wi, wo)
    for axis in (0, 1):  # in bins, where the lookup uses them: clamped to the centres
        # (below the first centre, float32 arccos is off by up to 0.006 bin; clamped away)
        close(np.clip(fast[axis], 0, 89), np.clip(ref[axis], 0, 89), rtol=0, atol=1e-3)
    # phi_d: compare on the circle of 180 bins. It is ill-defined where theta_d ~ 0, and
    # arbitrary where theta_h = 0 (an isotropic BRDF does not depend on it there)
    dphi = np.angle(np.exp(2j * np.pi * (fast[2] - ref[2]) / 180)) * 180 / (2 * np.pi)
    well_defined = (ref[1] > 0.5) & (ref[0] > -0.499)
    assert well_defined.sum() > 95_000
    assert np.abs(dphi[well_defined]).max() < 2e-3


def test_bin_centres_follow_merls_index_convention():
    th, td, pd = bin_centres()
    exact(np.floor(np.sqrt(th / (np.pi / 2)) * 90), np.arange(90))
    exact(np.floor(td / (np.pi / 2) * 90), np.arange(90))
    exact(np.floor(pd / np.pi * 180), np.arange(180))


# -- the material --------------------------------------------------------------------------
def test_tabulate_then_lookup_at_bin_centres_is_the_brdf(ggx_table):
    wi, wo, valid = centre_pairs()
    analytic = METAL.brdf_cos(wi, wo)[valid] / wi[valid][:, 2:3]
    close(np.moveaxis(ggx_table, 0, -1)[valid], analytic, rtol=1e-6, atol=1e-7)  # float32
    for interpolation in ("nearest", "trilinear"):
        m = MeasuredBRDF(ggx_table, interpolation=interpolation)
        # trilinear: the float32 bin coordinates of a centre are off by up to 1e-3 bin,
        # which blends in that much of a neighbour (measured: 3e-5 relative at worst)
        close(m.lookup(wi, wo)[valid], analytic, rtol=2e-4, atol=1e-6)
        assert (m.lookup(wi, wo)[~valid] == 0).all()
    close(tabulate(METAL.brdf_cos), ggx_table, rtol=0, atol=0)


def test_lookup_matches_ggx_between_centres(measured):
    """Trilinear between centres: random pairs within 0.2% of GGX (L1 over all pairs)."""
    rng = np.random.default_rng(5)
    wi, wo = upper(rng, 200_000), upper(rng, 200_000)
    ref = METAL.glossy_parts(wi, wo) @ METAL.lobe_colours
    got = measured.glossy_parts(wi, wo)
    assert np.isfinite(got).all()
    assert np.abs(got - ref).sum() / np.abs(ref).sum() < 2e-3
    # the same BRDF in every channel, because GGX metal with F0 = 1 is white
    close(got[:, 0], got[:, 2], rtol=0, atol=0)


def test_glossy_parts_contract(measured):
    rng = np.random.default_rng(6)
    wi = upper(rng, 6).reshape(2, 1, 3, 3)
    wo = upper(rng, 4).reshape(1, 4, 1, 3)
    f = measured.glossy_parts(wi, wo)
    assert f.shape == (2, 4, 3, 3) and f.dtype == np.float64
    # the cosine is applied in float32, like the table
    close(f, measured.lookup(wi, wo) * wi[..., 2:3], rtol=2e-7)
    below = wi.copy()
    below[..., 2] *= -1
    assert (measured.glossy_parts(below, wo) == 0).all()
    assert (measured.glossy_parts(wo, below) == 0).all()
    assert (measured.glossy_parts(wi, -wi) == 0).all()  # h undefined, and below anyway
    assert measured.glossy_parts(wi[0, 0, 0], wo[0, 0, 0]).shape == (3,)
    assert measured.glossy_parts(np.zeros((0, 3)), np.zeros((0, 3))).shape == (0, 3)
    # reciprocity and isotropy of the lookup itself
    a, b = upper(rng, 1000), upper(rng, 1000)
    close(measured.lookup(a, b), measured.lookup(b, a), rtol=1e-5, atol=1e-7)
    c, s = np.cos(1.1), np.sin(1.1)
    rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    close(measured.lookup(a @ rz.T, b @ rz.T), measured.lookup(a, b), rtol=1e-4, atol=1e-6)
    assert measured.albedo == (0.0, 0.0, 0.0)
    exact(measured.lobe_colours, np.eye(3))
    close(measured.brdf_cos(a, b), measured.glossy_parts(a, b), rtol=1e-15)


def test_key_hashes_the_content(ggx_table, measured):
    assert measured.key() == MeasuredBRDF(ggx_table.copy(), name="other").key()
    changed = ggx_table.copy()
    changed[1, 2, 3, 4] += 1e-3
    assert MeasuredBRDF(changed).key() != measured.key()
    nearest = MeasuredBRDF(ggx_table, interpolation="nearest")
    assert nearest.key() != measured.key()
    assert len(measured.key()["sha256"]) == 16


def test_table_is_held_once(measured, ggx_table):
    assert np.shares_memory(measured.table, measured._padded)
    exact(measured.table, ggx_table)
    assert measured.nbytes < 26 * 2**20  # (91, 91, 182, 4) float32: 24.1 MB
    with pytest.raises(ValueError, match="read-only"):
        measured.table[0, 0, 0, 0] = 1.0


@pytest.mark.parametrize(
    ("table", "message"),
    [
        (np.zeros((3, 90, 90, 90), np.float32), "table shape must be"),
        (np.full(SHAPE, -1.0, np.float32), "negative, NaN or infinite"),
        (np.full(SHAPE, np.nan, np.float32), "negative, NaN or infinite"),
    ],
)
def test_bad_tables_are_refused(table, message):
    with pytest.raises(BRDFError, match=message):
        MeasuredBRDF(table)
    if table.shape != SHAPE or not np.isfinite(table).all():
        with pytest.raises(BRDFError):
            encode_merl(table)


def test_from_file(tmp_path, ggx_table):
    save_merl(tmp_path / "gold-metallic-paint.binary", ggx_table)
    m = MeasuredBRDF.from_file(tmp_path / "gold-metallic-paint.binary")
    assert m.name == "gold-metallic-paint" and m.key() == MeasuredBRDF(ggx_table).key()


# -- a render: tabulated GGX against the analytic one ----------------------------------------
def visible_bunny_vertices(design: Design) -> np.ndarray:
    """Bunny vertices that face EYE and that the ray from EYE reaches first."""
    bunny = design.scene.objects[0]
    to_eye = EYE - bunny.vertices
    dist = np.linalg.norm(to_eye, axis=1)
    facing = np.sum(to_eye * bunny.normals, axis=1) > 0.05 * dist
    hit = design.caster.first_hit(np.broadcast_to(EYE, bunny.vertices.shape),
                                  -to_eye / dist[:, None])
    seen = np.abs(hit["tfar"] - dist) < 1e-3 * dist
    return np.flatnonzero(facing & seen)


@pytest.mark.parametrize(
    "interpolation", ["trilinear", pytest.param("nearest", marks=pytest.mark.slow)]
)
def test_tabulated_ggx_renders_like_ggx(glossy_transfer, cache, ggx_table, tmp_path,
                                        interpolation):
    """A MERL file made from GGX(0.3, metal) renders within 2% (mean relative, per vertex)
    of the analytic GGX, through the whole transfer. Measured: trilinear 0.07%, nearest 0.4%."""
    save_merl(tmp_path / "ggx.binary", ggx_table)
    measured = MeasuredBRDF.from_file(tmp_path / "ggx.binary", interpolation=interpolation)
    d_ref = Design(glossy_transfer.scene, transfer=glossy_transfer)
    d_merl = Design(default_scene(measured), cache=cache)  # visibility: a cache hit
    visible = visible_bunny_vertices(d_ref)
    assert len(visible) >= 800
    ids = np.random.default_rng(8).choice(visible, 800, replace=False)
    lights = np.random.default_rng(7).uniform(0, 1, (162, 3))
    d_ref.coefficients = lights
    d_merl.coefficients = lights
    ref, got = d_ref.radiance(EYE, ids), d_merl.radiance(EYE, ids)
    assert np.isfinite(got).all() and (ref > 0).all()
    rel = np.abs(got - ref).sum(axis=1) / ref.sum(axis=1)
    assert rel.mean() <= 0.02, f"mean relative error {rel.mean():.4f}"
