//! The sea anemone on its rock: the base follows the rock (no gap, no
//! penetration, checked along the rock surface under the base) and the tentacles follow the
//! golden-angle phyllotaxis (measured on the grid against θ_n = n·π(3 − √5), r_n = c√n).
//! The rock has relief under the base (the point of Fig. 10.1: a base fitted to a flat
//! pebble shows no fit): on the vertical lines through the foot, the rock's top varies in
//! height by more than the foot's half thickness (a smooth lump would vary by less).

use std::f64::consts::{PI, TAU};

use glam::{DVec3, IVec3};
use whorl::grid::{Accessor, Grid};
use whorl::models::anemone::{AnemoneParams, AnemoneScene, builtin_scene};
use whorl::pipeline::{ContactBuild, Resolution, sample_pair};
use whorl::sample::SubLeaf;

/// Trilinear interpolation of a grid at a world point (voxel centres at ijk·h).
fn trilinear(acc: &mut Accessor<'_, f32>, p: DVec3, h: f64) -> f64 {
    let q = p / h;
    let b = q.floor();
    let f = q - b;
    let b = b.as_ivec3();
    let mut v = 0.0;
    for (dx, wx) in [(0, 1.0 - f.x), (1, f.x)] {
        for (dy, wy) in [(0, 1.0 - f.y), (1, f.y)] {
            for (dz, wz) in [(0, 1.0 - f.z), (1, f.z)] {
                v += wx * wy * wz * acc.get(b + IVec3::new(dx, dy, dz)) as f64;
            }
        }
    }
    v
}

/// [`trilinear`] with a fresh accessor.
fn at(g: &Grid<f32>, p: DVec3, h: f64) -> f64 {
    trilinear(&mut Accessor::new(g), p, h)
}

/// The zero of `f` between `lo` (f < 0) and `hi` (f ≥ 0), by bisection.
fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    for _ in 0..60 {
        let m = 0.5 * (lo + hi);
        if f(m) < 0.0 {
            lo = m;
        } else {
            hi = m;
        }
    }
    0.5 * (lo + hi)
}

fn build(res: u32) -> (AnemoneScene, ContactBuild) {
    let scene = builtin_scene(1);
    let b = sample_pair(
        &scene.pair,
        Resolution::Voxels(res),
        3.0,
        SubLeaf::default(),
    )
    .unwrap();
    (scene, b)
}

#[test]
fn the_rock_has_relief_under_the_base() {
    let p = AnemoneParams::default();
    let s = builtin_scene(1);
    let rock = whorl::blobtree::Model::compile(&s.pair.b).unwrap();
    let heights: Vec<f64> = s
        .footprint
        .iter()
        .map(|&[x, z]| {
            whorl::models::anemone::surface_height(&rock, x, z, 2.0, -3.0, 1e-3)
                .expect("rock under the foot")
        })
        .collect();
    let lo = heights.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = heights.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    eprintln!(
        "rock top under the foot: {lo:.3} .. {hi:.3} ({} lines)",
        heights.len()
    );
    // A smooth main lump alone (visible radius R = rock_radius, squashed by rock_squash)
    // drops by squash·(R − √(R² − r²)) from its top to the foot's rim r = foot_radius:
    // 0.056 for the defaults. The knobs must add relief beyond that, to more than the foot's
    // half thickness (the pedal disc's visible radius, 0.08).
    let (r, rr) = (p.rock_radius, p.foot_radius);
    let smooth = p.rock_squash * (r - (r * r - rr * rr).sqrt());
    assert!(smooth < p.foot_thickness);
    assert!(
        hi - lo > p.foot_thickness,
        "relief {:.3} under a foot of half thickness {:.3} (a smooth lump: {smooth:.3})",
        hi - lo,
        p.foot_thickness
    );
}

/// Smallest angular distance between two azimuths.
fn angle_between(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(TAU);
    d.min(TAU - d)
}

