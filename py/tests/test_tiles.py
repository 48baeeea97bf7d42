"""Distributed builds in-process: a plan's tiles built in parts (in any order, by any
process) and assembled give the untiled build's bytes; a plan equals the command line's."""

from __future__ import annotations

import json
import pickle

import pytest

import whorl

MODEL, RES = "helix-1000", 200


@pytest.fixture(scope="module")
def plan():
    p = whorl.TilePlan.make(MODEL, RES, tile_blocks=1)
    assert p.tile_count >= 3, p
    return p


def test_parts_in_reverse_order_assemble_into_the_untiled_bytes(plan, tmp_path):
    n = plan.tile_count
    cuts = [0, 1, n // 2, n]
    for a, b in reversed(list(zip(cuts, cuts[1:]))):
        part = plan.build_part(a, b, tmp_path / "parts", threads=1)
        assert part["tiles"] == (a, b) and part["bytes"] > 0
    stats = plan.assemble([tmp_path / "parts"], tmp_path / "tiled.vdb")
    assert stats["tiles"] == n and stats["parts"] == 3
    whorl.build(MODEL, RES).write_vdb(tmp_path / "untiled.vdb")
    assert (tmp_path / "tiled.vdb").read_bytes() == (tmp_path / "untiled.vdb").read_bytes()
    assert stats["active_voxels"] == whorl.read_vdb(tmp_path / "untiled.vdb").active_voxels


def test_a_plan_is_the_command_lines_plan(plan, tmp_path, cli):
    cli("plan", MODEL, "--res", str(RES), "--tile-blocks", "1", "-o", tmp_path / "plan.json")
    theirs = whorl.TilePlan.load(tmp_path / "plan.json")
    assert theirs.hash == plan.hash and theirs.tile_count == plan.tile_count
    plan.save(tmp_path / "mine.json")
    mine = json.loads((tmp_path / "mine.json").read_text())
    assert mine["hash"] == json.loads((tmp_path / "plan.json").read_text())["hash"]
    # A part built from Python is assembled by the command line.
    plan.build_part(0, plan.tile_count, tmp_path / "p")
    cli("assemble", tmp_path / "plan.json", tmp_path / "p", "-o", tmp_path / "cli.vdb")
    cli("build", MODEL, "--res", str(RES), "-o", tmp_path / "direct.vdb")
    assert (tmp_path / "cli.vdb").read_bytes() == (tmp_path / "direct.vdb").read_bytes()


def test_a_plan_pickles_as_its_json(plan):
    again = pickle.loads(pickle.dumps(plan))
    assert again.hash == plan.hash and again.to_json() == plan.to_json()
    assert whorl.TilePlan.from_json(plan.to_json()).to_dict() == plan.to_dict()
    assert len(plan.estimated_peak_bytes) == plan.tile_count


def test_refusals(plan, tmp_path):
    with pytest.raises(whorl.ArgumentError):
        plan.build_part(2, 1, tmp_path)
    with pytest.raises(whorl.ArgumentError):
        plan.build_part(0, plan.tile_count + 1, tmp_path)
    d = plan.to_dict()
    d["hash"] = "0" * 32
    with pytest.raises(whorl.BuildError) as e:
        whorl.TilePlan.from_json(json.dumps(d)).build_part(0, 1, tmp_path)
    assert "hash" in str(e.value)
    with pytest.raises(whorl.ArgumentError):
        whorl.TilePlan.from_json('{"format": 1}')
    plan.build_part(0, 1, tmp_path / "gap")
    with pytest.raises(whorl.BuildError) as e:
        plan.assemble([tmp_path / "gap"], tmp_path / "out.vdb")
    assert "no part covers" in str(e.value)
    assert not (tmp_path / "out.vdb").exists()


def test_a_parameter_file_plans_as_on_the_command_line(tmp_path, cli):
    params = tmp_path / "shell.ron"
    params.write_text("(textures: false)")
    mine = whorl.TilePlan.make("murex", 48, params_file=params, params={"v_count": 4})
    cli("plan", "murex", "--res", "48", "--params", params, "--param", "v_count=4",
        "-o", tmp_path / "plan.json")
    theirs = whorl.TilePlan.load(tmp_path / "plan.json")
    assert mine.hash == theirs.hash
    # The file is part of what fixes the bytes: without it, another plan.
    without = whorl.TilePlan.make("murex", 48, params={"v_count": 4})
    assert without.hash != mine.hash
