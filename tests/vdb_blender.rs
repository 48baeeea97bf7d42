//! Blender as a reader of Whorl's `.vdb` files: Debian's `blender` (headless, `-b`) runs
//! `tools/vdb_blender.py`, which loads the file as a Volume object, lists its grids and runs
//! Volume to Mesh (OpenVDB's `volumeToMesh` inside Blender) on one of them.
//!
//! The expected values are independent of Whorl's reader: the grid names and Blender's data
//! types for float, vec3 and int32 grids, and the size of Blender's mesh against Whorl's own
//! mesher on the same file (both put one vertex or one quad per crossed voxel edge of the
//! zero level set: on murex res 256, 224,116 faces and 224,116 vertices), to 1%.
//!
//! Compiled with the feature `oracles` only. These tests fail, never skip, when Blender is
//! missing: `tools/test` installs it.

use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value;

fn whorl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_whorl"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(args: &[&str]) -> String {
    let o = whorl(args);
    assert!(
        o.status.success(),
        "whorl {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs the Blender script on `file` (grid `grid`) and returns its `VDB_BLENDER` JSON line.
fn blender(file: &Path, grid: &str) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/vdb_blender.py");
    let out = Command::new("blender")
        .args(["-b", "--factory-startup", "--python"])
        .arg(&script)
        .arg("--")
        .arg(file)
        .arg(grid)
        .output()
        .unwrap_or_else(|e| {
            panic!("cannot run blender: {e} (run tools/test, which installs Debian's blender)")
        });
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "blender failed ({}):\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let line = stdout
        .lines()
        .find_map(|l| l.strip_prefix("VDB_BLENDER "))
        .unwrap_or_else(|| panic!("no VDB_BLENDER line in:\n{stdout}"));
    serde_json::from_str(line).unwrap()
}

fn grid_types(v: &Value) -> Vec<(String, String)> {
    let mut g: Vec<(String, String)> = v["grids"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| {
            (
                g["name"].as_str().unwrap().to_string(),
                g["data_type"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    g.sort();
    g
}

/// Whorl's mesh vertex count for `file` (from `whorl mesh --report`).
fn whorl_vertices(file: &Path, dir: &Path) -> f64 {
    let ply = dir.join("m.ply");
    let rep = dir.join("m.json");
    ok(&[
        "mesh",
        file.to_str().unwrap(),
        "-o",
        ply.to_str().unwrap(),
        "--report",
        rep.to_str().unwrap(),
    ]);
    let r: Value = serde_json::from_str(&std::fs::read_to_string(rep).unwrap()).unwrap();
    r["vertices"].as_f64().unwrap()
}

#[test]
fn blender_reads_the_grids_and_meshes_the_surface() {
    let dir = tempfile::tempdir().unwrap();
    for half in [false, true] {
        let file = dir.path().join(if half { "h.vdb" } else { "f.vdb" });
        let f = file.to_str().unwrap();
        let mut args = vec![
            "build",
            "volumes/textured-blend.ron",
            "--res",
            "96",
            "-o",
            f,
        ];
        args.push("--fog");
        if half {
            args.push("--half");
        }
        let o = Command::new(env!("CARGO_BIN_EXE_whorl"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(&args)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v = blender(&file, "surface");
        let want = [
            ("color", "VECTOR_FLOAT"),
            ("density", "FLOAT"),
            ("part", "INT"),
            ("surface", "FLOAT"),
        ]
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .to_vec();
        assert_eq!(grid_types(&v), want, "half = {half}");
        let faces = v["faces"].as_f64().unwrap();
        let ours = whorl_vertices(&file, dir.path());
        assert!(
            (faces - ours).abs() <= 0.01 * ours,
            "half = {half}: Blender's Volume to Mesh has {faces} faces, Whorl's mesh {ours} vertices"
        );
        // The fog volume meshes too (threshold 0.5: the surface).
        let d = blender(&file, "density");
        let df = d["faces"].as_f64().unwrap();
        assert!(
            (df - ours).abs() <= 0.1 * ours,
            "half = {half}: density mesh {df} faces against {ours}"
        );
    }
}
