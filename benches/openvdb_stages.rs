//! Each stage of Whorl against its OpenVDB counterpart on the same grid, in one run
//! (the table is in docs/openvdb-stages.md):
//!
//! | Whorl | OpenVDB |
//! |---|---|
//! | `io::vdb::read` (every grid) | `io::File::getGrids`, delayed loading off |
//! | `io::vdb::write_refs`, blosc (the default of both) and zip | `io::File::write`, blosc and zip |
//! | `ops::narrow_band_of_grids` of the `surface` grid | `tools::sdfToSdf` (and `tools::levelSetRebuild`) |
//! | `mesh::extract_level_set_with`, no attributes | `tools::volumeToMesh` |
//!
//! Run with `cargo bench --bench openvdb_stages`. The file is `$WHORL_STAGES_VDB`, or else a
//! murex built at `$WHORL_STAGES_RES` (default 256) into `target/stages/`; writes go to the
//! file's folder (so both writers write to the same disk). `$WHORL_STAGES_REPEAT` (default 3)
//! runs of each stage, the best kept. OpenVDB's side is `tools/openvdb_stages.cpp`, compiled
//! here with g++ into `target/openvdb_stages` when missing (it needs Debian's
//! `libopenvdb-dev` and `libboost-dev`). Prints the table in Markdown, with CPU time / wall
//! time per stage and the machine's load average. `$WHORL_STAGES_ONLY=read,write_zip` (stage names of the table)
//! runs only those stages of Whorl and not OpenVDB's driver: for profiling one stage.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use whorl::io::vdb::{self, Compression, WriteOptions};
use whorl::mesh::{MeshAttributes, MeshOptions};
use whorl::ops::{NarrowBandOptions, narrow_band_of_grids};

#[path = "util/cpu.rs"]
mod cpu;
use cpu::cpu_seconds;

/// Wall and CPU seconds of the fastest of `repeat` runs.
#[derive(Clone, Copy)]
struct Timing {
    wall: f64,
    cpu: f64,
}

fn best_of<R>(repeat: usize, mut f: impl FnMut() -> R) -> (Timing, R) {
    let mut best: Option<(Timing, R)> = None;
    for _ in 0..repeat.max(1) {
        let c0 = cpu_seconds();
        let t0 = Instant::now();
        let r = f();
        let t = Timing {
            wall: t0.elapsed().as_secs_f64(),
            cpu: cpu_seconds() - c0,
        };
        if best.as_ref().is_none_or(|(b, _)| t.wall < b.wall) {
            best = Some((t, r));
        }
    }
    best.expect("at least one run")
}

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The input file: `$WHORL_STAGES_VDB`, or a murex built for the run.
fn input(root: &Path) -> PathBuf {
    if let Some(p) = std::env::var_os("WHORL_STAGES_VDB") {
        return PathBuf::from(p);
    }
    let res = env_usize("WHORL_STAGES_RES", 256) as u32;
    let dir = root.join("target/stages");
    std::fs::create_dir_all(&dir).expect("target/stages");
    let path = dir.join(format!("murex{res}.vdb"));
    if !path.exists() {
        eprintln!("building murex at res {res} into {}", path.display());
        let opts = whorl::BuildOptions::at_resolution(res);
        let built = whorl::build(&whorl::ModelSpec::builtin("murex"), &opts).expect("murex");
        built
            .write_vdb(&path, &Default::default())
            .expect("write the murex");
    }
    path
}

/// The OpenVDB driver, compiled when missing or older than its source.
fn driver(root: &Path) -> Option<PathBuf> {
    let src = root.join("tools/openvdb_stages.cpp");
    let bin = root.join("target/openvdb_stages");
    let stale = match (std::fs::metadata(&src), std::fs::metadata(&bin)) {
        (Ok(s), Ok(b)) => s.modified().ok() > b.modified().ok(),
        _ => true,
    };
    if stale {
        eprintln!("compiling {}", src.display());
        let ok = Command::new("g++")
            .args(["-O2", "-std=c++17"])
            .arg(&src)
            .arg("-o")
            .arg(&bin)
            .args(["-lopenvdb", "-ltbb", "-lImath-3_1", "-lpthread"])
            .status()
            .is_ok_and(|s| s.success());
        if !ok {
            eprintln!(
                "(g++ could not build the driver: are libopenvdb-dev and libboost-dev installed?)"
            );
            return None;
        }
    }
    Some(bin)
}

/// One stage's row: Whorl's timing, OpenVDB's.
struct Row {
    stage: &'static str,
    whorl: Timing,
    openvdb: Option<Timing>,
    note: String,
}

