//! Internal nodes (internal-16³ over leaves, internal-32³ over internal-16³) and the
//! read-only views the VDB writer walks.
//!
//! Neither node holds a dense array of slots. Each has a *fill* tile, the value and state of
//! every slot that is neither a child nor listed, and a sorted sparse list of the tiles that
//! differ from the fill. An internal-16³ node keeps a dense 4096-bit child mask with per-word
//! prefix counts, so that slot → leaf index is a mask test and a popcount; an internal-32³
//! node keeps its (few) children in a sorted sparse list too. Splitting a tile into a child
//! therefore costs O(1) memory: the child's fill is the tile.

use std::mem::size_of;

use glam::IVec3;

use super::coord::{
    INTERNAL16_SIZE, INTERNAL32_SIZE, internal16_slot_to_local, internal32_slot_to_local,
};
use super::leaf::Leaf;
use super::mask::{Internal16Mask, Internal32Mask, Mask};
use super::sparse::SparseSlots;
use super::value::GridValue;

/// A tile: one value and one active state standing for a whole cube of voxels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tile<T> {
    /// The value of every voxel of the tile.
    pub value: T,
    /// Whether the tile (every voxel of it) is active.
    pub active: bool,
}

impl<T> Tile<T> {
    /// A tile.
    #[inline]
    pub const fn new(value: T, active: bool) -> Self {
        Self { value, active }
    }
}

/// Sets `slot` to `tile` in a fill + sparse-exceptions store.
#[inline]
fn put_tile<T: GridValue>(
    tiles: &mut SparseSlots<Tile<T>>,
    fill: Tile<T>,
    slot: usize,
    tile: Tile<T>,
) {
    if tile == fill {
        tiles.remove(slot);
    } else {
        tiles.insert(slot, tile);
    }
}

/// The value mask of a fill + sparse-exceptions store, with `is_child` slots off.
fn value_mask_of<const W: usize, T: GridValue>(
    tiles: &SparseSlots<Tile<T>>,
    fill: Tile<T>,
    is_child: impl Fn(usize) -> bool,
    children: impl Iterator<Item = usize>,
) -> Mask<W> {
    let mut m = Mask::<W>::new();
    if fill.active {
        m.set_all(true);
        for s in children {
            m.set_off(s);
        }
        for (s, t) in tiles.iter() {
            if !t.active {
                m.set_off(s);
            }
        }
    } else {
        for (s, t) in tiles.iter() {
            if t.active && !is_child(s) {
                m.set_on(s);
            }
        }
    }
    m
}

/// Active tile slots of a fill + sparse-exceptions store with `children` child slots.
fn active_tile_count<T: GridValue>(
    tiles: &SparseSlots<Tile<T>>,
    fill: Tile<T>,
    slots: usize,
    children: usize,
) -> usize {
    if fill.active {
        slots - children - tiles.values().iter().filter(|t| !t.active).count()
    } else {
        tiles.values().iter().filter(|t| t.active).count()
    }
}

/// An internal-16³ node: 4096 slots, each a leaf (child) or a tile of 8³ voxels.
#[derive(Clone, Debug)]
pub(super) struct Node16<T> {
    /// Origin, a multiple of 128.
    pub(super) origin: IVec3,
    /// Slots holding a leaf.
    pub(super) child_mask: Internal16Mask,
    /// `prefix[w]` = number of children in words before `w` of the child mask.
    prefix: [u16; 64],
    /// Leaf arena indices of the children, in ascending slot order.
    pub(super) children: Vec<u32>,
    /// Tiles that differ from `fill` (never at a child slot).
    pub(super) tiles: SparseSlots<Tile<T>>,
    /// The tile of every other non-child slot.
    pub(super) fill: Tile<T>,
}

impl<T: GridValue> Node16<T> {
    /// A node with no child whose every slot is `fill`.
    pub(super) fn new(origin: IVec3, fill: Tile<T>) -> Self {
        Self {
            origin,
            child_mask: Mask::new(),
            prefix: [0; 64],
            children: Vec::new(),
            tiles: SparseSlots::new(),
            fill,
        }
    }

