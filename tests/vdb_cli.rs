//! `whorl build -o FILE.vdb [--fog] [--half]` and `whorl info FILE.vdb [--json]` end to end:
//! the grids written, the report's outputs, the JSON listing, and one clear error (naming
//! the file) for a bad file, never a panic or a partial output.

use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value;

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
