//! End-to-end tests of the `whorl` command line: scenes, models, errors.

use std::path::Path;
use std::process::Command;

use glam::Vec3A;
use whorl::blobtree::Scene;
use whorl::blobtree::{Evaluator, Model, Want};

fn whorl(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_whorl"))
        .args(args)
        .output()
        .expect("run whorl")
}

#[test]
fn scene_of_a_builtin_evaluates_bit_identically() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("h.ron");
    let out = whorl(&["scene", "helix-100", "-o", path.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let scene = Scene::load(&path).unwrap();
    let loaded = Model::compile(&scene.root).unwrap();
    let builtin = Model::compile(&whorl::models::builtin("helix-100").unwrap()).unwrap();
    assert_eq!(loaded.primitive_count(), 100);
    // A deterministic cloud of points over the helix's box, some on the surface band.
    let b = builtin.support();
    let mut ev = Evaluator::new();
    let mut s = 0x9e3779b97f4a7c15u64;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 40) as f32 / (1u64 << 24) as f32
    };
    let mut inside = 0;
    for _ in 0..20_000 {
        let p = b.min + (b.max - b.min) * Vec3A::new(next(), next(), next());
        let x = ev.eval_point(&builtin, builtin.program(), p, Want::ALL);
        let y = ev.eval_point(&loaded, loaded.program(), p, Want::ALL);
        assert_eq!(x.field.to_bits(), y.field.to_bits(), "field at {p}");
        assert_eq!(
            x.gradient.to_array().map(f32::to_bits),
            y.gradient.to_array().map(f32::to_bits)
        );
        inside += (x.field > 0.5) as usize;
    }
    assert!(inside > 0, "the sample points must reach the inside");
    // Writing the loaded scene again gives the same text.
    let again = dir.path().join("h2.ron");
    let out = whorl(&[
        "scene",
        path.to_str().unwrap(),
        "-o",
        again.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    assert_eq!(
        std::fs::read(&path).unwrap(),
        std::fs::read(&again).unwrap()
    );
}

#[test]
fn scene_errors_name_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.ron");
    std::fs::write(
        &path,
        "// a bad scene\nScene(\n  root: Blend(children: [\n    Primitive(skeleton: Point(center: (0.0, 0.0, 0.0)), radius: 1.0),\n    Primitive(\n      skeleton: Point(center: (1.0, 0.0, 0.0)),\n      radius: -2.0,\n    ),\n  ]),\n)\n",
    )
    .unwrap();
    let out = whorl(&["build", path.to_str().unwrap(), "--res", "16"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    let want = format!("{}:7:", path.display());
    assert!(err.contains(&want), "expected {want} in: {err}");
    assert!(err.contains("radius"), "{err}");
    assert_eq!(err.lines().count(), 1, "one clear line: {err}");
}

#[test]
fn unknown_models_and_bad_options_are_one_line_errors() {
    for args in [
        vec!["build", "no-such-model"],
        vec!["build", "sphere", "--res", "1"],
        vec!["build", "sphere", "--band", "0"],
        vec!["build", "sphere", "--threads", "0"],
        vec!["build", "missing.ron"],
    ] {
        let out = whorl(&args);
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.starts_with("whorl: error:"), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn models_lists_every_builtin() {
    let out = whorl(&["models"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for b in whorl::models::BUILTINS {
        assert!(text.contains(b.name), "{} missing", b.name);
        // Every listed concrete name builds a model.
        let name = b.name.replace("-N", "-10");
        assert!(whorl::models::builtin(&name).is_ok(), "{name}");
    }
}

#[test]
fn example_scenes_load_and_build() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("volumes");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "ron") {
            let tmp = tempfile::tempdir().unwrap();
            let report = tmp.path().join("r.json");
            let out = whorl(&[
                "build",
                p.to_str().unwrap(),
                "--res",
                "32",
                "--report",
                report.to_str().unwrap(),
            ]);
            assert!(
                out.status.success(),
                "{}: {}",
                p.display(),
                String::from_utf8_lossy(&out.stderr)
            );
            let r: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
            assert!(r["active_voxels"].as_u64().unwrap() > 0);
            for key in [
                "model",
                "resolution",
                "voxel_size",
                "band_voxels",
                "bbox_min",
                "bbox_max",
                "active_voxels",
                "leaf_count",
                "primitive_count",
                "field_evaluations",
                "dense_evaluations",
                "primitive_evaluations",
                "timings",
                "peak_rss_bytes",
                "grids",
                "outputs",
            ] {
                assert!(r.get(key).is_some(), "report lacks {key}");
            }
            assert!(r["timings"]["total"].as_f64().unwrap() > 0.0);
            n += 1;
        }
    }
    assert!(n >= 3, "volumes/ holds the example scenes");
}
