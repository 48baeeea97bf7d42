//! Linear voxel addressing: voxel `offset` of leaf `i` is `i * 512 + offset`, the flat index
//! space a solver (fast marching) works in, with its six axis neighbours.

use glam::IVec3;
use rayon::prelude::*;

use super::coord::{LEAF_DIM, LEAF_SIZE, internal16_offset, internal16_origin, leaf_offset};
use super::tree::Grid;
use super::value::GridValue;

/// Stride of a step along `axis` (0 = x, 1 = y, 2 = z) inside a leaf.
#[inline]
const fn axis_shift(axis: usize) -> usize {
    6 - 3 * axis
}

/// One voxel step from linear index `linear` along `axis` (0 = x, 1 = y, 2 = z), towards + if
/// `positive`, over leaves stored 512 voxels apiece (`leaf * 512 + offset`): inside the leaf
/// (7 steps in 8) it is one addition; across a leaf face, `across(leaf)` names the neighbour
/// leaf (or `None`), and the voxel is the one on that leaf's opposite face. Every neighbour
/// query over leaves (a grid, its neighbour table, a block of leaves) steps through this.
#[inline(always)]
pub fn leaf_step(
    linear: usize,
    axis: usize,
    positive: bool,
    across: impl FnOnce(usize) -> Option<usize>,
) -> Option<usize> {
    let shift = axis_shift(axis);
    let offset = linear % LEAF_SIZE;
    let c = (offset >> shift) & 7;
    if positive && c < 7 {
        return Some(linear + (1 << shift));
    }
    if !positive && c > 0 {
        return Some(linear - (1 << shift));
    }
    let li = across(linear / LEAF_SIZE)?;
    Some(li * LEAF_SIZE + (offset ^ (7 << shift)))
}

/// Sentinel of [`LeafNeighbors`]: no neighbour leaf.
const NONE: u32 = u32::MAX;

impl<T: GridValue> Grid<T> {
    /// Size of the linear index space, `leaf_count() * 512`.
    #[inline]
    pub fn linear_len(&self) -> usize {
        self.leaves.len() * LEAF_SIZE
    }

    /// Linear index of voxel `ijk`, if it lies in a leaf.
    #[inline]
    pub fn linear_index(&self, ijk: IVec3) -> Option<usize> {
        self.leaf_index(ijk)
            .map(|li| li * LEAF_SIZE + leaf_offset(ijk))
    }

    /// Index-space coordinate of linear index `linear`.
    #[inline]
    pub fn linear_coord(&self, linear: usize) -> IVec3 {
        self.leaves[linear / LEAF_SIZE].coord_of(linear % LEAF_SIZE)
    }

    /// Value at linear index `linear`.
    #[inline]
    pub fn value_at(&self, linear: usize) -> T {
        self.leaves[linear / LEAF_SIZE].get(linear % LEAF_SIZE)
    }

    /// Sets the value at linear index `linear` (its active state is kept).
    #[inline]
    pub fn set_value_at(&mut self, linear: usize, value: T) {
        self.leaves[linear / LEAF_SIZE].set_value(linear % LEAF_SIZE, value);
    }

    /// Whether the voxel at linear index `linear` is active.
    #[inline]
    pub fn is_active_at(&self, linear: usize) -> bool {
        self.leaves[linear / LEAF_SIZE].is_active(linear % LEAF_SIZE)
    }

    /// Sets the active state at linear index `linear`.
    #[inline]
    pub fn set_active_at(&mut self, linear: usize, active: bool) {
        self.leaves[linear / LEAF_SIZE].set_active(linear % LEAF_SIZE, active);
    }

    /// Linear index of the neighbour of `linear` one voxel along `axis` (0 = x, 1 = y,
    /// 2 = z), towards + if `positive`; `None` if that voxel is in no leaf.
    ///
    /// Inside a leaf (7 steps in 8) it is one addition; across a leaf face it looks the
    /// neighbour leaf up in the same internal-16³ node (15 faces in 16), else from the root.
    /// For many queries on a fixed topology, [`Grid::leaf_neighbors`] makes all O(1).
    #[inline]
    pub fn neighbor(&self, linear: usize, axis: usize, positive: bool) -> Option<usize> {
        leaf_step(linear, axis, positive, |leaf| {
            let leaf = &self.leaves[leaf];
            let mut o = leaf.origin();
            o[axis] = o[axis].checked_add(if positive { LEAF_DIM } else { -LEAF_DIM })?;
            let parent = &self.nodes16[leaf.parent as usize];
            if internal16_origin(o) == parent.origin {
                parent.child(internal16_offset(o)).map(|c| c as usize)
            } else {
                self.leaf_index(o)
            }
        })
    }

    /// The six neighbour leaves of every leaf, for O(1) [`LeafNeighbors::neighbor`] queries.
    /// Valid until the topology changes.
    pub fn leaf_neighbors(&self) -> LeafNeighbors {
        let table = self
            .leaves
            .par_iter()
            .map(|leaf| {
                let mut row = [NONE; 6];
                for (k, r) in row.iter_mut().enumerate() {
                    let (axis, positive) = (k / 2, k % 2 == 1);
                    let mut o = leaf.origin();
                    if let Some(v) =
                        o[axis].checked_add(if positive { LEAF_DIM } else { -LEAF_DIM })
                    {
                        o[axis] = v;
                        *r = self.leaf_index(o).map_or(NONE, |i| i as u32);
                    }
                }
                row
            })
            .collect();
        LeafNeighbors { table }
    }
}

/// For every leaf index, the leaf indices of its six face neighbours; built by
/// [`Grid::leaf_neighbors`] (24 bytes per leaf).
#[derive(Clone, Debug, Default)]
pub struct LeafNeighbors {
    /// `table[leaf][2 * axis + positive as usize]`, `u32::MAX` for none.
    table: Vec<[u32; 6]>,
}

impl LeafNeighbors {
    /// Leaf index of the neighbour of leaf `leaf` along `axis`, towards + if `positive`.
    #[inline]
    pub fn leaf(&self, leaf: usize, axis: usize, positive: bool) -> Option<usize> {
        let i = self.table[leaf][2 * axis + positive as usize];
        (i != NONE).then_some(i as usize)
    }

    /// Same as [`Grid::neighbor`], from the table.
    #[inline]
    pub fn neighbor(&self, linear: usize, axis: usize, positive: bool) -> Option<usize> {
        leaf_step(linear, axis, positive, |leaf| {
            self.leaf(leaf, axis, positive)
        })
    }

    /// Heap bytes of the table.
    pub fn mem_bytes(&self) -> usize {
        self.table.capacity() * std::mem::size_of::<[u32; 6]>()
    }
}
