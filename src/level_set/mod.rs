//! Level sets on the sparse grid: the narrow band built from sampled field values
//! ([`narrow_band`]), and later thickness measurement.
//!
//! A [`LevelSet`] is a valid narrow band: signed distance in world units, negative inside;
//! active voxels exactly those with |φ| < band·h; inactive leaf voxels ±background by side;
//! inside tiles −background; background = band·h. Its colour and part grids share the
//! surface's topology (same leaves, same active masks).

mod redistance;

pub use redistance::{NarrowBandOptions, narrow_band};

use crate::grid::Grid;

/// A narrow-band level set with its attribute grids.
#[derive(Debug, Clone)]
pub struct LevelSet {
    /// Signed distance (see the module doc).
    pub surface: Grid<f32>,
    /// Linear RGB colour, extended off the surface along the distance.
    pub color: Grid<[f32; 3]>,
    /// Part id, extended by nearest upwind neighbour.
    pub part: Grid<i32>,
    /// Voxel size h.
    pub voxel_size: f64,
    /// Half width of the band in voxels.
    pub band: f64,
}

impl LevelSet {
    /// The background value, band·h.
    pub fn background(&self) -> f32 {
        (self.band * self.voxel_size) as f32
    }
}
