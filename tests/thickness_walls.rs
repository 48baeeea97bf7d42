//! Local thickness of hollow shapes whose wall is known exactly, each made by the
//! real pipeline (BlobTree → sampler → narrow band) as a difference of two primitives of the
//! same skeleton, whose surfaces lie exactly at the visible radii (the field of a point,
//! segment or circle primitive is a function of the distance to its skeleton):
//! * a pipe (an open-ended hollow tube, outer radius R, inner r): τ = R − r in the wall;
//! * a hollow torus (tube radius R about the ring, inner r): τ = R − r in the wall;
//! * an eccentric spherical shell (outer r2 at the origin, inner r1 at (e, 0, 0)): the wall
//!   is r2 − r1 − e thick on the +x axis (its minimum) and r2 − r1 + e on the −x axis (its
//!   maximum), the diameters of the largest balls there.
//!
//! Each at two resolutions; "within 0.5 voxel" over at least 95 % of the wall's measured
//! voxels (the pipe away from its open ends).

use glam::DVec3;
use whorl::blobtree::Node;
use whorl::level_set::LevelSet;
use whorl::level_set::thickness::{Thickness, ThicknessOptions, thickness};
use whorl::{BuildOptions, ModelSpec};

fn level_set(tree: &Node, res: u32) -> LevelSet {
    let spec = ModelSpec::node("test", tree.clone());
    whorl::build(&spec, &BuildOptions::at_resolution(res).band(3.0))
        .unwrap()
        .into_level_set()
}

fn measure(tree: &Node, res: u32) -> Thickness {
    thickness(&level_set(tree, res), &ThicknessOptions::default()).unwrap()
}

/// The measured voxels accepted by `keep`: (world position, thickness).
fn values(t: &Thickness, keep: impl Fn(DVec3) -> bool) -> Vec<(DVec3, f64)> {
    t.grid
        .active_voxels()
        .map(|(ijk, v)| (ijk.as_dvec3() * t.voxel_size, v as f64))
        .filter(|(p, _)| keep(*p))
        .collect()
}

/// The fraction of `v` within `tol` voxels of `expect`.
fn fraction_within(v: &[(DVec3, f64)], expect: f64, tol: f64) -> f64 {
    v.iter().filter(|(_, x)| (x - expect).abs() <= tol).count() as f64 / v.len().max(1) as f64
}

#[test]
fn pipe_and_hollow_torus_walls_are_r_minus_r() {
    let (big, small) = (0.35, 0.2);
    let pipe = Node::difference(vec![
        Node::segment([0.0, -1.0, 0.0], [0.0, 1.0, 0.0], big),
        Node::segment([0.0, -1.6, 0.0], [0.0, 1.6, 0.0], small),
    ]);
    let torus = Node::difference(vec![
        Node::circle([0.0; 3], [0.0, 1.0, 0.0], 1.0, big),
        Node::circle([0.0; 3], [0.0, 1.0, 0.0], 1.0, small),
    ]);
    for (name, tree) in [("pipe", &pipe), ("hollow torus", &torus)] {
        for res in [72u32, 110] {
            let t = measure(tree, res);
            let h = t.voxel_size;
            // The pipe away from its open ends (the rim there is a rounded lip).
            let v = values(&t, |p| name != "pipe" || p.y.abs() < 0.6);
            let frac = fraction_within(&v, big - small, 0.5 * h);
            let mean = v.iter().map(|x| x.1).sum::<f64>() / v.len() as f64;
            println!(
                "{name} res {res}: τ = {:.2} voxels, {} voxels, {:.2} % within 0.5 voxel, mean {:+.3} voxel",
                (big - small) / h,
                v.len(),
                frac * 100.0,
                (mean - (big - small)) / h
            );
            assert!(v.len() > 1000);
            assert!(
                frac >= 0.95,
                "{name} res {res}: {:.2} % within 0.5 voxel",
                frac * 100.0
            );
        }
    }
}

#[test]
fn eccentric_shell_min_and_max_are_analytic() {
    let (r2, r1, e) = (1.0, 0.7, 0.08);
    let shell = Node::difference(vec![
        Node::point([0.0; 3], r2),
        Node::point([e, 0.0, 0.0], r1),
    ]);
    let (thin, thick) = (r2 - r1 - e, r2 - r1 + e);
    for res in [72u32, 100] {
        let t = measure(&shell, res);
        let h = t.voxel_size;
        // Near the axis on each side: within 0.15 of it.
        let near = |p: DVec3, side: f64| p.x * side > 0.5 && p.y.hypot(p.z) < 0.15;
        let plus = values(&t, |p| near(p, 1.0));
        let minus = values(&t, |p| near(p, -1.0));
        let all = values(&t, |_| true);
        let min_plus = plus.iter().map(|x| x.1).fold(f64::INFINITY, f64::min);
        let max_all = all.iter().map(|x| x.1).fold(f64::NEG_INFINITY, f64::max);
        let median = |v: &[(DVec3, f64)]| {
            let mut s: Vec<f64> = v.iter().map(|x| x.1).collect();
            s.sort_by(f64::total_cmp);
            s[s.len() / 2]
        };
        println!(
            "eccentric res {res}: h {h:.4}; +x median {:.4} (min {min_plus:.4}) vs {thin}, −x median {:.4} vs {thick}, overall max {max_all:.4}",
            median(&plus),
            median(&minus)
        );
        assert!(plus.len() > 20 && minus.len() > 20);
        assert!(
            (median(&plus) - thin).abs() <= 0.5 * h,
            "+x: {}",
            median(&plus)
        );
        assert!(
            (median(&minus) - thick).abs() <= 0.5 * h,
            "−x: {}",
            median(&minus)
        );
        assert!(
            (max_all - thick).abs() <= 0.5 * h,
            "max {max_all} vs {thick}"
        );
        assert!(fraction_within(&plus, thin, 0.5 * h) >= 0.9);
        assert!(fraction_within(&minus, thick, 0.5 * h) >= 0.9);
    }
}
