"""numpy shapes, dtypes and placement of every array the package returns."""

from __future__ import annotations

import numpy as np
import pytest

import whorl


@pytest.fixture(scope="module")
def ls():
    tree = whorl.union(
        whorl.point((0, 0, 0), 0.7, color=(0.8, 0.2, 0.1), part=1),
        whorl.point((1.4, 0, 0), 0.5, color=(0.1, 0.3, 0.9), part=2),
    )
    return whorl.build(whorl.Model(tree, name="two"), res=48)


def test_properties(ls):
    assert ls.name == "two"
    assert ls.band == 3.0 and ls.voxel_size > 0
    assert ls.background == pytest.approx(3.0 * ls.voxel_size)
    assert ls.origin == (0.0, 0.0, 0.0)
    assert ls.active_voxels > 1000 and ls.leaf_count > 10
    (i0, j0, k0), (i1, j1, k1) = ls.index_bbox
    lo, hi = ls.bbox
    assert lo == pytest.approx([i0 * ls.voxel_size, j0 * ls.voxel_size, k0 * ls.voxel_size])
    assert hi == pytest.approx([i1 * ls.voxel_size, j1 * ls.voxel_size, k1 * ls.voxel_size])
    # The band reaches band·h beyond the two spheres' surfaces.
    assert lo[0] == pytest.approx(-0.7 - 3 * ls.voxel_size, abs=1.01 * ls.voxel_size)
    assert hi[0] == pytest.approx(1.9 + 3 * ls.voxel_size, abs=1.01 * ls.voxel_size)
    s = ls.stats
    assert s["active_voxels"] == ls.active_voxels and s["tiles"] is None


def test_dense_arrays(ls):
    v, origin = ls.to_numpy()
    (i0, j0, k0), (i1, j1, k1) = ls.index_bbox
    assert v.dtype == np.float32 and v.shape == (i1 - i0 + 1, j1 - j0 + 1, k1 - k0 + 1)
    assert origin == pytest.approx([i0 * ls.voxel_size, j0 * ls.voxel_size, k0 * ls.voxel_size])
    c, _ = ls.to_numpy("color")
    p, _ = ls.to_numpy("part")
    assert c.dtype == np.float32 and c.shape == v.shape + (3,)
    assert p.dtype == np.int32 and p.shape == v.shape
    # A box of our own: its origin, and the same values where it overlaps.
    sub, o2 = ls.to_numpy(bbox=((i0 + 2, j0 + 3, k0 + 4), (i0 + 9, j0 + 9, k0 + 9)))
    assert sub.shape == (8, 7, 6)
    assert o2 == pytest.approx([(i0 + 2) * ls.voxel_size, (j0 + 3) * ls.voxel_size, (k0 + 4) * ls.voxel_size])
    np.testing.assert_array_equal(sub, v[2:10, 3:10, 4:10])
    # Colours and parts of the two spheres on their own sides.
    inside = (v < 0) & (v > -ls.background)  # the band inside: attributes are set there
    x = origin[0] + np.arange(v.shape[0]) * ls.voxel_size
    left = inside & (x[:, None, None] < 0.3)
    right = inside & (x[:, None, None] > 1.0)
    assert (p[left] == 1).all() and (p[right] == 2).all()


def test_leaves_match_the_dense_array(ls):
    d = ls.leaves()
    n = ls.leaf_count
    assert d["origins"].shape == (n, 3) and d["origins"].dtype == np.int32
    assert d["values"].shape == (n, 8, 8, 8) and d["values"].dtype == np.float32
    assert d["active"].shape == (n, 8, 8, 8) and d["active"].dtype == np.bool_
    assert int(d["active"].sum()) == ls.active_voxels
    assert (d["origins"] % 8 == 0).all()
    v, _ = ls.to_numpy()
    (i0, j0, k0), _ = ls.index_bbox
    for o, vals, act in zip(d["origins"][:40], d["values"][:40], d["active"][:40]):
        a, b, c = o - (i0, j0, k0)
        block = v[max(a, 0):a + 8, max(b, 0):b + 8, max(c, 0):c + 8]
        lb = vals[max(-a, 0):max(-a, 0) + block.shape[0], max(-b, 0):max(-b, 0) + block.shape[1],
                  max(-c, 0):max(-c, 0) + block.shape[2]]
        np.testing.assert_array_equal(block, lb)
    c = ls.leaves("color")
    assert c["values"].shape == (n, 8, 8, 8, 3)
    assert ls.leaves("part")["values"].dtype == np.int32


def test_mesh_arrays(ls, tmp_path):
    m = ls.mesh()
    v, f = m.vertices, m.faces
    assert v.dtype == np.float32 and v.ndim == 2 and v.shape[1] == 3
    assert f.dtype == np.uint32 and f.shape[1] == 3 and len(m) == f.shape[0]
    assert m.normals.shape == v.shape and m.colors.shape == v.shape
    assert m.parts.shape == (v.shape[0],) and m.parts.dtype == np.int32
    assert f.max() < v.shape[0]
    # Closed: every edge is in exactly two triangles.
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    assert (counts == 2).all()
    # The vertices lie on the spheres (within a small fraction of a voxel).
    d = np.minimum(np.linalg.norm(v, axis=1) - 0.7, np.linalg.norm(v - (1.4, 0, 0), axis=1) - 0.5)
    assert np.abs(d).max() < 0.15 * ls.voxel_size
    # Outward normals.
    assert (np.einsum("ij,ij->i", m.normals[np.abs(v[:, 0]) < 0.3], v[np.abs(v[:, 0]) < 0.3]) > 0).all()
    m.write(tmp_path / "m.ply")
    head = (tmp_path / "m.ply").read_bytes()[:400].decode("latin-1")
    assert f"element vertex {v.shape[0]}" in head and f"element face {f.shape[0]}" in head
    assert len(ls.mesh(adaptivity=0.5)) < len(m)


def test_render_and_preview(ls):
    rgb = ls.render((96, 64), azimuth=10, elevation=5, samples=1, ao_samples=0)
    assert rgb.shape == (64, 96, 3) and rgb.dtype == np.uint8
    # The object is in the middle, the background in the corner differs from it.
    assert (rgb[32, 48].astype(int) - rgb[0, 0].astype(int)).any()
    png = ls._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert whorl.Model.builtin("torus")._repr_png_()[:8] == b"\x89PNG\r\n\x1a\n"


def test_thickness_arrays(ls):
    th = whorl.thickness(ls)
    ijk, vals = th.voxels()
    assert ijk.dtype == np.int32 and ijk.shape == (vals.shape[0], 3)
    assert vals.dtype == np.float32
    np.testing.assert_array_equal(vals, th.values)
    assert th.report["measured_voxels"] == vals.shape[0]
    s = th.surface
    k = s["ijk"].shape[0]
    assert s["position"].shape == (k, 3) and s["position"].dtype == np.float64
    assert s["thickness"].shape == (k,) and s["saturated"].dtype == np.bool_
    assert s["area"].dtype == np.float32
    # The two balls' diameters bound the thickness (1.4 and 1.0 wide).
    assert vals.max() == pytest.approx(1.4, abs=2 * ls.voxel_size)
    dense, origin = th.to_numpy()
    assert dense.dtype == np.float32 and dense.max() == vals.max()
    assert th.leaves()["values"].shape[1:] == (8, 8, 8)


def test_volume_is_the_two_balls(ls):
    want = 4 / 3 * np.pi * (0.7**3 + 0.5**3)
    assert ls.volume() == pytest.approx(want, rel=0.01)
