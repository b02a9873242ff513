"""The precompute's fast paths give the values of the plain ones (issue 13, item 3).

Each fast path against what it replaced, on small inputs: clamped_cosine against
np.interp of its table, the bounce rows against a dense sum of their records, the
sparse blocked part against the dense product, the Morton-ordered bounce products against
the products in vertex order, and the reduceat glossy sums against np.add.at.
"""

from __future__ import annotations

from dataclasses import replace
from unittest import mock

import numpy as np
import scipy.sparse as sp

from envpaint.materials import tables
from envpaint.materials.analytic import Phong, Ward
from envpaint.materials.brdf import GGX
from envpaint.materials.plastic import RoughPlastic
from envpaint.materials.tables import clamped_cosine, clamped_cosine_table
from envpaint.maths.srbf import SRBFBasis
from envpaint.precompute import diffuse, kernels
from envpaint.precompute.bounce import interreflect, vertex_albedo
from envpaint.precompute.bounce_rows import bounce_rows
from tests.test_precompute import small_scene
from tests.tolerance import close, exact


def test_clamped_cosine_is_np_interp_of_its_table_bit_for_bit():
    sharpness = SRBFBasis.icosahedral(42).sharpness
    table = clamped_cosine_table(sharpness)
    grid = np.linspace(-1, 1, len(table))
    rng = np.random.default_rng(5)
    mu = np.concatenate([rng.uniform(-1, 1, 50_000), np.linspace(-1.2, 1.2, 20_001), grid,
                         np.nextafter(grid, 2), np.nextafter(grid, -2),
                         (grid[:, None] - np.ldexp(1.0, -np.arange(40, 56))).ravel(),
                         [-1.0, -0.0, 0.0, 1.0, -1.5, 1.5, -np.inf, np.inf, 1e-300, -1e-300]])
    exact(clamped_cosine(sharpness, mu), np.interp(mu, grid, table))
    got = clamped_cosine(sharpness, mu.reshape(2, -1))  # any shape
    exact(got, np.interp(mu, grid, table).reshape(2, -1))


def test_clamped_cosine_keeps_np_interp_dtypes_and_nan():
    sharpness = SRBFBasis.icosahedral(42).sharpness
    table = clamped_cosine_table(sharpness)
    grid = np.linspace(-1, 1, len(table))
    single = np.linspace(-1.1, 1.1, 4001, dtype=np.float32)
    got = clamped_cosine(sharpness, single)
    assert got.dtype == np.interp(single, grid, table).dtype == np.float64
    exact(got, np.interp(single, grid, table))
    with_nan = clamped_cosine(sharpness, np.array([0.5, np.nan, -np.nan, 1.0]))
    assert np.isnan(with_nan).tolist() == [False, True, True, False]
    scalar = clamped_cosine(sharpness, 0.25)
    assert np.ndim(scalar) == 0 and scalar == np.interp(0.25, grid, table)


def test_bounce_rows_sum_every_record_into_its_corners():
    rng = np.random.default_rng(3)
    n, m, r = 40, 6, 500
    faces = rng.integers(0, n, (30, 3))
    face = rng.integers(0, len(faces), r).astype(np.int32)
    u, v = (rng.random(r).astype(np.float32) * 0.5 for _ in range(2))
    front, cos = rng.random(r) > 0.2, rng.random(r).astype(np.float32)
    rows = np.sort(rng.integers(0, m, r))
    dense = np.zeros((m, n))
    weights = np.stack([1 - u - v, u, v], 1) * (cos * front)[:, None]
    np.add.at(dense, (np.repeat(rows, 3), faces[face].ravel()), weights.ravel())
    got = bounce_rows(faces, face, u, v, front, cos, rows, m, n)
    pairs = np.unique(np.repeat(rows, 3) * n + faces[face].ravel())
    assert got.has_canonical_format and got.nnz == len(pairs)  # one entry per pair
    close(got.toarray(), dense, rtol=1e-6, atol=1e-6)


