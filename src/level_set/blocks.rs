//! Fast marching in independent blocks: the leaves of each internal-16³ node (128³ voxels)
//! with a halo of one leaf on every side, marched on their own and in parallel.
//!
//! In a band of half width W voxels a voxel's distance depends only on interface voxels a
//! few voxels away (the march's dependency chains are at most about W·√3 steps long), so a
//! halo of 8 voxels gives each block the values a global march would give. Each block's
//! result depends only on the input values of the block and its halo, never on scheduling:
//! the output is identical at any thread count. Marching only some blocks (`only`) leaves the
//! others' values as they were.

use fast_marching::{Domain, Marcher, Options};
use glam::IVec3;
use rayon::prelude::*;

use crate::grid::linear::leaf_step;
use crate::grid::{Grid, LEAF_DIM, LEAF_SIZE, internal16_origin};

const NONE: u32 = u32::MAX;

/// One block's result: its own leaf indices and their marched values.
type BlockResult = (Vec<usize>, Vec<f32>, Vec<[f32; 3]>, Vec<i32>);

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

/// The per-voxel arrays of the whole grid, indexed `leaf * 512 + offset`.
pub(crate) struct Arrays<'a> {
    pub phi: &'a mut [f32],
    pub color: &'a mut [[f32; 3]],
    pub part: &'a mut [i32],
}

/// Redistances every block of `grid`'s leaves (values in `arrays`, same leaf indexing) with
/// interface initialisation and a signed march, extending colour and part.
pub(crate) fn redistance_blocks<T: crate::grid::GridValue>(
    grid: &Grid<T>,
    arrays: Arrays<'_>,
    fm: &Options,
    only: Option<&std::collections::HashSet<IVec3>>,
    progress: &dyn crate::progress::Progress,
) {
    // Leaves grouped by their internal-16³ node, blocks in sorted order, leaves in index order.
    let mut keyed: Vec<(IVec3, usize)> = (0..grid.leaf_count())
        .map(|li| (internal16_origin(grid.leaf(li).origin()), li))
        .collect();
    keyed.sort_by_key(|&(o, li)| (o.x, o.y, o.z, li));
    let mut blocks: Vec<(usize, usize)> = Vec::new();
    let mut s = 0;
    for i in 1..=keyed.len() {
        if i == keyed.len() || keyed[i].0 != keyed[s].0 {
            if only.is_none_or(|b| b.contains(&keyed[s].0)) {
                blocks.push((s, i));
            }
            s = i;
        }
    }
    progress.start("level set", blocks.len() as u64);
    let src_phi: &[f32] = arrays.phi;
    let src_col: &[[f32; 3]] = arrays.color;
    let src_part: &[i32] = arrays.part;
    // Each block marches on copies; results are collected, then written back.
    let results: Vec<BlockResult> = blocks
        .par_iter()
        .map_init(Marcher::new, |marcher, &(b0, b1)| {
            let own: Vec<usize> = keyed[b0..b1].iter().map(|&(_, li)| li).collect();
            let block = internal16_origin(grid.leaf(own[0]).origin());
            // Local leaves: the block's, then the halo (leaves touching the block's leaves).
            let mut local: Vec<usize> = own.clone();
            let mut local_of = std::collections::HashMap::with_capacity(own.len() * 2);
            for (k, &li) in own.iter().enumerate() {
                local_of.insert(li, k as u32);
            }
            for &li in &own {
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
                                    local.push(nl);
                                }
                            }
                        }
                    }
                }
            }
            let table: Vec<[u32; 6]> = local
                .iter()
                .map(|&li| {
                    let o = grid.leaf(li).origin();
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
            let mut col = Vec::with_capacity(n);
            let mut part = Vec::with_capacity(n);
            for &li in &local {
                let r = li * LEAF_SIZE..(li + 1) * LEAF_SIZE;
                phi.extend_from_slice(&src_phi[r.clone()]);
                col.extend_from_slice(&src_col[r.clone()]);
                part.extend_from_slice(&src_part[r]);
            }
            let domain = LocalDomain { table };
            let ext = (&mut col[..], &mut part[..]);
            marcher.redistance(&domain, &mut phi, fm, ext);
            let keep = own.len() * LEAF_SIZE;
            phi.truncate(keep);
            col.truncate(keep);
            part.truncate(keep);
            progress.inc(1);
            (own, phi, col, part)
        })
        .collect();
    progress.finish();
    let (dst_phi, dst_col, dst_part) = (arrays.phi, arrays.color, arrays.part);
    for (own, phi, col, part) in results {
        for (k, &li) in own.iter().enumerate() {
            let r = li * LEAF_SIZE..(li + 1) * LEAF_SIZE;
            let s = k * LEAF_SIZE..(k + 1) * LEAF_SIZE;
            dst_phi[r.clone()].copy_from_slice(&phi[s.clone()]);
            dst_col[r.clone()].copy_from_slice(&col[s.clone()]);
            dst_part[r].copy_from_slice(&part[s]);
        }
    }
}
