//! Local thickness against independent tools (feature `oracles`; `tools/test` installs them
//! and these tests fail, never skip, when one is missing):
//!
//! * a cross-check against the `localthickness` Python package (Dahl & Dahl) on the dense
//!   occupancy of the same voxels (tools/thickness_check.py, run with the Python named by
//!   `WHORL_PYTHON`: the virtual environment `tools/test` creates);
//! * a shell written by OpenVDB itself (pyopenvdb in Debian's `/usr/bin/python3`), measured
//!   through the library and the command line.

mod thickness_util;

use std::process::Command;

use glam::IVec3;
use thickness_util::{eccentric, level_set, measure, shell, within};
use whorl::blobtree::Node;
use whorl::level_set::LevelSet;
use whorl::level_set::thickness::Thickness;

/// The Python with `localthickness` (and numpy, scipy, matplotlib): `WHORL_PYTHON`, which
/// `tools/test` sets to its virtual environment's interpreter.
fn whorl_python() -> String {
    std::env::var("WHORL_PYTHON").unwrap_or_else(|_| {
        panic!(
            "WHORL_PYTHON is not set: it names the Python that has `localthickness` \
             (tools/test creates target/venv and sets it)"
        )
    })
}

/// The dense occupancy (φ < 0) of a level set's bounding box.
fn dense_occupancy(ls: &LevelSet) -> (Vec<u8>, [usize; 3], IVec3) {
    let (lo, hi) = ls.surface().active_bbox().unwrap();
    let (lo, hi) = (lo - IVec3::ONE, hi + IVec3::ONE);
    let n = (hi - lo + IVec3::ONE).as_uvec3();
    let mut occ = vec![0u8; (n.x * n.y * n.z) as usize];
    let mut acc = ls.surface().accessor();
    let mut i = 0;
    for x in lo.x..=hi.x {
        for y in lo.y..=hi.y {
            for z in lo.z..=hi.z {
                occ[i] = (acc.get(IVec3::new(x, y, z)) < 0.0) as u8;
                i += 1;
            }
        }
    }
    (occ, [n.x as usize, n.y as usize, n.z as usize], lo)
}

fn mean_voxels(t: &Thickness) -> (f64, u64) {
    let (mut s, mut n) = (0.0, 0u64);
    for (_, v) in t.grid.active_voxels() {
        s += v as f64;
        n += 1;
    }
    (s / n as f64 / t.voxel_size, n)
}

#[test]
fn cross_check_with_localthickness() {
    let dir = tempfile::tempdir().unwrap();
    for (name, tree, res) in [
        ("shell", shell(1.0, 0.7), 64u32),
        ("thin spot", eccentric(1.0, 0.7, 0.15), 64),
        (
            "tube",
            Node::circle([0.0; 3], [0.0, 1.0, 0.0], 1.0, 0.2),
            64,
        ),
    ] {
        let ls = level_set(&tree, res);
        let t = measure(&ls);
        let (ours, n) = mean_voxels(&t);
        let (theirs, m) = localthickness_mean(&ls, dir.path());
        assert_eq!(m, n, "{name}: the same voxels");
        println!(
            "{name} res {res}: mean thickness ours {ours:.3} voxels, localthickness {theirs:.3} ({:+.3})",
            theirs - ours
        );
        assert!(
            (theirs - ours).abs() <= 1.0,
            "{name}: ours {ours:.3}, localthickness {theirs:.3}"
        );
    }
}

/// Runs tools/thickness_check.py `local` on the dense occupancy of `ls`: localthickness's
/// mean thickness in voxels and its voxel count.
fn localthickness_mean(ls: &LevelSet, dir: &std::path::Path) -> (f64, u64) {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tools/thickness_check.py");
    let python = whorl_python();
    let (occ, shape, _) = dense_occupancy(ls);
    let path = dir.join("occ.raw");
    std::fs::write(&path, &occ).unwrap();
    let out = Command::new(&python)
        .arg(script)
        .arg("local")
        .arg(&path)
        .args(shape.map(|v| v.to_string()))
        .output()
        .unwrap_or_else(|e| panic!("cannot run WHORL_PYTHON={python}: {e}"));
    assert!(
        out.status.success(),
        "tools/thickness_check.py failed (does WHORL_PYTHON={python} have `localthickness`? tools/test installs it): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    (
        v["mean_thickness"].as_f64().unwrap(),
        v["voxels"].as_u64().unwrap(),
    )
}

#[test]
fn hollow_murex_against_localthickness() {
    // The hollow murex (wall 0.15 model units, about 3 voxels at res 128; no textures) on the
    // same voxels: the mean local thickness of localthickness and ours agree within a voxel
    // (the shell holds thin walls and thick solid parts: the apex, the varices, the canal).
    use whorl::models::murex::{self, MurexParams};
    let mut p = MurexParams::default();
    p.set_assignment("textures=false").unwrap();
    p.set_assignment("wall=0.15").unwrap();
    let spec = whorl::ModelSpec::node("murex", murex::murex(&p, 1).unwrap());
    let ls = whorl::build(&spec, &whorl::BuildOptions::at_resolution(128).band(3.0))
        .unwrap()
        .into_level_set();
    let t = measure(&ls);
    let (ours, n) = mean_voxels(&t);
    let dir = tempfile::tempdir().unwrap();
    let (theirs, m) = localthickness_mean(&ls, dir.path());
    assert_eq!(m, n, "the same voxels");
    println!(
        "hollow murex res 128 (h {:.4}): mean thickness ours {ours:.3} voxels, localthickness {theirs:.3} ({:+.3})",
        t.voxel_size,
        theirs - ours
    );
    assert!(
        (theirs - ours).abs() <= 1.0,
        "ours {ours:.3}, localthickness {theirs:.3}"
    );
}

