//! Voxel-wise operations between two narrow-band level sets on one lattice: CSG
//! ([`csg()`]), precise contact modelling ([`contact()`]) and the volume measure
//! ([`volume()`]).
//!
//! # Inputs
//! Every operation takes [`LevelSet`]s that are valid narrow bands (signed distance, negative
//! inside, active voxels exactly |φ| < band·h, inactive leaf voxels ±band·h, inside tiles
//! −band·h) and whose leaves hold the whole band. Two inputs must share the lattice: equal
//! voxel sizes (within 1e-9 relative) and origins that differ by whole voxels
//! ([`lattice_offset`]); each level set carries its transform, so a grid read from a file
//! with its own origin is combined with one built at the world origin as long as their
//! lattices agree, and two level sets on different lattices are an error. The result lives on
//! the first input's index space and transform; the second input is shifted by the
//! whole-voxel offset between the two.
//!
//! # Outputs
//! Valid narrow bands again: the leaves are the union of the inputs' leaves (plus, for
//! contact, the blocks around the contact), the distance is rebuilt by fast marching
//! (`fast-marching` on [`SparseDomain`](super::SparseDomain)) wherever the voxel-wise
//! formula is not a distance, and is kept bit for bit wherever it provably is. Colour and
//! part come from the side that decides the voxel and are extended along the distance where
//! it is rebuilt. Inside tiles are combined region by region without being expanded.
//!
//! # Cost
//! Linear in the leaves of the inputs (parallel over leaves), plus one fast march (O(N log N)
//! over the rebuilt voxels) per output; tiles cost one probe per tile of the inputs, plus a
//! subdivision only where the other input has finer structure inside the tile.

use std::borrow::Cow;
use std::fmt;

use glam::IVec3;

use super::{Grid, GridValue, LevelSet, Transform};

pub(crate) mod band;
pub(crate) use band::{block_values, pack_leaf};
pub mod contact;
pub mod csg;
pub mod fog;
pub mod rebuild;
pub mod volume;

pub use contact::{Contact, ContactOptions, ContactReport, bulge, contact};
pub use csg::{CsgOp, csg};
pub use rebuild::{MAX_REBUILD_BAND, rebuild};
pub use volume::volume;

/// What can go wrong in an operation between two grids.
#[derive(Debug, Clone, PartialEq)]
pub enum OpsError {
    /// The two grids have different voxel sizes.
    VoxelSize {
        /// Voxel size of the first grid.
        a: f64,
        /// Voxel size of the second grid.
        b: f64,
    },
    /// The two grids' voxel centres are not on one lattice: the offset between their origins
    /// is not a whole number of voxels.
    Misaligned {
        /// The offset, in voxels of the first grid, from the first origin to the second.
        offset: [f64; 3],
    },
    /// A transform is not usable (non-positive or non-finite voxel size, non-finite origin),
    /// or it disagrees with the level set's own voxel size.
    BadTransform(String),
    /// An option is out of range.
    BadOption(String),
}

impl fmt::Display for OpsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OpsError::VoxelSize { a, b } => write!(
                f,
                "the two grids have different voxel sizes ({a} and {b}); resample one first"
            ),
            OpsError::Misaligned { offset } => write!(
                f,
                "the two grids are not on the same lattice: their origins differ by \
                 ({:.6}, {:.6}, {:.6}) voxels, not a whole number",
                offset[0], offset[1], offset[2]
            ),
            OpsError::BadTransform(m) => write!(f, "unusable transform: {m}"),
            OpsError::BadOption(m) => write!(f, "invalid option: {m}"),
        }
    }
}

impl std::error::Error for OpsError {}

use super::level_set::same_voxel_size as same_size;

/// Checks what an operation needs of an input beyond the type's invariant: a usable transform
/// and band (a level set made by [`LevelSet::new`] or the crate's algorithms has them).
fn check(ls: &LevelSet) -> Result<(), OpsError> {
    let t = ls.transform();
    if !t.is_valid() {
        return Err(OpsError::BadTransform(format!(
            "voxel size {} and origin {:?}",
            t.voxel_size, t.origin
        )));
    }
    let band = ls.band();
    if !(band.is_finite() && band > 0.0) {
        return Err(OpsError::BadTransform(format!("band of {band} voxels")));
    }
    Ok(())
}

/// Largest distance, in voxels, of an origin offset from a whole number that still counts as
/// whole (file transforms are stored in f64, so real offsets are whole to ~1e-12).
const ALIGN_TOLERANCE: f64 = 1e-6;

/// The whole-voxel offset `d` that maps the first grid's index space onto the second's:
/// voxel `i` of `a` is voxel `i + d` of `b`. Fails unless the voxel sizes agree within 1e-9
/// relative and `(a.origin − b.origin) / h` is whole within 1e-6 voxel.
pub fn lattice_offset(a: &Transform, b: &Transform) -> Result<IVec3, OpsError> {
    for t in [a, b] {
        if !t.is_valid() {
            return Err(OpsError::BadTransform(format!(
                "voxel size {} and origin {:?}",
                t.voxel_size, t.origin
            )));
        }
    }
    if !same_size(a.voxel_size, b.voxel_size) {
        return Err(OpsError::VoxelSize {
            a: a.voxel_size,
            b: b.voxel_size,
        });
    }
    let d = (a.origin - b.origin) / a.voxel_size;
    let r = d.round();
    if (d - r).abs().max_element() > ALIGN_TOLERANCE || r.abs().max_element() > 1e9 {
        return Err(OpsError::Misaligned {
            offset: (-d).to_array(),
        });
    }
    Ok(r.as_ivec3())
}

/// One input on the common index space (the first input's): its grids, shifted if needed.
pub(super) struct Input<'a> {
    pub surface: Cow<'a, Grid<f32>>,
    pub color: Cow<'a, Grid<[f32; 3]>>,
    pub part: Cow<'a, Grid<i32>>,
    /// Its background, band·h.
    pub bg: f32,
    /// Its half width in voxels.
    pub band: f64,
}

impl<'a> Input<'a> {
    fn borrowed(ls: &'a LevelSet) -> Self {
        Input {
            surface: Cow::Borrowed(ls.surface()),
            color: Cow::Borrowed(ls.color()),
            part: Cow::Borrowed(ls.part()),
            bg: ls.background(),
            band: ls.band(),
        }
    }

    /// `ls` with voxel `i` moved to `i − d`.
    fn shifted(ls: &'a LevelSet, d: IVec3) -> Self {
        if d == IVec3::ZERO {
            return Self::borrowed(ls);
        }
        Input {
            surface: Cow::Owned(band::shift(ls.surface(), d)),
            color: Cow::Owned(band::shift(ls.color(), d)),
            part: Cow::Owned(band::shift(ls.part(), d)),
            bg: ls.background(),
            band: ls.band(),
        }
    }
}

/// Both inputs on the first one's index space, with the first one's transform (the result's).
pub(super) fn align<'a>(
    a: &'a LevelSet,
    b: &'a LevelSet,
) -> Result<(Input<'a>, Input<'a>, Transform), OpsError> {
    check(a)?;
    check(b)?;
    let d = lattice_offset(&a.transform(), &b.transform())?;
    Ok((Input::borrowed(a), Input::shifted(b, d), a.transform()))
}

/// A grid of one value type moved by a whole-voxel offset (used by tests and tools that need
/// to put a grid on another's index space): voxel `i` of `grid` becomes voxel `i − d`.
pub fn shift_grid<T: GridValue>(grid: &Grid<T>, d: IVec3) -> Grid<T> {
    band::shift(grid, d)
}
