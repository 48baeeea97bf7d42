//! The interior distance D = −φ beyond the narrow band: the interior domain (the band's
//! leaves plus the inside tiles split into leaves, all of them or only those within reach of
//! the march limit) and fast marching inward from the band's interior voxels, frozen.

use std::collections::HashSet;

use fast_marching::{Options, Order};
use glam::IVec3;
use rayon::prelude::*;

use crate::grid::{Grid, LEAF_DIM, LEAF_SIZE, Leaf, LeafMask, Probe, SparseDomain, TileLevel};
use crate::level_set::LevelSet;

/// Value of a voxel whose distance was not computed (deeper than the march went).
pub(super) const FAR: f32 = f32::INFINITY;

/// Value given to exterior voxels while marching: frozen and never upwind.
const WALL: f32 = 1.0e30;

/// The interior distance in voxel units.
pub(super) struct Interior {
    /// D in voxels, leaves in VDB file order: D = −φ/h in the band's leaves (so ≤ 0
    /// outside), the marched distance inside, [`FAR`] where the march did not reach and in
    /// the inside tiles left unsplit. Background −band (outside). Active exactly where D > 0.
    pub dist: Grid<f32>,
    /// Interior voxels whose distance came from the band (frozen).
    pub frozen: u64,
    /// Interior voxels whose distance the march computed.
    pub marched: u64,
}

/// An inclusive box of leaf origins (index space, multiples of the leaf edge) that the
/// interior domain is restricted to: the leaves of a block and its halo.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Region {
    /// Least leaf origin.
    pub lo: IVec3,
    /// Greatest leaf origin.
    pub hi: IVec3,
}

impl Region {
    /// Whether the leaf at origin `o` lies in the region.
    #[inline]
    pub fn contains(&self, o: IVec3) -> bool {
        o.cmpge(self.lo).all() && o.cmple(self.hi).all()
    }

    /// Whether the box `[o, o + dim)` meets the region.
    #[inline]
    fn meets(&self, o: IVec3, dim: i32) -> bool {
        (o + IVec3::splat(dim - 1)).cmpge(self.lo).all() && o.cmple(self.hi + (LEAF_DIM - 1)).all()
    }
}

/// Builds the interior domain of `ls` and marches inward from the band, as far as `reach`
/// voxels (∞: until the interior is exhausted).
pub(super) fn interior_distance(ls: &LevelSet, reach: f32) -> Interior {
    interior_distance_in(ls, reach, None)
}