/// The level set of the grid "surface" of a `.vdb` file (OpenVDB's own writer), by the
/// library's reader.
fn read_vdb_level_set(path: &std::path::Path) -> LevelSet {
    whorl::read_level_set(path, &whorl::Select::grid("surface"))
        .unwrap()
        .level_set
}

#[test]
fn a_shell_written_by_openvdb() {
    let dir = tempfile::tempdir().unwrap();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tools/thickness_check.py");
    let vdb = dir.path().join("shell.vdb");
    let (r2, r1, h) = (1.0, 0.7, 0.025);
    let out = Command::new("/usr/bin/python3")
        .args([script, "openvdb-shell"])
        .arg(&vdb)
        .args([r2, r1, h].map(|v| v.to_string()))
        .output()
        .expect("/usr/bin/python3 runs");
    assert!(
        out.status.success(),
        "pyopenvdb shell failed (tools/test installs python3-openvdb): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Library level: the same acceptance as the sampled shells.
    let ls = read_vdb_level_set(&vdb);
    let t = measure(&ls);
    // By blocks of 32 voxels (the shell spans about 90: dozens of blocks, each with its
    // halo): the same measurement bit for bit.
    let blocked = whorl::level_set::thickness::thickness_blocks(
        &ls,
        &whorl::level_set::thickness::ThicknessOptions::default(),
        32,
        &whorl::progress::NoProgress,
    )
    .unwrap();
    thickness_util::assert_same_thickness(&t, &blocked, "the OpenVDB shell by blocks of 32");
    let (frac, n, mean) = within(&t, r2 - r1, 0.5, |_| true);
    println!(
        "OpenVDB shell: h {h}, t = {:.1} voxels, {n} wall voxels, {:.2} % within 0.5 voxel, mean {:+.3} voxel",
        (r2 - r1) / h,
        frac * 100.0,
        (mean - (r2 - r1)) / h
    );
    assert!(frac >= 0.95);

    // Through the command line, every output.
    let p = |name: &str| dir.path().join(name);
    let run = Command::new(env!("CARGO_BIN_EXE_whorl"))
        .arg("thickness")
        .arg(&vdb)
        .args(["--min", "0.25", "--size", "320x240"])
        .arg("--report")
        .arg(p("t.json"))
        .arg("--histogram")
        .arg(p("t.png"))
        .arg("-o")
        .arg(p("out.vdb"))
        .arg("--mesh")
        .arg(p("t.ply"))
        .arg("--preview")
        .arg(p("preview.png"))
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(p("t.json")).unwrap()).unwrap();
    for k in [
        "min",
        "mean",
        "std",
        "max",
        "percentiles",
        "histogram",
        "area_below_min",
        "thin_regions",
    ] {
        assert!(r.get(k).is_some(), "report key {k}");
    }
    for k in ["5", "25", "50", "75", "95"] {
        let v = r["percentiles"][k].as_f64().unwrap();
        assert!((v - (r2 - r1)).abs() <= 0.5 * h, "percentile {k} = {v}");
    }
    assert!((r["mean"].as_f64().unwrap() - (r2 - r1)).abs() <= 0.5 * h);
    assert_eq!(r["area_below_min"].as_f64().unwrap(), 0.0);
    assert!(r["thin_regions"].as_array().unwrap().is_empty());
    let bins: u64 = r["histogram"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["count"].as_u64().unwrap())
        .sum();
    assert_eq!(bins, r["measured_voxels"].as_u64().unwrap());
    // The thickness grid beside the surface.
    let f = whorl::io::vdb::read(&p("out.vdb")).unwrap();
    let names: Vec<&str> = f.grids.iter().map(|g| g.name.as_str()).collect();
    assert_eq!(names, ["surface", "thickness"]);
    assert_eq!(
        f.grid("thickness").unwrap().data.active_voxel_count(),
        r["measured_voxels"].as_u64().unwrap()
    );
    // Pictures: PNGs of the asked sizes, not blank.
    for (name, w, hgt) in [("t.png", 960, 600), ("preview.png", 320, 240)] {
        let dec = png::Decoder::new(std::fs::File::open(p(name)).unwrap());
        let mut reader = dec.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (w, hgt), "{name}");
        let first = &buf[..3];
        let other = buf.chunks(3).filter(|px| *px != first).count();
        assert!(other * 50 > buf.len() / 3, "{name} looks blank");
    }
    let ply = std::fs::read(p("t.ply")).unwrap();
    let head = String::from_utf8_lossy(&ply[..ply.len().min(400)]).to_string();
    assert!(head.starts_with("ply") && head.contains("red"), "{head}");
}
