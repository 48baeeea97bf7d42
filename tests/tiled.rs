//! Tiled builds (`whorl build --tile-blocks K` / `--max-memory`): the same `.vdb` bytes as the
//! untiled build, at any tile size and thread count, with the same counters; a killed tiled
//! build leaves no partial output.

use std::path::{Path, PathBuf};
use std::process::Command;

use whorl::blobtree::Model;
use whorl::grid::TileLevel;
use whorl::io::vdb::{TiledWriter, VdbOptions, WriteOptions, write_level_set};
use whorl::level_set::NarrowBandOptions;
use whorl::sample::{SampleOptions, plan};
use whorl::{BuildOptions, ModelSpec};

fn whorl(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_whorl"))
        .args(args)
        .output()
        .expect("run whorl")
}

fn ok(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The untiled and tiled (each `k`) files of `model` at `res`, through the library.
fn library_files(dir: &Path, name: &str, res: u32, ks: &[usize], fog: bool, half: bool) {
    let wopts = VdbOptions {
        fog,
        write: WriteOptions {
            half,
            ..Default::default()
        },
    };
    let built = whorl::build(
        &ModelSpec::builtin(name),
        &BuildOptions::at_resolution(res).band(3.0),
    )
    .unwrap();
    let counters = built.stats.counters.clone();
    let ls = built.into_level_set();
    let untiled = dir.join(format!("{name}-untiled.vdb"));
    write_level_set(&untiled, &ls, &wopts).unwrap();
    // The tiled builder itself, on the sampler's plan.
    let m = Model::compile(&whorl::models::builtin(name).unwrap()).unwrap();
    let o = SampleOptions::for_resolution(&m, res, 3.0).unwrap();
    let nb = NarrowBandOptions::default();
    let p = plan(&m, &o).unwrap();
    assert!(p.cells().len() > 1, "{name}: several 128³ cells");
    for &k in ks {
        let path = dir.join(format!("{name}-k{k}.vdb"));
        let w = TiledWriter::new(&path, &wopts).unwrap();
        let st = whorl::tiled::build_tiled(&m, &p, &nb, k, w, &mut |_, _| {}).unwrap();
        assert_eq!(st.counters, counters, "{name} k={k}: counters add up");
        assert_eq!(st.active_voxels, ls.surface().active_voxel_count());
        assert_eq!(st.leaf_count, ls.surface().leaf_count());
        assert_eq!(st.tiles, p.cells().len().div_ceil(k));
        let a = std::fs::read(&untiled).unwrap();
        let b = std::fs::read(&path).unwrap();
        assert!(a == b, "{name} res {res} k={k}: tiled bytes differ");
    }
    // Spill files are gone.
    for e in std::fs::read_dir(dir).unwrap() {
        let n = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!n.starts_with('.'), "left over: {n}");
    }
}

#[test]
fn tiled_files_are_byte_identical_to_untiled() {
    let dir = tempfile::tempdir().unwrap();
    library_files(dir.path(), "helix-100", 256, &[1, 3], false, false);
    library_files(dir.path(), "murex", 128, &[1, 3], false, false);
    // Fog and half floats go through the same parts.
    library_files(dir.path(), "torus", 300, &[1, 5], true, true);
}

/// A sphere large enough for inside tiles of 128³ voxels (placed by the serial phase, so
/// added to the file apart from the tiles).
#[test]
fn coarse_inside_tiles_are_placed_as_untiled() {
    let opts = BuildOptions::at_resolution(480).band(3.0);
    let ls = whorl::build(&ModelSpec::builtin("sphere"), &opts)
        .unwrap()
        .into_level_set();
    assert!(
        ls.surface().tiles(TileLevel::Tile128).count() > 0,
        "the test needs a 128³ inside tile"
    );
    drop(ls);
    let dir = tempfile::tempdir().unwrap();
    library_files(dir.path(), "sphere", 480, &[4], false, false);
}

