//! Acceptance tests of local thickness (issue 10), on level sets made by the real pipeline
//! (BlobTree → sampler → narrow band) of shapes whose local thickness is known exactly:
//!
//! * a spherical shell, outer radius r2, inner r1 (`difference(point r2, point r1)`, whose
//!   field min(f0, 1 − f1) has its surface exactly at |p| = r2 and |p| = r1): τ = r2 − r1
//!   everywhere in the wall;
//! * a slab (a disc primitive of large disc radius): τ = 2·visible radius (the rounded rim is
//!   a half torus of the same tube radius, so τ is that everywhere);
//! * a tube (a circle primitive, a torus): τ = 2·visible radius;
//! * a shell with a thin spot (the inner sphere off centre by e along +x): the thinnest wall,
//!   r2 − r1 − e, is on the +x axis, and the maximal ball there has exactly that diameter;
//! * saturation under `max_thickness`;
//! * a cross-check against the `localthickness` Python package (Dahl & Dahl) on the dense
//!   occupancy of the same voxels (tools/thickness_check.py; fails, never skips, when the
//!   package is missing: `tools/test` installs it);
//! * a shell written by OpenVDB itself (pyopenvdb), read back with the `vdb-rs` reader.
//!
//! "Within 0.5 voxel over at least 95 % of the wall voxels" is checked over every measured
//! interior voxel.

use std::process::Command;

use glam::{DVec3, IVec3};
use whorl::blobtree::Node;
use whorl::level_set::LevelSet;
use whorl::level_set::thickness::{
    Measure, ReportOptions, Thickness, ThicknessOptions, report, thickness,
};
use whorl::pipeline::{BuildOptions, ModelSpec, build};

fn level_set(tree: &Node, res: u32) -> LevelSet {
    let spec = ModelSpec::node("test", tree.clone());
    build(&spec, &BuildOptions::at_resolution(res))
        .unwrap()
        .into_level_set()
}

fn shell(r2: f64, r1: f64) -> Node {
    Node::difference(vec![Node::point([0.0; 3], r2), Node::point([0.0; 3], r1)])
}

/// Fraction of the measured voxels accepted by `keep` whose thickness is within `tol`
/// voxels of `expect` (world units), with their count and mean.
fn within(t: &Thickness, expect: f64, tol: f64, keep: impl Fn(DVec3) -> bool) -> (f64, u64, f64) {
    let h = t.voxel_size;
    let (mut n, mut ok, mut sum) = (0u64, 0u64, 0.0f64);
    for (ijk, v) in t.grid.active_voxels() {
        let p = ijk.as_dvec3() * h;
        if !keep(p) {
            continue;
        }
        n += 1;
        sum += v as f64;
        if (v as f64 - expect).abs() <= tol * h {
            ok += 1;
        }
    }
    (ok as f64 / n.max(1) as f64, n, sum / n.max(1) as f64)
}

fn measure(ls: &LevelSet) -> Thickness {
    thickness(ls, &ThicknessOptions::default()).unwrap()
}

#[test]
fn spherical_shell_at_several_resolutions() {
    let (r2, r1) = (1.0, 0.7);
    for res in [48u32, 72, 96] {
        let ls = level_set(&shell(r2, r1), res);
        let t = measure(&ls);
        let h = t.voxel_size;
        let (frac, n, mean) = within(&t, r2 - r1, 0.5, |_| true);
        println!(
            "shell res {res}: h {h:.5}, t = {:.2} voxels, {n} wall voxels, {:.2} % within 0.5 voxel, mean {:.4} ({:+.3} voxel), {:?}",
            (r2 - r1) / h,
            frac * 100.0,
            mean,
            (mean - (r2 - r1)) / h,
            t.stats
        );
        assert!(n > 1000);
        assert_eq!(
            t.stats.saturated_voxels, 0,
            "nothing saturates without a limit"
        );
        assert!(
            frac >= 0.95,
            "res {res}: only {:.2} % within 0.5 voxel",
            frac * 100.0
        );
        // Every interior voxel got a value.
        assert_eq!(t.stats.measured_voxels, t.stats.interior_voxels);
        // The surface map agrees too.
        let sfrac = t
            .surface
            .iter()
            .filter(|p| ((p.thickness as f64) - (r2 - r1)).abs() <= 0.5 * h)
            .count() as f64
            / t.surface.len() as f64;
        println!(
            "  surface points {}, {:.2} % within 0.5 voxel",
            t.surface.len(),
            sfrac * 100.0
        );
        assert!(sfrac >= 0.95);
        // Area estimate: 4π(r2² + r1²).
        let area: f64 = t.surface.iter().map(|p| p.area as f64).sum();
        let exact = 4.0 * std::f64::consts::PI * (r2 * r2 + r1 * r1);
        println!("  area {area:.4} vs {exact:.4}");
        assert!((area / exact - 1.0).abs() < 0.03);
    }
}