#[test]
fn the_base_follows_the_rock_and_the_tentacles_follow_the_golden_angle() {
    let (scene, b) = build(192);
    let h = b.voxel_size;
    let c = &b.contact;
    let p = AnemoneParams::default();
    eprintln!(
        "anemone at {} voxels: h = {h:.5}, contact {:?}",
        192, c.report
    );
    assert!(
        c.report.interpenetration_voxels > 0,
        "the foot must press into the rock"
    );
    // Rigid: the rock is unchanged.
    assert_eq!(
        c.b.surface().active_voxel_count(),
        b.b.surface().active_voxel_count()
    );

    // --- The base along the rock surface under it. ---
    let mut rock0 = Accessor::new(b.b.surface());
    let mut anem = Accessor::new(c.a.surface());
    let mut anem0 = Accessor::new(b.a.surface());
    let mut union = Accessor::new(c.union.surface());
    // Lines through the foot, out to 0.8 of its skeleton radius, on a 1.5-voxel lattice.
    let reach = 0.8 * p.foot_radius;
    let n = (reach / (1.5 * h)).floor() as i32;
    let (mut points, mut worst_gap, mut worst_union) = (0usize, 0.0f64, f64::NEG_INFINITY);
    for i in -n..=n {
        for k in -n..=n {
            let (x, z) = (i as f64 * 1.5 * h, k as f64 * 1.5 * h);
            if x.hypot(z) > reach {
                continue;
            }
            // The rock's surface on this line: the first crossing from above.
            let f = |y: f64| at(c.b.surface(), DVec3::new(x, y, z), h);
            let mut y = 0.6;
            assert!(f(y) > 0.0);
            let y_rock = loop {
                let y1 = y - 0.5 * h;
                let v = f(y1);
                if v < 0.0 {
                    break bisect(f, y1, y);
                }
                y = y1;
                assert!(y > -1.5, "no rock under ({x}, {z})");
            };
            let q = DVec3::new(x, y_rock, z);
            // Before contact the anemone was inside the rock here (the model's placement).
            let before = trilinear(&mut anem0, q, h);
            assert!(
                before < -h,
                "at {q}: the anemone before contact is only {:.3} voxel inside",
                -before / h
            );
            assert!(trilinear(&mut rock0, q, h).abs() < 1e-3 * h);
            // No gap: the deformed anemone's surface is the rock's surface here.
            let after = trilinear(&mut anem, q, h) / h;
            worst_gap = worst_gap.max(after.abs());
            // And the union is solid across the interface (no seam opens there).
            worst_union = worst_union.max(trilinear(&mut union, q, h) / h);
            points += 1;
        }
    }
    eprintln!(
        "{points} rock-surface points under the base: |φ_anemone| ≤ {worst_gap:.3} voxel, \
         union φ ≤ {worst_union:.3} voxel"
    );
    assert!(points > 100, "{points}");
    assert!(worst_gap <= 1.0, "gap or penetration of {worst_gap} voxel");
    assert!(worst_union < -0.5, "the union has a seam: {worst_union}");

    // No penetration: no voxel of either band (nor of the other's) is inside both deeper
    // than half a voxel.
    let mut rock = Accessor::new(c.b.surface());
    let mut depth = f64::NEG_INFINITY;
    let mut count = 0u64;
    for leaf in c.a.surface().leaves().chain(c.b.surface().leaves()) {
        let o = leaf.origin();
        for dx in 0..8 {
            for dy in 0..8 {
                for dz in 0..8 {
                    let ijk = o + IVec3::new(dx, dy, dz);
                    let both = -(anem.get(ijk).max(rock.get(ijk)) as f64) / h;
                    depth = depth.max(both);
                    count += 1;
                }
            }
        }
    }
    eprintln!("{count} voxels checked: deepest inside both {depth:.3} voxel");
    assert!(depth <= 0.5, "{depth}");

    // --- The tentacles: measured azimuths against the golden angle. ---
    let golden = PI * (3.0 - 5f64.sqrt());
    let mut measured = Vec::new();
    for t in &scene.tentacles {
        assert!((t.azimuth - t.n as f64 * golden).abs() < 1e-9);
        assert!((t.radius - p.phyllotaxis_c * (t.n as f64).sqrt()).abs() < 1e-12);
        // A point 80 % along the tentacle, on a horizontal ring about the axis.
        let q = t.along(0.8);
        let rho = q.x.hypot(q.z);
        let ring = |psi: f64| {
            at(
                c.union.surface(),
                DVec3::new(rho * psi.cos(), q.y, rho * psi.sin()),
                h,
            )
        };
        assert!(
            ring(t.azimuth) < 0.0,
            "tentacle {} missing on the grid at {q}",
            t.n
        );
        // The inside arc through the predicted azimuth, its ends by bisection.
        let step = 0.25f64.to_radians();
        let end = |dir: f64| {
            let mut a = t.azimuth;
            loop {
                let b = a + dir * step;
                if ring(b) >= 0.0 {
                    return bisect(
                        |s| ring(t.azimuth + dir * s),
                        (a - t.azimuth) * dir,
                        (b - t.azimuth) * dir,
                    );
                }
                a = b;
                assert!(
                    (a - t.azimuth).abs() < 0.5 * PI,
                    "tentacle {} merges around",
                    t.n
                );
            }
        };
        let (lo, hi) = (end(-1.0), end(1.0));
        let mid = t.azimuth + 0.5 * (hi - lo);
        // Its width is a tentacle's, not the disc's or the column's.
        let width = (lo + hi) * rho;
        let r = t.radius_at(0.8);
        assert!(
            width < 2.0 * r + 4.0 * h,
            "tentacle {}: arc {width} for a radius {r}",
            t.n
        );
        measured.push((t.n, mid, rho, r));
    }
    let mut worst = 0.0f64;
    for &(n, mid, rho, _) in &measured {
        let err = angle_between(mid, n as f64 * golden) * rho / h;
        worst = worst.max(err);
        assert!(err < 1.0, "tentacle {n}: centre {err} voxel off n·α");
    }
    let mut worst_step = 0.0f64;
    for w in measured.windows(2) {
        let (d, expect) = ((w[1].1 - w[0].1).rem_euclid(TAU), golden);
        let err = angle_between(d, expect).to_degrees();
        worst_step = worst_step.max(err);
        let tol = (1.5 * h / w[0].2 + 1.5 * h / w[1].2).to_degrees();
        assert!(
            err < tol,
            "tentacles {} → {}: step {d} vs {expect} ({err}° > {tol}°)",
            w[0].0,
            w[1].0
        );
    }
    eprintln!(
        "{} tentacles: centres within {worst:.3} voxel of θ_n = n·α; successive steps within \
         {worst_step:.3}° of {:.5}°",
        measured.len(),
        golden.to_degrees()
    );
}

