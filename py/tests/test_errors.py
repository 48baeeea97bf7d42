"""Errors for bad arguments and malformed files: one clear exception of the package's
hierarchy, never a crash, never a partial output file."""

from __future__ import annotations

import errno
import os

import numpy as np
import pytest

import whorl


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda: whorl.point((0, 0, 0), -1.0), "radius"),
        (lambda: whorl.point((0, float("nan"), 0), 1.0), "centre"),
        (lambda: whorl.segment((0, 0, 0), (1, 0, 0), 0.0), "radius"),
        (lambda: whorl.circle((0, 0, 0), (0, 0, 0), 1.0, 0.2), "normal"),
        (lambda: whorl.point((0, 0, 0), 1.0, color=(2.0, 0, 0)), "colour"),
        (lambda: whorl.point((0, 0, 0), 1.0, falloff="gauss"), "fall-off"),
        (lambda: whorl.super_blend(0.5, whorl.point((0, 0, 0), 1.0)), "exponent"),
        (lambda: whorl.union(), "at least one child"),
        (lambda: whorl.controlled([[0, 5]], whorl.point((0, 0, 0), 1.0)), "5"),
        (lambda: whorl.point((0, 0, 0), 1.0).bend(200.0, 1.0), "bend angle"),
        (lambda: whorl.point((0, 0, 0), 1.0).taper(-1.0), "taper"),
        (lambda: whorl.Texture.noise(4, 4, (0, 0, 0), (1, 1, 1), octaves=9), "octaves"),
        (lambda: whorl.Support.helico_spiral(95.0, 1.2, 0.5), "beta"),
        (lambda: whorl.Model.builtin("no-such-model"), "no-such-model"),
        (lambda: whorl.Model.builtin("murex", params={"no_such_key": 1}), "no_such_key"),
        (lambda: whorl.Model.builtin("sphere", params={"x": 1}), "no parameters"),
        (lambda: whorl.build("sphere", res=1), "resolution"),
        (lambda: whorl.build("sphere", res=32, voxel_size=0.1), "not both"),
        (lambda: whorl.build("sphere", res=32, band=0.5), "band"),
        (lambda: whorl.build("sphere", res=32, threads=0), "threads"),
        (lambda: whorl.build("sphere", res=32).to_numpy("density"), "grid"),
        (lambda: whorl.build("sphere", res=32).render((0, 10)), "size"),
        (lambda: whorl.build("sphere", res=32).mesh(adaptivity=2.0), "adaptivity"),
        (lambda: whorl.thickness(whorl.build("sphere", res=32), max_thickness=-1.0), "thickness"),
        (lambda: whorl.csg("xor", whorl.build("sphere", res=32), whorl.build("sphere", res=32)), "xor"),
        (lambda: whorl.build("sphere", res=32) | whorl.build("sphere", res=40), "voxel size"),
        (lambda: whorl.Model.builtin("sphere").field(np.zeros((4, 2))), "(N, 3)"),
        (lambda: whorl.build("sphere", res=32).to_numpy(bbox=((0, 0, 0), (5000, 5000, 5000))), "limit"),
    ],
)
def test_bad_arguments_are_argument_errors(make, words):
    with pytest.raises(whorl.ArgumentError) as e:
        make()
    assert isinstance(e.value, ValueError) and isinstance(e.value, whorl.WhorlError)
    assert words in str(e.value)


@pytest.mark.parametrize(
    "make",
    [
        lambda: whorl.point(5, 1.0),
        lambda: whorl.point((0, 0, 0), "big"),
        lambda: whorl.union(whorl.point((0, 0, 0), 1.0), 3),
        lambda: whorl.build(42, res=32),
        lambda: whorl.Model.builtin("murex", params={"v_count": object()}),
    ],
)
def test_wrong_types_are_type_errors(make):
    with pytest.raises(TypeError):
        make()


def test_scene_errors_name_the_file_and_place(tmp_path):
    p = tmp_path / "bad.ron"
    p.write_text("(\n  root: Primitive(\n    skeleton: Point(center: (0, 0, 0)),\n    radius: -2.0,\n  ),\n)\n")
    with pytest.raises(whorl.SceneError) as e:
        whorl.Model.load(p)
    assert e.value.path == str(p) and e.value.line == 4
    assert "radius" in str(e.value) and str(p) in str(e.value)
    with pytest.raises(whorl.SceneError):
        whorl.build(str(tmp_path / "missing.ron"), res=32)


