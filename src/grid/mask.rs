//! Fixed-size bit masks stored as `u64` words, bit `n` in word `n >> 6` at bit `n & 63`,
//! which is how OpenVDB lays them out in a file.

use std::fmt;

/// A mask of `W * 64` bits.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Mask<const W: usize> {
    words: [u64; W],
}

/// The 512-bit value mask of a leaf (64 bytes on disk).
pub type LeafMask = Mask<8>;
/// A 4096-bit mask of an internal-16³ node (512 bytes on disk).
pub type Internal16Mask = Mask<64>;
/// A 32768-bit mask of an internal-32³ node (4096 bytes on disk).
pub type Internal32Mask = Mask<512>;

impl<const W: usize> Default for Mask<W> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const W: usize> fmt::Debug for Mask<W> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "Mask<{}>({} of {} on)",
            W * 64,
            self.count_ones(),
            Self::BITS
        )
    }
}

impl<const W: usize> Mask<W> {
    /// Number of bits.
    pub const BITS: usize = W * 64;

    /// All bits off.
    #[inline]
    pub const fn new() -> Self {
        Self { words: [0; W] }
    }

    /// All bits on.
    #[inline]
    pub const fn full() -> Self {
        Self {
            words: [u64::MAX; W],
        }
    }

    /// A mask with the given words.
    #[inline]
    pub const fn from_words(words: [u64; W]) -> Self {
        Self { words }
    }

    /// The words, in file order.
    #[inline]
    pub const fn words(&self) -> &[u64; W] {
        &self.words
    }

    /// The words, mutable.
    #[inline]
    pub fn words_mut(&mut self) -> &mut [u64; W] {
        &mut self.words
    }

    /// Whether bit `n` is on.
    #[inline]
    pub fn is_on(&self, n: usize) -> bool {
        (self.words[n >> 6] >> (n & 63)) & 1 != 0
    }

    /// Turns bit `n` on.
    #[inline]
    pub fn set_on(&mut self, n: usize) {
        self.words[n >> 6] |= 1u64 << (n & 63);
    }

    /// Turns bit `n` off.
    #[inline]
    pub fn set_off(&mut self, n: usize) {
        self.words[n >> 6] &= !(1u64 << (n & 63));
    }

    /// Sets bit `n` to `on`.
    #[inline]
    pub fn set(&mut self, n: usize, on: bool) {
        if on { self.set_on(n) } else { self.set_off(n) }
    }

    /// Turns every bit on or off.
    #[inline]
    pub fn set_all(&mut self, on: bool) {
        self.words = [if on { u64::MAX } else { 0 }; W];
    }

    /// Number of bits on.
    #[inline]
    pub fn count_ones(&self) -> usize {
        self.words.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// Whether no bit is on.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.words.iter().all(|&w| w == 0)
    }

    /// Whether every bit is on.
    #[inline]
    pub fn is_full(&self) -> bool {
        self.words.iter().all(|&w| w == u64::MAX)
    }

    /// The bits that are on, ascending.
    #[inline]
    pub fn iter_ones(&self) -> MaskOnes<'_, W> {
        MaskOnes {
            words: &self.words,
            word: 0,
            bits: self.words.first().copied().unwrap_or(0),
            invert: false,
        }
    }

    /// The bits that are off, ascending.
    #[inline]
    pub fn iter_zeros(&self) -> MaskOnes<'_, W> {
        MaskOnes {
            words: &self.words,
            word: 0,
            bits: !self.words.first().copied().unwrap_or(u64::MAX),
            invert: true,
        }
    }
}

/// Iterator over the on (or off) bits of a [`Mask`], ascending.
#[derive(Clone, Debug)]
pub struct MaskOnes<'a, const W: usize> {
    words: &'a [u64; W],
    word: usize,
    bits: u64,
    invert: bool,
}

impl<const W: usize> Iterator for MaskOnes<'_, W> {
    type Item = usize;

    #[inline]
    fn next(&mut self) -> Option<usize> {
        while self.bits == 0 {
            self.word += 1;
            if self.word >= W {
                return None;
            }
            let w = self.words[self.word];
            self.bits = if self.invert { !w } else { w };
        }
        let bit = self.bits.trailing_zeros() as usize;
        self.bits &= self.bits - 1;
        Some((self.word << 6) | bit)
    }
}
