//! The march's priority queue: an exact min-queue of packed keys (distance bits, node index)
//! kept in buckets by distance, each bucket a small binary heap.
//!
//! A march's tentative distances lie in `[0, max_distance]` and the live entries at any
//! moment span about one grid spacing of it, so one large binary heap spends most of its
//! time in cache misses along deep sift paths. Splitting the range into equal buckets keeps
//! each heap small. Bucket `⌊t · n / max⌋` is monotone in `t`, so the smallest key of the
//! first non-empty bucket is the smallest key overall: entries come out in exactly the order
//! a single heap gives (ties by node index), and the march's results are unchanged.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Buckets over `[0, max_distance]` when the band is finite.
const BUCKETS: usize = 1024;

/// Exact min-queue of keys `K` (see the module doc).
#[derive(Debug, Clone)]
pub(crate) struct BucketQueue<K: Ord> {
    buckets: Vec<BinaryHeap<Reverse<K>>>,
    /// `BUCKETS / max_distance`, or 0 for one bucket (unbounded marches).
    scale: f32,
    /// No bucket below this one holds an entry.
    cursor: usize,
    len: usize,
}

impl<K: Ord> Default for BucketQueue<K> {
    fn default() -> Self {
        Self {
            buckets: Vec::new(),
            scale: 0.0,
            cursor: 0,
            len: 0,
        }
    }
}

impl<K: Ord + Copy> BucketQueue<K> {
    /// Empties the queue and sets its range to `[0, max_distance]` (one bucket when
    /// `max_distance` is not a positive finite number).
    pub(crate) fn reset(&mut self, max_distance: f32) {
        for b in &mut self.buckets {
            b.clear();
        }
        let n = if max_distance > 0.0 && max_distance.is_finite() {
            self.scale = BUCKETS as f32 / max_distance;
            BUCKETS
        } else {
            self.scale = 0.0;
            1
        };
        self.buckets
            .resize_with(n.max(self.buckets.len()), BinaryHeap::new);
        self.cursor = 0;
        self.len = 0;
    }

    /// The bucket of distance `t` (monotone non-decreasing in `t`).
    #[inline(always)]
    fn bucket(&self, t: f32) -> usize {
        // `as` saturates: negative distances and NaN go to bucket 0.
        ((t * self.scale) as usize).min(BUCKETS - 1)
    }

    /// Adds `key`, whose distance is `t`.
    #[inline]
    pub(crate) fn push(&mut self, t: f32, key: K) {
        let b = self.bucket(t);
        self.cursor = self.cursor.min(b);
        self.buckets[b].push(Reverse(key));
        self.len += 1;
    }

    /// Removes and returns the smallest key.
    #[inline]
    pub(crate) fn pop(&mut self) -> Option<K> {
        if self.len == 0 {
            return None;
        }
        while self.buckets[self.cursor].is_empty() {
            self.cursor += 1;
        }
        self.len -= 1;
        self.buckets[self.cursor].pop().map(|Reverse(k)| k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pops_in_key_order_like_one_heap() {
        // Pseudo-random distances in and beyond [0, 1], keys ordered by (distance, index),
        // pushes interleaved with pops; the order must match a single binary heap's.
        let mut q = BucketQueue::<u64>::default();
        q.reset(1.0);
        let mut heap = BinaryHeap::new();
        let mut x = 12345u64;
        let mut out = (Vec::new(), Vec::new());
        for i in 0..20_000u64 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let t = (x >> 40) as f32 / (1u64 << 24) as f32 * 1.2 - 0.1;
            let key = ((t.to_bits() as u64 ^ 0x8000_0000) << 32) | (i % 97);
            let key = if t < 0.0 { i % 97 } else { key };
            q.push(t, key);
            heap.push(Reverse(key));
            if i % 3 == 0 {
                out.0.push(q.pop());
                out.1.push(heap.pop().map(|Reverse(k)| k));
            }
        }
        while let Some(k) = heap.pop() {
            out.1.push(Some(k.0));
            out.0.push(q.pop());
        }
        assert_eq!(q.pop(), None);
        assert_eq!(out.0, out.1);
        // Unbounded: one bucket.
        q.reset(f32::INFINITY);
        q.push(5.0, 7u64);
        q.push(1.0, 3u64);
        assert_eq!((q.pop(), q.pop(), q.pop()), (Some(3), Some(7), None));
    }
}