def test_empty_surface_is_a_build_error():
    weak = whorl.point((0, 0, 0), 1.0, strength=0.4)  # the field never reaches 0.5
    with pytest.raises(whorl.BuildError) as e:
        whorl.build(whorl.Model(weak), res=32)
    assert isinstance(e.value, RuntimeError) and "empty" in str(e.value)


def test_a_build_over_the_memory_budget_asks_for_a_file(tmp_path):
    with pytest.raises(whorl.BuildError) as e:
        whorl.build("sphere", res=64, max_memory=1024)
    assert "tiles" in str(e.value)
    # Into a file it goes in tiles, and gives the untiled bytes.
    s = whorl.build_vdb("sphere", tmp_path / "t.vdb", res=64, max_memory=1024)
    assert s["tiles"]["tiles"] >= 1
    whorl.build("sphere", res=64).write_vdb(tmp_path / "u.vdb")
    assert (tmp_path / "t.vdb").read_bytes() == (tmp_path / "u.vdb").read_bytes()


@pytest.fixture(scope="module")
def good_vdb(tmp_path_factory):
    p = tmp_path_factory.mktemp("vdb") / "good.vdb"
    whorl.build("torus", res=32).write_vdb(p)
    return p


@pytest.mark.parametrize("cut", [0, 7, 60, 300, 2000, -10])
def test_truncated_files_are_vdb_format_errors_with_the_offset(tmp_path, good_vdb, cut):
    data = good_vdb.read_bytes()
    bad = tmp_path / "bad.vdb"
    bad.write_bytes(data[:cut] if cut >= 0 else data[:cut])
    with pytest.raises(whorl.VdbFormatError) as e:
        whorl.read_vdb(bad)
    err = e.value
    assert isinstance(err, OSError) and isinstance(err, whorl.WhorlError)
    assert err.filename == str(bad) and str(bad) in str(err)
    assert isinstance(err.offset, int) and 0 <= err.offset <= len(data)
    assert f"byte {err.offset}" in str(err)


def test_corrupted_bytes_never_crash(tmp_path, good_vdb):
    data = bytearray(good_vdb.read_bytes())
    rng = np.random.default_rng(3)
    bad = tmp_path / "bad.vdb"
    for _ in range(60):
        d = bytearray(data)
        for i in rng.integers(0, len(d), size=4):
            d[i] = int(rng.integers(0, 256))
        bad.write_bytes(bytes(d))
        try:
            ls = whorl.read_vdb(bad)
        except whorl.VdbFormatError:
            continue
        assert ls.voxel_size > 0  # a flipped byte in a value block may still read


def test_files_without_a_level_set(tmp_path, good_vdb):
    with pytest.raises(whorl.VdbFormatError) as e:
        whorl.read_vdb(good_vdb, grid="color")
    assert e.value.grid == "color" and e.value.offset is None
    with pytest.raises(whorl.VdbFormatError):
        whorl.read_vdb(good_vdb, grid="nothing")
    junk = tmp_path / "junk.vdb"
    junk.write_bytes(b"not a vdb file at all" * 10)
    with pytest.raises(whorl.VdbFormatError) as e:
        whorl.read_vdb(junk)
    assert e.value.offset is not None


def test_missing_files_are_os_errors_with_errno(tmp_path):
    with pytest.raises(whorl.WhorlOSError) as e:
        whorl.read_vdb(tmp_path / "none.vdb")
    assert e.value.errno == errno.ENOENT and isinstance(e.value, OSError)


def test_failed_writes_leave_no_file(tmp_path):
    ls = whorl.build("sphere", res=24)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(whorl.WhorlOSError):
        ls.write_vdb(blocker / "sub" / "out.vdb")  # a file where a folder must be
    with pytest.raises(whorl.ArgumentError):
        ls.mesh().write(tmp_path / "m.stl")
    assert sorted(os.listdir(tmp_path)) == ["file"]
