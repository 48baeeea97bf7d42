//! [`Grid`]: the background, the sorted root, the node and leaf arenas, lookups and every
//! operation that changes the topology.

use std::fmt;
use std::mem::size_of;

use glam::IVec3;
use rayon::prelude::*;

use super::coord::{
    LEAF_DIM, LEAF_SIZE, TileLevel, internal16_offset, internal16_origin, internal32_offset,
    internal32_origin, leaf_offset,
};
use super::internal::{Internal32Ref, Node16, Node32, Tile};
use super::leaf::{Leaf, LeafMut};
use super::mask::LeafMask;
use super::value::GridValue;

/// Sort key of a root child or root tile: lexicographic (x, y, z), as OpenVDB's root map.
#[inline]
pub(super) fn root_key(origin: IVec3) -> [i32; 3] {
    origin.to_array()
}

/// A sparse volume shaped exactly like OpenVDB's 5-4-3 tree; see the [module docs](super).
///
/// Leaves live in an arena addressed by *leaf index*; voxel `offset` of leaf `i` has the
/// *linear index* `i * 512 + offset`. Indices are stable while leaves are only added; an
/// operation that removes leaves (`set_tile` over leaves, `fill`, `prune`, `clear`,
/// `sort_leaves`) may renumber them, as its documentation says.
#[derive(Clone)]
pub struct Grid<T: GridValue> {
    pub(super) background: T,
    /// Root children (internal-32³ nodes), sorted by [`root_key`].
    pub(super) roots: Vec<Node32<T>>,
    /// Root tiles sorted by [`root_key`]; never `(background, inactive)`, never over a child.
    pub(super) root_tiles: Vec<(IVec3, Tile<T>)>,
    /// Arena of internal-16³ nodes, referenced by index from their parent.
    pub(super) nodes16: Vec<Node16<T>>,
    /// Arena of leaves, referenced by index from their parent.
    pub(super) leaves: Vec<Box<Leaf<T>>>,
}

impl<T: GridValue> fmt::Debug for Grid<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Grid")
            .field("value_type", &T::VDB_TYPE_NAME)
            .field("background", &self.background)
            .field("nodes", &self.node_counts())
            .finish_non_exhaustive()
    }
}

/// Where a coordinate resolves: a leaf voxel, a tile, or nothing (the background).
#[derive(Clone, Copy, Debug)]
pub enum Probe<'a, T: GridValue> {
    /// A voxel of a leaf.
    Voxel {
        /// The leaf.
        leaf: &'a Leaf<T>,
        /// Its leaf index.
        index: usize,
        /// The voxel's offset in the leaf.
        offset: usize,
    },
    /// A tile (an explicit one or the fill of an internal node).
    Tile {
        /// The tile's level.
        level: TileLevel,
        /// Its value and state.
        tile: Tile<T>,
    },
    /// Outside every root child and root tile: the (inactive) background.
    Background(T),
}

impl<T: GridValue> Probe<'_, T> {
    /// The value found.
    #[inline]
    pub fn value(&self) -> T {
        match *self {
            Probe::Voxel { leaf, offset, .. } => leaf.get(offset),
            Probe::Tile { tile, .. } => tile.value,
            Probe::Background(v) => v,
        }
    }

    /// Whether the voxel is active.
    #[inline]
    pub fn is_active(&self) -> bool {
        match *self {
            Probe::Voxel { leaf, offset, .. } => leaf.is_active(offset),
            Probe::Tile { tile, .. } => tile.active,
            Probe::Background(_) => false,
        }
    }
}

/// Where a coordinate resolves, by arena index (internal).
#[derive(Clone, Copy, Debug)]
pub(super) enum Found<T> {
    Leaf(u32),
    Tile(TileLevel, Tile<T>),
    Background,
}

/// Last root child position and internal-16³ index visited (`u32::MAX`: none).
#[derive(Clone, Copy, Debug)]
pub(super) struct Hint {
    pub(super) n32: u32,
    pub(super) n16: u32,
}

impl Hint {
    /// No node cached.
    #[inline]
    pub(super) const fn none() -> Hint {
        Hint {
            n32: u32::MAX,
            n16: u32::MAX,
        }
    }
}

