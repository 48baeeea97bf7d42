//! The sparse grid as a fast-marching domain (the `fast-marching` crate's `Domain` trait): voxel `offset` of leaf `i` is node
//! `i * 512 + offset`; neighbours cross leaf faces through a precomputed table.

use super::{Grid, GridValue, LeafNeighbors};

/// A [`fast_marching::Domain`] over the leaves of a grid (fixed topology).
pub struct SparseDomain {
    len: usize,
    table: LeafNeighbors,
}

impl SparseDomain {
    /// The domain of `grid`'s leaves.
    pub fn new<T: GridValue>(grid: &Grid<T>) -> SparseDomain {
        SparseDomain {
            len: grid.linear_len(),
            table: grid.leaf_neighbors(),
        }
    }
}

impl fast_marching::Domain for SparseDomain {
    fn len(&self) -> usize {
        self.len
    }

    #[inline]
    fn neighbor(&self, node: usize, axis: usize, positive: bool) -> Option<usize> {
        self.table.neighbor(node, axis, positive)
    }
}
