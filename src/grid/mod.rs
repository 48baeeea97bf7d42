//! The sparse volume grid: a tree shaped exactly like OpenVDB's 5-4-3 tree.
//!
//! # Shape
//! - **Root**: a map, sorted by origin `(x, y, z)`, from origins that are multiples of 4096
//!   to *internal-32³* nodes (each 32³ slots of 128³ voxels, covering 4096³), plus root tiles
//!   (4096³ each). Anything outside both is the grid's inactive *background*.
//! - **Internal-32³** slot: an *internal-16³* node (16³ slots of 8³ voxels, 128³) or a 128³ tile.
//! - **Internal-16³** slot: an 8³ *leaf* or an 8³ tile.
//! - **Leaf**: 512 values and a 512-bit active mask.
//!
//! Offsets are OpenVDB's (`coord`): in a leaf `(x&7)<<6 | (y&7)<<3 | (z&7)`, in an
//! internal-16³ `((x&127)>>3)<<8 | …`, in an internal-32³ `((x&4095)>>7)<<10 | …`; masks are
//! `u64` words with bit `n` in word `n>>6`. Coordinates are `i32` with origins found by
//! flooring (`x & !4095`), so negative coordinates are ordinary. The views
//! [`Internal32Ref`] / [`Internal16Ref`] and [`Leaf`] give a VDB writer what it writes: child
//! mask, value mask, the values of all slots in slot order, children in ascending bit order.
//!
//! # Storage
//! Leaves live in one arena (`Vec<Box<Leaf>>`) addressed by *leaf index*; voxel `offset` of
//! leaf `i` has *linear index* `i * 512 + offset` ([`Grid::neighbor`] walks it). Internal
//! nodes hold no dense slot arrays: each has a *fill* tile for all slots plus a sorted list of
//! the tiles that differ; an internal-16³ node finds a leaf by its child mask and per-word
//! popcount prefixes, an internal-32³ node by a sorted slot list. About 2.1 KB per f32 leaf
//! and well under 1 % on top for the nodes: ≈ 11.5 bytes per active voxel for a narrow
//! band of half width 3 (measured in the tests).
//!
//! # Invariants
//! - Root children and root tiles are sorted by origin; no origin is both; no root tile is
//!   the inactive background (that is what absence means).
//! - A slot is a child or a tile, never both. Explicit tiles are never at a child slot.
//! - Children are listed in ascending slot order, so iteration is VDB file order
//!   ([`Grid::leaves`]); the arena order (leaf indices) is insertion order, deterministic,
//!   and [`Grid::sort_leaves`] makes it file order.
//! - Each leaf knows its parent internal-16³ node; removing a leaf moves the last leaf into
//!   its index (only `set_tile`, `fill`, `prune`, `clear` and `sort_leaves` renumber).
//! - Creating a node or leaf in a tile gives it that tile's value and state, so no lookup
//!   changes; a write that would not change a tile creates nothing.
//!
//! # Dependencies
//! This module depends on nothing of Whorl's other modules (no `blobtree`, no `sample`, no
//! `io`, no `level_set`): only `glam`, `rayon`, `serde` and the `fast-marching` crate, whose
//! `Domain` trait the grid implements ([`SparseDomain`]). The transform ([`Transform`]) is
//! not part of the tree.

#![warn(missing_docs)]

mod accessor;
pub(crate) mod coord;
mod domain;
mod internal;
mod iter;
mod leaf;
mod level_set;
pub(crate) mod linear;
mod mask;
pub(crate) mod ops;
mod sparse;
mod transform;
mod tree;
mod value;

#[cfg(test)]
mod tests;

pub use accessor::{Accessor, AccessorMut};
pub use coord::{
    Coord, INTERNAL16_DIM, INTERNAL16_SIZE, INTERNAL32_DIM, INTERNAL32_SIZE, LEAF_DIM, LEAF_SIZE,
    TileLevel, internal16_offset, internal16_origin, internal32_offset, internal32_origin,
    leaf_offset, leaf_origin,
};
pub use domain::SparseDomain;
pub use internal::{Internal16Ref, Internal32Ref, Tile};
pub use iter::{LeafIndices, TileEntry};
pub use leaf::{Leaf, LeafMut};
pub use level_set::{LevelSet, LevelSetError, LevelSetParts};
pub use linear::LeafNeighbors;
pub use mask::{Internal16Mask, Internal32Mask, LeafMask, Mask, MaskOnes};
pub use transform::Transform;
pub use tree::{Grid, NodeCounts, Probe};
pub use value::GridValue;
