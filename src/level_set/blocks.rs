//! Fast marching in independent blocks: the leaves of each internal-16³ node (128³ voxels)
//! with a halo of one leaf on every side, marched on their own and in parallel, the block's
//! own leaves packed into narrow-band leaves in the same task (read straight from the input
//! grids, so no array of the whole grid is made).
//!
//! In a band of half width W voxels a voxel's distance depends only on interface voxels a
//! few voxels away (the march's dependency chains are at most about W·√3 steps long), so a
//! halo of 8 voxels gives each block the values a global march would give up to the last
//! bit of a few voxels (second-order stencils reach two voxels a step, and ties between
//! equal distances are broken by node number, which differs). Each block's result depends
//! only on the input values of the block and its halo, never on scheduling or on which
//! other blocks are marched: the output is identical at any thread count, and marching only
//! some blocks (`only`, the tiled build) gives those blocks' leaves of the untiled build.

use std::collections::{HashMap, HashSet};

use fast_marching::{Attribute, Domain, Marcher, Options};
use glam::IVec3;
use rayon::prelude::*;

use crate::grid::linear::leaf_step;
use crate::grid::ops::{block_values, pack_leaf};
use crate::grid::{Grid, LEAF_DIM, LEAF_SIZE, Leaf, internal16_origin};

const NONE: u32 = u32::MAX;

/// A domain over a list of leaves with a neighbour table in local leaf indices.
struct LocalDomain {
    table: Vec<[u32; 6]>,
}

impl Domain for LocalDomain {
    fn len(&self) -> usize {
        self.table.len() * LEAF_SIZE
    }

    #[inline]
    fn neighbor(&self, node: usize, axis: usize, positive: bool) -> Option<usize> {
        leaf_step(node, axis, positive, |leaf| {
            let li = self.table[leaf][2 * axis + positive as usize];
            (li != NONE).then_some(li as usize)
        })
    }

    #[inline]
    fn neighbors(&self, node: usize) -> [Option<usize>; 6] {
        let offset = node % LEAF_SIZE;
        let row = &self.table[node / LEAF_SIZE];
        let mut out = [None; 6];
        for axis in 0..3 {
            let shift = 6 - 3 * axis;
            let c = (offset >> shift) & 7;
            let step = 1usize << shift;
            let across = |k: usize| {
                let li = row[k];
                (li != NONE).then(|| li as usize * LEAF_SIZE + (offset ^ (7 << shift)))
            };
            out[2 * axis] = if c > 0 {
                Some(node - step)
            } else {
                across(2 * axis)
            };
            out[2 * axis + 1] = if c < 7 {
                Some(node + step)
            } else {
                across(2 * axis + 1)
            };
        }
        out
    }
}

/// The colour and part of a voxel side by side (one cache line holds four), extended as the
/// pair of a colour array and a part array would be: the colour by weighted means, the part
/// by the nearest (the same arithmetic, value for value).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Attr {
    pub color: [f32; 3],
    pub part: i32,
}

impl Attribute for Attr {
    #[inline]
    fn interpolate(a: Self, b: Self, t: f32) -> Self {
        Attr {
            color: <[f32; 3]>::interpolate(a.color, b.color, t),
            part: i32::interpolate(a.part, b.part, t),
        }
    }

    #[inline]
    fn combine(items: &[(Self, f32)]) -> Self {
        let mut color = [([0.0f32; 3], 0.0f32); 3];
        let mut part = [(0i32, 0.0f32); 3];
        for (k, &(a, w)) in items.iter().enumerate() {
            color[k] = (a.color, w);
            part[k] = (a.part, w);
        }
        Attr {
            color: <[f32; 3]>::combine(&color[..items.len()]),
            part: i32::combine(&part[..items.len()]),
        }
    }
}

/// The grids a march reads: φ₀ and the attributes, with whether each attribute grid has
/// φ₀'s leaf layout (then read leaf by leaf, else at φ₀'s leaf origins).
pub(crate) struct Sources<'a> {
    pub phi: &'a Grid<f32>,
    pub color: &'a Grid<[f32; 3]>,
    pub part: &'a Grid<i32>,
    pub color_same: bool,
    pub part_same: bool,
}

impl Sources<'_> {
    /// Appends the input values of φ₀'s leaf `li` to the two arrays.
    pub(crate) fn gather(&self, li: usize, phi: &mut Vec<f32>, attrs: &mut Vec<Attr>) {
        let leaf = self.phi.leaf(li);
        phi.extend_from_slice(leaf.values());
        let other_color;
        let color = if self.color_same {
            self.color.leaf(li).values()
        } else {
            other_color = block_values(self.color, leaf.origin());
            &other_color
        };
        let other_part;
        let part = if self.part_same {
            self.part.leaf(li).values()
        } else {
            other_part = block_values(self.part, leaf.origin());
            &other_part
        };
        attrs.extend(
            color
                .iter()
                .zip(part)
                .map(|(&color, &part)| Attr { color, part }),
        );
    }
}

/// One marched leaf as the narrow band holds it.
pub(crate) enum LeafOut {
    /// Some voxel is active: the surface leaf and the colour and part leaves on its mask
    /// (zero where inactive).
    Active(Box<Leaf<f32>>, Box<Leaf<[f32; 3]>>, Box<Leaf<i32>>),
    /// No voxel is active and every one is inside: a −background tile.
    Inside,
    /// No voxel is active and some is outside: nothing.
    Empty,
}

