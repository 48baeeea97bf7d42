//! Acceptance tests of local thickness, on level sets made by the real pipeline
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
//! * saturation under `max_thickness`.
//!
//! The cross-checks against the `localthickness` package and a shell written by OpenVDB are
//! in `thickness_oracles.rs` (feature `oracles`).
//!
//! "Within 0.5 voxel over at least 95 % of the wall voxels" is checked over every measured
//! interior voxel.

mod thickness_util;

use glam::DVec3;
use thickness_util::{eccentric, level_set, measure, shell, within};
use whorl::blobtree::Node;
use whorl::level_set::thickness::{Measure, ReportOptions, ThicknessOptions, report, thickness};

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

#[test]
fn blocked_thickness_equals_untiled() {
    // The eccentric shell (walls of 0.15 to 0.45) at res 64, in blocks of 32 voxels (27
    // blocks, the wall crossing most of them) without a march limit and of 64 (8 blocks)
    // with a limit that saturates the thick side.
    use thickness_util::assert_same_thickness;
    use whorl::level_set::thickness::thickness_blocks;
    use whorl::progress::NoProgress;
    let ls = level_set(&eccentric(1.0, 0.7, 0.15), 64);
    for (max_thickness, block) in [(None, 32u32), (Some(0.3), 64)] {
        let opts = ThicknessOptions {
            max_thickness,
            ..ThicknessOptions::default()
        };
        let whole = thickness(&ls, &opts).unwrap();
        let blocked = thickness_blocks(&ls, &opts, block, &NoProgress).unwrap();
        assert_same_thickness(
            &whole,
            &blocked,
            &format!("blocks of {block}, max thickness {max_thickness:?}"),
        );
        assert!(whole.stats.saturated_voxels > 0 || max_thickness.is_none());
    }
}

#[test]
fn thickness_within_a_budget_runs_by_blocks_with_the_same_result() {
    // A thin torus (tube radius 0.1, about 9 voxels) at res 160, with a budget of the fixed
    // part plus 80 % of the untiled working memory: blocks of 64 with their halos fit.
    use thickness_util::assert_same_thickness;
    use whorl::level_set::thickness::{Blocking, memory_estimate, thickness_within};
    use whorl::progress::NoProgress;
    let ls = level_set(&Node::circle([0.0; 3], [0.0, 1.0, 0.0], 1.0, 0.1), 160);
    let opts = ThicknessOptions::default();
    let est = memory_estimate(&ls);
    assert!(est.fixed > 0 && est.untiled > 0, "{est:?}");
    let (whole, how) = thickness_within(&ls, &opts, u64::MAX, &NoProgress).unwrap();
    assert_eq!(how, Blocking::Untiled);
    let (blocked, how) =
        thickness_within(&ls, &opts, est.fixed + est.untiled / 5 * 4, &NoProgress).unwrap();
    assert!(matches!(how, Blocking::Blocks(_)), "{how:?}");
    assert_same_thickness(&whole, &blocked, &format!("{how:?}"));
    // Below what the level set and the result take: one clear error, no measurement.
    let err = thickness_within(&ls, &opts, est.fixed / 2, &NoProgress).unwrap_err();
    assert!(err.to_string().contains("too small"), "{err}");
}

/// Runs `whorl thickness` with `args`; the report as JSON.
fn cli_thickness(dir: &std::path::Path, name: &str, args: &[String]) -> serde_json::Value {
    let report = dir.join(format!("{name}.json"));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_whorl"))
        .arg("thickness")
        .args(args)
        .arg("--report")
        .arg(&report)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{name}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap()
}

/// A report without what differs between runs (timings, memory, outputs, how it ran).
fn comparable(mut r: serde_json::Value) -> serde_json::Value {
    let o = r.as_object_mut().unwrap();
    for k in ["timings", "peak_rss_bytes", "outputs", "blocking"] {
        o.remove(k);
    }
    let st = o["stats"].as_object_mut().unwrap();
    st.retain(|k, _| !k.starts_with("t_"));
    r
}