fn main() {
    // `cargo bench` passes `--bench`; nothing else is taken from the command line.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let repeat = env_usize("WHORL_STAGES_REPEAT", 3);
    let path = input(root);
    let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let size = std::fs::metadata(&path).map_or(0, |m| m.len());
    let threads = rayon::current_num_threads();
    let only: Option<Vec<String>> = std::env::var("WHORL_STAGES_ONLY")
        .ok()
        .map(|v| v.split(',').map(|s| s.trim().to_string()).collect());
    let wanted = |stage: &str| only.as_ref().is_none_or(|o| o.iter().any(|s| s == stage));
    let mut rows = Vec::new();

    let (t, file) = best_of(if wanted("read") { repeat } else { 1 }, || {
        vdb::read(&path).expect("read the file")
    });
    let active: u64 = file.grids.iter().map(|g| g.data.active_voxel_count()).sum();
    rows.push(Row {
        stage: "read",
        whorl: t,
        openvdb: None,
        note: format!(
            "{} grids, {active} active voxels, {:.1} MB",
            file.grids.len(),
            size as f64 / 1e6
        ),
    });

    let refs: Vec<_> = file.grids.iter().map(|g| g.as_ref()).collect();
    let out = dir.join("whorl-stages.vdb");
    for (stage, compression) in [
        ("write_blosc", Compression::Blosc),
        ("write_zip", Compression::Zip),
    ] {
        if !wanted(stage) {
            continue;
        }
        let opts = WriteOptions {
            compression,
            ..Default::default()
        };
        let (t, ()) = best_of(repeat, || {
            vdb::write_refs(&out, &refs, &opts).expect("write the grids")
        });
        let bytes = std::fs::metadata(&out).map_or(0, |m| m.len());
        rows.push(Row {
            stage,
            whorl: t,
            openvdb: None,
            note: format!("Whorl {:.1} MB", bytes as f64 / 1e6),
        });
    }
    let _ = std::fs::remove_file(&out);

    let ls = vdb::level_set_from_file(file, &path, &vdb::Select::default())
        .expect("the file holds a level set")
        .level_set;
    if wanted("narrow band") {
        let (t, banded) = best_of(repeat, || {
            narrow_band_of_grids(
                ls.surface(),
                ls.color(),
                ls.part(),
                ls.voxel_size(),
                ls.band(),
                &NarrowBandOptions::default(),
            )
        });
        rows.push(Row {
            stage: "narrow band",
            whorl: t,
            openvdb: None,
            note: format!(
                "Whorl {} active voxels",
                banded.surface().active_voxel_count()
            ),
        });
    }
    if wanted("mesh") {
        let opts = MeshOptions::default();
        let none = MeshAttributes {
            color: false,
            part: false,
        };
        let (t, m) = best_of(repeat, || {
            whorl::mesh::extract_level_set_with(&ls, &opts, none)
        });
        rows.push(Row {
            stage: "mesh",
            whorl: t,
            openvdb: None,
            note: format!("Whorl {} triangles", m.triangle_count()),
        });
    }
    drop(ls);

    // OpenVDB on the same file, in the same folder.
    let mut rebuild = None;
    if let Some(bin) = driver(root).filter(|_| only.is_none()) {
        let out = Command::new(&bin)
            .arg(&path)
            .arg("surface")
            .arg(&dir)
            .arg(repeat.to_string())
            .output();
        match out {
            Ok(o) if o.status.success() => {
                for line in String::from_utf8_lossy(&o.stdout).lines() {
                    let Ok(v) = serde_json::from_str::<serde_json::Value>(line) else {
                        continue;
                    };
                    let t = Timing {
                        wall: v["seconds"].as_f64().unwrap_or(f64::NAN),
                        cpu: v["cpu_seconds"].as_f64().unwrap_or(f64::NAN),
                    };
                    let stage = match v["stage"].as_str() {
                        Some("sdf_to_sdf") => "narrow band",
                        Some("rebuild") => {
                            rebuild = Some(t);
                            continue;
                        }
                        Some(s) => s,
                        None => continue,
                    };
                    if let Some(r) = rows.iter_mut().find(|r| r.stage == stage) {
                        r.openvdb = Some(t);
                        if let Some(b) = v["bytes"].as_u64() {
                            r.note
                                .push_str(&format!(", OpenVDB {:.1} MB", b as f64 / 1e6));
                        }
                        if let Some(n) = v["triangles"].as_u64() {
                            r.note.push_str(&format!(", OpenVDB {n} triangles"));
                        }
                        if let Some(n) = v["active_voxels"].as_u64()
                            && stage == "narrow band"
                        {
                            r.note.push_str(&format!(", OpenVDB {n}"));
                        }
                    }
                }
            }
            Ok(o) => eprintln!(
                "{} failed: {}",
                bin.display(),
                String::from_utf8_lossy(&o.stderr).trim()
            ),
            Err(e) => eprintln!("{}: {e}", bin.display()),
        }
    }

    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "\n{} ({:.1} MB), best of {repeat}, Whorl on {threads} threads; load average {}\n",
        path.display(),
        size as f64 / 1e6,
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    println!(
        "| stage | Whorl (s) | Whorl CPU/wall | OpenVDB (s) | OpenVDB CPU/wall | OpenVDB / Whorl | notes |"
    );
    println!("|---|---|---|---|---|---|---|");
    let ratio = |t: Timing| t.cpu / t.wall.max(1e-9);
    for r in &rows {
        let (ov, ovr, x) = match r.openvdb {
            Some(o) => (
                format!("{:.3}", o.wall),
                format!("{:.2}", ratio(o)),
                format!("{:.2}×", o.wall / r.whorl.wall.max(1e-9)),
            ),
            None => ("—".into(), "—".into(), "—".into()),
        };
        println!(
            "| {} | {:.3} | {:.2} | {ov} | {ovr} | {x} | {} |",
            r.stage,
            r.whorl.wall,
            ratio(r.whorl),
            r.note
        );
    }
    if let Some(t) = rebuild {
        println!(
            "\nOpenVDB's levelSetRebuild of the same surface: {:.3} s (CPU/wall {:.2}).",
            t.wall,
            ratio(t)
        );
    }
}
