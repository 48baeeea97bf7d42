//! The distance ridge: the voxels next to the medial surface, each with the largest ball
//! found there, centred and sized to sub-voxel accuracy.
//!
//! A voxel y is on the ridge when D has a *kink* next to it along one of the 26 lattice
//! directions d: along the line y + s·d, D rises towards the segment [y, y + d] from both
//! ends with slopes σ₁ = D(y) − D(y − d) and σ₂ = D(y + d) − D(y + 2d) of at least
//! `min_slope`·|d| each. A distance function has |∇D| = 1 and a gradient that jumps only on
//! the medial surface, so a kink with steep slopes on both sides is a crossing of the medial
//! surface; a smooth maximum of D along a line (a line passing beside the centre of a curved
//! wall) has shallow slopes and is rejected. The two one-sided lines meet at
//! s = (D(y + d) − D(y) + σ₂)/(σ₁ + σ₂) (in steps of d), where D peaks at
//! P = D(y) + σ₁·s: the ball centred at y + s·d with radius P is the maximal ball there,
//! exact for a wall of parallel planes at any position of the lattice (a plain voxel maximum
//! of D would be up to half a voxel short, a whole voxel of thickness). The crossing belongs
//! to the nearer end (s ≤ ½ for y); each ridge voxel keeps the crossing of its most
//! steeply-sloped direction (the most accurate one).
//!
//! Under a march limit L (voxels), voxels with D ≥ L next to a voxel with D < L give
//! *saturated* balls (radius D ≥ L): every voxel they contain has a thickness of at least 2L.

use glam::{IVec3, Vec3};
use rayon::prelude::*;

use super::interior::FAR;
use crate::grid::{Grid, LEAF_SIZE};

/// A ball to paint: centre in index space, radius in voxels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Ball {
    /// Centre (index space, sub-voxel).
    pub c: Vec3,
    /// Radius in voxels.
    pub r: f32,
    /// Whether the ball reaches the march limit (its voxels are saturated).
    pub saturated: bool,
}

/// Halo: three voxels on each side of the leaf.
const HALO: i32 = 3;
/// Halo edge: the leaf (8) and the halo on each side.
const E: i32 = 8 + 2 * HALO;

#[inline]
fn at(x: i32, y: i32, z: i32) -> usize {
    (((x + HALO) * E + (y + HALO)) * E + (z + HALO)) as usize
}

/// The 26 lattice directions with their lengths.
fn directions() -> Vec<(IVec3, f32)> {
    let mut v = Vec::with_capacity(26);
    for x in -1..=1 {
        for y in -1..=1 {
            for z in -1..=1 {
                let d = IVec3::new(x, y, z);
                if d != IVec3::ZERO {
                    v.push((d, d.as_vec3().length()));
                }
            }
        }
    }
    v
}

/// Counts of the ridge stage.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct RidgeCounts {
    /// Ridge balls (unsaturated).
    pub ridge: u64,
    /// Saturated balls (at the march limit).
    pub saturated: u64,
}

/// The balls of the ridge of `dist` (see the module doc), leaf by leaf in parallel, in leaf
/// order (deterministic).
pub(super) fn ridge_balls(
    dist: &Grid<f32>,
    limit: f32,
    min_slope: f32,
) -> (Vec<Ball>, RidgeCounts) {
    flatten(ridge_balls_per_leaf(dist, limit, min_slope))
}

/// The balls of [`ridge_balls`] per leaf of `dist` (leaf index order), each leaf's balls
/// those of its ridge voxels.
pub(super) fn ridge_balls_per_leaf(dist: &Grid<f32>, limit: f32, min_slope: f32) -> Vec<Vec<Ball>> {
    let dirs = directions();
    (0..dist.leaf_count())
        .into_par_iter()
        .map_init(
            || (dist.accessor(), vec![0.0f32; (E * E * E) as usize]),
            |(acc, buf), li| {
                let leaf = dist.leaf(li);
                let mut out = Vec::new();
                if leaf.value_mask().is_empty() || leaf.values().iter().all(|&d| d == FAR) {
                    return out;
                }
                let o = leaf.origin();
                for x in -HALO..E - HALO {
                    for y in -HALO..E - HALO {
                        for z in -HALO..E - HALO {
                            buf[at(x, y, z)] = acc.get(o + IVec3::new(x, y, z));
                        }
                    }
                }
                for off in 0..LEAF_SIZE {
                    let p = crate::grid::coord::leaf_offset_to_local(off);
                    let a = buf[at(p.x, p.y, p.z)];
                    if a <= 0.0 || a == FAR {
                        continue;
                    }
                    if a >= limit {
                        // A saturated ball where the deep region meets the measured one.
                        let touches = [
                            IVec3::X,
                            IVec3::NEG_X,
                            IVec3::Y,
                            IVec3::NEG_Y,
                            IVec3::Z,
                            IVec3::NEG_Z,
                        ]
                        .iter()
                        .any(|&e| {
                            let q = p + e;
                            let d = buf[at(q.x, q.y, q.z)];
                            d > 0.0 && d < limit
                        });
                        if touches {
                            out.push(Ball {
                                c: (o + p).as_vec3(),
                                r: a,
                                saturated: true,
                            });
                        }
                        continue;
                    }
                    let mut best: Option<(f32, f32, Vec3)> = None; // (score, radius, centre)
                    for &(d, len) in &dirs {
                        let v = |k: i32| {
                            let q = p + k * d;
                            buf[at(q.x, q.y, q.z)]
                        };
                        let thr = min_slope * len;
                        // The rising line on y's side, through s = −2 and s = −1.
                        let (l2, l1) = (v(-2), v(-1));
                        let s1 = l1 - l2;
                        if s1.is_nan() || s1 < thr || a < l1 {
                            continue;
                        }
                        // The other side, through s = 3 and s = 2.
                        let b = v(1);
                        if b == FAR {
                            continue;
                        }
                        let (r2, r3) = (v(2), v(3));
                        let s2 = r2 - r3;
                        if s2.is_nan() || s2 < thr || b < r2 {
                            continue;
                        }
                        // Where the lines meet; a tolerance at both ends so that a kink
                        // exactly on a lattice point (s = 0) or half-way (s = ½) does not fall
                        // between y and its neighbour by rounding.
                        let s = (r2 + 2.0 * s2 - l1 - s1) / (s1 + s2);
                        if !(-1e-3..=0.5 + 1e-3).contains(&s) {
                            continue;
                        }
                        let s = s.clamp(0.0, 0.5);
                        let r = l1 + s1 * (s + 1.0);
                        if r < a.max(b) - 0.25 {
                            continue; // not a kink between y and y + d
                        }
                        let score = s1.min(s2) / len;
                        if best.is_none_or(|(bs, _, _)| score > bs) {
                            best = Some((score, r, (o + p).as_vec3() + d.as_vec3() * s));
                        }
                    }
                    if let Some((_, r, c)) = best {
                        out.push(Ball {
                            c,
                            r,
                            saturated: r >= limit,
                        });
                    }
                }
                out
            },
        )
        .collect()
}

/// The balls of every leaf in order, with their counts.
pub(super) fn flatten(per_leaf: Vec<Vec<Ball>>) -> (Vec<Ball>, RidgeCounts) {
    let mut counts = RidgeCounts::default();
    let total: usize = per_leaf.iter().map(Vec::len).sum();
    let mut balls = Vec::with_capacity(total);
    for v in per_leaf {
        for b in v {
            if b.saturated {
                counts.saturated += 1;
            } else {
                counts.ridge += 1;
            }
            balls.push(b);
        }
    }
    (balls, counts)
}
