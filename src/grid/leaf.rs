//! The 8³ leaf node: 512 values in VDB offset order and a 512-bit active mask.

use std::fmt;

use glam::IVec3;

use super::coord::{LEAF_SIZE, leaf_offset, leaf_offset_to_local, leaf_origin};
use super::mask::LeafMask;
use super::value::GridValue;

/// Marks a leaf that is not (yet) in a grid.
pub(super) const NO_PARENT: u32 = u32::MAX;

/// An 8³ block of voxels: values at offsets `(x&7)<<6 | (y&7)<<3 | (z&7)` and the value
/// (active) mask. Inactive voxels keep a value too (for a level set: ±background by side).
#[derive(Clone)]
pub struct Leaf<T> {
    values: [T; LEAF_SIZE],
    mask: LeafMask,
    origin: IVec3,
    /// Index of the parent internal-16³ node in the grid's node arena (`NO_PARENT` outside).
    pub(super) parent: u32,
}

impl<T: GridValue> fmt::Debug for Leaf<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Leaf")
            .field("origin", &self.origin)
            .field("active", &self.mask.count_ones())
            .finish_non_exhaustive()
    }
}

impl<T: GridValue> Leaf<T> {
    /// A leaf at the leaf origin of `ijk` with every voxel `value`, all active or all inactive.
    pub fn new(ijk: IVec3, value: T, active: bool) -> Self {
        let mut mask = LeafMask::new();
        mask.set_all(active);
        Self::from_parts(ijk, [value; LEAF_SIZE], mask)
    }

    /// A leaf at the leaf origin of `ijk` from its values (VDB offset order) and mask.
    pub fn from_parts(ijk: IVec3, values: [T; LEAF_SIZE], mask: LeafMask) -> Self {
        Self {
            values,
            mask,
            origin: leaf_origin(ijk),
            parent: NO_PARENT,
        }
    }

    /// Origin (minimum corner) of the leaf, a multiple of 8 on each axis.
    #[inline]
    pub fn origin(&self) -> IVec3 {
        self.origin
    }

    /// The 512 values in VDB offset order.
    #[inline]
    pub fn values(&self) -> &[T; LEAF_SIZE] {
        &self.values
    }

    /// The 512 values, mutable.
    #[inline]
    pub fn values_mut(&mut self) -> &mut [T; LEAF_SIZE] {
        &mut self.values
    }

    /// The value (active) mask.
    #[inline]
    pub fn value_mask(&self) -> &LeafMask {
        &self.mask
    }

    /// The value mask, mutable.
    #[inline]
    pub fn value_mask_mut(&mut self) -> &mut LeafMask {
        &mut self.mask
    }

    /// Values and mask together, mutable (for code that updates both in one pass).
    #[inline]
    pub fn parts_mut(&mut self) -> (&mut [T; LEAF_SIZE], &mut LeafMask) {
        (&mut self.values, &mut self.mask)
    }

    /// Value at offset `offset` (0..512).
    #[inline]
    pub fn get(&self, offset: usize) -> T {
        self.values[offset]
    }

    /// Whether the voxel at `offset` is active.
    #[inline]
    pub fn is_active(&self, offset: usize) -> bool {
        self.mask.is_on(offset)
    }

    /// Sets the value at `offset` and its active state.
    #[inline]
    pub fn set(&mut self, offset: usize, value: T, active: bool) {
        self.values[offset] = value;
        self.mask.set(offset, active);
    }

    /// Sets the value at `offset`, leaving its active state.
    #[inline]
    pub fn set_value(&mut self, offset: usize, value: T) {
        self.values[offset] = value;
    }

    /// Sets the active state at `offset`, leaving its value.
    #[inline]
    pub fn set_active(&mut self, offset: usize, active: bool) {
        self.mask.set(offset, active);
    }

    /// Offset in this leaf of the voxel `ijk` (which must lie in the leaf).
    #[inline]
    pub fn offset_of(&self, ijk: IVec3) -> usize {
        debug_assert_eq!(leaf_origin(ijk), self.origin);
        leaf_offset(ijk)
    }

    /// Index-space coordinate of the voxel at `offset`.
    #[inline]
    pub fn coord_of(&self, offset: usize) -> IVec3 {
        self.origin + leaf_offset_to_local(offset)
    }