    /// Position in `children` of the child at `slot` (or where it would go).
    #[inline]
    fn rank(&self, slot: usize) -> usize {
        let w = slot >> 6;
        let below = self.child_mask.words()[w] & ((1u64 << (slot & 63)) - 1);
        self.prefix[w] as usize + below.count_ones() as usize
    }

    /// Leaf index of the child at `slot`.
    #[inline]
    pub(super) fn child(&self, slot: usize) -> Option<u32> {
        if self.child_mask.is_on(slot) {
            Some(self.children[self.rank(slot)])
        } else {
            None
        }
    }

    /// Tile at a non-child `slot`.
    #[inline]
    pub(super) fn tile(&self, slot: usize) -> Tile<T> {
        debug_assert!(!self.child_mask.is_on(slot));
        self.tiles.get(slot).copied().unwrap_or(self.fill)
    }

    /// Sets the tile at a non-child `slot`.
    #[inline]
    pub(super) fn put_tile(&mut self, slot: usize, tile: Tile<T>) {
        debug_assert!(!self.child_mask.is_on(slot));
        put_tile(&mut self.tiles, self.fill, slot, tile);
    }

    /// Makes leaf `index` the child at the (tile) `slot`.
    pub(super) fn add_child(&mut self, slot: usize, index: u32) {
        debug_assert!(!self.child_mask.is_on(slot));
        let r = self.rank(slot);
        self.children.insert(r, index);
        self.child_mask.set_on(slot);
        for p in &mut self.prefix[(slot >> 6) + 1..] {
            *p += 1;
        }
        self.tiles.remove(slot);
    }

    /// Detaches the child at `slot`, which becomes `tile`; returns the leaf index.
    pub(super) fn remove_child(&mut self, slot: usize, tile: Tile<T>) -> u32 {
        debug_assert!(self.child_mask.is_on(slot));
        let index = self.children.remove(self.rank(slot));
        self.child_mask.set_off(slot);
        for p in &mut self.prefix[(slot >> 6) + 1..] {
            *p -= 1;
        }
        self.put_tile(slot, tile);
        index
    }

    /// Points the child at `slot` to leaf `index` (after the arena moved it).
    #[inline]
    pub(super) fn set_child_index(&mut self, slot: usize, index: u32) {
        let r = self.rank(slot);
        self.children[r] = index;
    }

    /// Whether the node has no child and every slot holds the same tile; that tile.
    pub(super) fn as_uniform(&self) -> Option<Tile<T>> {
        if !self.children.is_empty() {
            return None;
        }
        if self.tiles.is_empty() {
            return Some(self.fill);
        }
        let t = self.tiles.values()[0];
        (self.tiles.len() == INTERNAL16_SIZE && self.tiles.values().iter().all(|&x| x == t))
            .then_some(t)
    }

    /// Number of active tile slots.
    pub(super) fn active_tiles(&self) -> usize {
        active_tile_count(&self.tiles, self.fill, INTERNAL16_SIZE, self.children.len())
    }

    /// The same node with mapped tile values.
    pub(super) fn map<U: GridValue>(&self, f: &impl Fn(T) -> U) -> Node16<U> {
        let mt = |t: &Tile<T>| Tile::new(f(t.value), t.active);
        Node16 {
            origin: self.origin,
            child_mask: self.child_mask,
            prefix: self.prefix,
            children: self.children.clone(),
            tiles: self.tiles.map(mt),
            fill: mt(&self.fill),
        }
    }

    /// Heap bytes owned by the node (not counting its leaves or itself).
    pub(super) fn heap_bytes(&self) -> usize {
        self.children.capacity() * size_of::<u32>() + self.tiles.heap_bytes()
    }

    /// Releases spare capacity.
    pub(super) fn shrink_to_fit(&mut self) {
        self.children.shrink_to_fit();
        self.tiles.shrink_to_fit();
    }
}

/// An internal-32³ node (root child): 32768 slots, each an internal-16³ node or a 128³ tile.
#[derive(Clone, Debug)]
pub(super) struct Node32<T> {
    /// Origin, a multiple of 4096.
    pub(super) origin: IVec3,
    /// Internal-16³ arena indices by slot.
    pub(super) children: SparseSlots<u32>,
    /// Tiles that differ from `fill` (never at a child slot).
    pub(super) tiles: SparseSlots<Tile<T>>,
    /// The tile of every other non-child slot.
    pub(super) fill: Tile<T>,
}