#[test]
fn slab_and_tube() {
    // A slab: a disc of radius 1.2 and visible radius 0.15 (τ = 0.3), away from the rim.
    let slab = Node::disc([0.0; 3], [0.0, 0.0, 1.0], 1.2, 0.15);
    // A tube: a circle of radius 1 and visible radius 0.2 (τ = 0.4).
    let tube = Node::circle([0.0; 3], [0.0, 1.0, 0.0], 1.0, 0.2);
    // A long segment: a capsule of radius 0.12 (τ = 0.24).
    let rod = Node::segment([0.0, -1.0, 0.0], [0.0, 1.0, 0.0], 0.12);
    for (name, tree, expect, res) in [
        ("slab", &slab, 0.3, 96u32),
        ("tube", &tube, 0.4, 80),
        ("rod", &rod, 0.24, 140),
    ] {
        let ls = level_set(tree, res);
        let t = measure(&ls);
        let h = t.voxel_size;
        let keep = |p: DVec3| name != "slab" || p.x.hypot(p.y) < 1.0;
        let (frac, n, mean) = within(&t, expect, 0.5, keep);
        println!(
            "{name} res {res}: t = {:.2} voxels, {n} voxels, {:.2} % within 0.5 voxel, mean {:+.3} voxel",
            expect / h,
            frac * 100.0,
            (mean - expect) / h
        );
        assert!(n > 1000);
        assert!(
            frac >= 0.95,
            "{name}: only {:.2} % within 0.5 voxel",
            frac * 100.0
        );
    }
}

/// The eccentric shell: outer sphere r2 at the origin, inner r1 at (e, 0, 0).
fn eccentric(r2: f64, r1: f64, e: f64) -> Node {
    Node::difference(vec![
        Node::point([0.0; 3], r2),
        Node::point([e, 0.0, 0.0], r1),
    ])
}

#[test]
fn thin_spot_is_found_at_the_right_place_with_the_right_value() {
    let (r2, r1, e) = (1.0, 0.7, 0.15);
    let thinnest = r2 - r1 - e; // 0.15, on the +x axis
    for res in [72u32, 96] {
        let ls = level_set(&eccentric(r2, r1, e), res);
        let t = measure(&ls);
        let h = t.voxel_size;
        let min = 0.2;
        let r = report(
            &t,
            &ReportOptions {
                min_thickness: Some(min),
                ..Default::default()
            },
        );
        assert!(!r.thin_regions.is_empty());
        let big = &r.thin_regions[0];
        let err = (big.min_thickness - thinnest) / h;
        let c = big.centroid;
        println!(
            "thin spot res {res}: {} regions, largest {} voxels, area {:.4}, min {:.4} ({err:+.3} voxel) at {:?}, centroid {:?}, global min {:?}",
            r.thin_regions.len(),
            big.voxels,
            big.area,
            big.min_thickness,
            big.min_at,
            c,
            r.min
        );
        // The caps around +x: one on the outer surface and one on the inner (two sheets
        // 7 voxels apart, so not 26-connected); nothing else.
        assert!(r.thin_regions.len() <= 2, "{:?}", r.thin_regions);
        assert!(
            err.abs() <= 0.5,
            "thinnest wall {:.4} vs {thinnest}",
            big.min_thickness
        );
        assert!((r.min.unwrap() - thinnest).abs() <= 0.5 * h);
        // On the +x axis: centroid off-axis by less than a voxel, on the +x side.
        assert!(
            c[0] > 0.5 && c[1].abs() < h && c[2].abs() < h,
            "centroid {c:?}"
        );
        let m = big.min_at;
        assert!(m[0] > 0.8 && m[1].hypot(m[2]) < 0.25, "min at {m:?}");
        // Everything else is thicker than the minimum.
        for p in &t.surface {
            let q = DVec3::from(p.ijk.map(|v| v as f64)) * h;
            if q.x < 0.0 {
                assert!(p.thickness as f64 > min, "thin at {q}");
            }
        }
        assert!(r.area_below_min.unwrap() > 0.0);
    }
}