/// Node counts of a grid, per level.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct NodeCounts {
    /// Root children (internal-32³ nodes).
    pub internal32: usize,
    /// Internal-16³ nodes.
    pub internal16: usize,
    /// Leaves.
    pub leaves: usize,
    /// Root tiles.
    pub root_tiles: usize,
}

impl<T: GridValue> Grid<T> {
    /// An empty grid: every voxel is `background`, inactive.
    pub fn new(background: T) -> Self {
        Self {
            background,
            roots: Vec::new(),
            root_tiles: Vec::new(),
            nodes16: Vec::new(),
            leaves: Vec::new(),
        }
    }

    /// The background value (of every voxel outside the tree's nodes and tiles).
    #[inline]
    pub fn background(&self) -> T {
        self.background
    }

    /// Whether the grid has no node and no tile (every voxel is the background).
    pub fn is_empty(&self) -> bool {
        self.roots.is_empty() && self.root_tiles.is_empty()
    }

    /// Removes every node and tile (the background stays). Leaf indices become invalid.
    pub fn clear(&mut self) {
        self.roots.clear();
        self.root_tiles.clear();
        self.nodes16.clear();
        self.leaves.clear();
    }

    /// Changes the background. As in OpenVDB, inactive voxels and inactive tiles holding the
    /// old background take the new one; everything else keeps its value.
    pub fn set_background(&mut self, background: T) {
        let old = self.background;
        self.background = background;
        if old == background {
            return;
        }
        self.leaves.par_iter_mut().for_each(|leaf| {
            let (values, mask) = leaf.parts_mut();
            for o in mask.iter_zeros() {
                if values[o] == old {
                    values[o] = background;
                }
            }
        });
        let swap = |t: &mut Tile<T>| {
            if !t.active && t.value == old {
                t.value = background;
            }
        };
        for n in &mut self.nodes16 {
            swap(&mut n.fill);
            n.tiles.values_mut().iter_mut().for_each(swap);
            let fill = n.fill;
            n.tiles.retain(|_, t| *t != fill);
        }
        for n in &mut self.roots {
            swap(&mut n.fill);
            n.tiles.values_mut().iter_mut().for_each(swap);
            let fill = n.fill;
            n.tiles.retain(|_, t| *t != fill);
        }
        self.root_tiles.retain(|(_, t)| t.active || t.value != old);
    }

    // ----- lookup -------------------------------------------------------------------------

    /// Position in `roots` of the root child with origin `o32`, or where it would go.
    #[inline]
    pub(super) fn root_pos(&self, o32: IVec3) -> Result<usize, usize> {
        self.roots
            .binary_search_by_key(&root_key(o32), |n| root_key(n.origin))
    }

    /// The root tile at `o32`, if one is stored.
    #[inline]
    pub(super) fn root_tile(&self, o32: IVec3) -> Option<Tile<T>> {
        if self.root_tiles.is_empty() {
            return None;
        }
        self.root_tiles
            .binary_search_by_key(&root_key(o32), |(o, _)| root_key(*o))
            .ok()
            .map(|i| self.root_tiles[i].1)
    }

    /// The root-level tile at `o32`: a stored root tile or the inactive background.
    #[inline]
    fn root_tile_or_background(&self, o32: IVec3) -> Tile<T> {
        self.root_tile(o32)
            .unwrap_or(Tile::new(self.background, false))
    }

    /// Resolves `ijk`, starting from the nodes cached in `hint` and updating it.
    #[inline]
    pub(super) fn find(&self, ijk: IVec3, hint: &mut Hint) -> Found<T> {
        if let Some(n16) = self.nodes16.get(hint.n16 as usize)
            && n16.origin == internal16_origin(ijk)
        {
            return Self::find_in16(n16, ijk);
        }
        let o32 = internal32_origin(ijk);
        let p = match self.roots.get(hint.n32 as usize) {
            Some(n) if n.origin == o32 => hint.n32 as usize,
            _ => match self.root_pos(o32) {
                Ok(p) => {
                    hint.n32 = p as u32;
                    p
                }
                Err(_) => {
                    return match self.root_tile(o32) {
                        Some(t) => Found::Tile(TileLevel::Tile4096, t),
                        None => Found::Background,
                    };
                }
            },
        };
        let n32 = &self.roots[p];
        let s32 = internal32_offset(ijk);
        match n32.child(s32) {
            Some(i16) => {
                hint.n16 = i16;
                Self::find_in16(&self.nodes16[i16 as usize], ijk)
            }
            None => Found::Tile(TileLevel::Tile128, n32.tile(s32)),
        }
    }