impl<T: GridValue> Node32<T> {
    /// A node with no child whose every slot is `fill`.
    pub(super) fn new(origin: IVec3, fill: Tile<T>) -> Self {
        Self {
            origin,
            children: SparseSlots::new(),
            tiles: SparseSlots::new(),
            fill,
        }
    }

    /// Internal-16³ arena index of the child at `slot`.
    #[inline]
    pub(super) fn child(&self, slot: usize) -> Option<u32> {
        self.children.get(slot).copied()
    }

    /// Tile at a non-child `slot`.
    #[inline]
    pub(super) fn tile(&self, slot: usize) -> Tile<T> {
        self.tiles.get(slot).copied().unwrap_or(self.fill)
    }

    /// Sets the tile at a non-child `slot`.
    #[inline]
    pub(super) fn put_tile(&mut self, slot: usize, tile: Tile<T>) {
        debug_assert!(!self.children.contains(slot));
        put_tile(&mut self.tiles, self.fill, slot, tile);
    }

    /// Makes internal-16³ node `index` the child at the (tile) `slot`.
    pub(super) fn add_child(&mut self, slot: usize, index: u32) {
        self.tiles.remove(slot);
        let old = self.children.insert(slot, index);
        debug_assert!(old.is_none());
    }

    /// Detaches the child at `slot`, which becomes `tile`; returns its arena index.
    pub(super) fn remove_child(&mut self, slot: usize, tile: Tile<T>) -> u32 {
        let index = self.children.remove(slot).expect("child slot");
        self.put_tile(slot, tile);
        index
    }

    /// Whether the node has no child and every slot holds the same tile; that tile.
    pub(super) fn as_uniform(&self) -> Option<Tile<T>> {
        if !self.children.is_empty() {
            return None;
        }
        if self.tiles.is_empty() {
            return Some(self.fill);
        }
        let t = self.tiles.values()[0];
        (self.tiles.len() == INTERNAL32_SIZE && self.tiles.values().iter().all(|&x| x == t))
            .then_some(t)
    }

    /// Number of active tile slots.
    pub(super) fn active_tiles(&self) -> usize {
        active_tile_count(&self.tiles, self.fill, INTERNAL32_SIZE, self.children.len())
    }

    /// The same node with mapped tile values.
    pub(super) fn map<U: GridValue>(&self, f: &impl Fn(T) -> U) -> Node32<U> {
        let mt = |t: &Tile<T>| Tile::new(f(t.value), t.active);
        Node32 {
            origin: self.origin,
            children: self.children.clone(),
            tiles: self.tiles.map(mt),
            fill: mt(&self.fill),
        }
    }

    /// Heap bytes owned by the node (not counting its children or itself).
    pub(super) fn heap_bytes(&self) -> usize {
        self.children.heap_bytes() + self.tiles.heap_bytes()
    }

    /// Releases spare capacity.
    pub(super) fn shrink_to_fit(&mut self) {
        self.children.shrink_to_fit();
        self.tiles.shrink_to_fit();
    }
}

/// Read-only view of an internal-16³ node, for writers: masks, slot values, children.
#[derive(Clone, Copy)]
pub struct Internal16Ref<'a, T> {
    pub(super) node: &'a Node16<T>,
    pub(super) leaves: &'a [Box<Leaf<T>>],
}

impl<'a, T: GridValue> Internal16Ref<'a, T> {
    /// Origin, a multiple of 128.
    pub fn origin(&self) -> IVec3 {
        self.node.origin
    }