def test_sparse_blocked_part_equals_the_dense_product():
    scene, basis = small_scene(), SRBFBasis.icosahedral(42)
    with mock.patch.object(diffuse, "SPARSE", 0.0):
        dense = diffuse.visibility_and_transfer(scene, basis, samples=64, chunk=100)
    with mock.patch.object(diffuse, "SPARSE", 1.0):
        sparse = diffuse.visibility_and_transfer(scene, basis, samples=64, chunk=100)
    exact(sparse[1], dense[1])
    close(sparse[0], dense[0], rtol=0, atol=1e-6 * dense[0].max())


def test_morton_ordered_bounces_are_the_same_bits():
    scene, basis = small_scene(), SRBFBasis.icosahedral(42)
    d, _, _, s = diffuse.transfer_hits_and_bounce(scene, basis, samples=64)
    assert s is not None
    albedo = vertex_albedo(scene)
    albedo[: len(scene.objects[0].vertices), 0] *= 0.5  # coloured: one chain per channel
    for rho in (vertex_albedo(scene), albedo):
        plain = interreflect(d, sp.csr_matrix(s), rho, 3)
        exact(interreflect(d, sp.csr_matrix(s), rho, 3, points=scene.vertices), plain)


def test_glossy_table_sums_are_those_of_np_add_at():
    """Also the BRDF fed arrays stored by coordinate: the same bits for every kind."""
    wide = 4.0  # wider lobes than 42 lights have: smaller tables for the other kinds
    for material, sharpness in ((GGX(alpha=0.3, kind="metal"), SRBFBasis.icosahedral(42).sharpness),
                                (GGX(alpha=0.5), wide), (Phong(exponent=40.0), wide),
                                (Ward(alpha=0.2), wide), (RoughPlastic(alpha=0.4), wide)):
        want = _table_by_add_at(material, sharpness)
        exact(tables.build_glossy_table(material, sharpness, chunk=16).values, want)
        # on one thread, as the precompute builds it beside its rays
        exact(tables.build_glossy_table(material, sharpness, chunk=16, threads=1).values, want)


def _table_by_add_at(material, sharpness):
    """build_glossy_table's sums written with np.add.at, as before the reduceat."""
    n_o, n_xi, n_phi, theta_max = tables.table_shape(sharpness, material.angular_width())
    pts, w = tables._cap_quadrature(sharpness, 24, 48)
    t_o = np.linspace(0.0, np.pi / 2, n_o)
    wo = np.stack([np.sin(t_o), np.zeros(n_o), np.cos(t_o)], axis=1)
    t_x, d_p = np.meshgrid(np.linspace(0, theta_max, n_xi), np.linspace(0, np.pi, n_phi),
                           indexing="ij")
    axes = np.stack([np.sin(t_x) * np.cos(d_p), np.sin(t_x) * np.sin(d_p), np.cos(t_x)], -1)
    axes = axes.reshape(-1, 3)
    c = len(material.lobe_colours)
    out = np.zeros((len(axes), n_o, c))
    wi = np.einsum("mij,kj->mki", tables._frame_to(axes), pts)
    mi, ki = np.nonzero(wi[..., 2] > 0)
    f = material.glossy_parts(wi[mi, ki][None], wo[:, None, :])
    np.add.at(out, mi, np.moveaxis(f * w[ki][None, :, None], 1, 0))
    grid = out.reshape(n_xi, n_phi, n_o, c).transpose(3, 2, 0, 1)
    return np.ascontiguousarray(grid, dtype=np.float32)


def test_objects_that_share_a_material_share_its_table():
    from envpaint.precompute import pipeline
    from envpaint.scene import Scene

    box, ground = small_scene().objects
    metal = GGX(alpha=0.4, kind="metal")
    scene = Scene((replace(box, material=metal), replace(ground, material=GGX(alpha=0.4,
                                                                              kind="metal"))))
    basis = SRBFBasis.icosahedral(42)
    built = []

    def counted(material, sharpness, **options):
        built.append(material)
        return tables.build_glossy_table(material, sharpness, **options)

    with mock.patch.object(pipeline, "build_glossy_table", counted):
        transfer = pipeline.precompute(scene, basis, samples=16, bounces=0)
    assert len(built) == 1  # equal materials (by Material.key) built once
    first, second = transfer.tables
    exact(second.values, first.values)
    exact(first.values, tables.build_glossy_table(metal, basis.sharpness).values)


