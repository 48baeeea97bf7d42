"""CSG and contact on level sets, against the analytic volumes of overlapping balls."""

from __future__ import annotations

import math

import pytest

import whorl

H = 0.04
R1, R2, D = 0.8, 0.6, 1.0  # two balls, centres D apart


def lens(r1: float, r2: float, d: float) -> float:
    """The volume of the intersection of two balls of radii r1, r2 with centres d apart."""
    return math.pi * (r1 + r2 - d) ** 2 * (d * d + 2 * d * r2 - 3 * r2 * r2 + 2 * d * r1 + 6 * r1 * r2 - 3 * r1 * r1) / (12 * d)


def ball(r: float, x: float) -> whorl.LevelSet:
    return whorl.build(whorl.Model(whorl.point((x, 0, 0), r)), voxel_size=H)


@pytest.fixture(scope="module")
def balls():
    return ball(R1, 0.0), ball(R2, D)


def test_csg_volumes_are_the_analytic_ones(balls):
    a, b = balls
    va, vb, vi = 4 / 3 * math.pi * R1**3, 4 / 3 * math.pi * R2**3, lens(R1, R2, D)
    assert a.volume() == pytest.approx(va, rel=0.01)
    assert (a | b).volume() == pytest.approx(va + vb - vi, rel=0.01)
    assert (a & b).volume() == pytest.approx(vi, rel=0.02)
    assert (a - b).volume() == pytest.approx(va - vi, rel=0.01)
    assert whorl.csg("union", a, b).volume() == (a | b).volume()


def test_csg_result_writes_and_reads_back(balls, tmp_path):
    a, b = balls
    u = a | b
    u.write_vdb(tmp_path / "u.vdb")
    r = whorl.read_vdb(tmp_path / "u.vdb")
    assert r.active_voxels == u.active_voxels and r.volume() == u.volume()
    v1, o1 = u.to_numpy()
    v2, o2 = r.to_numpy()
    assert o1 == o2 and (v1 == v2).all()


def test_contact_keeps_volumes_and_separates_the_objects(balls):
    a, b = balls
    c = whorl.contact(a, b, preserve_volume=True)
    rep = c["report"]
    assert rep["interpenetration_voxels"] > 0
    # The deepest points: B's surface reaches R2 − (D − R1) into A, and A's R1 − (D − R2) into B.
    assert rep["depth_a"] == pytest.approx(R1 + R2 - D, abs=2 * H)
    assert rep["volume_a_after"] == pytest.approx(rep["volume_a_before"], rel=0.011)
    assert rep["volume_b_after"] == pytest.approx(rep["volume_b_before"], rel=0.011)
    # After contact the two objects no longer overlap: what remains of the lens is the partial
    # voxels along the shared contact face (about its area × h / 6).
    assert (c["a"] & c["b"]).volume() < 0.1 * lens(R1, R2, D)
    assert c["union"].volume() == pytest.approx(rep["volume_a_after"] + rep["volume_b_after"], rel=0.02)
