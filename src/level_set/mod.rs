//! Level-set algorithms on the sparse grid: the narrow band built from sampled field values
//! ([`narrow_band`]), and later thickness measurement. The [`LevelSet`] type itself (a valid
//! narrow band with its attribute grids) lives in [`crate::grid`].

mod blocks;
mod redistance;
pub mod thickness;

pub use crate::grid::{LevelSet, LevelSetError, LevelSetParts};
pub use redistance::{
    NarrowBandOptions, narrow_band, narrow_band_blocks, narrow_band_of_grids, narrow_band_with,
};