#[test]
fn saturation_under_max_thickness() {
    let (r2, r1, e) = (1.0, 0.7, 0.15);
    let ls = level_set(&eccentric(r2, r1, e), 72);
    let full = measure(&ls);
    let h = full.voxel_size;
    let max = 0.3;
    let lim = thickness(
        &ls,
        &ThicknessOptions {
            max_thickness: Some(max),
            ..Default::default()
        },
    )
    .unwrap();
    println!("saturation: {:?}", lim.stats);
    assert!(lim.stats.saturated_voxels > 0 && lim.stats.measured_voxels > 0);
    assert_eq!(lim.stats.interior_voxels, full.stats.interior_voxels);
    assert!(lim.stats.marched_voxels < full.stats.marched_voxels);
    let (mut agree, mut measured, mut sat_ok, mut sat) = (0u64, 0u64, 0u64, 0u64);
    let mut acc = full.grid.accessor();
    for (ijk, v) in full.grid.active_voxels() {
        match lim.at_voxel(ijk) {
            Some(Measure::Value(w)) => {
                measured += 1;
                assert!(
                    (w as f64) < max + 0.5 * h,
                    "a measured value {w} above the limit"
                );
                agree += ((w - v).abs() as f64 <= 0.5 * h) as u64;
            }
            Some(Measure::Saturated(b)) => {
                assert!((b as f64 - max).abs() < 1e-6);
                sat += 1;
                sat_ok += (acc.get(ijk) as f64 >= max - h) as u64;
            }
            None => panic!("{ijk} interior in one and not the other"),
        }
    }
    println!(
        "  measured {measured}, {agree} agree; saturated {sat}, {sat_ok} thick in the full run"
    );
    assert!(agree as f64 >= 0.99 * measured as f64);
    assert!(sat_ok as f64 >= 0.99 * sat as f64);
    let r = report(&lim, &ReportOptions::default());
    assert_eq!(r.saturated.voxels, lim.stats.saturated_voxels);
    assert!(r.max.unwrap() < max + 0.5 * h);
}

/// The dense occupancy (φ < 0) of a level set's bounding box.
fn dense_occupancy(ls: &LevelSet) -> (Vec<u8>, [usize; 3], IVec3) {
    let (lo, hi) = ls.surface.active_bbox().unwrap();
    let (lo, hi) = (lo - IVec3::ONE, hi + IVec3::ONE);
    let n = (hi - lo + IVec3::ONE).as_uvec3();
    let mut occ = vec![0u8; (n.x * n.y * n.z) as usize];
    let mut acc = ls.surface.accessor();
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
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tools/thickness_check.py");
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
        let (occ, shape, _) = dense_occupancy(&ls);
        let path = dir.path().join("occ.raw");
        std::fs::write(&path, &occ).unwrap();
        let out = Command::new("python3")
            .arg(script)
            .arg("local")
            .arg(&path)
            .args(shape.map(|v| v.to_string()))
            .output()
            .expect("python3 runs");
        assert!(
            out.status.success(),
            "tools/thickness_check.py failed (is `localthickness` installed? tools/test installs it): {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let theirs = v["mean_thickness"].as_f64().unwrap();
        assert_eq!(v["voxels"].as_u64().unwrap(), n, "{name}: the same voxels");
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

/// The level set of the grid "surface" of a `.vdb` file (OpenVDB's own writer).
fn read_vdb_level_set(path: &std::path::Path) -> LevelSet {
    let g = whorl::io::vdb::read_grid(path, "surface").unwrap();
    let whorl::io::vdb::GridData::Float(surface) = g.data else {
        panic!("not float")
    };
    let h = g.transform.as_uniform().unwrap().voxel_size;
    LevelSet {
        color: surface.topology_copy([0.0f32; 3]),
        part: surface.topology_copy(0i32),
        band: surface.background() as f64 / h,
        surface,
        voxel_size: h,
    }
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