#[test]
fn whorl_build_anemone_writes_the_contact_grids() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("anemone.vdb");
    let run = |threads: &str, out: &std::path::Path| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_whorl"))
            .args([
                "build",
                "anemone",
                "--res",
                "96",
                "--threads",
                threads,
                "-o",
            ])
            .arg(out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run("2", &out);
    // The same file at any thread count.
    let one = dir.path().join("one.vdb");
    run("1", &one);
    assert!(
        std::fs::read(&out).unwrap() == std::fs::read(&one).unwrap(),
        "the build differs between 1 and 2 threads"
    );
    let f = whorl::io::vdb::read(&out).unwrap();
    let float = |name: &str| -> Grid<f32> {
        match &f.grid(name).unwrap_or_else(|| panic!("grid {name}")).data {
            whorl::io::vdb::GridData::Float(g) => g.clone(),
            _ => panic!("{name} is not a float grid"),
        }
    };
    let (s, sa, sb) = (float("surface"), float("surface_a"), float("surface_b"));
    let whorl::io::vdb::GridData::Int(part) = &f.grid("part").unwrap().data else {
        panic!("part is not an int grid")
    };
    let h = f
        .grid("surface")
        .unwrap()
        .transform
        .as_uniform()
        .unwrap()
        .voxel_size;
    let (mut aa, mut ab, mut ap) = (Accessor::new(&sa), Accessor::new(&sb), Accessor::new(part));
    let (mut ones, mut twos) = (0, 0);
    for (ijk, v) in s.active_voxels() {
        let (a, b) = (aa.get(ijk), ab.get(ijk));
        // The union's inside is the inside of one of the two.
        if (v as f64) < -h {
            assert!(a.min(b) < 0.0, "at {ijk}: union {v}, a {a}, b {b}");
        }
        // Part: 1 where the anemone decides, 2 where the rock does.
        let pid = ap.get(ijk);
        match pid {
            1 => ones += 1,
            2 => twos += 1,
            _ => panic!("part {pid} at {ijk}"),
        }
        if (a as f64) < -h && (b as f64) > h {
            assert_eq!(pid, 1, "at {ijk}");
        }
        if (b as f64) < -h && (a as f64) > h {
            assert_eq!(pid, 2, "at {ijk}");
        }
    }
    assert!(ones > 0 && twos > 0, "{ones} {twos}");
}
