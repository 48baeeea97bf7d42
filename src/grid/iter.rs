//! Iteration in VDB file order (root children sorted by origin, then children in ascending
//! bit order) and parallel leaf iteration.
//!
//! File order depends only on the topology, never on how the grid was built or on the
//! number of threads. Leaf *index* order (the arena) is insertion order, also deterministic;
//! [`Grid::sort_leaves`] makes the two the same.

use std::iter::FusedIterator;

use glam::IVec3;
use rayon::prelude::*;

use super::coord::{
    INTERNAL32_SIZE, TileLevel, internal16_slot_to_local, internal32_slot_to_local,
};
use super::internal::{Node16, Node32, Tile};
use super::leaf::{Leaf, LeafMut};
use super::tree::Grid;
use super::value::GridValue;

/// Leaf indices in VDB file order; see [`Grid::leaf_indices`].
#[derive(Clone, Debug)]
pub struct LeafIndices<'a, T: GridValue> {
    grid: &'a Grid<T>,
    root: usize,
    child: usize,
    leaf: usize,
    left: usize,
}

impl<T: GridValue> Iterator for LeafIndices<'_, T> {
    type Item = usize;

    #[inline]
    fn next(&mut self) -> Option<usize> {
        loop {
            let n32 = self.grid.roots.get(self.root)?;
            let Some(&i16) = n32.children.values().get(self.child) else {
                self.root += 1;
                self.child = 0;
                continue;
            };
            let Some(&li) = self.grid.nodes16[i16 as usize].children.get(self.leaf) else {
                self.child += 1;
                self.leaf = 0;
                continue;
            };
            self.leaf += 1;
            self.left -= 1;
            return Some(li as usize);
        }
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        (self.left, Some(self.left))
    }
}

impl<T: GridValue> ExactSizeIterator for LeafIndices<'_, T> {}
impl<T: GridValue> FusedIterator for LeafIndices<'_, T> {}

/// A tile with its place: what [`Grid::tiles`] yields.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TileEntry<T> {
    /// Level of the tile (its edge is `level.dim()` voxels).
    pub level: TileLevel,
    /// Origin (minimum corner) of the tile.
    pub origin: IVec3,
    /// Value and state.
    pub tile: Tile<T>,
}

type TileIter<'a, T> = Box<dyn Iterator<Item = TileEntry<T>> + 'a>;

/// Tiles of an internal-16³ node that are not the inactive background, ascending slot.
fn node16_tiles<T: GridValue>(n: &Node16<T>, bg: Tile<T>) -> TileIter<'_, T> {
    let entry = move |(s, tile): (usize, Tile<T>)| TileEntry {
        level: TileLevel::Tile8,
        origin: n.origin + internal16_slot_to_local(s),
        tile,
    };
    if n.fill == bg {
        Box::new(
            n.tiles
                .iter()
                .map(|(s, t)| (s, *t))
                .filter(move |(_, t)| *t != bg)
                .map(entry),
        )
    } else {
        Box::new(
            n.child_mask
                .iter_zeros()
                .map(|s| (s, n.tile(s)))
                .filter(move |(_, t)| *t != bg)
                .map(entry),
        )
    }
}

/// Tiles of an internal-32³ node that are not the inactive background, ascending slot.
fn node32_tiles<T: GridValue>(n: &Node32<T>, bg: Tile<T>) -> TileIter<'_, T> {
    let entry = move |(s, tile): (usize, Tile<T>)| TileEntry {
        level: TileLevel::Tile128,
        origin: n.origin + internal32_slot_to_local(s),
        tile,
    };
    if n.fill == bg {
        Box::new(
            n.tiles
                .iter()
                .map(|(s, t)| (s, *t))
                .filter(move |(_, t)| *t != bg)
                .map(entry),
        )
    } else {
        Box::new(
            (0..INTERNAL32_SIZE)
                .filter(|&s| !n.children.contains(s))
                .map(|s| (s, n.tile(s)))
                .filter(move |(_, t)| *t != bg)
                .map(entry),
        )
    }
}

impl<T: GridValue> Grid<T> {
    /// Leaf indices in VDB file order.
    pub fn leaf_indices(&self) -> LeafIndices<'_, T> {
        LeafIndices {
            grid: self,
            root: 0,
            child: 0,
            leaf: 0,
            left: self.leaves.len(),
        }
    }

    /// Leaves in VDB file order.
    pub fn leaves(&self) -> impl ExactSizeIterator<Item = &Leaf<T>> + '_ {
        self.leaf_indices().map(|i| &*self.leaves[i])
    }

    /// Leaves in leaf index order (index `i` is the `i`-th item).
    pub fn leaves_by_index(&self) -> impl ExactSizeIterator<Item = &Leaf<T>> + '_ {
        self.leaves.iter().map(|l| &**l)
    }

    /// Leaves in leaf index order, mutable (index `i` is the `i`-th item).
    pub fn leaves_mut(&mut self) -> impl ExactSizeIterator<Item = LeafMut<'_, T>> + '_ {
        self.leaves.iter_mut().map(|l| LeafMut::new(l))
    }

    /// Active leaf voxels `(ijk, value)`: leaves in file order, voxels in offset order.
    /// Active tiles are not expanded into voxels; see [`Grid::tiles`].
    pub fn active_voxels(&self) -> impl Iterator<Item = (IVec3, T)> + '_ {
        self.leaves().flat_map(Leaf::active_voxels)
    }

    /// The tiles of one level that are not the inactive background (explicit tiles, and the
    /// slots an internal node's fill gives a value), in file order.
    pub fn tiles(&self, level: TileLevel) -> TileIter<'_, T> {
        let bg = Tile::new(self.background, false);
        match level {
            TileLevel::Tile4096 => {
                Box::new(self.root_tiles.iter().map(|&(origin, tile)| TileEntry {
                    level: TileLevel::Tile4096,
                    origin,
                    tile,
                }))
            }
            TileLevel::Tile128 => {
                Box::new(self.roots.iter().flat_map(move |n| node32_tiles(n, bg)))
            }
            TileLevel::Tile8 => Box::new(self.roots.iter().flat_map(move |n32| {
                n32.children
                    .values()
                    .iter()
                    .flat_map(move |&i| node16_tiles(&self.nodes16[i as usize], bg))
            })),
        }
    }

    /// Active tiles of every level, coarsest level first, each level in file order.
    pub fn active_tiles(&self) -> impl Iterator<Item = TileEntry<T>> + '_ {
        TileLevel::ALL
            .into_iter()
            .rev()
            .flat_map(|l| self.tiles(l))
            .filter(|t| t.tile.active)
    }

    /// Leaves in VDB file order, in parallel: `collect` gives them in file order whatever the
    /// number of threads.
    pub fn par_leaves(&self) -> impl IndexedParallelIterator<Item = &Leaf<T>> + '_ {
        let order: Vec<usize> = self.leaf_indices().collect();
        order.into_par_iter().map(move |i| &*self.leaves[i])
    }

    /// Leaves in leaf index order, in parallel and mutable (`enumerate` gives leaf indices).
    /// Each leaf is visited once; call [`Grid::sort_leaves`] first for file order.
    pub fn par_leaves_mut(&mut self) -> impl IndexedParallelIterator<Item = LeafMut<'_, T>> + '_ {
        self.leaves.par_iter_mut().map(|l| LeafMut::new(l))
    }
}
