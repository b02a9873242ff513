"""Everything a scene needs before painting: D with visibility (and its bounces) and the
glossy tables, cached."""

from __future__ import annotations

import hashlib
import json
import logging
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from envpaint.cores import default_threads
from envpaint.materials.brdf import Material
from envpaint.materials.tables import GlossyTable, build_glossy_table, table_shape
from envpaint.maths.sphere import fibonacci_sphere
from envpaint.maths.srbf import SRBFBasis
from envpaint.precompute.bounce import bounce_matrix, interreflect, vertex_albedo
from envpaint.precompute.cache import ArrayCache, cache_key
from envpaint.precompute.diffuse import RAY_OFFSET, Hits, transfer_hits_and_bounce
from envpaint.precompute.progress import Progress
from envpaint.scene import Scene
from envpaint.transfer import SceneTransfer

log = logging.getLogger(__name__)

#: bump when the meaning of a cached array changes
TRANSFER_VERSION = 4
#: interreflected bounces by default (docs/solver.md: three bring the Lambert bunny on its
#: ground within 1 % of Mitsuba's path tracer at the p90; two leave 4 %)
DEFAULT_BOUNCES = 3


TRANSFER_PARTS = ("", "-vis", "-hitface", "-hituv")
"""The cached arrays of a direct transfer, by the suffix of their key: D, blocked, hits."""


def transfer_key(scene: Scene, basis: SRBFBasis, samples: int) -> str:
    """The cache key of the direct transfer (D, its blocked bits and hits: '-vis', '-hit*')."""
    return cache_key("diffuse", v=TRANSFER_VERSION, geometry=scene.geometry_hash,
                     centres=basis.centres.round(12).tolist(), sharpness=basis.sharpness,
                     samples=samples, offset=RAY_OFFSET)


def precompute(scene: Scene, basis: SRBFBasis, *, samples: int = 256,
               cache: ArrayCache | None = None, progress: Progress | None = None,
               threads: int | None = None, bounces: int = DEFAULT_BOUNCES) -> SceneTransfer:
    """The scene's transfer; loaded from ``cache`` when the same geometry was seen before.

    ``bounces``: interreflected bounces of diffuse light (precompute/bounce.py); 0 is the
    paper's direct transfer. ``progress(done, total)`` counts vertices: ``(0, total)``
    before the first ray, then after each chunk; a cache hit is one ``(total, total)``
    (envpaint.precompute.progress).
    """
    key = transfer_key(scene, basis, samples)
    # the glossy tables (a fixed cost per material, built once for objects that share one)
    # build beside the rays when threads allow
    pool = ThreadPoolExecutor(1) if (threads or default_threads()) > 1 else None
    materials, which = unique_materials(scene)
    tables_of = [(m, basis.sharpness, cache) for m in materials]
    pending = [pool.submit(object_tables, *a) for a in tables_of] if pool else []
    loaded = cached_direct(scene, basis, samples, key, cache)
    if loaded is None:
        if progress is not None:
            progress(0, scene.n_vertices)
        diffuse, blocked, found, s = transfer_hits_and_bounce(
            scene, basis, samples=samples, progress=progress, threads=threads,
            bounce=bounces > 0)
        assert found is not None
        hits = found
        if cache:
            arrays: tuple[NDArray, ...] = (diffuse, blocked, hits.face, hits.uv)
            for part, array in zip(TRANSFER_PARTS, arrays, strict=True):
                cache.put(key + part, array)
    else:
        diffuse, blocked, hits = loaded
        s = None
        if progress is not None:
            progress(scene.n_vertices, scene.n_vertices)
    if bounces > 0:
        diffuse = bounced(scene, samples, diffuse, blocked, hits, bounces, key, cache, s)
    if pool is None:
        built = [object_tables(*a) for a in tables_of]
    else:
        built = [p.result() for p in pending]
        pool.shutdown()
    tables = [built[i] for i in which]
    return SceneTransfer(scene, basis, diffuse, tables, blocked=blocked, samples=samples,
                         hits=hits if bounces > 0 else None)


def cached_direct(scene: Scene, basis: SRBFBasis, samples: int, key: str,
                  cache: ArrayCache | None) -> tuple[NDArray, NDArray, Hits] | None:
    """D, its blocked bits and hits from the cache, or None when any is missing or stale."""
    if cache is None:
        return None
    d, bits, face, uv = (cache.get(key + part) for part in TRANSFER_PARTS)
    if d is None or bits is None or face is None or uv is None:
        return None
    if d.shape != (scene.n_vertices, basis.size) or len(bits) != scene.n_vertices:
        return None
    counts = np.unpackbits(bits, axis=1, count=2 * samples).sum(axis=1, dtype=np.int64)
    if len(face) != len(uv) or len(face) != counts.sum():
        return None
    return d, bits, Hits(face, uv, np.concatenate([[0], np.cumsum(counts)]))


def bounced(scene: Scene, samples: int, direct: NDArray[np.float32],
            blocked: NDArray[np.uint8], hits: Hits, bounces: int, key: str,
            cache: ArrayCache | None, s: sp.csr_matrix | None = None) -> NDArray[np.float32]:
    """D_0 + ... + D_B, cached by the direct transfer's key, the albedos and B; ``s`` is
    the bounce matrix when the ray loop built it (else it is built from the hits)."""
    albedo = vertex_albedo(scene)
    digest = hashlib.sha256(np.ascontiguousarray(albedo).tobytes()).hexdigest()
    bounce_key = cache_key("bounced", direct=key, albedo=digest, bounces=bounces)
    stored = cache.get(bounce_key) if cache else None
    if stored is not None and stored.shape[:2] == direct.shape:
        return stored
    if s is None:
        s = bounce_matrix(scene, blocked, hits, fibonacci_sphere(2 * samples))
    out = interreflect(direct, s, albedo, bounces, points=scene.vertices)
    if cache:
        cache.put(bounce_key, out)
    return out


def unique_materials(scene: Scene) -> tuple[list[Material], list[int]]:
    """The scene's materials once each, by what their tables depend on (Material.key, as
    the tables' cache keys), and each object's index among them."""
    index: dict[str, int] = {}
    materials: list[Material] = []
    which = []
    for o in scene.objects:
        key = json.dumps(o.material.key(), sort_keys=True, default=str)
        if key not in index:
            index[key] = len(materials)
            materials.append(o.material)
        which.append(index[key])
    return materials, which


def object_tables(material: Material, sharpness: float, cache: ArrayCache | None
                  ) -> GlossyTable | list[GlossyTable] | None:
    """The glossy table of a material, or one per roughness level for a textured one."""
    levels = material.levels()
    if levels is None:
        return glossy_table(material, sharpness, cache)
    tables = [glossy_table(m, sharpness, cache) for m in levels[0]]
    return [t for t in tables if t is not None]


def glossy_table(material: Material, sharpness: float, cache: ArrayCache | None
                 ) -> GlossyTable | None:
    if not material.glossy:
        return None
    n_o, n_xi, n_phi, theta_max = table_shape(sharpness, material.angular_width())
    key = cache_key("glossy", v=TRANSFER_VERSION, material=material.key(), sharpness=sharpness,
                    shape=[n_o, n_xi, n_phi])
    stored = cache.get(key) if cache else None
    if stored is not None and stored.shape == (len(material.lobe_colours), n_o, n_xi, n_phi):
        return GlossyTable(theta_max, stored)
    table = build_glossy_table(material, sharpness, threads=1)  # beside the rays
    if cache:
        cache.put(key, table.values)
    return table