def test_unoccluded_once_per_run_of_equal_normals_is_the_full_product():
    basis = SRBFBasis.icosahedral(162)
    rng = np.random.default_rng(7)
    tilted = rng.normal(size=(50, 3))
    tilted /= np.linalg.norm(tilted, axis=1, keepdims=True)
    up = np.tile([0.0, 1.0, 0.0], (300, 1))  # a flat ground's normals, in runs
    for normals in (np.concatenate([tilted[:20], up, tilted[20:], up[:7]]), tilted):
        full = clamped_cosine(basis.sharpness, normals @ basis.centres.T)
        exact(diffuse.unoccluded(basis, normals), full)


def test_indexed_bvh_gives_the_hits_of_a_triangle_soup():
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    from envpaint.precompute.raycast import RayCaster

    scene = small_scene()
    soup = rtcore_scene.EmbreeScene()
    TriangleMesh(soup, np.ascontiguousarray(scene.vertices[scene.faces], dtype=np.float32))
    rng = np.random.default_rng(11)
    origins = (scene.vertices[rng.integers(0, scene.n_vertices, 20_000)]
               + 1e-3 * rng.normal(size=(20_000, 3))).astype(np.float32)
    directions = rng.normal(size=(20_000, 3))
    directions = (directions / np.linalg.norm(directions, axis=1, keepdims=True)).astype(np.float32)
    got = RayCaster(scene.vertices, scene.faces, threads=1).first_hit(origins, directions)
    want = soup.run(origins, directions, output=True)
    assert 0.2 < np.mean(got["primID"] >= 0) < 0.8
    for key in ("primID", "u", "v", "tfar", "Ng"):
        exact(got[key], want[key])


def test_bounces_skip_the_columns_of_vertices_that_reflect_nothing():
    scene, basis = small_scene(), SRBFBasis.icosahedral(42)
    d, _, _, s = diffuse.transfer_hits_and_bounce(scene, basis, samples=64)
    assert s is not None
    albedo = vertex_albedo(scene)
    albedo[: len(scene.objects[0].vertices)] = 0.0  # a metal box on the Lambert ground
    rho = (albedo[:, 0] / np.pi).astype(np.float32)[:, None]
    total, term = d.copy(), d
    for _ in range(3):  # the plain products, every entry of S
        term = sp.csr_matrix(s) @ (rho * term)
        total += term
    assert np.isin(s.indices, np.arange(len(scene.objects[0].vertices))).mean() > 0.2
    exact(interreflect(d, sp.csr_matrix(s), albedo, 3), total)
    exact(interreflect(d, sp.csr_matrix(s), albedo, 3, points=scene.vertices), total)


def test_one_blas_thread_in_the_ray_loop_is_within_float32_rounding():
    """The chunks' products on one BLAS thread (OpenBLAS splits a product among its threads
    differently): the same bits, hits and S, and D within 1e-6 of its largest value."""
    from contextlib import nullcontext

    scene, basis = small_scene(), SRBFBasis.icosahedral(162)
    d, bits, hits, s = diffuse.transfer_hits_and_bounce(scene, basis, samples=256, chunk=256)
    with mock.patch.object(diffuse, "single_threaded", nullcontext):
        d2, bits2, hits2, s2 = diffuse.transfer_hits_and_bounce(scene, basis, samples=256,
                                                                chunk=256)
    assert hits is not None and hits2 is not None and s is not None and s2 is not None
    exact(bits, bits2)
    exact(hits.face, hits2.face)
    exact(hits.uv, hits2.uv)
    exact(s.toarray(), s2.toarray())
    close(d, d2, rtol=0, atol=1e-6 * d2.max())