    /// Slots holding a leaf.
    pub fn child_mask(&self) -> &'a Internal16Mask {
        &self.node.child_mask
    }

    /// Non-child slots whose tile is active.
    pub fn value_mask(&self) -> Internal16Mask {
        let n = self.node;
        value_mask_of(
            &n.tiles,
            n.fill,
            |s| n.child_mask.is_on(s),
            n.child_mask.iter_ones(),
        )
    }

    /// Number of leaf children.
    pub fn child_count(&self) -> usize {
        self.node.children.len()
    }

    /// Tile at `slot`, or `None` if the slot holds a leaf.
    pub fn tile(&self, slot: usize) -> Option<Tile<T>> {
        (!self.node.child_mask.is_on(slot)).then(|| self.node.tile(slot))
    }

    /// Writes the values of all 4096 slots in slot order into `out` (replacing its contents):
    /// tile values, and `T::ZERO` at child slots, as OpenVDB writes them.
    pub fn slot_values(&self, out: &mut Vec<T>) {
        let n = self.node;
        out.clear();
        out.resize(INTERNAL16_SIZE, n.fill.value);
        for (s, t) in n.tiles.iter() {
            out[s] = t.value;
        }
        for s in n.child_mask.iter_ones() {
            out[s] = T::ZERO;
        }
    }

    /// Leaf arena indices of the children, ascending bit order.
    pub fn child_indices(&self) -> &'a [u32] {
        &self.node.children
    }

    /// Children `(slot, leaf)` in ascending bit order.
    pub fn children(&self) -> impl Iterator<Item = (usize, &'a Leaf<T>)> + 'a {
        let leaves = self.leaves;
        self.node
            .child_mask
            .iter_ones()
            .zip(self.node.children.iter())
            .map(move |(s, &i)| (s, &*leaves[i as usize]))
    }

    /// Tiles `(origin, tile)` of every non-child slot, ascending bit order.
    pub fn all_tiles(&self) -> impl Iterator<Item = (IVec3, Tile<T>)> + 'a {
        let n = self.node;
        n.child_mask
            .iter_zeros()
            .map(move |s| (n.origin + internal16_slot_to_local(s), n.tile(s)))
    }
}

/// Read-only view of an internal-32³ node (a root child), for writers.
#[derive(Clone, Copy)]
pub struct Internal32Ref<'a, T> {
    pub(super) node: &'a Node32<T>,
    pub(super) nodes16: &'a [Node16<T>],
    pub(super) leaves: &'a [Box<Leaf<T>>],
}

impl<'a, T: GridValue> Internal32Ref<'a, T> {
    /// Origin, a multiple of 4096.
    pub fn origin(&self) -> IVec3 {
        self.node.origin
    }

    /// Slots holding an internal-16³ node (built on demand: the node stores them sparsely).
    pub fn child_mask(&self) -> Internal32Mask {
        let mut m = Mask::new();
        for (s, _) in self.node.children.iter() {
            m.set_on(s);
        }
        m
    }

    /// Non-child slots whose tile is active.
    pub fn value_mask(&self) -> Internal32Mask {
        let n = self.node;
        value_mask_of(
            &n.tiles,
            n.fill,
            |s| n.children.contains(s),
            n.children.iter().map(|(s, _)| s),
        )
    }

    /// Number of internal-16³ children.
    pub fn child_count(&self) -> usize {
        self.node.children.len()
    }

    /// Tile at `slot`, or `None` if the slot holds a child.
    pub fn tile(&self, slot: usize) -> Option<Tile<T>> {
        (!self.node.children.contains(slot)).then(|| self.node.tile(slot))
    }

    /// Writes the values of all 32768 slots in slot order into `out` (replacing its contents):
    /// tile values, and `T::ZERO` at child slots, as OpenVDB writes them.
    pub fn slot_values(&self, out: &mut Vec<T>) {
        let n = self.node;
        out.clear();
        out.resize(INTERNAL32_SIZE, n.fill.value);
        for (s, t) in n.tiles.iter() {
            out[s] = t.value;
        }
        for (s, _) in n.children.iter() {
            out[s] = T::ZERO;
        }
    }

    /// Children `(slot, node)` in ascending bit order.
    pub fn children(&self) -> impl ExactSizeIterator<Item = (usize, Internal16Ref<'a, T>)> + 'a {
        let (nodes16, leaves) = (self.nodes16, self.leaves);
        self.node.children.iter().map(move |(s, &i)| {
            (
                s,
                Internal16Ref {
                    node: &nodes16[i as usize],
                    leaves,
                },
            )
        })
    }

    /// Tiles `(origin, tile)` of every non-child slot, ascending bit order.
    pub fn all_tiles(&self) -> impl Iterator<Item = (IVec3, Tile<T>)> + 'a {
        let n = self.node;
        (0..INTERNAL32_SIZE)
            .filter(move |&s| !n.children.contains(s))
            .map(move |s| (n.origin + internal32_slot_to_local(s), n.tile(s)))
    }
}
