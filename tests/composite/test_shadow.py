"""The ground's transfer with the object (the precompute) and without it (the ground alone)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from envpaint.composite.shadow import (
    ground_alone,
    ground_transfer,
    shadow_ratio,
    unoccluded_transfer,
)
from envpaint.errors import InputError
from envpaint.materials.brdf import GGX
from envpaint.precompute.diffuse import visibility_and_transfer
from envpaint.scene import Scene
from envpaint.transfer import SceneTransfer
from tests.composite.conftest import key_lights
from tests.tolerance import close, exact


@pytest.fixture(scope="module")
def ground(lambert_transfer):
    return ground_transfer(lambert_transfer)


def test_ground_alone_closed_form_is_its_precompute(lambert_transfer):
    scene = lambert_transfer.scene
    k = next(i for i, o in enumerate(scene.objects) if o.ground)
    alone = Scene((scene.objects[k],))
    precomputed, blocked = visibility_and_transfer(alone, lambert_transfer.basis, samples=256)
    assert not np.unpackbits(blocked).any()  # nothing is above a lone plane
    closed = unoccluded_transfer(lambert_transfer.basis, scene.objects[k].normals)
    assert np.array_equal(closed, precomputed)
    assert np.array_equal(ground_alone(lambert_transfer, [k]), closed)


def test_unshadowed_vertices_already_have_the_unoccluded_transfer(lambert_transfer, ground):
    """The mask that sets with = without where nothing is blocked changes no number."""
    clear = ~ground.shadowed
    assert 0 < clear.sum() < len(clear)
    raw = lambert_transfer.diffuse[ground.ids[clear]]
    assert np.array_equal(raw, ground.without_object[clear])
    shadowed = lambert_transfer.diffuse[ground.ids[ground.shadowed]]
    assert (shadowed.sum(axis=1) < ground.without_object[ground.shadowed].sum(axis=1)).all()


def test_radiance_with_and_without(lambert_transfer, ground):
    lights = key_lights(lambert_transfer.basis)
    with_object, without = ground.radiance(lights)
    eye = np.array([0.0, 1.2, 3.2])
    engine = lambert_transfer.radiance(lights, eye, ground.ids)
    close(with_object, engine, rtol=1e-12, atol=1e-15)
    # the object takes light away (its shadow) and, with interreflection, bounces some back
    # onto the ground next to it: with exceeds without there (measured: at most 1.22, by
    # the bunny's key-lit flank), never by more than the object could send
    ratio = with_object / without
    assert 1 + 1e-3 < ratio.max() < 1.5
    clear = ~ground.shadowed
    assert np.array_equal(with_object[clear], without[clear])
    # the bunny's own shadow is deep under the key: some vertex loses most of its light
    assert (with_object / without).min() < 0.3


def test_shadow_ratio_rules():
    with_object = np.array([[0.5, 0.0, 2.0], [0.0, 1.0, 3.0]])
    without = np.array([[1.0, 0.0, 1.0], [2.0, -1.0, 3.0]])
    # above 1 is kept (the object's bounce can brighten the ground), below 0 clipped
    exact(shadow_ratio(with_object, without), [[0.5, 1.0, 2.0], [0.0, 1.0, 1.0]])
    x = np.array([[0.123456789, 7.0, 1e-30]])
    assert np.array_equal(shadow_ratio(x, x), np.ones_like(x))  # exactly 1


def test_a_ground_that_is_not_flat_is_precomputed_alone(lambert_transfer):
    scene = lambert_transfer.scene
    k = next(i for i, o in enumerate(scene.objects) if o.ground)
    g = scene.objects[k]
    bumpy = g.vertices.copy()
    r = np.hypot(bumpy[:, 0], bumpy[:, 2])
    bumpy[:, 1] += 0.3 * np.exp(-((r - 2.0) ** 2) * 4)  # a ring-shaped ridge
    normals = g.normals + np.array([0.0, 0.0, 1e-3])  # not all equal any more
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    rough = dataclasses.replace(g, vertices=bumpy, normals=normals)
    alone = Scene((rough,))
    transfer = SceneTransfer(alone, lambert_transfer.basis,
                             np.zeros((alone.n_vertices, lambert_transfer.basis.size),
                                      np.float32), [None],
                             blocked=np.zeros((alone.n_vertices, 64), np.uint8), samples=256)
    got = ground_alone(transfer, [0])
    expected, blocked = visibility_and_transfer(alone, lambert_transfer.basis, samples=256)
    assert np.unpackbits(blocked).any()  # the ridge shadows the ground next to it
    assert np.array_equal(got, expected)


def test_ground_errors(lambert_transfer):
    scene = lambert_transfer.scene
    no_ground = Scene((scene.objects[0],))
    t = SceneTransfer(no_ground, lambert_transfer.basis,
                      lambert_transfer.diffuse[: no_ground.n_vertices], [None],
                      blocked=lambert_transfer.blocked[: no_ground.n_vertices], samples=256)
    with pytest.raises(InputError, match=r"no ground"):
        ground_transfer(t)
    shiny = dataclasses.replace(scene.objects[1], material=GGX(alpha=0.2))
    glossy = Scene((scene.objects[0], shiny))
    t = SceneTransfer(glossy, lambert_transfer.basis, lambert_transfer.diffuse, [None, None],
                      blocked=lambert_transfer.blocked, samples=256)
    with pytest.raises(InputError, match=r"Lambertian"):
        ground_transfer(t)
