//! The volume enclosed by a narrow-band level set, measured on the grid.
//!
//! Each voxel counts `H(−φ/h)·h³` with the one-voxel ramp `H(x) = clamp(x + ½, 0, 1)`, and each
//! inside tile its whole volume. Sampled at voxel spacing, the ramp integrates a plane exactly
//! when the plane is axis-aligned (whatever its offset) and in the mean otherwise, so the
//! error is a small fraction of a voxel layer over the surface, far below the error of φ
//! itself; the ramp being symmetric about 0, it needs φ linear only within ±h/2 of the
//! surface, not a unit gradient. Cost: one pass over the leaves (parallel) and the tiles; the sum is
//! taken in file order, so the result does not depend on the number of threads.

use rayon::prelude::*;

use crate::grid::{Grid, LevelSet, TileLevel};

/// The one-voxel smoothed Heaviside of `−φ/h`: the inside fraction a voxel counts.
#[inline]
pub fn inside_fraction(phi: f32, h: f64) -> f64 {
    (0.5 - phi as f64 / h).clamp(0.0, 1.0)
}

/// Volume (world units³) inside the level set: leaf voxels by [`inside_fraction`], inside tiles
/// (value < 0) whole.
pub fn volume(ls: &LevelSet) -> f64 {
    grid_volume(ls.surface(), ls.voxel_size())
}

/// [`volume`] of a signed-distance grid with voxel size `h`.
pub fn grid_volume(g: &Grid<f32>, h: f64) -> f64 {
    // Per-leaf sums in file order, then one ordered sum: the same bits for any thread count.
    let per_leaf: Vec<f64> = g
        .par_leaves()
        .map(|l| {
            l.values()
                .iter()
                .map(|&v| inside_fraction(v, h))
                .sum::<f64>()
        })
        .collect();
    let voxels: f64 = per_leaf.iter().sum();
    let tiles: f64 = TileLevel::ALL
        .into_iter()
        .flat_map(|level| g.tiles(level))
        .filter(|t| t.tile.value < 0.0)
        .map(|t| t.level.voxel_count() as f64)
        .sum();
    (voxels + tiles) * h * h * h
}