/// Packs one leaf's marched values (active where |φ| < `bg`, see `pack_leaf`).
pub(crate) fn pack_output(origin: IVec3, phi: &[f32], attrs: &[Attr], bg: f32) -> LeafOut {
    match pack_leaf(phi, bg) {
        (Some(vals), mask, _) => {
            let mut cv = [[0.0f32; 3]; LEAF_SIZE];
            let mut pv = [0i32; LEAF_SIZE];
            for k in mask.iter_ones() {
                cv[k] = attrs[k].color;
                pv[k] = attrs[k].part;
            }
            LeafOut::Active(
                Box::new(Leaf::from_parts(origin, vals, mask)),
                Box::new(Leaf::from_parts(origin, cv, mask)),
                Box::new(Leaf::from_parts(origin, pv, mask)),
            )
        }
        (None, _, true) => LeafOut::Inside,
        (None, _, false) => LeafOut::Empty,
    }
}

/// Redistances the leaves of `src.phi` block by block (see the module doc) with interface
/// initialisation and a signed march, extending colour and part, and packs them; returns
/// every marched leaf (those of the blocks in `only`, or all) by φ₀ leaf index, in index
/// order.
pub(crate) fn march_blocks(
    src: &Sources<'_>,
    fm: &Options,
    bg: f32,
    only: Option<&HashSet<IVec3>>,
    progress: &dyn crate::progress::Progress,
) -> Vec<(usize, LeafOut)> {
    let grid = src.phi;
    // Leaves grouped by their internal-16³ node, blocks in sorted order.
    let mut keyed: Vec<(IVec3, usize)> = (0..grid.leaf_count())
        .map(|li| (internal16_origin(grid.leaf(li).origin()), li))
        .filter(|(o, _)| only.is_none_or(|b| b.contains(o)))
        .collect();
    keyed.sort_unstable_by_key(|&(o, li)| (o.x, o.y, o.z, li));
    let mut blocks: Vec<(usize, usize)> = Vec::new();
    let mut s = 0;
    for i in 1..=keyed.len() {
        if i == keyed.len() || keyed[i].0 != keyed[s].0 {
            blocks.push((s, i));
            s = i;
        }
    }
    progress.start("level set", blocks.len() as u64);
    let results: Vec<Vec<(usize, LeafOut)>> = blocks
        .par_iter()
        .map_init(Marcher::new, |marcher, &(b0, b1)| {
            let block = keyed[b0].0;
            // Local leaves: the block's (in index order), then the halo (leaves touching
            // them) in the order found.
            let mut local: Vec<(IVec3, usize, bool)> = keyed[b0..b1]
                .iter()
                .map(|&(_, li)| (grid.leaf(li).origin(), li, true))
                .collect();
            let mut local_of: HashMap<usize, u32> = HashMap::with_capacity(local.len() * 2);
            for (k, &(_, li, _)) in local.iter().enumerate() {
                local_of.insert(li, k as u32);
            }
            for &(_, li) in &keyed[b0..b1] {
                let o = grid.leaf(li).origin();
                for dz in -1..=1 {
                    for dy in -1..=1 {
                        for dx in -1..=1 {
                            let n = o + IVec3::new(dx, dy, dz) * LEAF_DIM;
                            if internal16_origin(n) == block {
                                continue;
                            }
                            if let Some(nl) = grid.leaf_index(n) {
                                if let std::collections::hash_map::Entry::Vacant(e) =
                                    local_of.entry(nl)
                                {
                                    e.insert(local.len() as u32);
                                    local.push((n, nl, false));
                                }
                            }
                        }
                    }
                }
            }
            let table: Vec<[u32; 6]> = local
                .iter()
                .map(|&(o, _, _)| {
                    let mut row = [NONE; 6];
                    for (k, r) in row.iter_mut().enumerate() {
                        let mut n = o;
                        n[k / 2] += if k % 2 == 1 { LEAF_DIM } else { -LEAF_DIM };
                        if let Some(nl) = grid.leaf_index(n) {
                            if let Some(&l) = local_of.get(&nl) {
                                *r = l;
                            }
                        }
                    }
                    row
                })
                .collect();
            let n = local.len() * LEAF_SIZE;
            let mut phi = Vec::with_capacity(n);
            let mut attrs = Vec::with_capacity(n);
            for &(_, li, _) in &local {
                src.gather(li, &mut phi, &mut attrs);
            }
            let domain = LocalDomain { table };
            marcher.redistance(&domain, &mut phi, fm, &mut attrs[..]);
            let out: Vec<(usize, LeafOut)> = local
                .iter()
                .enumerate()
                .filter(|(_, l)| l.2)
                .map(|(k, &(o, li, _))| {
                    let r = k * LEAF_SIZE..(k + 1) * LEAF_SIZE;
                    (li, pack_output(o, &phi[r.clone()], &attrs[r], bg))
                })
                .collect();
            progress.inc(1);
            out
        })
        .collect();
    progress.finish();
    let mut all: Vec<(usize, LeafOut)> = results.into_iter().flatten().collect();
    all.sort_unstable_by_key(|&(li, _)| li);
    all
}
