//! Helpers shared by the thickness tests: level sets of shells through the real pipeline
//! and the statistics the acceptance checks use.

#![allow(dead_code)]

use glam::DVec3;
use whorl::blobtree::Node;
use whorl::level_set::LevelSet;
use whorl::level_set::thickness::{Thickness, ThicknessOptions, thickness};
use whorl::{BuildOptions, ModelSpec};

/// The level set of `tree` at `res` voxels along its longest side, band 3.
pub fn level_set(tree: &Node, res: u32) -> LevelSet {
    let spec = ModelSpec::node("test", tree.clone());
    whorl::build(&spec, &BuildOptions::at_resolution(res).band(3.0))
        .unwrap()
        .into_level_set()
}

/// The spherical shell r1 < |p| < r2.
pub fn shell(r2: f64, r1: f64) -> Node {
    Node::difference(vec![Node::point([0.0; 3], r2), Node::point([0.0; 3], r1)])
}

/// Fraction of the measured voxels accepted by `keep` whose thickness is within `tol`
/// voxels of `expect` (world units), with their count and mean.
pub fn within(
    t: &Thickness,
    expect: f64,
    tol: f64,
    keep: impl Fn(DVec3) -> bool,
) -> (f64, u64, f64) {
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

/// The local thickness with the default options.
pub fn measure(ls: &LevelSet) -> Thickness {
    thickness(ls, &ThicknessOptions::default()).unwrap()
}

/// The eccentric shell: outer sphere r2 at the origin, inner r1 at (e, 0, 0).
pub fn eccentric(r2: f64, r1: f64, e: f64) -> Node {
    Node::difference(vec![
        Node::point([0.0; 3], r2),
        Node::point([e, 0.0, 0.0], r1),
    ])
}
