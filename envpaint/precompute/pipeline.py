"""Everything a scene needs before painting: D with visibility and the glossy tables, cached."""

from __future__ import annotations

import logging

from envpaint.materials.brdf import Material
from envpaint.materials.tables import GlossyTable, build_glossy_table, table_shape
from envpaint.maths.srbf import SRBFBasis
from envpaint.precompute.cache import ArrayCache, cache_key
from envpaint.precompute.diffuse import RAY_OFFSET, visibility_and_transfer
from envpaint.precompute.progress import Progress
from envpaint.scene import Scene
from envpaint.transfer import SceneTransfer

log = logging.getLogger(__name__)

#: bump when the meaning of a cached array changes
TRANSFER_VERSION = 3


def precompute(scene: Scene, basis: SRBFBasis, *, samples: int = 256,
               cache: ArrayCache | None = None, progress: Progress | None = None,
               threads: int | None = None) -> SceneTransfer:
    """The scene's transfer; loaded from ``cache`` when the same geometry was seen before.

    ``progress(done, total)`` counts vertices: ``(0, total)`` before the first ray, then
    after each chunk; a cache hit is one ``(total, total)`` (envpaint.precompute.progress).
    """
    key = cache_key("diffuse", v=TRANSFER_VERSION, geometry=scene.geometry_hash,
                    centres=basis.centres.round(12).tolist(), sharpness=basis.sharpness,
                    samples=samples, offset=RAY_OFFSET)
    diffuse = cache.get(key) if cache else None
    blocked = cache.get(key + "-vis") if cache else None
    if (diffuse is None or blocked is None or diffuse.shape != (scene.n_vertices, basis.size)
            or len(blocked) != scene.n_vertices):
        if progress is not None:
            progress(0, scene.n_vertices)
        diffuse, blocked = visibility_and_transfer(scene, basis, samples=samples,
                                                   progress=progress, threads=threads)
        if cache:
            cache.put(key, diffuse)
            cache.put(key + "-vis", blocked)
    elif progress is not None:
        progress(scene.n_vertices, scene.n_vertices)
    tables = [object_tables(o.material, basis.sharpness, cache) for o in scene.objects]
    return SceneTransfer(scene, basis, diffuse, tables, blocked=blocked, samples=samples)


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
    table = build_glossy_table(material, sharpness)
    if cache:
        cache.put(key, table.values)
    return table
