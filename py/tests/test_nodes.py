"""The node constructors build the trees the scene format describes, and texture nodes give
the colours their textures define."""

from __future__ import annotations

import numpy as np
import pytest

import whorl

RED, BLUE = (0.9, 0.1, 0.1), (0.1, 0.2, 0.9)


def test_operators_take_children_as_arguments_or_a_list():
    a, b = whorl.point((0, 0, 0), 1.0), whorl.point((1, 0, 0), 1.0)
    assert whorl.blend(a, b) == whorl.blend([a, b]) == whorl.blend((a, b))
    u = whorl.union(a, b)
    assert u.kind == "Union" and u.children == [a, b] and u.count() == 3
    assert whorl.super_blend(4.0, a, b).kind == "SuperBlend"
    assert whorl.controlled([[0, 1]], a, b).kind == "Controlled"
    assert whorl.difference(a, b).primitive_count() == 2


def test_transforms_are_the_analytic_maps():
    rng = np.random.default_rng(2)
    pts = rng.uniform(-2, 2, size=(2000, 3))
    base = whorl.Model(whorl.point((0.5, 0, 0), 0.8))
    moved = whorl.Model(whorl.point((0.5, 0, 0), 0.8).translate((0.2, -0.3, 0.4)))
    np.testing.assert_allclose(moved.field(pts), base.field(pts - (0.2, -0.3, 0.4)), atol=1e-6)
    # Rotating by 90° about z maps (x, y) to (-y, x): the rotated field at p is the field at R⁻¹p.
    rot = whorl.Model(whorl.point((0.5, 0, 0), 0.8).rotate(90.0, (0, 0, 1)))
    back = np.stack([pts[:, 1], -pts[:, 0], pts[:, 2]], 1)
    np.testing.assert_allclose(rot.field(pts), base.field(back), atol=1e-5)
    scaled = whorl.Model(whorl.point((0.5, 0, 0), 0.8).scale(2.0))
    assert scaled.field([[1.0, 0, 0]])[0] == pytest.approx(base.field([[0.5, 0, 0]])[0], abs=1e-6)


def test_the_scene_text_round_trips(tmp_path):
    tree = whorl.controlled(
        [[0, 1]],
        whorl.cone((0, 0, 0), (0, 1, 0), 0.3, 0.1, falloff="soft"),
        whorl.tapered_segment((0, 0, 0), (1, 0, 0), 0.2, 0.1, strength=1.5),
        whorl.disc((0, 0, 0), (0, 1, 0), 0.5, 0.05, part=3),
    ).taper(0.1, 0.2).bend(30.0, 1.0).twist(5.0)
    m = whorl.Model(tree, name="kit")
    m.save(tmp_path / "kit.ron")
    again = whorl.Model.load(tmp_path / "kit.ron")
    assert again.node == tree and again.name == "kit"
    assert "Controlled" in m.to_ron()


def test_a_solid_texture_colours_everything():
    tree = whorl.segment((0, 0, 0), (1, 0, 0), 0.3).texture_f(whorl.Texture.solid(RED))
    s = whorl.Model(tree).sample([[0.5, 0.3, 0], [0.0, 0, 0.3], [1.1, 0, 0]])
    np.testing.assert_allclose(s["color"], [RED] * 3, atol=1e-6)


def test_stripes_along_a_segment_alternate_at_equal_steps():
    tex = whorl.Texture.stripes(2.0, RED, BLUE)  # first half of each period BLUE, then RED
    tree = whorl.segment((0, 0, 0), (1, 0, 0), 0.3).texture_f(tex)
    ts = np.array([0.1, 0.35, 0.6, 0.85])
    s = whorl.Model(tree).sample(np.stack([ts, np.full(4, 0.3), np.zeros(4)], 1))
    np.testing.assert_allclose(s["color"], [BLUE, RED, BLUE, RED], atol=1e-6)


def test_gradient_textures_on_a_skeleton_and_the_helico_spiral():
    seg = whorl.segment((0, 0, 0), (1, 0, 0), 0.3)
    tex = whorl.Texture.solid(BLUE)
    for support in (whorl.Support.skeleton(seg), whorl.Support.helico_spiral(30.0, 1.5, 0.5)):
        s = whorl.Model(seg.texture_g(tex, support)).sample([[0.5, 0.3, 0.0]])
        np.testing.assert_allclose(s["color"], [BLUE], atol=1e-6)
    checker = whorl.Texture.product(whorl.Texture.checker(4, 4, RED, BLUE), whorl.Texture.solid((1, 1, 1)))
    ls = whorl.build(whorl.Model(seg.texture_f(checker)), res=40)
    c, _ = ls.to_numpy("color")
    v, _ = ls.to_numpy()
    band = np.abs(v) < ls.voxel_size
    colours = {tuple(np.round(x.astype(np.float64), 2).tolist()) for x in c[band]}
    assert (0.9, 0.1, 0.1) in colours and (0.1, 0.2, 0.9) in colours