    /// Number of active voxels.
    #[inline]
    pub fn active_count(&self) -> usize {
        self.mask.count_ones()
    }

    /// Active voxels `(ijk, value)` in offset order.
    pub fn active_voxels(&self) -> impl Iterator<Item = (IVec3, T)> + '_ {
        self.mask
            .iter_ones()
            .map(|o| (self.coord_of(o), self.values[o]))
    }

    /// Whether every voxel has the same value and the same active state; if so, that tile.
    pub fn as_uniform(&self) -> Option<(T, bool)> {
        let v = self.values[0];
        let active = self.mask.is_full();
        ((active || self.mask.is_empty()) && self.values.iter().all(|&x| x == v))
            .then_some((v, active))
    }

    /// Index-space bounding box `(min, max)` (inclusive) of the active voxels, if any.
    pub fn active_bbox(&self) -> Option<(IVec3, IVec3)> {
        // Word w of the mask holds x = w; byte b of a word holds y = b; bit z of a byte holds z.
        let words = self.mask.words();
        let x0 = words.iter().position(|&w| w != 0)? as i32;
        let x1 = words.iter().rposition(|&w| w != 0)? as i32;
        let any = words.iter().fold(0u64, |a, &w| a | w);
        let mut zbits = 0u8;
        let (mut y0, mut y1) = (8, -1);
        for y in 0..8 {
            let byte = (any >> (8 * y)) as u8;
            if byte != 0 {
                y0 = y0.min(y);
                y1 = y;
                zbits |= byte;
            }
        }
        let z0 = zbits.trailing_zeros() as i32;
        let z1 = 7 - zbits.leading_zeros() as i32;
        Some((
            self.origin + IVec3::new(x0, y0, z0),
            self.origin + IVec3::new(x1, y1, z1),
        ))
    }

    /// A leaf at the same place with mapped values and the same mask.
    pub fn map<U: GridValue>(&self, f: impl Fn(T) -> U) -> Leaf<U> {
        Leaf {
            values: self.values.map(f),
            mask: self.mask,
            origin: self.origin,
            parent: self.parent,
        }
    }
}

/// Mutable access to a leaf that lives in a grid: its values and mask can change, its place
/// (origin, parent) cannot. Reads go through `Deref` to [`Leaf`].
pub struct LeafMut<'a, T> {
    leaf: &'a mut Leaf<T>,
}

impl<'a, T> LeafMut<'a, T> {
    /// Wraps a leaf of a grid.
    #[inline]
    pub(super) fn new(leaf: &'a mut Leaf<T>) -> Self {
        Self { leaf }
    }
}

impl<T: GridValue> fmt::Debug for LeafMut<'_, T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.leaf.fmt(f)
    }
}

impl<T> std::ops::Deref for LeafMut<'_, T> {
    type Target = Leaf<T>;

    #[inline]
    fn deref(&self) -> &Leaf<T> {
        self.leaf
    }
}

impl<T: GridValue> LeafMut<'_, T> {
    /// The 512 values, mutable.
    #[inline]
    pub fn values_mut(&mut self) -> &mut [T; LEAF_SIZE] {
        &mut self.leaf.values
    }

    /// The value mask, mutable.
    #[inline]
    pub fn value_mask_mut(&mut self) -> &mut LeafMask {
        &mut self.leaf.mask
    }

    /// Values and mask together, mutable.
    #[inline]
    pub fn parts_mut(&mut self) -> (&mut [T; LEAF_SIZE], &mut LeafMask) {
        (&mut self.leaf.values, &mut self.leaf.mask)
    }

    /// Sets the value at `offset` and its active state.
    #[inline]
    pub fn set(&mut self, offset: usize, value: T, active: bool) {
        self.leaf.set(offset, value, active);
    }

    /// Sets the value at `offset`, leaving its active state.
    #[inline]
    pub fn set_value(&mut self, offset: usize, value: T) {
        self.leaf.set_value(offset, value);
    }

    /// Sets the active state at `offset`, leaving its value.
    #[inline]
    pub fn set_active(&mut self, offset: usize, active: bool) {
        self.leaf.set_active(offset, active);
    }

    /// Replaces all values and the mask.
    #[inline]
    pub fn set_contents(&mut self, values: &[T; LEAF_SIZE], mask: LeafMask) {
        self.leaf.values = *values;
        self.leaf.mask = mask;
    }
}
