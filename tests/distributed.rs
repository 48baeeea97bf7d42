//! Distributed builds (`whorl plan`, `whorl build --plan --tiles --part-out`, `whorl
//! assemble`), each step in its own process: the assembled file is byte for byte the untiled
//! build's (a different code path: one sampling, one narrow band, one write), with the same
//! counters; every refusal is one clear error and leaves no output; a part build killed with
//! SIGKILL leaves no part, and building it again gives the same bytes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use whorl::blobtree::Model;
use whorl::grid::TileLevel;
use whorl::sample::{SampleOptions, plan};

fn whorl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_whorl"))
        .args(args)
        .output()
        .expect("run whorl")
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Runs `args`, which must fail with an error message containing every one of `words`.
fn refused(args: &[&str], words: &[&str]) -> String {
    let out = whorl(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "{args:?} should fail");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    for w in words {
        assert!(err.contains(w), "{args:?}: expected '{w}' in: {err}");
    }
    err
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

fn tile_count(plan: &Path) -> usize {
    json(plan)["tiles"].as_array().unwrap().len()
}

/// Builds tiles `range` of `plan` into `dir`, returning the part's path.
fn build_range(plan: &Path, range: (usize, usize), dir: &Path) -> PathBuf {
    build_range_with(plan, range, dir, &[])
}

/// [`build_range`] with more options (`--threads`).
fn build_range_with(plan: &Path, range: (usize, usize), dir: &Path, extra: &[&str]) -> PathBuf {
    let tiles = format!("{}..{}", range.0, range.1);
    let mut a = vec![
        "build",
        "--plan",
        s(plan),
        "--tiles",
        &tiles,
        "--part-out",
        s(dir),
    ];
    a.extend_from_slice(extra);
    ok(&whorl(&a));
    let p = dir.join(format!("part-{:06}-{:06}.wpart", range.0, range.1));
    assert!(p.is_file(), "{} was written", p.display());
    p
}

/// The untiled build of `model_args` with its report (counters).
fn untiled(dir: &Path, model_args: &[&str], vdb_args: &[&str]) -> (PathBuf, serde_json::Value) {
    let out = dir.join("untiled.vdb");
    let report = dir.join("untiled.json");
    let mut a = vec!["build"];
    a.extend_from_slice(model_args);
    a.extend_from_slice(vdb_args);
    a.extend_from_slice(&["--max-memory", "1T", "-o", s(&out), "--report", s(&report)]);
    ok(&whorl(&a));
    let r = json(&report);
    assert_eq!(r["memory"]["tiled"], false, "the reference is untiled");
    (out, r)
}

/// Assembles the parts in `dir` and checks the bytes and counters against the untiled
/// build.
fn assemble_matches(plan: &Path, parts: &[&Path], want: &Path, want_report: &serde_json::Value) {
    let dir = plan.parent().unwrap();
    let out = dir.join("assembled.vdb");
    let report = dir.join("assembled.json");
    let mut a = vec!["assemble", s(plan)];
    a.extend(parts.iter().map(|p| s(p)));
    a.extend_from_slice(&["-o", s(&out), "--report", s(&report)]);
    ok(&whorl(&a));
    let x = std::fs::read(&out).unwrap();
    let y = std::fs::read(want).unwrap();
    assert!(x == y, "assembled bytes differ from the untiled build");
    let r = json(&report);
    assert_eq!(r["counters"], want_report["counters"], "counters add up");
    assert_eq!(r["active_voxels"], want_report["active_voxels"]);
    assert_eq!(r["leaf_count"], want_report["leaf_count"]);
    std::fs::remove_file(&out).unwrap();
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// murex at a small resolution, one block per tile: the ranges built in reversed order in
/// separate processes; the first attempt at the middle range is killed with SIGKILL once
/// its first tile is written, which leaves only its temporary; the rerun gives the same
/// bytes.
#[test]
fn murex_parts_built_apart_in_reverse_assemble_to_the_untiled_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let model = ["murex", "--res", "160"];
    let (want, want_report) = untiled(dir, &model, &[]);
    let plan = dir.join("plan.json");
    let mut a = vec!["plan"];
    a.extend_from_slice(&model);
    a.extend_from_slice(&["--tile-blocks", "1", "-o", s(&plan)]);
    ok(&whorl(&a));
    let n = tile_count(&plan);
    assert!(n >= 6, "murex at res 160 has {n} tiles");
    let parts = dir.join("parts");
    let (a, b) = (n / 3, 2 * n / 3);
    let last = build_range(&plan, (b, n), &parts);

    // The middle range, killed after its first tile record is in the temporary.
    let mut child = Command::new(env!("CARGO_BIN_EXE_whorl"))
        .args(["build", "--plan", s(&plan), "--tiles", &format!("{a}..{b}")])
        .args(["--part-out", s(&parts)])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let writing = |d: &Path| {
        std::fs::read_dir(d).unwrap().any(|e| {
            let e = e.unwrap();
            e.file_name().to_string_lossy().starts_with(".part-")
                && e.metadata().unwrap().len() > whorl::io::vdb::PART_HEADER_LEN
        })
    };
    while !writing(&parts) {
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "no temporary part appeared"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "the part finished before it could be killed"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let left = names(&parts);
    assert_eq!(left.len(), 2, "the last part and one temporary: {left:?}");
    assert!(left.contains(&format!("part-{b:06}-{n:06}.wpart")));
    let temp = left.iter().find(|x| x.starts_with('.')).unwrap();
    assert!(
        temp.starts_with(&format!(".part-{a:06}-{b:06}.wpart.tmp."))
            && temp.ends_with(&format!(".{}", child.id())),
        "the temporary names the host and the pid: {temp}"
    );
    // The temporary is not a part: assembling with it fails clearly.
    refused(
        &[
            "assemble",
            s(&plan),
            s(&parts.join(temp)),
            "-o",
            s(&dir.join("x.vdb")),
        ],
        &["truncated"],
    );
    assert!(!dir.join("x.vdb").exists());

    let middle = build_range(&plan, (a, b), &parts);
    // One thread or all: the same bytes.
    let first = build_range_with(&plan, (0, a), &parts, &["--threads", "1"]);
    assemble_matches(&plan, &[&last, &first, &middle], &want, &want_report);
    // A folder of parts is read as its part files (the temporary is skipped).
    assemble_matches(&plan, &[&parts], &want, &want_report);
}

/// A sphere with inside tiles of 128³ voxels (placed by the serial phase, apart from the
/// tiles), with fog, half floats and zip compression (the plan carries the codec), four
/// blocks per tile, one part per tile.
#[test]
fn inside_tiles_fog_and_half_assemble_to_the_untiled_bytes() {
    let m = Model::compile(&whorl::models::builtin("sphere").unwrap()).unwrap();
    let o = SampleOptions::for_resolution(&m, 480, 3.0).unwrap();
    let p = plan(&m, &o).unwrap();
    assert!(
        p.coarse_tiles().phi.tiles(TileLevel::Tile128).count() > 0,
        "the test needs a 128³ inside tile"
    );
    drop(p);
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let model = ["sphere", "--res", "480"];
    let write = ["--fog", "--half", "--compression", "zip"];
    let (want, want_report) = untiled(dir, &model, &write);
    let plan = dir.join("plan.json");
    let mut a = vec!["plan"];
    a.extend_from_slice(&model);
    a.extend_from_slice(&write);
    a.extend_from_slice(&["--tile-blocks", "4", "-o", s(&plan)]);
    ok(&whorl(&a));
    let n = tile_count(&plan);
    assert!(n >= 3, "{n} tiles");
    let parts = dir.join("parts");
    let built: Vec<PathBuf> = (0..n)
        .rev()
        .map(|t| build_range(&plan, (t, t + 1), &parts))
        .collect();
    let refs: Vec<&Path> = built.iter().map(PathBuf::as_path).collect();
    assemble_matches(&plan, &refs, &want, &want_report);
}

/// Every refusal: a plan this binary and model do not give (edited hash, options, version;
/// a changed scene file), bad tile ranges, and parts that are missing, overlapping, foreign,
/// truncated, corrupt or not parts at all. Each is one clear error and writes nothing.
#[test]
fn refusals_are_clear_errors_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let plan = dir.join("plan.json");
    let model = ["helix-100", "--res", "256"];
    let mut a = vec!["plan"];
    a.extend_from_slice(&model);
    a.extend_from_slice(&["--tile-blocks", "1", "-o", s(&plan)]);
    ok(&whorl(&a));
    let n = tile_count(&plan);
    assert!(n >= 4, "{n} tiles");
    let parts = dir.join("parts");
    let p0 = build_range(&plan, (0, 2), &parts);
    let p1 = build_range(&plan, (2, n), &parts);
    let out = dir.join("out.vdb");
    let o = s(&out);

    // Edited plans.
    let edit = |name: &str, f: &dyn Fn(&mut serde_json::Value)| -> PathBuf {
        let mut v = json(&plan);
        f(&mut v);
        let p = dir.join(name);
        std::fs::write(&p, serde_json::to_vec_pretty(&v).unwrap()).unwrap();
        p
    };
    let bad_hash = edit("hash.json", &|v| {
        v["hash"] = "0123456789abcdef0123456789abcdef".into()
    });
    let bad_res = edit("res.json", &|v| v["options"]["res"] = 200.into());
    let bad_version = edit("version.json", &|v| {
        v["whorl_version"] = "0.0.0-other".into()
    });
    let bad_tiles = edit("tiles.json", &|v| {
        let t = v["tiles"].as_array_mut().unwrap();
        let c = t.remove(1);
        t[0]["cells"]
            .as_array_mut()
            .unwrap()
            .extend(c["cells"].as_array().unwrap().iter().cloned());
    });
    // A surface box moved by a voxel (the hash covers it), and one that is no box.
    let bad_box = edit("box.json", &|v| {
        let x = v["surface_box"][1][0].as_f64().unwrap();
        v["surface_box"][1][0] = (x + v["voxel_size"].as_f64().unwrap()).into();
    });
    let nan_box = edit("nan_box.json", &|v| {
        v["surface_box"][0] = [1e30, -1e30, 0.0].into()
    });
    for p in [&bad_hash, &bad_res, &bad_tiles, &bad_box, &nan_box] {
        refused(
            &[
                "build",
                "--plan",
                s(p),
                "--tiles",
                "0..1",
                "--part-out",
                s(&dir.join("no")),
            ],
            &["hash", "make a new plan"],
        );
        refused(&["assemble", s(p), s(&p0), s(&p1), "-o", o], &["hash"]);
    }
    refused(
        &[
            "build",
            "--plan",
            s(&bad_version),
            "--tiles",
            "0",
            "--part-out",
            s(&dir.join("no")),
        ],
        &["0.0.0-other", "make a new plan"],
    );
    assert!(!dir.join("no").exists(), "refused builds write no part");
    std::fs::write(dir.join("junk.json"), b"{\"format\": 1").unwrap();
    refused(
        &[
            "build",
            "--plan",
            s(&dir.join("junk.json")),
            "--tiles",
            "0",
            "--part-out",
            s(&parts),
        ],
        &["junk.json", "not a usable tile plan"],
    );

    // Bad ranges.
    let nn = format!("0..{}", n + 1);
    for (r, words) in [
        (nn.as_str(), &["not a non-empty range"][..]),
        ("3..3", &["empty"][..]),
        ("x..2", &["not a tile range"][..]),
    ] {
        refused(
            &[
                "build",
                "--plan",
                s(&plan),
                "--tiles",
                r,
                "--part-out",
                s(&parts),
            ],
            words,
        );
    }

    // A scene file changed after planning.
    let scene = dir.join("ball.ron");
    ok(&whorl(&["scene", "sphere", "-o", s(&scene)]));
    let splan = dir.join("scene-plan.json");
    ok(&whorl(&["plan", s(&scene), "--res", "64", "-o", s(&splan)]));
    let text = std::fs::read_to_string(&scene).unwrap();
    std::fs::write(&scene, format!("{text}\n// edited\n")).unwrap();
    refused(
        &[
            "build",
            "--plan",
            s(&splan),
            "--tiles",
            "0",
            "--part-out",
            s(&parts),
        ],
        &["hash", "scene"],
    );

    // Parts: a gap, an overlap, a foreign part.
    refused(
        &["assemble", s(&plan), s(&p1), "-o", o],
        &["no part covers the tiles 0..2"],
    );
    refused(
        &["assemble", s(&plan), s(&p0), "-o", o],
        &[&format!("no part covers the tiles 2..{n}")],
    );
    let extra = dir.join("extra");
    let p_over = build_range(&plan, (1, 3), &extra);
    refused(
        &["assemble", s(&plan), s(&p0), s(&p_over), s(&p1), "-o", o],
        &["both hold tile 1"],
    );
    refused(
        &["assemble", s(&plan), s(&p0), s(&p0), s(&p1), "-o", o],
        &["both hold tile 0"],
    );
    let other = dir.join("other.json");
    ok(&whorl(&[
        "plan",
        "helix-100",
        "--res",
        "256",
        "--seed",
        "2",
        "--tile-blocks",
        "2",
        "-o",
        s(&other),
    ]));
    let foreign = build_range(&other, (0, 1), &dir.join("foreign"));
    refused(
        &["assemble", s(&plan), s(&foreign), s(&p1), "-o", o],
        &["built for another plan"],
    );

    // Damaged parts: truncated, one byte flipped, trailing bytes, not a part, empty.
    let bytes = std::fs::read(&p1).unwrap();
    let damaged = |name: &str, b: &[u8]| -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, b).unwrap();
        p
    };
    let cut = damaged("cut.wpart", &bytes[..bytes.len() / 2]);
    let mut flipped = bytes.clone();
    flipped[bytes.len() / 2] ^= 0x10;
    let flipped = damaged("flipped.wpart", &flipped);
    let mut long = bytes.clone();
    long.extend_from_slice(b"more");
    let long = damaged("long.wpart", &long);
    let text = damaged("text.wpart", b"not a part at all");
    let empty = damaged("empty.wpart", b"");
    for (p, words) in [
        (&cut, &["truncated", "cut.wpart"][..]),
        (&flipped, &["corrupt", "checksum", "flipped.wpart"][..]),
        (&long, &["corrupt", "long.wpart"][..]),
        (&text, &["not a Whorl part file", "text.wpart"][..]),
        (&empty, &["not a Whorl part file"][..]),
    ] {
        refused(&["assemble", s(&plan), s(&p0), s(p), "-o", o], words);
    }
    assert!(!out.exists(), "no refusal wrote the output");
    let stray: Vec<String> = names(dir)
        .into_iter()
        .filter(|x| x.starts_with('.'))
        .collect();
    assert!(stray.is_empty(), "temporaries left: {stray:?}");
    // And the good parts still assemble.
    ok(&whorl(&["assemble", s(&plan), s(&p1), s(&p0), "-o", o]));
    assert!(out.is_file());
}
