"""`Model.field` against the analytic fields of the built-in sphere, torus and capsule, and
the built level sets' distances against the exact distances to their surfaces."""

from __future__ import annotations

import numpy as np
import pytest

import whorl
from conftest import ANALYTIC, wyvill_field


@pytest.mark.parametrize("name", sorted(ANALYTIC))
def test_field_is_the_analytic_wyvill_field(name):
    distance, r = ANALYTIC[name]
    rng = np.random.default_rng(5)
    pts = rng.uniform(-2.2, 2.2, size=(20000, 3))
    got = whorl.Model.builtin(name).field(pts)
    assert got.shape == (20000,) and got.dtype == np.float32
    want = wyvill_field(distance(pts), r)
    np.testing.assert_allclose(got, want, atol=2e-6, rtol=1e-5)
    # Both sides of the surface are sampled.
    assert (want > 0.5).sum() > 100 and ((want > 0) & (want < 0.5)).sum() > 100


def test_field_takes_any_float_or_int_array_like():
    m = whorl.Model.builtin("sphere")
    a = m.field([[0, 0, 0], [1, 0, 0]])
    b = m.field(np.array([[0, 0, 0], [1, 0, 0]], dtype=np.float32))
    c = m.field(np.asfortranarray(np.array([[0.0, 0, 0], [1, 0, 0]])))
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, c)
    np.testing.assert_allclose(a, [1.0, 0.5], atol=1e-6)
    assert m.field(np.zeros((0, 3))).shape == (0,)


def test_sample_gives_the_analytic_gradient_and_the_primitive_attributes():
    tree = whorl.point((0, 0, 0), 1.0, color=(0.25, 0.5, 0.75), part=4)
    m = whorl.Model(tree)
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1.5, 1.5, size=(500, 3))
    s = m.sample(pts)
    assert s["gradient"].shape == (500, 3) and s["color"].shape == (500, 3)
    # f = (1 - d²/R²)³  ⇒  ∇f = -6 (1 - d²/R²)² p / R².
    big_r2 = 1.0 / (1.0 - 2.0 ** (-1.0 / 3.0))
    q = np.clip(1.0 - (pts**2).sum(1) / big_r2, 0, None)
    grad = -6.0 * (q**2)[:, None] * pts / big_r2
    np.testing.assert_allclose(s["gradient"], grad, atol=1e-5)
    inside = s["field"] > 0
    np.testing.assert_allclose(s["color"][inside], np.tile([0.25, 0.5, 0.75], (inside.sum(), 1)), atol=1e-6)
    assert (s["part"][inside] == 4).all()


@pytest.mark.parametrize("name", sorted(ANALYTIC))
def test_built_distances_are_the_exact_distance_to_the_surface(name):
    distance, r = ANALYTIC[name]
    ls = whorl.build(name, res=64)
    values, origin = ls.to_numpy()
    h = ls.voxel_size
    n = values.shape
    ijk = np.stack(np.meshgrid(*[np.arange(k) for k in n], indexing="ij"), -1).reshape(-1, 3)
    world = np.asarray(origin) + ijk * h
    exact = distance(world) - r
    phi = values.reshape(-1)
    near = np.abs(exact) < 1.5 * h
    assert near.sum() > 1000
    # A level set sampled at 64 voxels is within a small fraction of a voxel of the surface.
    err = np.abs(phi[near] - exact[near])
    assert err.max() < 0.1 * h, err.max() / h
    # Far outside the band the value is +background, deep inside −background.
    far = exact > ls.band * h + 2 * h
    assert np.all(phi[far] == np.float32(ls.background))


def test_bounds_is_the_analytic_box():
    lo, hi = whorl.Model.builtin("capsule").bounds(tolerance=1e-3)
    np.testing.assert_allclose(lo, [-0.5, -1.5, -0.5], atol=1.01e-3)
    np.testing.assert_allclose(hi, [0.5, 1.5, 0.5], atol=1.01e-3)
    lo, hi = whorl.Model.builtin("torus").bounds()
    np.testing.assert_allclose(lo, [-1.25, -0.25, -1.25], atol=1e-3)
    np.testing.assert_allclose(hi, [1.25, 0.25, 1.25], atol=1e-3)
