//! The same model, seed and options give byte-identical files at any thread count: the `.vdb`,
//! the mesh and the preview of `whorl build`, and the thickness grid of `whorl thickness`.

use std::path::Path;
use std::process::Command;

fn whorl(dir: &Path, args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_whorl"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run whorl");
    assert!(
        o.status.success(),
        "whorl {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn bytes(dir: &Path, name: &str) -> Vec<u8> {
    std::fs::read(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn build_outputs_are_identical_at_one_two_and_three_threads() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for t in ["1", "2", "3"] {
        let (vdb, ply, png) = (
            format!("m{t}.vdb"),
            format!("m{t}.ply"),
            format!("m{t}.png"),
        );
        whorl(
            d,
            &[
                "build",
                "murex",
                "--res",
                "96",
                "--seed",
                "7",
                "--threads",
                t,
                "-o",
                &vdb,
                "--fog",
                "--mesh",
                &ply,
                "--preview",
                &png,
            ],
        );
    }
    for ext in ["vdb", "ply", "png"] {
        let one = bytes(d, &format!("m1.{ext}"));
        assert!(one.len() > 1000, "m1.{ext} is not empty");
        for t in ["2", "3"] {
            assert!(
                one == bytes(d, &format!("m{t}.{ext}")),
                ".{ext} differs between 1 and {t} threads"
            );
        }
    }
}

#[test]
fn thickness_is_identical_at_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    whorl(d, &["build", "torus", "--res", "64", "-o", "t.vdb"]);
    for t in ["1", "2"] {
        let out = format!("th{t}.vdb");
        whorl(d, &["thickness", "t.vdb", "--threads", t, "-o", &out]);
    }
    assert!(bytes(d, "th1.vdb") == bytes(d, "th2.vdb"));
}
