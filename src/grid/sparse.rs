//! A sorted sparse map from node slot to value, the storage of internal-node slots that
//! differ from the node's fill (and of internal-32³ children).

use std::mem::size_of;

/// Slots (below 65536) mapped to values, kept sorted by slot so that iteration is in
/// ascending bit order and lookup is a binary search over a compact `u16` array.
#[derive(Clone, Debug, Default)]
pub(super) struct SparseSlots<V> {
    keys: Vec<u16>,
    vals: Vec<V>,
}

impl<V> SparseSlots<V> {
    /// An empty map.
    pub(super) const fn new() -> Self {
        Self {
            keys: Vec::new(),
            vals: Vec::new(),
        }
    }

    /// Number of entries.
    #[inline]
    pub(super) fn len(&self) -> usize {
        self.keys.len()
    }

    /// Whether there is no entry.
    #[inline]
    pub(super) fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }

    #[inline]
    fn find(&self, slot: usize) -> Result<usize, usize> {
        debug_assert!(slot <= u16::MAX as usize);
        self.keys.binary_search(&(slot as u16))
    }

    /// The value at `slot`.
    #[inline]
    pub(super) fn get(&self, slot: usize) -> Option<&V> {
        self.find(slot).ok().map(|i| &self.vals[i])
    }

    /// The value at `slot`, mutable.
    #[inline]
    pub(super) fn get_mut(&mut self, slot: usize) -> Option<&mut V> {
        self.find(slot).ok().map(|i| &mut self.vals[i])
    }

    /// Whether `slot` has an entry.
    #[inline]
    pub(super) fn contains(&self, slot: usize) -> bool {
        self.find(slot).is_ok()
    }

    /// Sets the value at `slot`, returning the previous one.
    pub(super) fn insert(&mut self, slot: usize, v: V) -> Option<V> {
        match self.find(slot) {
            Ok(i) => Some(std::mem::replace(&mut self.vals[i], v)),
            Err(i) => {
                self.keys.insert(i, slot as u16);
                self.vals.insert(i, v);
                None
            }
        }
    }

    /// Removes the entry at `slot`.
    pub(super) fn remove(&mut self, slot: usize) -> Option<V> {
        let i = self.find(slot).ok()?;
        self.keys.remove(i);
        Some(self.vals.remove(i))
    }

    /// Entries in ascending slot order.
    #[inline]
    pub(super) fn iter(
        &self,
    ) -> impl DoubleEndedIterator<Item = (usize, &V)> + ExactSizeIterator + '_ {
        self.keys.iter().map(|&k| k as usize).zip(self.vals.iter())
    }

    /// Values in ascending slot order.
    #[inline]
    pub(super) fn values(&self) -> &[V] {
        &self.vals
    }

    /// Values in ascending slot order, mutable.
    #[inline]
    pub(super) fn values_mut(&mut self) -> &mut [V] {
        &mut self.vals
    }

    /// Keeps the entries for which `keep` is true.
    pub(super) fn retain(&mut self, mut keep: impl FnMut(usize, &V) -> bool) {
        let mut w = 0;
        for r in 0..self.keys.len() {
            if keep(self.keys[r] as usize, &self.vals[r]) {
                self.keys.swap(w, r);
                self.vals.swap(w, r);
                w += 1;
            }
        }
        self.keys.truncate(w);
        self.vals.truncate(w);
    }

    /// The same slots with mapped values.
    pub(super) fn map<U>(&self, f: impl FnMut(&V) -> U) -> SparseSlots<U> {
        SparseSlots {
            keys: self.keys.clone(),
            vals: self.vals.iter().map(f).collect(),
        }
    }

    /// Heap bytes held (capacities, not lengths).
    pub(super) fn heap_bytes(&self) -> usize {
        self.keys.capacity() * size_of::<u16>() + self.vals.capacity() * size_of::<V>()
    }

    /// Releases spare capacity.
    pub(super) fn shrink_to_fit(&mut self) {
        self.keys.shrink_to_fit();
        self.vals.shrink_to_fit();
    }
}
