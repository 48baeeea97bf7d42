//! Rebuilding a level set's narrow band at another half width: the surface stays where the
//! linear crossings of φ put it, the distance is marched afresh out to the new band, colour
//! and part are extended along it (OpenVDB's `levelSetRebuild` / band dilation in one call).

use rayon::prelude::*;

use super::OpsError;
use super::band::{self, Blocks, TileSources};
use crate::grid::{LEAF_DIM, LEAF_SIZE, LevelSet};

/// The widest band [`rebuild`] builds, in voxels: the leaves grow with the band, so a bound
/// keeps the memory bounded by the input.
pub const MAX_REBUILD_BAND: f64 = 64.0;

/// The narrow band of `ls`'s surface at half width `band` voxels (in (0,
/// [`MAX_REBUILD_BAND`]]), on `ls`'s lattice and transform.
///
/// Interface voxels (a sign change to an axis neighbour) get their distance to the plane
/// through the linear crossings of φ; every other voxel within the new band is fast-marched
/// from them (second order), its colour and part extended from the interface. The leaves
/// are `ls`'s grown by enough 8³ blocks to hold the wider band, then packed as every narrow
/// band is (active iff |φ| < band·h). Inside tiles stay inside tiles.
pub fn rebuild(ls: &LevelSet, band: f64) -> Result<LevelSet, OpsError> {
    if !(band.is_finite() && band > 0.0 && band <= MAX_REBUILD_BAND) {
        return Err(OpsError::BadOption(format!(
            "the band's half width must be in (0, {MAX_REBUILD_BAND}] voxels, got {band}"
        )));
    }
    let t = ls.transform();
    let h = t.voxel_size;
    // The march runs in f32: a voxel size that rounds to 0 or ∞ there has no distances.
    let (hf, bgf) = (h as f32, (band * h) as f32);
    if !(hf > 0.0 && hf.is_finite() && bgf > 0.0 && bgf.is_finite()) {
        return Err(OpsError::BadOption(format!(
            "the voxel size {h} and band {band} are outside what single precision can march"
        )));
    }
    let bg = (band * h) as f32;
    // A voxel within the new band lies within (band − old band + 1) voxels of an active one.
    let grow = ((band - ls.band() + 1.0).max(0.0) / LEAF_DIM as f64).ceil() as i32;
    let leaves: Vec<_> = band::leaf_origins(ls.surface()).collect();
    let origins = if grow > 0 {
        band::dilate(&leaves, grow, None)
    } else {
        leaves
    };
    let blocks = Blocks::new(origins);
    let (mut phi, _) = band::gather(&blocks, ls.surface());
    let (mut color, _) = band::gather(&blocks, ls.color());
    let (mut part, _) = band::gather(&blocks, ls.part());
    // Nothing is kept: only the sign of φ and its crossings count.
    let keep = vec![false; phi.len()];
    // The input's out-of-band values may exceed the new band: clamp so that the march's
    // far value is the new background.
    phi.par_iter_mut().for_each(|v| *v = v.clamp(-bg, bg));
    band::rebuild(
        &blocks,
        &mut phi,
        &keep,
        h,
        bg,
        (&mut color[..], &mut part[..]),
    );
    debug_assert_eq!(phi.len(), blocks.len() * LEAF_SIZE);
    let same = |v: &[f32]| v[0];
    let packed = band::pack(
        &blocks,
        &phi,
        &color,
        &part,
        bg,
        TileSources {
            grids: vec![ls.surface()],
            combine: &same,
        },
    );
    Ok(packed.into_level_set(t, band))
}
