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

/// Asserts that two measurements are the same bit for bit: the thickness grid's tree (every
/// tile, every leaf in leaf order with its values and active mask), the surface points in
/// order, and the counts (not the timings). Returns the number of differing voxel values
/// (0) for the message.
pub fn assert_same_thickness(a: &Thickness, b: &Thickness, what: &str) {
    use whorl::grid::TileLevel;
    assert_eq!(a.voxel_size, b.voxel_size, "{what}: voxel size");
    assert_eq!(a.saturation, b.saturation, "{what}: saturation");
    assert_eq!(
        a.grid.node_counts(),
        b.grid.node_counts(),
        "{what}: node counts"
    );
    assert_eq!(a.grid.leaf_count(), b.grid.leaf_count(), "{what}: leaves");
    let mut differ = 0usize;
    let mut worst = 0.0f32;
    for (la, lb) in a.grid.leaves_by_index().zip(b.grid.leaves_by_index()) {
        assert_eq!(la.origin(), lb.origin(), "{what}: leaf order");
        assert_eq!(
            la.value_mask(),
            lb.value_mask(),
            "{what}: active mask of the leaf at {}",
            la.origin()
        );
        for (x, y) in la.values().iter().zip(lb.values()) {
            if x.to_bits() != y.to_bits() {
                differ += 1;
                worst = worst.max((x - y).abs());
            }
        }
    }
    assert_eq!(
        differ, 0,
        "{what}: {differ} voxel values differ (largest difference {worst})"
    );
    for level in TileLevel::ALL {
        let ta: Vec<_> = a
            .grid
            .tiles(level)
            .map(|t| (t.origin, t.tile.value.to_bits(), t.tile.active))
            .collect();
        let tb: Vec<_> = b
            .grid
            .tiles(level)
            .map(|t| (t.origin, t.tile.value.to_bits(), t.tile.active))
            .collect();
        assert_eq!(ta, tb, "{what}: tiles of {level:?}");
    }
    assert_eq!(a.surface, b.surface, "{what}: surface points");
    let (sa, sb) = (&a.stats, &b.stats);
    let counts = |s: &whorl::level_set::thickness::ThicknessStats| {
        [
            s.interior_voxels,
            s.measured_voxels,
            s.saturated_voxels,
            s.frozen_voxels,
            s.marched_voxels,
            s.domain_leaves as u64,
            s.ridge_balls,
            s.saturated_balls,
            s.uncovered_voxels,
            s.surface_points as u64,
        ]
    };
    assert_eq!(counts(sa), counts(sb), "{what}: counts");
}
