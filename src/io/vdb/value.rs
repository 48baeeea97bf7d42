//! Byte encoding of the value types a `.vdb` file holds: full width, as halves, and the two
//! value operations OpenVDB's compression relies on (`negative`, exact equality).

use half::f16;

use crate::grid::GridValue;

/// A grid value type the codec reads and writes.
pub(crate) trait VdbValue: GridValue {
    /// Bytes per value at full width.
    const BYTES: usize;
    /// Bytes per value when stored as half (equal to `BYTES` for types that are not real).
    const HALF_BYTES: usize;
    /// Whether half storage applies (OpenVDB's `RealToHalf<T>::isReal`).
    const IS_REAL: bool;

    /// Appends the little-endian full-width bytes.
    fn put(self, out: &mut Vec<u8>);
    /// Decodes `BYTES` little-endian bytes (`b.len() >= BYTES`).
    fn get(b: &[u8]) -> Self;
    /// Appends the value as halves (full width for types that are not real).
    fn put_half(self, out: &mut Vec<u8>);
    /// Decodes `HALF_BYTES` bytes written by [`VdbValue::put_half`].
    fn get_half(b: &[u8]) -> Self;
    /// Bitwise equality (so that −0 ≠ +0 and a NaN equals itself): the writer's test for
    /// "the same inactive value", which makes every round trip exact.
    fn same(a: Self, b: Self) -> bool;
    /// OpenVDB's `math::negative`: −x (componentwise; wrapping for integers).
    fn negative(self) -> Self;
    /// The value rounded through half precision (identity for types that are not real).
    fn truncate_half(self) -> Self;
    /// A hashable key of the bits (for counting distinct values).
    fn key(self) -> [u32; 3];
}

#[inline]
fn f32_at(b: &[u8], i: usize) -> f32 {
    f32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}

#[inline]
fn f16_at(b: &[u8], i: usize) -> f32 {
    f16::from_bits(u16::from_le_bytes([b[i], b[i + 1]])).to_f32()
}

#[inline]
fn round_half(x: f32) -> f32 {
    f16::from_f32(x).to_f32()
}

impl VdbValue for f32 {
    const BYTES: usize = 4;
    const HALF_BYTES: usize = 2;
    const IS_REAL: bool = true;

    #[inline]
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
    #[inline]
    fn get(b: &[u8]) -> Self {
        f32_at(b, 0)
    }
    #[inline]
    fn put_half(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&f16::from_f32(self).to_bits().to_le_bytes());
    }
    #[inline]
    fn get_half(b: &[u8]) -> Self {
        f16_at(b, 0)
    }
    #[inline]
    fn same(a: Self, b: Self) -> bool {
        a.to_bits() == b.to_bits()
    }
    #[inline]
    fn negative(self) -> Self {
        -self
    }
    #[inline]
    fn truncate_half(self) -> Self {
        round_half(self)
    }
    #[inline]
    fn key(self) -> [u32; 3] {
        [self.to_bits(), 0, 0]
    }
}

impl VdbValue for [f32; 3] {
    const BYTES: usize = 12;
    const HALF_BYTES: usize = 6;
    const IS_REAL: bool = true;

    #[inline]
    fn put(self, out: &mut Vec<u8>) {
        for c in self {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
    #[inline]
    fn get(b: &[u8]) -> Self {
        [f32_at(b, 0), f32_at(b, 4), f32_at(b, 8)]
    }
    #[inline]
    fn put_half(self, out: &mut Vec<u8>) {
        for c in self {
            out.extend_from_slice(&f16::from_f32(c).to_bits().to_le_bytes());
        }
    }
    #[inline]
    fn get_half(b: &[u8]) -> Self {
        [f16_at(b, 0), f16_at(b, 2), f16_at(b, 4)]
    }
    #[inline]
    fn same(a: Self, b: Self) -> bool {
        a.map(f32::to_bits) == b.map(f32::to_bits)
    }
    #[inline]
    fn negative(self) -> Self {
        self.map(|c| -c)
    }
    #[inline]
    fn truncate_half(self) -> Self {
        self.map(round_half)
    }
    #[inline]
    fn key(self) -> [u32; 3] {
        self.map(f32::to_bits)
    }
}

impl VdbValue for i32 {
    const BYTES: usize = 4;
    const HALF_BYTES: usize = 4;
    const IS_REAL: bool = false;

    #[inline]
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
    #[inline]
    fn get(b: &[u8]) -> Self {
        i32::from_le_bytes([b[0], b[1], b[2], b[3]])
    }
    #[inline]
    fn put_half(self, out: &mut Vec<u8>) {
        self.put(out);
    }
    #[inline]
    fn get_half(b: &[u8]) -> Self {
        Self::get(b)
    }
    #[inline]
    fn same(a: Self, b: Self) -> bool {
        a == b
    }
    #[inline]
    fn negative(self) -> Self {
        self.wrapping_neg()
    }
    #[inline]
    fn truncate_half(self) -> Self {
        self
    }
    #[inline]
    fn key(self) -> [u32; 3] {
        [self as u32, 0, 0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encodings_round_trip() {
        let mut b = Vec::new();
        (-0.0f32).put(&mut b);
        [1.0f32, -2.5, f32::NAN].put(&mut b);
        i32::MIN.put(&mut b);
        assert_eq!(b.len(), 4 + 12 + 4);
        assert!(f32::same(f32::get(&b), -0.0));
        assert!(<[f32; 3]>::same(
            <[f32; 3]>::get(&b[4..]),
            [1.0, -2.5, f32::NAN]
        ));
        assert_eq!(i32::get(&b[16..]), i32::MIN);
        let mut h = Vec::new();
        0.3f32.put_half(&mut h);
        assert_eq!(h.len(), 2);
        assert_eq!(f32::get_half(&h), 0.30004883);
        assert_eq!(0.3f32.truncate_half(), 0.30004883);
        assert_eq!(i32::MIN.negative(), i32::MIN);
    }
}