fn args(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

fn build(dir: &Path, name: &str, extra: &[&str]) -> (PathBuf, String) {
    let out = dir.join(name);
    let mut args = vec!["build", "-o", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = whorl(&args);
    ok(&o);
    (out, String::from_utf8_lossy(&o.stderr).into_owned())
}

#[test]
fn cli_tiles_are_identical_at_every_thread_count_and_budget() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = ["helix-200", "--res", "300"];
    let with = |more: &[&str]| -> Vec<String> {
        base.iter()
            .chain(more)
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
    };
    let u = with(&[
        "--threads",
        "2",
        "--report",
        d.join("u.json").to_str().unwrap(),
    ]);
    let (untiled, msg) = build(d, "u.vdb", &args(&u));
    assert!(!msg.contains("tiles"), "{msg}");
    let mut files = Vec::new();
    for (name, more) in [
        ("t1.vdb", vec!["--threads", "1", "--tile-blocks", "2"]),
        ("t2.vdb", vec!["--threads", "2", "--tile-blocks", "2"]),
        ("m.vdb", vec!["--threads", "2", "--max-memory", "1M"]),
    ] {
        let report = d.join(format!("{name}.json"));
        let mut m = more.clone();
        m.extend(["--report", report.to_str().unwrap()]);
        let (f, msg) = build(d, name, &args(&with(&m)));
        assert!(msg.contains("tiles of"), "{name}: {msg}");
        files.push((f, report));
    }
    let a = std::fs::read(&untiled).unwrap();
    let ru: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("u.json")).unwrap()).unwrap();
    assert_eq!(ru["memory"]["tiled"], false);
    for (f, report) in files {
        assert!(a == std::fs::read(&f).unwrap(), "{}", f.display());
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(report).unwrap()).unwrap();
        assert_eq!(r["counters"], ru["counters"], "{}", f.display());
        assert_eq!(r["active_voxels"], ru["active_voxels"]);
        assert_eq!(r["leaf_count"], ru["leaf_count"]);
        assert_eq!(r["memory"]["tiled"], true);
    }
}

#[test]
fn bad_sizes_and_tiled_meshes_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.vdb");
    let o = out.to_str().unwrap();
    for bad in ["8Q", "abc", "", "-1G", "0", "1.2.3M"] {
        let flag = format!("--max-memory={bad}");
        let r = whorl(&["build", "sphere", "--res", "32", "-o", o, &flag]);
        assert!(!r.status.success(), "{bad}");
        let e = String::from_utf8_lossy(&r.stderr);
        assert!(e.contains("memory size"), "{bad}: {e}");
    }
    let mesh = dir.path().join("x.ply");
    let r = whorl(&[
        "build",
        "sphere",
        "--res",
        "32",
        "-o",
        o,
        "--tile-blocks",
        "1",
        "--mesh",
        mesh.to_str().unwrap(),
    ]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("--mesh and --preview"));
    assert!(!out.exists() && !mesh.exists());
    // Sizes that parse.
    for good in ["8G", "512M", "64k", "1.5GiB", "1000000"] {
        let r = whorl(&[
            "build",
            "sphere",
            "--res",
            "32",
            "-o",
            o,
            "--max-memory",
            good,
        ]);
        ok(&r);
    }
}

#[test]
fn a_killed_tiled_build_leaves_no_partial_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("big.vdb");
    let mut child = Command::new(env!("CARGO_BIN_EXE_whorl"))
        .args(["build", "murex", "--res", "512", "--tile-blocks", "1", "-o"])
        .arg(&out)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the tiles are being spilled, then kill.
    let t0 = std::time::Instant::now();
    let spilling = |d: &Path| {
        std::fs::read_dir(d).unwrap().any(|e| {
            let e = e.unwrap();
            e.file_name().to_string_lossy().starts_with(".big.vdb.tmp")
                && e.metadata().unwrap().len() > 0
        })
    };
    while !spilling(dir.path()) {
        assert!(t0.elapsed().as_secs() < 120, "no spill file appeared");
        assert!(child.try_wait().unwrap().is_none(), "finished too soon");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!out.exists(), "no partial output");
    for e in std::fs::read_dir(dir.path()).unwrap() {
        let n = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(n.starts_with(".big.vdb.tmp"), "unexpected file {n}");
    }
    // The next tiled build of the same output removes the killed run's spill files (its
    // process is gone) but not those of a running process (this test's), and leaves none of
    // its own.
    let live = dir
        .path()
        .join(format!(".big.vdb.tmp{}.surface", std::process::id()));
    std::fs::write(&live, b"in use").unwrap();
    let r = whorl(&[
        "build",
        "helix-100",
        "--res",
        "128",
        "--tile-blocks",
        "1",
        "-o",
        out.to_str().unwrap(),
    ]);
    ok(&r);
    assert!(out.is_file());
    let mut left: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    let live_name = live.file_name().unwrap().to_string_lossy().into_owned();
    assert_eq!(left, vec![live_name, "big.vdb".to_string()]);
}