#[test]
fn thickness_of_the_hollow_murex_by_blocks_with_parts_and_profile() {
    // The hollow murex through the command line: blocks give the same .vdb bytes and report,
    // and the report has the parts and the profile along θ.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = ["murex", "--res", "96", "--param", "textures=false"];
    let with = |extra: &[&str]| -> Vec<String> {
        base.iter()
            .chain(extra)
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
    };
    let a_vdb = d.join("a.vdb");
    let b_vdb = d.join("b.vdb");
    let prof = d.join("profile.png");
    let hollow = with(&[
        "--param",
        "wall=0.1",
        "-o",
        a_vdb.to_str().unwrap(),
        "--profile",
        prof.to_str().unwrap(),
    ]);
    let a = cli_thickness(d, "a", &hollow);
    let blocked = with(&[
        "--param",
        "wall=0.1",
        "-o",
        b_vdb.to_str().unwrap(),
        "--profile",
        prof.to_str().unwrap(),
        "--block",
        "32",
    ]);
    let b = cli_thickness(d, "b", &blocked);
    assert_eq!(a["blocking"], "Untiled");
    assert_eq!(b["blocking"]["Blocks"], 32);
    assert!(
        std::fs::read(&a_vdb).unwrap() == std::fs::read(&b_vdb).unwrap(),
        "blocked .vdb differs from the untiled one"
    );
    assert_eq!(comparable(a.clone()), comparable(b));

    // Parts: named, their points adding up to the surface's.
    let parts = a["parts"].as_array().unwrap();
    let names: Vec<&str> = parts.iter().filter_map(|p| p["name"].as_str()).collect();
    assert!(
        names.contains(&"body") && names.contains(&"varix"),
        "{names:?}"
    );
    let pts: u64 = parts
        .iter()
        .map(|p| p["surface_points"].as_u64().unwrap())
        .sum();
    assert_eq!(pts, a["surface"]["points"].as_u64().unwrap());
    for p in parts {
        if let (Some(lo), Some(med), Some(hi)) = (
            p["min"].as_f64(),
            p["percentiles"]["50"].as_f64(),
            p["max"].as_f64(),
        ) {
            assert!(lo <= med && med <= hi, "{p}");
        }
    }
    // The profile: rows of 10° within the body's angles (0 to the end angle, the canal and
    // the lip's varix up to a turn beyond), every measured surface point in one row.
    let end = whorl::models::murex::end_angle(&whorl::models::murex::MurexParams::default());
    let rows = a["profile"].as_array().unwrap();
    assert!(rows.len() > 20, "{} rows", rows.len());
    let mut in_rows = 0;
    for r in rows {
        let (lo, hi) = (r["lo"].as_f64().unwrap(), r["hi"].as_f64().unwrap());
        assert!(
            (hi - lo - 10.0).abs() < 1e-9 && lo >= 0.0 && hi <= end + 370.0,
            "{r}"
        );
        in_rows += r["points"].as_u64().unwrap();
    }
    let sat_pts: u64 = parts
        .iter()
        .map(|p| p["saturated_points"].as_u64().unwrap())
        .sum();
    // (Points on the shell axis have no angle: the few voxels of the columella's axis.)
    let measured = pts - sat_pts;
    assert!(
        in_rows <= measured && in_rows + 50 >= measured,
        "{in_rows} of {measured} points in the profile"
    );
    let png = std::fs::read(&prof).unwrap();
    assert!(png.starts_with(b"\x89PNG"));
}

#[test]
fn thickness_of_a_model_takes_its_parameters_and_seed() {
    // `--param`/`--seed` reach the model that `whorl thickness` samples: the hollow shell
    // (`wall`) has fewer interior voxels than the solid one, another seed moves the bumps, a
    // parameter the model does not have is an error naming it.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = ["murex", "--res", "48", "--param", "textures=false"];
    let with = |extra: &[&str]| -> Vec<String> {
        base.iter()
            .chain(extra)
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
    };
    let a = cli_thickness(d, "hollow", &with(&["--param", "wall=0.15"]));
    let solid = cli_thickness(d, "solid", &with(&[]));
    let seed2 = cli_thickness(d, "seed2", &with(&["--param", "wall=0.15", "--seed", "2"]));
    let n = |r: &serde_json::Value| r["interior_voxels"].as_u64().unwrap();
    assert!(n(&a) < n(&solid), "hollow {} vs solid {}", n(&a), n(&solid));
    assert_ne!(n(&a), n(&seed2), "--seed 2 gives the same shell");
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_whorl"))
        .args([
            "thickness",
            "murex",
            "--res",
            "32",
            "--param",
            "no_such_key=1",
        ])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("no_such_key"));
}
