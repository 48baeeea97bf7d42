//! Level-set operations in one home, each named input → output as OpenVDB's `tools` are:
//! - two level sets → one: CSG ([`csg()`]), precise contact modelling ([`contact()`]);
//! - a level set → a level set of another band width ([`rebuild()`]);
//! - a sampled φ₀ grid (any, with attribute grids of any layout) → its narrow band
//!   ([`narrow_band_of_grids`]);
//! - a level set → its enclosed volume ([`volume()`]), its fog volume ([`sdf_to_fog`]).
//!
//! The implementations live next to the data they work on (`grid::ops`, `level_set`); this
//! module is the place to find them.

pub use crate::grid::ops::volume::{grid_volume, inside_fraction};
pub use crate::grid::ops::{
    Contact, ContactOptions, ContactReport, CsgOp, MAX_REBUILD_BAND, OpsError, bulge, contact, csg,
    lattice_offset, rebuild, shift_grid, volume,
};
pub use crate::level_set::{NarrowBandOptions, narrow_band_of_grids};

use crate::grid::Grid;

/// The fog volume of a level set's signed distance: 1 inside beyond the band, 0 outside, a
/// smoothstep across the band (0.5 on the surface): the `.vdb` writer's `density` grid.
pub fn sdf_to_fog(surface: &Grid<f32>) -> Grid<f32> {
    crate::grid::ops::fog::density_from_level_set(surface)
}