/// [`interior_distance`] with the domain restricted to the leaves of `region` (all of it
/// when `None`). The restricted domain is the whole one's leaves inside the region, in the
/// same (file) order; the inside tiles that meet the region stay tiles of [`FAR`] where they
/// are not split, as in the whole domain, so that a voxel's neighbourhood reads the same.
pub(super) fn interior_distance_in(ls: &LevelSet, reach: f32, region: Option<Region>) -> Interior {
    let surface = &ls.surface();
    let inside = |o: IVec3| region.is_none_or(|r| r.contains(o));
    let inv_h = (1.0 / ls.voxel_size()) as f32;
    let band = ls.band() as f32;
    let mut dist = Grid::new(-band);

    // Inside tiles first (as far tiles), then the leaves that replace parts of them.
    let mut inside_tiles = Vec::new();
    for level in TileLevel::ALL {
        for t in surface.tiles(level) {
            if t.tile.value < 0.0 && region.is_none_or(|r| r.meets(t.origin, t.level.dim())) {
                inside_tiles.push((t.level, t.origin));
                dist.set_tile(t.level, t.origin, FAR, false);
            }
        }
    }

    // The band's leaves: frozen D = −φ/h at active interior voxels, FAR (to be marched) at
    // inactive interior voxels, −φ/h outside.
    let band_leaves: Vec<Box<Leaf<f32>>> = surface
        .par_leaves()
        .filter(|leaf| inside(leaf.origin()))
        .map(|leaf| {
            let mut vals = [0.0f32; LEAF_SIZE];
            let mut mask = LeafMask::default();
            for (o, v) in vals.iter_mut().enumerate() {
                let phi = leaf.get(o);
                if phi < 0.0 {
                    *v = if leaf.is_active(o) { -phi * inv_h } else { FAR };
                    mask.set_on(o);
                } else {
                    *v = -phi * inv_h;
                }
            }
            Box::new(Leaf::from_parts(leaf.origin(), vals, mask))
        })
        .collect();
    let mut seeds = Vec::new();
    for leaf in band_leaves {
        if !leaf.value_mask().is_empty() {
            seeds.push(leaf.origin());
        }
        dist.insert_leaf(leaf);
    }

    // Inside tiles split into leaves: all of them, or those within reach (a breadth-first
    // dilation over leaf cells, 26-connected, from the band leaves holding interior voxels).
    if reach.is_finite() {
        let steps = ((reach + 4.0) / LEAF_DIM as f32).ceil() as usize + 1;
        let mut seen: HashSet<[i32; 3]> = seeds.iter().map(|o| o.to_array()).collect();
        let mut frontier = seeds;
        for _ in 0..steps {
            let mut next = Vec::new();
            for o in &frontier {
                for dx in -1..=1 {
                    for dy in -1..=1 {
                        for dz in -1..=1 {
                            let n = *o + IVec3::new(dx, dy, dz) * LEAF_DIM;
                            if !inside(n) || !seen.insert(n.to_array()) {
                                continue;
                            }
                            if let Probe::Tile { tile, .. } = surface.probe(n)
                                && tile.value < 0.0
                            {
                                next.push(n);
                            }
                        }
                    }
                }
            }
            next.sort_unstable_by_key(|o| o.to_array());
            for &o in &next {
                dist.insert_leaf(Box::new(Leaf::new(o, FAR, true)));
            }
            if next.is_empty() {
                break;
            }
            frontier = next;
        }
    } else {
        for &(level, origin) in &inside_tiles {
            // The tile's leaves (those in the region): leaf steps [a, b] along each axis.
            let n = level.dim() / LEAF_DIM;
            let (a, b) = match region {
                Some(r) => (
                    ((r.lo - origin) / LEAF_DIM).max(IVec3::ZERO),
                    ((r.hi - origin) / LEAF_DIM).min(IVec3::splat(n - 1)),
                ),
                None => (IVec3::ZERO, IVec3::splat(n - 1)),
            };
            for i in a.x..=b.x {
                for j in a.y..=b.y {
                    for k in a.z..=b.z {
                        let o = origin + IVec3::new(i, j, k) * LEAF_DIM;
                        if !inside(o) {
                            continue;
                        }
                        dist.insert_leaf(Box::new(Leaf::new(o, FAR, true)));
                    }
                }
            }
        }
    }
    dist.sort_leaves();

    // March: frozen band values and exterior walls are known; the rest is computed.
    let n = dist.linear_len();
    let mut values = vec![0.0f32; n];
    let mut known = vec![false; n];
    values
        .par_chunks_mut(LEAF_SIZE)
        .zip(known.par_chunks_mut(LEAF_SIZE))
        .enumerate()
        .for_each(|(li, (v, k))| {
            for (o, &d) in dist.leaf(li).values().iter().enumerate() {
                if d <= 0.0 {
                    v[o] = WALL;
                    k[o] = true;
                } else if d.is_finite() {
                    v[o] = d;
                    k[o] = true;
                }
            }
        });
    let domain = SparseDomain::new(&dist);
    let opts = Options::new(1.0)
        .with_order(Order::Second)
        .with_max_distance(reach + 2.0)
        .with_far_value(FAR);
    let stats = fast_marching::march(&domain, &mut values, &known, &opts);
    drop(known);
    dist.par_leaves_mut()
        .enumerate()
        .for_each(|(li, mut leaf)| {
            let src = &values[li * LEAF_SIZE..(li + 1) * LEAF_SIZE];
            for (v, &m) in leaf.values_mut().iter_mut().zip(src) {
                if *v == FAR {
                    *v = m;
                }
            }
        });
    let frozen = dist
        .par_leaves()
        .map(|l| {
            l.value_mask()
                .iter_ones()
                .filter(|&o| l.get(o) != FAR)
                .count() as u64
        })
        .sum::<u64>();
    let marched = stats.accepted as u64;
    Interior {
        dist,
        frozen: frozen - marched,
        marched,
    }
}
