"""Values from Python equal the command line's: the same `.vdb` bytes for the same model and
options, and the same thickness statistics."""

from __future__ import annotations

import json

import pytest

import whorl


def same_bytes(a, b):
    da, db = open(a, "rb").read(), open(b, "rb").read()
    assert len(da) > 1000
    assert da == db, f"{a} ({len(da)} bytes) differs from {b} ({len(db)} bytes)"


def test_murex_with_seed_and_params_is_the_cli_file(tmp_path, cli):
    cli("build", "murex", "--res", "48", "--seed", "7", "--param", "v_count=6",
        "-o", tmp_path / "cli.vdb")
    model = whorl.Model.builtin("murex", seed=7, params={"v_count": 6})
    ls = whorl.build(model, res=48)
    ls.write_vdb(tmp_path / "py.vdb")
    same_bytes(tmp_path / "cli.vdb", tmp_path / "py.vdb")


@pytest.mark.parametrize("fog,half", [(False, False), (True, True)])
def test_builtin_by_name_with_fog_and_half(tmp_path, cli, fog, half):
    flags = (["--fog"] if fog else []) + (["--half"] if half else [])
    cli("build", "torus", "--res", "64", "--band", "2.5", *flags, "-o", tmp_path / "cli.vdb")
    whorl.build("torus", res=64, band=2.5).write_vdb(tmp_path / "py.vdb", fog=fog, half=half)
    same_bytes(tmp_path / "cli.vdb", tmp_path / "py.vdb")


@pytest.mark.parametrize("compression", ["zip", "none"])
def test_compression_is_the_cli_file(tmp_path, cli, compression):
    cli("build", "torus", "--res", "40", "--compression", compression, "-o", tmp_path / "cli.vdb")
    whorl.build("torus", res=40).write_vdb(tmp_path / "py.vdb", compression=compression)
    same_bytes(tmp_path / "cli.vdb", tmp_path / "py.vdb")
    whorl.build_vdb("torus", tmp_path / "t.vdb", res=40, tile_blocks=1, compression=compression)
    same_bytes(tmp_path / "cli.vdb", tmp_path / "t.vdb")
    # Another codec gives other bytes (the default, blosc).
    whorl.build("torus", res=40).write_vdb(tmp_path / "b.vdb")
    assert open(tmp_path / "b.vdb", "rb").read() != open(tmp_path / "py.vdb", "rb").read()


def test_an_unknown_compression_is_a_value_error(tmp_path):
    with pytest.raises(ValueError, match="'lz' is not a compression"):
        whorl.build("sphere", res=16).write_vdb(tmp_path / "x.vdb", compression="lz")
    with pytest.raises(ValueError, match="not a compression"):
        whorl.build_vdb("sphere", tmp_path / "y.vdb", res=16, compression="gzip")
    assert not (tmp_path / "x.vdb").exists() and not (tmp_path / "y.vdb").exists()


def test_tiled_build_vdb_is_the_cli_tiled_file_and_the_untiled_one(tmp_path, cli):
    cli("build", "helix-1000", "--voxel-size", "0.01", "--tile-blocks", "1",
        "-o", tmp_path / "cli.vdb")
    stats = whorl.build_vdb("helix-1000", tmp_path / "py.vdb", voxel_size=0.01, tile_blocks=1)
    assert stats["tiles"] is not None and stats["tiles"]["tiles"] > 1
    same_bytes(tmp_path / "cli.vdb", tmp_path / "py.vdb")
    whorl.build("helix-1000", voxel_size=0.01).write_vdb(tmp_path / "untiled.vdb")
    same_bytes(tmp_path / "cli.vdb", tmp_path / "untiled.vdb")


def test_a_tree_made_in_python_saved_as_a_scene_builds_the_same_bytes(tmp_path, cli):
    tree = whorl.blend(
        whorl.point((0, 0, 0), 0.8, color=(0.9, 0.3, 0.2)),
        whorl.segment((0, 0, 0), (1.6, 0, 0), 0.35, part=2),
    ).twist(15.0).translate((0.1, -0.2, 0.05))
    model = whorl.Model(tree, name="blob")
    model.save(tmp_path / "blob.ron")
    cli("build", tmp_path / "blob.ron", "--res", "56", "-o", tmp_path / "cli.vdb")
    whorl.build(model, res=56).write_vdb(tmp_path / "py.vdb")
    same_bytes(tmp_path / "cli.vdb", tmp_path / "py.vdb")
    # The scene read back is the same tree.
    assert whorl.Model.load(tmp_path / "blob.ron").node == tree


def test_contact_pair_writes_its_extra_grids_as_the_cli(tmp_path, cli):
    cli("build", "anemone", "--res", "40", "-o", tmp_path / "cli.vdb")
    ls = whorl.build(whorl.Model.builtin("anemone"), res=40)
    ls.write_vdb(tmp_path / "py.vdb")
    same_bytes(tmp_path / "cli.vdb", tmp_path / "py.vdb")


def test_level_set_read_and_written_again_is_the_same_file(tmp_path, cli):
    cli("build", "capsule", "--res", "48", "-o", tmp_path / "cli.vdb")
    whorl.read_vdb(tmp_path / "cli.vdb").write_vdb(tmp_path / "again.vdb")
    same_bytes(tmp_path / "cli.vdb", tmp_path / "again.vdb")


TIMING_KEYS = {"t_interior", "t_ridge", "t_paint", "t_surface"}


def test_thickness_report_is_the_cli_report(tmp_path, cli):
    cli("build", "torus", "--res", "64", "-o", tmp_path / "t.vdb")
    cli("thickness", tmp_path / "t.vdb", "--min", "0.4", "--report", tmp_path / "r.json")
    want = json.loads((tmp_path / "r.json").read_text())
    got = whorl.thickness(whorl.read_vdb(tmp_path / "t.vdb"), min_thickness=0.4).report
    for key, value in got.items():
        if key == "stats":
            for k, v in value.items():
                if k not in TIMING_KEYS:
                    assert v == want["stats"][k], k
        else:
            assert value == want[key], key
    # And against the analytic wall: the tube of a torus R = 1, r = 0.25 is 0.5 thick.
    assert abs(got["max"] - 0.5) < 2 * got["voxel_size"]


def test_level_set_read_without_attributes_writes_only_its_surface(tmp_path, cli):
    cli("build", "sphere", "--res", "32", "-o", tmp_path / "s.vdb")
    ls = whorl.read_vdb(tmp_path / "s.vdb", attributes=False)
    assert not ls.has_color and not ls.has_part
    ls.write_vdb(tmp_path / "only.vdb")
    info = json.loads(cli("info", tmp_path / "only.vdb", "--json").stdout)
    names = [g["name"] for g in info["grids"]]
    assert names == ["surface"], names
