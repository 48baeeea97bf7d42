//! Level-set operations in one home, each named input → output as OpenVDB's `tools` are:
//! CSG of two level sets ([`csg()`]), precise contact modelling ([`contact()`]), the enclosed
//! volume ([`volume()`]) and the signed distance → fog volume conversion
//! ([`sdf_to_fog`]). The implementations live next to the data they work on
//! (`grid::ops`, `io::vdb`); this module is the place to find them.

pub use crate::grid::ops::{
    Contact, ContactOptions, ContactReport, CsgOp, OpsError, bulge, contact, csg, lattice_offset,
    volume,
};

use crate::grid::Grid;

/// The fog volume of a level set's signed distance: 1 inside beyond the band, 0 outside, a
/// smoothstep across the band (0.5 on the surface); see
/// [`crate::io::vdb::density_from_level_set`], which the `.vdb` writer uses for `density`.
pub fn sdf_to_fog(surface: &Grid<f32>) -> Grid<f32> {
    crate::io::vdb::density_from_level_set(surface)
}
