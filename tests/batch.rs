//! `whorl batch`: jobs that fail do not stop the others, `--resume` redoes nothing that is
//! complete and up to date, changed settings are redone, bad batch files give one clear error,
//! and a batch killed in the middle leaves no partial output and resumes to completion.

use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, SystemTime};

fn whorl(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_whorl"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run whorl")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The summary row of `job` in the batch's standard output.
fn row(o: &Output, job: &str) -> String {
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .find(|l| l.split_whitespace().next() == Some(job))
        .unwrap_or_else(|| panic!("no summary row for {job} in:\n{}", text(o)))
        .to_string()
}

fn mtime(p: &Path) -> SystemTime {
    std::fs::metadata(p).unwrap().modified().unwrap()
}

const THREE_JOBS: &str = r#"
[[job]]
name = "first"
model = "sphere"
res = 48
output = "out/first.vdb"
report = "out/first.json"

[[job]]
name = "second"
model = "no-such-model"
res = 48
output = "out/second.vdb"

[[job]]
name = "third"
model = "scene.ron"
res = 48
output = "out/third.vdb"
mesh = "out/third.ply"
thickness = "out/third-thickness.json"
"#;

fn setup() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let o = whorl(dir.path(), &["scene", "torus", "-o", "scene.ron"]);
    assert!(o.status.success(), "{}", text(&o));
    std::fs::write(dir.path().join("jobs.toml"), THREE_JOBS).unwrap();
    dir
}

#[test]
fn a_broken_job_fails_alone_and_resume_redoes_nothing() {
    let dir = setup();
    let d = dir.path();
    let o = whorl(d, &["batch", "jobs.toml", "--quiet"]);
    assert!(!o.status.success(), "a failed job makes the batch fail");
    assert!(row(&o, "first").contains(" ok "), "{}", text(&o));
    assert!(row(&o, "third").contains(" ok "), "{}", text(&o));
    let second = row(&o, "second");
    assert!(
        second.contains("FAILED") && second.contains("unknown model 'no-such-model'"),
        "the summary names the error: {second}"
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("1 of 3 jobs failed"));
    let outputs = [
        "out/first.vdb",
        "out/first.json",
        "out/third.vdb",
        "out/third.ply",
        "out/third-thickness.json",
    ];
    for p in outputs {
        assert!(d.join(p).is_file(), "{p} written");
    }
    assert!(!d.join("out/second.vdb").exists());
    // The outputs are real: the .vdb files read back with a level set, the thickness of the
    // torus (tube radius 0.25) is the tube's diameter.
    for p in ["out/first.vdb", "out/third.vdb"] {
        let f = whorl::io::vdb::read(&d.join(p)).unwrap();
        assert!(f.grids.iter().any(|g| g.name == "surface"), "{p}");
    }
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("out/third-thickness.json")).unwrap())
            .unwrap();
    let median = t["percentiles"]["50"].as_f64().unwrap();
    assert!((median - 0.5).abs() < 0.05, "torus wall thickness {median}");

    let before: Vec<SystemTime> = outputs.iter().map(|p| mtime(&d.join(p))).collect();
    std::thread::sleep(Duration::from_millis(20));
    let o = whorl(d, &["batch", "jobs.toml", "--resume", "--quiet"]);
    assert!(!o.status.success(), "the broken job still fails");
    assert!(row(&o, "first").contains("skipped"), "{}", text(&o));
    assert!(row(&o, "third").contains("skipped"), "{}", text(&o));
    let after: Vec<SystemTime> = outputs.iter().map(|p| mtime(&d.join(p))).collect();
    assert_eq!(before, after, "--resume rewrote nothing");

    // A changed setting (or a changed scene file) is redone.
    let changed = THREE_JOBS.replacen("res = 48", "res = 40", 1);
    std::fs::write(d.join("jobs.toml"), changed).unwrap();
    let mut scene = std::fs::read_to_string(d.join("scene.ron")).unwrap();
    scene.push('\n');
    std::fs::write(d.join("scene.ron"), scene).unwrap();
    let o = whorl(d, &["batch", "jobs.toml", "--resume", "--quiet"]);
    assert!(row(&o, "first").contains(" ok "), "{}", text(&o));
    assert!(row(&o, "third").contains(" ok "), "{}", text(&o));
}

#[test]
fn bad_batch_files_give_one_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: &[(&str, &str)] = &[
        (
            "[[job]]\nname = \"a\"\nmodel = \"sphere\"\nres = \"big\"\n",
            "line 4",
        ),
        (
            "[[job]]\nname = \"a\"\nmodel = \"sphere\"\ncolour = 1\n",
            "colour",
        ),
        ("[[job]]\nname = \"a\"\n", "model"),
        ("", "no [[job]] tables"),
        (
            "[[job]]\nname = \"a\"\nmodel = \"sphere\"\noutput = \"a.vdb\"\n[[job]]\nname = \"a\"\nmodel = \"torus\"\noutput = \"b.vdb\"\n",
            "two jobs are named 'a'",
        ),
    ];
    for (k, (toml, want)) in cases.iter().enumerate() {
        let name = format!("bad{k}.toml");
        std::fs::write(d.join(&name), toml).unwrap();
        let o = whorl(d, &["batch", &name, "--quiet"]);
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(&name) && err.contains(want),
            "case {k}: expected the file name and '{want}' in: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    // A job that writes nothing, or thickness without a .vdb, fails alone with a reason.
    std::fs::write(
        d.join("jobs.toml"),
        "[[job]]\nname = \"idle\"\nmodel = \"sphere\"\n\n[[job]]\nname = \"t\"\nmodel = \"sphere\"\nthickness = \"t.json\"\n",
    )
    .unwrap();
    let o = whorl(d, &["batch", "jobs.toml", "--quiet"]);
    assert!(row(&o, "idle").contains("writes nothing"), "{}", text(&o));
    assert!(
        row(&o, "t").contains("thickness needs output"),
        "{}",
        text(&o)
    );
}

#[cfg(unix)]
#[test]
fn a_killed_batch_leaves_no_partial_output_and_resumes() {
    use std::os::unix::process::CommandExt;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Two jobs long enough to be killed in the middle.
    let jobs = r#"
[[job]]
name = "a"
model = "helix-1000"
res = 320
output = "out/a.vdb"
mesh = "out/a.ply"

[[job]]
name = "b"
model = "helix-300"
res = 320
output = "out/b.vdb"
"#;
    std::fs::write(d.join("jobs.toml"), jobs).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_whorl"))
        .args(["batch", "jobs.toml", "--quiet"])
        .current_dir(d)
        .process_group(0)
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    // Kill the batch and its job processes, as a terminal's interrupt would.
    let pgid = child.id().to_string();
    let killed = Command::new("kill")
        .args(["-KILL", "--", &format!("-{pgid}")])
        .status()
        .unwrap();
    assert!(killed.success());
    let _ = child.wait();
    // Whatever exists under a final name is complete.
    if let Ok(entries) = std::fs::read_dir(d.join("out")) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') {
                continue; // a temporary of the killed write
            }
            if name.ends_with(".vdb") {
                whorl::io::vdb::read(&e.path())
                    .unwrap_or_else(|err| panic!("{name} is partial: {err}"));
            }
        }
    }
    let o = whorl(d, &["batch", "jobs.toml", "--resume", "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    for p in ["out/a.vdb", "out/a.ply", "out/b.vdb"] {
        assert!(d.join(p).is_file(), "{p}");
    }
    let left: Vec<String> = std::fs::read_dir(d.join("out"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(
        left.is_empty(),
        "temporaries left after the resumed run: {left:?}"
    );
}