def test_compiled_bounce_rows_are_those_of_the_csc_round_trip_bit_for_bit():
    rng = np.random.default_rng(8)
    n, m, r = 60, 7, 900  # many repeats: ~40 records per corner
    faces = rng.integers(0, n, (40, 3)).astype(np.int32)
    face = rng.integers(0, len(faces), r).astype(np.int32)
    u, v = (rng.random(r).astype(np.float32) * 0.5 for _ in range(2))
    front, cos = rng.random(r) > 0.2, rng.random(r).astype(np.float32)
    rows = np.sort(rng.integers(0, m, r))
    want = bounce_rows(faces, face, u, v, front, cos, rows, m, n)
    indptr, columns, values = kernels.bounce_rows_csr(
        faces, face, u, v, front, cos, np.bincount(rows, minlength=m).astype(np.int64), n)
    exact(indptr, want.indptr)
    exact(columns, want.indices)
    exact(values, want.data)


def test_compiled_clamped_cosine_is_np_interp_bit_for_bit():
    sharpness = SRBFBasis.icosahedral(42).sharpness
    table = clamped_cosine_table(sharpness)
    grid = np.linspace(-1, 1, len(table))
    rng = np.random.default_rng(6)
    mu = np.concatenate([rng.uniform(-1, 1, 20_000), grid, np.nextafter(grid, 2),
                         np.nextafter(grid, -2),
                         (grid[:, None] - np.ldexp(1.0, -np.arange(40, 56))).ravel(),
                         [-1.0, -0.0, 0.0, 1.0, -1.5, 1.5, np.inf, -np.inf]])
    got = kernels.interpolate(np.stack([mu, -mu]), *tables.cosine_segments(sharpness))
    exact(got, np.interp(np.stack([mu, -mu]), grid, table))
    assert np.isnan(kernels.interpolate(np.full((1, 2), np.nan),
                                        *tables.cosine_segments(sharpness))).all()


def test_compiled_ray_arrays_and_bits_are_the_numpy_ones():
    rng = np.random.default_rng(2)
    cos = rng.normal(size=(50, 64)).astype(np.float32)
    lifted, dirs = rng.random((50, 3), np.float32), rng.random((64, 3), np.float32)
    flat, origins, directions = kernels.ray_arrays(cos, lifted, dirs)
    exact(flat, np.flatnonzero(cos > 0))
    exact(origins[:, :3], np.repeat(lifted, np.count_nonzero(cos > 0, axis=1), axis=0))
    exact(directions[:, :3], dirs[flat % 64])
    hit = rng.random(len(flat)) > 0.6
    records, per_row, bits = kernels.blocked_records(flat, hit, 64, 50)
    blocked = np.zeros(cos.size, bool)
    blocked[flat[hit]] = True
    exact(records, np.flatnonzero(hit))
    exact(per_row, blocked.reshape(50, 64).sum(axis=1))
    exact(bits, np.packbits(blocked.reshape(50, 64), axis=1))


def test_precompute_is_the_same_bits_when_run_twice():
    """Two ray threads and two product threads: nothing depends on their scheduling."""
    scene, basis = small_scene(), SRBFBasis.icosahedral(42)
    runs = [diffuse.transfer_hits_and_bounce(scene, basis, samples=64, chunk=64, threads=2)
            for _ in range(2)]
    exact(runs[0][0], runs[1][0])
    exact(runs[0][1], runs[1][1])
    s = [sp.csr_matrix(r[3]) for r in runs]
    exact(s[0].toarray(), s[1].toarray())
    albedo = vertex_albedo(scene)
    exact(interreflect(runs[0][0], s[0], albedo, 3, threads=2, points=scene.vertices),
          interreflect(runs[1][0], s[1], albedo, 3, threads=2, points=scene.vertices))


def test_kernels_compile_without_a_writable_cache():
    """numba raises at decoration when no cache directory is writable; compiled() then
    compiles in memory."""
    from numba.core import caching

    def doubled(x):
        return 2 * x

    with mock.patch.object(caching.CacheImpl, "_locator_classes", []):
        kernel = kernels.compiled(doubled)
    assert kernel(np.arange(3)).tolist() == [0, 2, 4]
