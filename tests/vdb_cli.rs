//! `whorl build -o FILE.vdb [--fog] [--half] [--compression C]` and `whorl info FILE.vdb
//! [--json]` end to end: the grids written, the report's outputs, the JSON listing, and one
//! clear error (naming the file) for a bad file, never a panic or a partial output.

use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value;
use vdb_util::assert_same_grid;

mod vdb_util;

fn whorl(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_whorl"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the whorl binary runs")
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

#[test]
fn build_writes_a_vdb_and_info_lists_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&whorl(
        &[
            "build",
            "sphere",
            "--res",
            "24",
            "-o",
            "out/s.vdb",
            "--fog",
            "--report",
            "r.json",
        ],
        d,
    ));
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("r.json")).unwrap()).unwrap();
    assert_eq!(report["outputs"][0], "out/s.vdb");
    let info: Value =
        serde_json::from_str(&ok(&whorl(&["info", "out/s.vdb", "--json"], d))).unwrap();
    let grids = info["grids"].as_array().unwrap();
    let names: Vec<&str> = grids.iter().map(|g| g["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["surface", "color", "part", "density"]);
    let surface = &grids[0];
    assert_eq!(surface["type"], "Tree_float_5_4_3");
    assert_eq!(surface["class"], "level set");
    assert_eq!(surface["active_voxels"], report["active_voxels"]);
    assert_eq!(surface["leaf_count"], report["leaf_count"]);
    assert_eq!(surface["transform"]["map"], "UniformScaleMap");
    let h = report["voxel_size"].as_f64().unwrap();
    assert!((surface["voxel_size"][0].as_f64().unwrap() - h).abs() < 1e-12);
    assert_eq!(surface["compression"], "blosc + active values");
    assert_eq!(surface["metadata"]["creator"], whorl::io::vdb::CREATOR);
    assert_eq!(grids[1]["type"], "Tree_vec3s_5_4_3");
    assert_eq!(grids[2]["type"], "Tree_int32_5_4_3");
    assert_eq!(grids[3]["class"], "fog volume");
    let text = ok(&whorl(&["info", "out/s.vdb"], d));
    assert!(
        text.contains("surface (Tree_float_5_4_3, level set)"),
        "{text}"
    );

    // Half floats.
    ok(&whorl(
        &["build", "sphere", "--res", "24", "-o", "h.vdb", "--half"],
        d,
    ));
    let info: Value = serde_json::from_str(&ok(&whorl(&["info", "h.vdb", "--json"], d))).unwrap();
    assert_eq!(info["grids"][0]["type"], "Tree_float_5_4_3_HalfFloat");
    assert_eq!(info["grids"][2]["type"], "Tree_int32_5_4_3");
    assert_eq!(info["grids"].as_array().unwrap().len(), 3);
}

#[test]
fn bad_files_give_one_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&whorl(
        &["build", "sphere", "--res", "16", "-o", "s.vdb"],
        d,
    ));
    let bytes = std::fs::read(d.join("s.vdb")).unwrap();
    std::fs::write(d.join("cut.vdb"), &bytes[..bytes.len() / 2]).unwrap();
    let out = whorl(&["info", "cut.vdb"], d);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cannot read cut.vdb") && err.contains("byte"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");

    let out = whorl(&["info", "missing.vdb"], d);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.vdb"));

    // An output that cannot be written leaves nothing behind.
    std::fs::create_dir(d.join("taken.vdb")).unwrap();
    let out = whorl(&["build", "sphere", "--res", "16", "-o", "taken.vdb"], d);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("taken.vdb"));
    let leftovers: Vec<_> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    // --fog and --half need -o.
    assert!(
        !whorl(&["build", "sphere", "--res", "16", "--fog"], d)
            .status
            .success()
    );
}

/// `--compression` reaches the file: each codec's header flags are OpenVDB's constants for it
/// (`io/Compression.h`: ZIP 0x1, ACTIVE_MASK 0x2, BLOSC 0x4), the decoded grids are the same
/// bits whatever the codec, a tiled build writes the untiled bytes with it, and an unknown
/// name is refused before any work. (OpenVDB reading every codec is `vdb_openvdb`'s test.)
#[test]
fn compression_flag_selects_the_codec() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let expected = [
        ("blosc", 0x6),
        ("zip", 0x3),
        ("active-mask", 0x2),
        ("none", 0x0),
    ];
    // `whorl build torus --res 40 -o FILE --compression CODEC [EXTRA…]`.
    let torus = |file: &str, codec: &str, extra: &[&str]| {
        let mut args = vec![
            "build",
            "torus",
            "--res",
            "40",
            "-o",
            file,
            "--compression",
            codec,
        ];
        args.extend_from_slice(extra);
        whorl(&args, d)
    };
    let mut first: Option<whorl::LevelSet> = None;
    for (name, flags) in expected {
        let file = format!("{name}.vdb");
        ok(&torus(&file, name, &[]));
        let vdb = whorl::io::vdb::read(&d.join(&file)).unwrap();
        for s in &vdb.storage {
            assert_eq!(s.compression, flags, "{name}: {}", s.unique_name);
        }
        let ls = whorl::read_level_set(&d.join(&file), &Default::default())
            .unwrap()
            .level_set;
        match &first {
            None => first = Some(ls),
            Some(f) => {
                assert_same_grid(f.surface(), ls.surface(), name);
                assert_same_grid(f.color(), ls.color(), name);
                assert_same_grid(f.part(), ls.part(), name);
            }
        }
    }
    ok(&torus("zt.vdb", "zip", &["--tile-blocks", "1"]));
    assert_eq!(
        std::fs::read(d.join("zt.vdb")).unwrap(),
        std::fs::read(d.join("zip.vdb")).unwrap()
    );
    let out = torus("x.vdb", "lzma", &[]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("'lzma' is not a compression"), "{err}");
    assert!(!d.join("x.vdb").exists());
}