    #[inline]
    fn find_in16(n16: &Node16<T>, ijk: IVec3) -> Found<T> {
        let s = internal16_offset(ijk);
        match n16.child(s) {
            Some(li) => Found::Leaf(li),
            None => Found::Tile(TileLevel::Tile8, n16.tile(s)),
        }
    }

    /// Turns an internal [`Found`] into a public [`Probe`].
    #[inline]
    pub(super) fn to_probe(&self, found: Found<T>, ijk: IVec3) -> Probe<'_, T> {
        match found {
            Found::Leaf(li) => Probe::Voxel {
                leaf: &self.leaves[li as usize],
                index: li as usize,
                offset: leaf_offset(ijk),
            },
            Found::Tile(level, tile) => Probe::Tile { level, tile },
            Found::Background => Probe::Background(self.background),
        }
    }

    /// Where `ijk` resolves: leaf voxel, tile (with its level) or background.
    #[inline]
    pub fn probe(&self, ijk: IVec3) -> Probe<'_, T> {
        let found = self.find(ijk, &mut Hint::none());
        self.to_probe(found, ijk)
    }

    /// Value at `ijk`: the leaf value, else the tile value, else the background.
    #[inline]
    pub fn get(&self, ijk: IVec3) -> T {
        self.probe(ijk).value()
    }

    /// Whether the voxel `ijk` is active (in an active leaf voxel or an active tile).
    #[inline]
    pub fn is_active(&self, ijk: IVec3) -> bool {
        self.probe(ijk).is_active()
    }

    /// Leaf index of the leaf holding `ijk`.
    #[inline]
    pub fn leaf_index(&self, ijk: IVec3) -> Option<usize> {
        match self.find(ijk, &mut Hint::none()) {
            Found::Leaf(li) => Some(li as usize),
            _ => None,
        }
    }

    /// The leaf holding `ijk` (any voxel of it, e.g. its origin).
    #[inline]
    pub fn probe_leaf(&self, ijk: IVec3) -> Option<&Leaf<T>> {
        self.leaf_index(ijk).map(|i| &*self.leaves[i])
    }

    /// The leaf holding `ijk`, mutable.
    #[inline]
    pub fn probe_leaf_mut(&mut self, ijk: IVec3) -> Option<LeafMut<'_, T>> {
        self.leaf_index(ijk)
            .map(|i| LeafMut::new(&mut self.leaves[i]))
    }

    /// The leaf with leaf index `index`. Panics if out of range.
    #[inline]
    pub fn leaf(&self, index: usize) -> &Leaf<T> {
        &self.leaves[index]
    }

    /// The leaf with leaf index `index`, mutable. Panics if out of range.
    #[inline]
    pub fn leaf_mut(&mut self, index: usize) -> LeafMut<'_, T> {
        LeafMut::new(&mut self.leaves[index])
    }

    /// Number of leaves (leaf indices are `0..leaf_count()`).
    #[inline]
    pub fn leaf_count(&self) -> usize {
        self.leaves.len()
    }

    /// Node counts per level.
    pub fn node_counts(&self) -> NodeCounts {
        NodeCounts {
            internal32: self.roots.len(),
            internal16: self.nodes16.len(),
            leaves: self.leaves.len(),
            root_tiles: self.root_tiles.len(),
        }
    }

    // ----- creating nodes -----------------------------------------------------------------

    /// Position of the root child at `o32`, created (from the root tile it replaces) if needed.
    pub(super) fn touch_root(&mut self, o32: IVec3) -> usize {
        match self.root_pos(o32) {
            Ok(p) => p,
            Err(p) => {
                let fill = self
                    .take_root_tile(o32)
                    .unwrap_or(Tile::new(self.background, false));
                self.roots.insert(p, Node32::new(o32, fill));
                p
            }
        }
    }

    /// Index of the internal-16³ node holding `ijk` under root child `p`, created if needed.
    pub(super) fn touch_node16_in(&mut self, p: usize, ijk: IVec3) -> u32 {
        let s32 = internal32_offset(ijk);
        let n32 = &mut self.roots[p];
        if let Some(i) = n32.child(s32) {
            return i;
        }
        let fill = n32.tile(s32);
        let i = u32::try_from(self.nodes16.len()).expect("fewer than 2^32 internal nodes");
        n32.add_child(s32, i);
        self.nodes16.push(Node16::new(internal16_origin(ijk), fill));
        i
    }

    /// Index of the leaf holding `ijk` under internal-16³ node `i16`, created if needed (its
    /// voxels take the value and state of the tile it replaces).
    pub(super) fn touch_leaf_in(&mut self, i16: u32, ijk: IVec3) -> u32 {
        let s = internal16_offset(ijk);
        let n = &mut self.nodes16[i16 as usize];
        if let Some(li) = n.child(s) {
            return li;
        }
        let t = n.tile(s);
        let li = u32::try_from(self.leaves.len()).expect("fewer than 2^32 leaves");
        n.add_child(s, li);
        let mut leaf = Box::new(Leaf::new(ijk, t.value, t.active));
        leaf.parent = i16;
        self.leaves.push(leaf);
        li
    }

    /// Leaf index of the leaf holding `ijk`, creating it (and its parents) if needed. A new
    /// leaf's voxels take the value and active state of the tile (or background) it replaces,
    /// so no voxel changes value or state.
    pub fn touch_leaf(&mut self, ijk: IVec3) -> usize {
        let p = self.touch_root(internal32_origin(ijk));
        let i16 = self.touch_node16_in(p, ijk);
        self.touch_leaf_in(i16, ijk) as usize
    }

    /// Writes one voxel through `write` unless `unchanged` says the tile already holds what
    /// would be written; creates the leaf if needed. Returns the leaf index written.
    #[inline]
    pub(super) fn write_voxel(
        &mut self,
        ijk: IVec3,
        hint: &mut Hint,
        unchanged: impl Fn(Tile<T>) -> bool,
        write: impl FnOnce(&mut Leaf<T>, usize),
    ) -> Option<u32> {
        let li = match self.find(ijk, hint) {
            Found::Leaf(li) => li,
            Found::Tile(_, t) if unchanged(t) => return None,
            Found::Background if unchanged(Tile::new(self.background, false)) => return None,
            Found::Tile(TileLevel::Tile8, _) => self.touch_leaf_in(hint.n16, ijk),
            _ => {
                let p = self.touch_root(internal32_origin(ijk));
                hint.n32 = p as u32;
                let i16 = self.touch_node16_in(p, ijk);
                hint.n16 = i16;
                self.touch_leaf_in(i16, ijk)
            }
        };
        write(&mut self.leaves[li as usize], leaf_offset(ijk));
        Some(li)
    }

    /// Sets the value at `ijk` and marks it active.
    #[inline]
    pub fn set(&mut self, ijk: IVec3, value: T) {
        self.set_active(ijk, value, true);
    }

    /// Sets the value and the active state at `ijk`, creating the leaf if needed (nothing is
    /// created when the tile there already has that value and state).
    #[inline]
    pub fn set_active(&mut self, ijk: IVec3, value: T, active: bool) {
        let want = Tile::new(value, active);
        self.write_voxel(
            ijk,
            &mut Hint::none(),
            |t| t == want,
            |l, o| l.set(o, value, active),
        );
    }

    /// Sets the value at `ijk`, leaving its active state.
    pub fn set_value_only(&mut self, ijk: IVec3, value: T) {
        self.write_voxel(
            ijk,
            &mut Hint::none(),
            |t| t.value == value,
            |l, o| l.set_value(o, value),
        );
    }

    /// Sets the active state at `ijk`, leaving its value.
    pub fn set_active_state(&mut self, ijk: IVec3, active: bool) {
        self.write_voxel(
            ijk,
            &mut Hint::none(),
            |t| t.active == active,
            |l, o| l.set_active(o, active),
        );
    }

    /// Makes sure the internal-16³ node holding `ijk` exists (an empty one, whose every slot
    /// is the tile that held `ijk`, if it did not); used to rebuild a grid's upper levels.
    pub fn touch_internal16(&mut self, ijk: IVec3) {
        let p = self.touch_root(internal32_origin(ijk));
        self.touch_node16_in(p, ijk);
    }

    /// Inserts a whole leaf at its origin (replacing the leaf or tile there) and returns its
    /// leaf index: the existing leaf's index if one was replaced, else the next free one.
    pub fn insert_leaf(&mut self, mut leaf: Box<Leaf<T>>) -> usize {
        let o = leaf.origin();
        let p = self.touch_root(internal32_origin(o));
        let i16 = self.touch_node16_in(p, o);
        leaf.parent = i16;
        let s = internal16_offset(o);
        if let Some(li) = self.nodes16[i16 as usize].child(s) {
            self.leaves[li as usize] = leaf;
            return li as usize;
        }
        let li = u32::try_from(self.leaves.len()).expect("fewer than 2^32 leaves");
        self.nodes16[i16 as usize].add_child(s, li);
        self.leaves.push(leaf);
        li as usize
    }

    /// Inserts a leaf at the leaf origin of `origin` from its values (VDB offset order) and
    /// active mask; see [`Grid::insert_leaf`].
    pub fn insert_leaf_values(
        &mut self,
        origin: IVec3,
        values: [T; LEAF_SIZE],
        mask: LeafMask,
    ) -> usize {
        self.insert_leaf(Box::new(Leaf::from_parts(origin, values, mask)))
    }

    /// Makes the tile of `level` holding `ijk` (its origin is `level.origin(ijk)`) one tile
    /// of `value` and state `active`, dropping whatever nodes were below it.
    ///
    /// Creates the parent nodes if needed; does nothing if a coarser tile already holds this
    /// value and state. Dropping leaves renumbers leaves (the last ones move into the holes).
    pub fn set_tile(&mut self, level: TileLevel, ijk: IVec3, value: T, active: bool) {
        let tile = Tile::new(value, active);
        let o32 = internal32_origin(ijk);
        match level {
            TileLevel::Tile4096 => {
                if let Ok(p) = self.root_pos(o32) {
                    self.remove_root_child(p);
                }
                self.put_root_tile(o32, tile);
            }
            TileLevel::Tile128 => {
                let p = match self.root_pos(o32) {
                    Ok(p) => p,
                    Err(_) if self.root_tile_or_background(o32) == tile => return,
                    Err(_) => self.touch_root(o32),
                };
                let s32 = internal32_offset(ijk);
                if self.roots[p].child(s32).is_some() {
                    let i16 = self.roots[p].remove_child(s32, tile);
                    self.drop_node16(i16);
                } else {
                    self.roots[p].put_tile(s32, tile);
                }
            }
            TileLevel::Tile8 => {
                let s16 = internal16_offset(ijk);
                let mut hint = Hint::none();
                match self.find(ijk, &mut hint) {
                    Found::Leaf(li) => {
                        let i16 = self.leaves[li as usize].parent;
                        self.nodes16[i16 as usize].remove_child(s16, tile);
                        self.swap_remove_leaf(li);
                    }
                    Found::Tile(TileLevel::Tile8, _) => {
                        self.nodes16[hint.n16 as usize].put_tile(s16, tile)
                    }
                    Found::Tile(_, t) if t == tile => {}
                    Found::Background if tile == Tile::new(self.background, false) => {}
                    _ => {
                        let p = self.touch_root(o32);
                        let i16 = self.touch_node16_in(p, ijk);
                        self.nodes16[i16 as usize].put_tile(s16, tile);
                    }
                }
            }
        }
    }

    /// Sets every voxel of the inclusive box `[min, max]` to `value` and `active`, using the
    /// coarsest tiles that fit wholly inside the box and leaves only along its boundary.
    /// May renumber leaves (as [`Grid::set_tile`]).
    pub fn fill(&mut self, min: IVec3, max: IVec3, value: T, active: bool) {
        if min.cmpgt(max).any() {
            return;
        }
        let want = Tile::new(value, active);
        for o32 in aligned_blocks(min, max, TileLevel::Tile4096.dim()) {
            let (lo, hi) = clip(o32, TileLevel::Tile4096.dim(), min, max);
            if covers(o32, TileLevel::Tile4096.dim(), lo, hi) {
                self.set_tile(TileLevel::Tile4096, o32, value, active);
                continue;
            }
            for o16 in aligned_blocks(lo, hi, TileLevel::Tile128.dim()) {
                let (lo, hi) = clip(o16, TileLevel::Tile128.dim(), lo, hi);
                if covers(o16, TileLevel::Tile128.dim(), lo, hi) {
                    self.set_tile(TileLevel::Tile128, o16, value, active);
                    continue;
                }
                for o8 in aligned_blocks(lo, hi, LEAF_DIM) {
                    let (lo, hi) = clip(o8, LEAF_DIM, lo, hi);
                    if covers(o8, LEAF_DIM, lo, hi) {
                        self.set_tile(TileLevel::Tile8, o8, value, active);
                        continue;
                    }
                    let li = match self.find(o8, &mut Hint::none()) {
                        Found::Leaf(li) => li as usize,
                        Found::Tile(_, t) if t == want => continue,
                        Found::Background if want == Tile::new(self.background, false) => continue,
                        _ => self.touch_leaf(o8),
                    };
                    let leaf = &mut self.leaves[li];
                    for x in lo.x..=hi.x {
                        for y in lo.y..=hi.y {
                            for z in lo.z..=hi.z {
                                leaf.set(leaf_offset(IVec3::new(x, y, z)), value, active);
                            }
                        }
                    }
                }
            }
        }
    }

    // ----- removing nodes -----------------------------------------------------------------

    /// Removes the root tile at `o32`, returning it.
    fn take_root_tile(&mut self, o32: IVec3) -> Option<Tile<T>> {
        let i = self
            .root_tiles
            .binary_search_by_key(&root_key(o32), |(o, _)| root_key(*o))
            .ok()?;
        Some(self.root_tiles.remove(i).1)
    }

    /// Sets the root tile at `o32` (no root child may be there).
    fn put_root_tile(&mut self, o32: IVec3, tile: Tile<T>) {
        debug_assert!(self.root_pos(o32).is_err());
        let pos = self
            .root_tiles
            .binary_search_by_key(&root_key(o32), |(o, _)| root_key(*o));
        let implicit = tile == Tile::new(self.background, false);
        match (pos, implicit) {
            (Ok(i), true) => {
                self.root_tiles.remove(i);
            }
            (Ok(i), false) => self.root_tiles[i].1 = tile,
            (Err(_), true) => {}
            (Err(i), false) => self.root_tiles.insert(i, (o32, tile)),
        }
    }

    /// Removes leaf `li` from the arena (already detached from its parent): the last leaf
    /// moves into its index and its parent is repointed.
    fn swap_remove_leaf(&mut self, li: u32) {
        self.leaves.swap_remove(li as usize);
        if let Some(moved) = self.leaves.get(li as usize) {
            let (p, s) = (moved.parent, internal16_offset(moved.origin()));
            self.nodes16[p as usize].set_child_index(s, li);
        }
    }

    /// Removes internal-16³ node `i16` (already detached from its parent) and its leaves.
    fn drop_node16(&mut self, i16: u32) {
        let mut leaves = std::mem::take(&mut self.nodes16[i16 as usize].children);
        // Descending: the leaf moved into a hole is never one still to be removed.
        leaves.sort_unstable_by(|a, b| b.cmp(a));
        for li in leaves {
            self.swap_remove_leaf(li);
        }
        self.nodes16.swap_remove(i16 as usize);
        if let Some(moved) = self.nodes16.get(i16 as usize) {
            let o = moved.origin;
            let p = self
                .root_pos(internal32_origin(o))
                .expect("parent of a live internal node");
            *self.roots[p]
                .children
                .get_mut(internal32_offset(o))
                .expect("child slot") = i16;
            for &li in &self.nodes16[i16 as usize].children {
                self.leaves[li as usize].parent = i16;
            }
        }
    }

    /// Removes root child `p` and everything below it.
    fn remove_root_child(&mut self, p: usize) {
        let n32 = self.roots.remove(p);
        let mut kids = n32.children.values().to_vec();
        kids.sort_unstable_by(|a, b| b.cmp(a));
        for i16 in kids {
            self.drop_node16(i16);
        }
    }

    /// Replaces every leaf whose voxels share one value and one state by a tile, every node
    /// whose slots are all one tile by a tile one level up, and drops root tiles equal to the
    /// inactive background. Values and states are unchanged; leaves are renumbered.
    pub fn prune(&mut self) {
        let uniform: Vec<(u32, Tile<T>)> = self
            .leaves
            .par_iter()
            .enumerate()
            .filter_map(|(i, l)| l.as_uniform().map(|(v, a)| (i as u32, Tile::new(v, a))))
            .collect();
        for &(li, tile) in uniform.iter().rev() {
            let leaf = &self.leaves[li as usize];
            let (p, s) = (leaf.parent, internal16_offset(leaf.origin()));
            self.nodes16[p as usize].remove_child(s, tile);
            self.swap_remove_leaf(li);
        }
        for n in &mut self.nodes16 {
            let fill = n.fill;
            n.tiles.retain(|_, t| *t != fill);
        }
        let uniform: Vec<(u32, Tile<T>)> = self
            .nodes16
            .iter()
            .enumerate()
            .filter_map(|(i, n)| n.as_uniform().map(|t| (i as u32, t)))
            .collect();
        for &(i16, tile) in uniform.iter().rev() {
            let o = self.nodes16[i16 as usize].origin;
            let p = self
                .root_pos(internal32_origin(o))
                .expect("parent of a live internal node");
            self.roots[p].remove_child(internal32_offset(o), tile);
            self.drop_node16(i16);
        }
        let mut p = 0;
        while p < self.roots.len() {
            let n = &mut self.roots[p];
            let fill = n.fill;
            n.tiles.retain(|_, t| *t != fill);
            match n.as_uniform() {
                Some(tile) => {
                    let o = self.roots.remove(p).origin;
                    self.put_root_tile(o, tile);
                }
                None => p += 1,
            }
        }
        let bg = Tile::new(self.background, false);
        self.root_tiles.retain(|(_, t)| *t != bg);
    }

    /// Renumbers the leaves so that leaf index order is VDB file order (then
    /// [`Grid::par_leaves_mut`] and linear indices also run in file order).
    pub fn sort_leaves(&mut self) {
        let order: Vec<u32> = self.leaf_indices().map(|i| i as u32).collect();
        if order.iter().enumerate().all(|(k, &i)| k as u32 == i) {
            return;
        }
        let mut new_index = vec![0u32; order.len()];
        for (k, &i) in order.iter().enumerate() {
            new_index[i as usize] = k as u32;
        }
        let mut old: Vec<Option<Box<Leaf<T>>>> = std::mem::take(&mut self.leaves)
            .into_iter()
            .map(Some)
            .collect();
        self.leaves = order
            .iter()
            .map(|&i| old[i as usize].take().expect("each leaf once"))
            .collect();
        for n in &mut self.nodes16 {
            for c in &mut n.children {
                *c = new_index[*c as usize];
            }
        }
    }

    /// Releases spare capacity of every container.
    pub fn shrink_to_fit(&mut self) {
        self.roots.shrink_to_fit();
        self.root_tiles.shrink_to_fit();
        self.nodes16.shrink_to_fit();
        self.leaves.shrink_to_fit();
        self.roots.iter_mut().for_each(Node32::shrink_to_fit);
        self.nodes16.iter_mut().for_each(Node16::shrink_to_fit);
    }

    // ----- statistics ---------------------------------------------------------------------

    /// Heap bytes held by the grid plus the grid struct itself: capacities of every arena and
    /// node list, each leaf's box. (The allocator's own per-block headers are not included.)
    pub fn mem_bytes(&self) -> usize {
        size_of::<Self>()
            + self.root_tiles.capacity() * size_of::<(IVec3, Tile<T>)>()
            + self.roots.capacity() * size_of::<Node32<T>>()
            + self.roots.iter().map(Node32::heap_bytes).sum::<usize>()
            + self.nodes16.capacity() * size_of::<Node16<T>>()
            + self.nodes16.iter().map(Node16::heap_bytes).sum::<usize>()
            + self.leaves.capacity() * size_of::<Box<Leaf<T>>>()
            + self.leaves.len() * size_of::<Leaf<T>>()
    }

    /// Active voxels in leaves.
    pub fn active_leaf_voxel_count(&self) -> u64 {
        self.leaves
            .par_iter()
            .map(|l| l.active_count() as u64)
            .sum()
    }

    /// Active voxels, tiles included (an active 8³ tile counts 512, and so on).
    pub fn active_voxel_count(&self) -> u64 {
        let tiles16: u64 = self.nodes16.iter().map(|n| n.active_tiles() as u64).sum();
        let tiles32: u64 = self.roots.iter().map(|n| n.active_tiles() as u64).sum();
        let tiles_root = self.root_tiles.iter().filter(|(_, t)| t.active).count() as u64;
        self.active_leaf_voxel_count()
            + tiles16 * TileLevel::Tile8.voxel_count()
            + tiles32 * TileLevel::Tile128.voxel_count()
            + tiles_root * TileLevel::Tile4096.voxel_count()
    }

    /// Inclusive index-space bounding box `(min, max)` of the active voxels, active tiles
    /// included; `None` if nothing is active.
    pub fn active_bbox(&self) -> Option<(IVec3, IVec3)> {
        let leaves = self
            .leaves
            .par_iter()
            .filter_map(|l| l.active_bbox())
            .reduce_with(|a, b| (a.0.min(b.0), a.1.max(b.1)));
        TileLevel::ALL
            .into_iter()
            .flat_map(|level| self.tiles(level))
            .filter(|t| t.tile.active)
            .map(|t| (t.origin, t.origin + IVec3::splat(t.level.dim() - 1)))
            .chain(leaves)
            .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
    }

    // ----- views for writers --------------------------------------------------------------

    /// Root children in VDB file order (sorted by origin (x, y, z)).
    pub fn root_children(&self) -> impl ExactSizeIterator<Item = Internal32Ref<'_, T>> + '_ {
        self.roots.iter().map(|node| Internal32Ref {
            node,
            nodes16: &self.nodes16,
            leaves: &self.leaves,
        })
    }

    /// Root tiles `(origin, tile)` in VDB file order (sorted by origin). Regions with neither a
    /// root tile nor a root child are the inactive background.
    pub fn root_tiles(&self) -> impl ExactSizeIterator<Item = (IVec3, Tile<T>)> + '_ {
        self.root_tiles.iter().copied()
    }

    // ----- other value types --------------------------------------------------------------

    /// A grid of another value type with the same nodes, tiles, active states and leaf
    /// indices, every value (background included) mapped through `f`.
    pub fn map_values<U: GridValue>(&self, f: impl Fn(T) -> U + Sync) -> Grid<U> {
        Grid {
            background: f(self.background),
            roots: self.roots.iter().map(|n| n.map(&f)).collect(),
            root_tiles: self
                .root_tiles
                .iter()
                .map(|&(o, t)| (o, Tile::new(f(t.value), t.active)))
                .collect(),
            nodes16: self.nodes16.iter().map(|n| n.map(&f)).collect(),
            leaves: self
                .leaves
                .par_iter()
                .map(|l| Box::new(l.map(&f)))
                .collect(),
        }
    }

    /// A grid of another value type with the same topology and leaf indices (so linear
    /// indices address the same voxels in both), every value `background`.
    pub fn topology_copy<U: GridValue>(&self, background: U) -> Grid<U> {
        self.map_values(|_| background)
    }

    /// Whether `other` has the same leaves at the same leaf indices with the same active
    /// masks (so that a linear index means the same voxel in both).
    pub fn same_leaf_layout<U: GridValue>(&self, other: &Grid<U>) -> bool {
        self.leaves.len() == other.leaves.len()
            && self
                .leaves
                .iter()
                .zip(&other.leaves)
                .all(|(a, b)| a.origin() == b.origin() && a.value_mask() == b.value_mask())
    }
}

/// Origins of the blocks of edge `dim` (a power of two) that meet the inclusive box.
fn aligned_blocks(min: IVec3, max: IVec3, dim: i32) -> impl Iterator<Item = IVec3> {
    let lo = min & !(dim - 1);
    let d = dim as i64;
    let steps = move |a: i32, b: i32| (a as i64..=b as i64).step_by(d as usize).map(|v| v as i32);
    let (hx, hy, hz) = (max.x, max.y, max.z);
    steps(lo.x, hx).flat_map(move |x| {
        steps(lo.y, hy).flat_map(move |y| steps(lo.z, hz).map(move |z| IVec3::new(x, y, z)))
    })
}

/// The part of the inclusive box `[min, max]` inside the block at `origin` of edge `dim`.
fn clip(origin: IVec3, dim: i32, min: IVec3, max: IVec3) -> (IVec3, IVec3) {
    (origin.max(min), (origin + IVec3::splat(dim - 1)).min(max))
}

/// Whether `[lo, hi]` is the whole block at `origin` of edge `dim`.
fn covers(origin: IVec3, dim: i32, lo: IVec3, hi: IVec3) -> bool {
    lo == origin && hi == origin + IVec3::splat(dim - 1)
}
