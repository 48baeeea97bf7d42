//! CSG of two narrow-band level sets, voxel by voxel: union `min(φa, φb)`, intersection
//! `max(φa, φb)`, difference `max(φa, −φb)` (signed distance, negative inside).
//!
//! # Where the formula is a distance
//! For exact signed distances, `min(φa, φb)` is the exact distance to the union wherever
//! `φa + φb ≥ 0`:
//! * outside both, the distance to a union is the smaller distance;
//! * inside A only (φa < 0 < φb) with φb ≥ |φa|: the ball of radius |φa| about the voxel lies
//!   in A, so no boundary of the union is nearer, and A's nearest surface point is at most
//!   |φa| ≤ φb away, so it is not inside B: it is on the union's boundary.
//!
//! Where `φa + φb < 0` (inside both, or inside one within the other's distance) the formula
//! is only a bound: |min| ≤ the true distance, equality failing near the crease. By
//! complement, `max(φa, φb)` is exact where `φa + φb ≤ 0` and `max(φa, −φb)` where
//! `φa − φb ≤ 0`. So the result keeps the formula's value wherever it is exact (or beyond the
//! band, where the bound already says ±band·h) and rebuilds the rest by fast marching from
//! the crossings of the combined field: away from the crease the result is the inputs' own
//! distances bit for bit.
//!
//! # Topology
//! The leaves are the union of the inputs' leaves: every voxel within band·h of the result's
//! surface is within band·h of one input's surface (the result's boundary is part of the
//! inputs' boundaries), hence in one input's leaves. Regions where both inputs are tiles (or
//! background) are combined as tiles: union inside where either is inside, intersection
//! where both are, difference where A is and B is not.
//!
//! # Attributes
//! Colour and part come from the side whose value decides the voxel (for the difference, B's
//! where −φb wins), and are extended along the distance where it is rebuilt.

use rayon::prelude::*;

use super::band::{self, Blocks, TileSources};
use super::{OpsError, align};
use crate::grid::{LEAF_SIZE, LevelSet};

/// A CSG operation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CsgOp {
    /// Inside either: `min(φa, φb)`.
    Union,
    /// Inside both: `max(φa, φb)`.
    Intersection,
    /// Inside A and not B: `max(φa, −φb)`.
    Difference,
}

impl CsgOp {
    /// The combined value and whether A decides it.
    #[inline]
    pub fn apply(self, a: f32, b: f32) -> (f32, bool) {
        match self {
            CsgOp::Union => {
                if a <= b {
                    (a, true)
                } else {
                    (b, false)
                }
            }
            CsgOp::Intersection => {
                if a >= b {
                    (a, true)
                } else {
                    (b, false)
                }
            }
            CsgOp::Difference => {
                if a >= -b {
                    (a, true)
                } else {
                    (-b, false)
                }
            }
        }
    }

    /// Whether the combined value of two exact signed distances is itself the exact signed
    /// distance (see the module doc).
    #[inline]
    pub fn is_exact(self, a: f32, b: f32) -> bool {
        match self {
            CsgOp::Union => a + b >= 0.0,
            CsgOp::Intersection => a + b <= 0.0,
            CsgOp::Difference => a - b <= 0.0,
        }
    }

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            CsgOp::Union => "union",
            CsgOp::Intersection => "intersection",
            CsgOp::Difference => "difference",
        }
    }
}

/// CSG of two level sets on one lattice (see [`lattice_offset`](super::lattice_offset)).
///
/// The result is a valid narrow band on `a`'s index space (with `a`'s transform), of
/// half width the smaller of the two bands. Away from the crease (where the combined field
/// is provably a distance, see the module doc) its values are the inputs' values exactly;
/// near the crease they are rebuilt by second-order fast marching.
pub fn csg(op: CsgOp, a: &LevelSet, b: &LevelSet) -> Result<LevelSet, OpsError> {
    let (ia, ib, t) = align(a, b)?;
    let h = t.voxel_size;
    let band_voxels = ia.band.min(ib.band);
    let bg = ia.bg.min(ib.bg);
    let blocks = Blocks::new(
        band::leaf_origins(&ia.surface)
            .chain(band::leaf_origins(&ib.surface))
            .collect(),
    );
    let (pa, _) = band::gather(&blocks, &ia.surface);
    let (pb, _) = band::gather(&blocks, &ib.surface);
    let (ca, _) = band::gather(&blocks, &ia.color);
    let (cb, _) = band::gather(&blocks, &ib.color);
    let (ra, _) = band::gather(&blocks, &ia.part);
    let (rb, _) = band::gather(&blocks, &ib.part);
    let n = blocks.len();
    let mut phi = vec![0.0f32; n];
    let mut keep = vec![false; n];
    let mut color = vec![[0.0f32; 3]; n];
    let mut part = vec![0i32; n];
    phi.par_chunks_mut(LEAF_SIZE)
        .zip(keep.par_chunks_mut(LEAF_SIZE))
        .zip(
            color
                .par_chunks_mut(LEAF_SIZE)
                .zip(part.par_chunks_mut(LEAF_SIZE)),
        )
        .enumerate()
        .for_each(|(li, ((p, k), (c, r)))| {
            for o in 0..LEAF_SIZE {
                let i = li * LEAF_SIZE + o;
                let fa = pa[i].clamp(-bg, bg);
                let fb = pb[i].clamp(-bg, bg);
                let (v, a_wins) = op.apply(fa, fb);
                p[o] = v;
                // Beyond the band the bound |formula| <= |distance| already gives ±bg.
                k[o] = op.is_exact(fa, fb) || v.abs() >= bg;
                (c[o], r[o]) = if a_wins {
                    (ca[i], ra[i])
                } else {
                    (cb[i], rb[i])
                };
            }
        });
    band::rebuild(
        &blocks,
        &mut phi,
        &keep,
        h,
        bg,
        (&mut color[..], &mut part[..]),
    );
    let combine = move |v: &[f32]| op.apply(v[0], v[1]).0;
    let packed = band::pack(
        &blocks,
        &phi,
        &color,
        &part,
        bg,
        TileSources {
            grids: vec![&ia.surface, &ib.surface],
            combine: &combine,
        },
    );
    Ok(packed.into_level_set(t, band_voxels))
}
