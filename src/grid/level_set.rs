//! The narrow-band level set as data: a signed-distance grid with its attribute grids.

use super::Grid;

/// A narrow-band level set with its attribute grids.
///
/// A valid narrow band: signed distance in world units, negative inside; active voxels
/// exactly those with |φ| < band·h; inactive leaf voxels ±background by side; inside tiles
/// −background; background = band·h. The colour and part grids share the surface's
/// topology (same leaves, same active masks). Algorithms that build one live in
/// `crate::level_set`.
#[derive(Debug, Clone)]
pub struct LevelSet {
    /// Signed distance (see the type doc).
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
    /// The signed-distance grid.
    pub fn surface(&self) -> &Grid<f32> {
        &self.surface
    }

    /// The colour grid (linear RGB), on the surface's topology.
    pub fn color(&self) -> &Grid<[f32; 3]> {
        &self.color
    }

    /// The part-id grid, on the surface's topology.
    pub fn part(&self) -> &Grid<i32> {
        &self.part
    }

    /// The voxel size h in world units.
    pub fn voxel_size(&self) -> f64 {
        self.voxel_size
    }

    /// The index-to-world map (for now always at the origin with this voxel size; a level set
    /// read from a file keeps its own in `LevelSetFile::transform`).
    pub fn transform(&self) -> super::Transform {
        super::Transform {
            voxel_size: self.voxel_size,
            origin: glam::DVec3::ZERO,
        }
    }

    /// The half width of the band in voxels.
    pub fn band(&self) -> f64 {
        self.band
    }

    /// The background value, band·h.
    pub fn background(&self) -> f32 {
        (self.band * self.voxel_size) as f32
    }
}
