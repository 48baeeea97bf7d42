//! Accessors: lookups that remember the last leaf and internal nodes visited, so that
//! neighbouring queries skip the root and node searches.

use glam::IVec3;

use super::coord::{leaf_offset, leaf_origin};
use super::internal::Tile;
use super::leaf::{Leaf, LeafMut};
use super::tree::{Grid, Hint, Probe};
use super::value::GridValue;

/// A read-only accessor caching the last leaf, internal-16³ and internal-32³ node visited.
/// Always agrees with the direct lookups of [`Grid`].
#[derive(Clone, Debug)]
pub struct Accessor<'a, T: GridValue> {
    grid: &'a Grid<T>,
    /// Cached leaf: its origin, itself and its index.
    leaf: Option<(IVec3, &'a Leaf<T>, usize)>,
    hint: Hint,
}

impl<'a, T: GridValue> Accessor<'a, T> {
    /// An accessor with an empty cache.
    pub fn new(grid: &'a Grid<T>) -> Self {
        Self {
            grid,
            leaf: None,
            hint: Hint::none(),
        }
    }

    /// The grid.
    pub fn grid(&self) -> &'a Grid<T> {
        self.grid
    }

    /// Where `ijk` resolves (see [`Grid::probe`]).
    #[inline]
    pub fn probe(&mut self, ijk: IVec3) -> Probe<'a, T> {
        if let Some((origin, leaf, index)) = self.leaf
            && origin == leaf_origin(ijk)
        {
            return Probe::Voxel {
                leaf,
                index,
                offset: leaf_offset(ijk),
            };
        }
        let found = self.grid.find(ijk, &mut self.hint);
        let probe = self.grid.to_probe(found, ijk);
        if let Probe::Voxel { leaf, index, .. } = probe {
            self.leaf = Some((leaf.origin(), leaf, index));
        }
        probe
    }

    /// Value at `ijk`.
    #[inline]
    pub fn get(&mut self, ijk: IVec3) -> T {
        if let Some((origin, leaf, _)) = self.leaf
            && origin == leaf_origin(ijk)
        {
            return leaf.get(leaf_offset(ijk));
        }
        self.probe(ijk).value()
    }

    /// Whether `ijk` is active.
    #[inline]
    pub fn is_active(&mut self, ijk: IVec3) -> bool {
        self.probe(ijk).is_active()
    }

    /// The leaf holding `ijk`.
    #[inline]
    pub fn probe_leaf(&mut self, ijk: IVec3) -> Option<&'a Leaf<T>> {
        match self.probe(ijk) {
            Probe::Voxel { leaf, .. } => Some(leaf),
            _ => None,
        }
    }

    /// Leaf index of the leaf holding `ijk`.
    #[inline]
    pub fn leaf_index(&mut self, ijk: IVec3) -> Option<usize> {
        match self.probe(ijk) {
            Probe::Voxel { index, .. } => Some(index),
            _ => None,
        }
    }
}

/// A mutable accessor caching the last leaf and internal nodes visited (by index, so the
/// cache stays valid as leaves are added).
#[derive(Debug)]
pub struct AccessorMut<'a, T: GridValue> {
    grid: &'a mut Grid<T>,
    /// Cached leaf: its origin and index.
    leaf: Option<(IVec3, u32)>,
    hint: Hint,
}

impl<'a, T: GridValue> AccessorMut<'a, T> {
    /// An accessor with an empty cache.
    pub fn new(grid: &'a mut Grid<T>) -> Self {
        Self {
            grid,
            leaf: None,
            hint: Hint::none(),
        }
    }

    /// The grid.
    pub fn grid(&self) -> &Grid<T> {
        self.grid
    }

    #[inline]
    fn cached(&self, ijk: IVec3) -> Option<usize> {
        match self.leaf {
            Some((o, li)) if o == leaf_origin(ijk) => Some(li as usize),
            _ => None,
        }
    }

    /// Where `ijk` resolves (see [`Grid::probe`]).
    #[inline]
    pub fn probe(&mut self, ijk: IVec3) -> Probe<'_, T> {
        if let Some(li) = self.cached(ijk) {
            return Probe::Voxel {
                leaf: &self.grid.leaves[li],
                index: li,
                offset: leaf_offset(ijk),
            };
        }
        let found = self.grid.find(ijk, &mut self.hint);
        if let super::tree::Found::Leaf(li) = found {
            self.leaf = Some((leaf_origin(ijk), li));
        }
        self.grid.to_probe(found, ijk)
    }

    /// Value at `ijk`.
    #[inline]
    pub fn get(&mut self, ijk: IVec3) -> T {
        if let Some(li) = self.cached(ijk) {
            return self.grid.leaves[li].get(leaf_offset(ijk));
        }
        self.probe(ijk).value()
    }

    /// Whether `ijk` is active.
    #[inline]
    pub fn is_active(&mut self, ijk: IVec3) -> bool {
        self.probe(ijk).is_active()
    }

    #[inline]
    fn write(
        &mut self,
        ijk: IVec3,
        unchanged: impl Fn(Tile<T>) -> bool,
        write: impl FnOnce(&mut Leaf<T>, usize),
    ) {
        if let Some(li) = self.cached(ijk) {
            write(&mut self.grid.leaves[li], leaf_offset(ijk));
            return;
        }
        if let Some(li) = self.grid.write_voxel(ijk, &mut self.hint, unchanged, write) {
            self.leaf = Some((leaf_origin(ijk), li));
        }
    }

    /// Sets the value at `ijk` and marks it active.
    #[inline]
    pub fn set(&mut self, ijk: IVec3, value: T) {
        self.set_active(ijk, value, true);
    }

    /// Sets value and active state at `ijk` (see [`Grid::set_active`]).
    #[inline]
    pub fn set_active(&mut self, ijk: IVec3, value: T, active: bool) {
        let want = Tile::new(value, active);
        self.write(ijk, |t| t == want, |l, o| l.set(o, value, active));
    }

    /// Sets the value at `ijk`, leaving its active state.
    #[inline]
    pub fn set_value_only(&mut self, ijk: IVec3, value: T) {
        self.write(ijk, |t| t.value == value, |l, o| l.set_value(o, value));
    }

    /// Sets the active state at `ijk`, leaving its value.
    #[inline]
    pub fn set_active_state(&mut self, ijk: IVec3, active: bool) {
        self.write(ijk, |t| t.active == active, |l, o| l.set_active(o, active));
    }

    /// Leaf index of the leaf holding `ijk`, created if needed (see [`Grid::touch_leaf`]).
    pub fn touch_leaf(&mut self, ijk: IVec3) -> usize {
        if let Some(li) = self.cached(ijk) {
            return li;
        }
        let li = self.grid.touch_leaf(ijk);
        self.leaf = Some((leaf_origin(ijk), li as u32));
        li
    }

    /// The leaf holding `ijk`, created if needed, mutable.
    pub fn leaf_mut(&mut self, ijk: IVec3) -> LeafMut<'_, T> {
        let li = self.touch_leaf(ijk);
        LeafMut::new(&mut self.grid.leaves[li])
    }
}

impl<T: GridValue> Grid<T> {
    /// A read-only accessor (cached lookups).
    pub fn accessor(&self) -> Accessor<'_, T> {
        Accessor::new(self)
    }

    /// A mutable accessor (cached lookups and writes).
    pub fn accessor_mut(&mut self) -> AccessorMut<'_, T> {
        AccessorMut::new(self)
    }
}
