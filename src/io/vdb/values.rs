//! The values of one node (OpenVDB's `writeCompressedValues` / `readCompressedValues`).
//!
//! One metadata byte, always:
//!
//! | code | meaning |
//! |---|---|
//! | 0 | no inactive values, or all are +background |
//! | 1 | all inactive values are −background |
//! | 2 | all inactive values are one other value (written) |
//! | 3 | a selection mask picks +background (bit on) or −background (off) |
//! | 4 | a selection mask picks the background (on) or one other value (off, written) |
//! | 5 | a selection mask picks the second (on) or the first (off) of two written values |
//! | 6 | every value is written |
//!
//! then the 0–2 inactive values (full width), the selection mask for codes 3–5, and a
//! block ([`super::compress`]) of the active values in slot order (of all values for code 6).
//! Without the active-mask flag the writer always uses code 6.

use std::io::{self, Write};

use super::compress::{Packer, Scratch, read_block, skip_block, write_block};
use super::cursor::Cursor;
use super::value::VdbValue;
use super::{COMPRESS_ACTIVE_MASK, VdbError};
use crate::grid::Mask;

/// Node metadata codes.
const NO_MASK_OR_INACTIVE_VALS: u8 = 0;
const NO_MASK_AND_MINUS_BG: u8 = 1;
const NO_MASK_AND_ONE_INACTIVE_VAL: u8 = 2;
const MASK_AND_NO_INACTIVE_VALS: u8 = 3;
const MASK_AND_ONE_INACTIVE_VAL: u8 = 4;
const MASK_AND_TWO_INACTIVE_VALS: u8 = 5;
const NO_MASK_AND_ALL_VALS: u8 = 6;

/// Reusable buffers of the writer.
#[derive(Default)]
pub(crate) struct EncodeBuffers {
    raw: Vec<u8>,
    packer: Packer,
}

/// Writes a mask as its little-endian `u64` words.
pub(crate) fn write_mask<W: Write, const N: usize>(w: &mut W, m: &Mask<N>) -> io::Result<()> {
    let mut b = [0u8; 8];
    for word in m.words() {
        b.copy_from_slice(&word.to_le_bytes());
        w.write_all(&b)?;
    }
    Ok(())
}

/// Reads a mask of `N` words.
pub(crate) fn read_mask<const N: usize>(
    c: &mut Cursor<'_>,
    what: &'static str,
) -> Result<Mask<N>, VdbError> {
    let b = c.bytes(N * 8, what)?;
    let mut words = [0u64; N];
    for (w, chunk) in words.iter_mut().zip(b.chunks_exact(8)) {
        *w = u64::from_le_bytes([
            chunk[0], chunk[1], chunk[2], chunk[3], chunk[4], chunk[5], chunk[6], chunk[7],
        ]);
    }
    Ok(Mask::from_words(words))
}

/// Writes the values of a node (`values.len() == Mask::<N>::BITS`). `children` marks the
/// slots holding child nodes (their values are ignored when looking for inactive values).
#[allow(clippy::too_many_arguments)]
pub(crate) fn write_values<W: Write, T: VdbValue, const N: usize>(
    w: &mut W,
    values: &[T],
    value_mask: &Mask<N>,
    children: Option<&Mask<N>>,
    background: T,
    flags: u32,
    half: bool,
    buf: &mut EncodeBuffers,
) -> io::Result<()> {
    debug_assert_eq!(values.len(), Mask::<N>::BITS);
    let half = half && T::IS_REAL;
    let mut code = NO_MASK_AND_ALL_VALS;
    let mut inactive = [background; 2];
    if flags & COMPRESS_ACTIVE_MASK != 0 {
        (code, inactive) = classify(values, value_mask, children, background);
    }
    w.write_all(&[code])?;
    let truncate = |v: T| if half { v.truncate_half() } else { v };
    let raw = &mut buf.raw;
    raw.clear();
    if matches!(
        code,
        NO_MASK_AND_ONE_INACTIVE_VAL | MASK_AND_ONE_INACTIVE_VAL | MASK_AND_TWO_INACTIVE_VALS
    ) {
        truncate(inactive[0]).put(raw);
        if code == MASK_AND_TWO_INACTIVE_VALS {
            truncate(inactive[1]).put(raw);
        }
        w.write_all(raw)?;
        raw.clear();
    }
    if matches!(
        code,
        MASK_AND_NO_INACTIVE_VALS | MASK_AND_ONE_INACTIVE_VAL | MASK_AND_TWO_INACTIVE_VALS
    ) {
        // As OpenVDB: every inactive slot (child slots included) equal to the second value.
        let mut sel = Mask::<N>::new();
        for s in value_mask.iter_zeros() {
            if T::same(values[s], inactive[1]) {
                sel.set_on(s);
            }
        }
        write_mask(w, &sel)?;
    }
    let put = |v: T, raw: &mut Vec<u8>| {
        if half { v.put_half(raw) } else { v.put(raw) }
    };
    let count = if code == NO_MASK_AND_ALL_VALS {
        raw.reserve(values.len() * T::BYTES);
        for &v in values {
            put(v, raw);
        }
        values.len()
    } else {
        for s in value_mask.iter_ones() {
            put(values[s], raw);
        }
        value_mask.count_ones()
    };
    if half && count == 0 {
        // OpenVDB's half writer writes nothing at all for an empty block.
        return Ok(());
    }
    let type_size = if half { 2 } else { 4 };
    write_block(w, raw, flags, type_size, &mut buf.packer)
}

/// OpenVDB's choice of code and inactive values (`MaskCompress`), with bitwise equality.
fn classify<T: VdbValue, const N: usize>(
    values: &[T],
    value_mask: &Mask<N>,
    children: Option<&Mask<N>>,
    bg: T,
) -> (u8, [T; 2]) {
    let mut inactive = [bg; 2];
    let mut unique = 0usize;
    for s in value_mask.iter_zeros() {
        if children.is_some_and(|c| c.is_on(s)) {
            continue;
        }
        let v = values[s];
        let seen =
            (unique > 0 && T::same(v, inactive[0])) || (unique > 1 && T::same(v, inactive[1]));
        if !seen {
            if unique < 2 {
                inactive[unique] = v;
            }
            unique += 1;
            if unique > 2 {
                break;
            }
        }
    }
    let neg = bg.negative();
    let code = match unique {
        0 => NO_MASK_OR_INACTIVE_VALS,
        1 if T::same(inactive[0], bg) => NO_MASK_OR_INACTIVE_VALS,
        1 if T::same(inactive[0], neg) => NO_MASK_AND_MINUS_BG,
        1 => NO_MASK_AND_ONE_INACTIVE_VAL,
        2 => {
            let (a, b) = (inactive[0], inactive[1]);
            if !T::same(a, bg) && !T::same(b, bg) {
                MASK_AND_TWO_INACTIVE_VALS
            } else if T::same(b, bg) {
                if T::same(a, neg) {
                    MASK_AND_NO_INACTIVE_VALS
                } else {
                    MASK_AND_ONE_INACTIVE_VAL
                }
            } else {
                // a is the background.
                inactive.swap(0, 1);
                if T::same(b, neg) {
                    MASK_AND_NO_INACTIVE_VALS
                } else {
                    MASK_AND_ONE_INACTIVE_VAL
                }
            }
        }
        _ => NO_MASK_AND_ALL_VALS,
    };
    (code, inactive)
}

/// The part of a node's value record before its block of values: the compression code, the
/// inactive values it stores, the selection mask, and the size of the block that follows.
struct NodeHeader<T, const N: usize> {
    code: u8,
    /// The stored inactive values (`None` where the code implies them from the background).
    stored: (Option<T>, Option<T>),
    selection: Option<Mask<N>>,
    /// Values are stored for the active slots only.
    masked: bool,
    /// Values in the block, and bytes per value.
    count: usize,
    width: usize,
}

/// Reads a node's header with the checks every reader of nodes shares.
fn read_header<T: VdbValue, const N: usize>(
    c: &mut Cursor<'_>,
    value_mask: &Mask<N>,
    flags: u32,
    half: bool,
) -> Result<NodeHeader<T, N>, VdbError> {
    let at = c.pos();
    let code = c.u8("a node's compression code")?;
    if code > NO_MASK_AND_ALL_VALS {
        return Err(c.malformed_at(
            at,
            format!("node compression code {code} (0–6 are defined)"),
        ));
    }
    let mut stored = (None, None);
    if matches!(
        code,
        NO_MASK_AND_ONE_INACTIVE_VAL | MASK_AND_ONE_INACTIVE_VAL | MASK_AND_TWO_INACTIVE_VALS
    ) {
        stored.0 = Some(T::get(c.bytes(T::BYTES, "an inactive value")?));
        if code == MASK_AND_TWO_INACTIVE_VALS {
            stored.1 = Some(T::get(c.bytes(T::BYTES, "an inactive value")?));
        }
    }
    let selection = if matches!(
        code,
        MASK_AND_NO_INACTIVE_VALS | MASK_AND_ONE_INACTIVE_VAL | MASK_AND_TWO_INACTIVE_VALS
    ) {
        Some(read_mask::<N>(c, "a selection mask")?)
    } else {
        None
    };
    let masked = flags & COMPRESS_ACTIVE_MASK != 0 && code != NO_MASK_AND_ALL_VALS;
    let count = if masked {
        value_mask.count_ones()
    } else {
        Mask::<N>::BITS
    };
    let width = if half { T::HALF_BYTES } else { T::BYTES };
    Ok(NodeHeader {
        code,
        stored,
        selection,
        masked,
        count,
        width,
    })
}

/// Reads the values of a node into `out` (`out.len() == Mask::<N>::BITS`), given its value
/// mask, the grid's background (as read from the file) and the grid's flags. Returns the
/// value of every inactive slot when the node's code says they all hold one value.
pub(crate) fn read_values<T: VdbValue, const N: usize>(
    c: &mut Cursor<'_>,
    out: &mut [T],
    value_mask: &Mask<N>,
    background: T,
    flags: u32,
    half: bool,
    scratch: &mut Scratch,
) -> Result<Option<T>, VdbError> {
    debug_assert_eq!(out.len(), Mask::<N>::BITS);
    let half = half && T::IS_REAL;
    let NodeHeader {
        code,
        stored,
        selection,
        masked,
        count,
        width,
    } = read_header::<T, N>(c, value_mask, flags, half)?;
    let inactive0 = stored.0.unwrap_or(if code == NO_MASK_OR_INACTIVE_VALS {
        background
    } else {
        background.negative()
    });
    let inactive1 = stored.1.unwrap_or(background);
    let decode = |b: &[u8]| if half { T::get_half(b) } else { T::get(b) };
    let bytes: &[u8] = if half && count == 0 {
        &[]
    } else {
        read_block(c, count * width, flags, scratch)?
    };
    if !masked || count == out.len() {
        for (v, b) in out.iter_mut().zip(bytes.chunks_exact(width)) {
            *v = decode(b);
        }
        return Ok(None);
    }
    match &selection {
        None => {
            // Every inactive slot holds `inactive0`: fill, then place the active values.
            out.fill(inactive0);
            for (s, b) in value_mask.iter_ones().zip(bytes.chunks_exact(width)) {
                out[s] = decode(b);
            }
            Ok(Some(inactive0))
        }
        Some(sel) => {
            let mut active = bytes.chunks_exact(width);
            for (s, v) in out.iter_mut().enumerate() {
                *v = if value_mask.is_on(s) {
                    // `count` chunks for `count` on bits: never exhausted.
                    active.next().map_or(background, decode)
                } else if sel.is_on(s) {
                    inactive1
                } else {
                    inactive0
                };
            }
            Ok(None)
        }
    }
}

/// Moves `c` past the values of a node as [`read_values`] reads them, with the same checks
/// of the node's structure (code, inactive values, selection mask, block size) but without
/// decompressing: the reader finds where each leaf buffer starts with it, then decodes the
/// buffers in parallel. Returns the same error `read_values` gives at a structural fault.
pub(crate) fn skip_values<T: VdbValue, const N: usize>(
    c: &mut Cursor<'_>,
    value_mask: &Mask<N>,
    flags: u32,
    half: bool,
) -> Result<(), VdbError> {
    let half = half && T::IS_REAL;
    let h = read_header::<T, N>(c, value_mask, flags, half)?;
    if half && h.count == 0 {
        return Ok(());
    }
    skip_block(c, h.count * h.width, flags)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::LeafMask;

    fn round_trip(
        values: &[f32; 512],
        mask: &LeafMask,
        bg: f32,
        flags: u32,
        half: bool,
    ) -> Vec<f32> {
        let mut file = Vec::new();
        let mut buf = EncodeBuffers::default();
        write_values(&mut file, values, mask, None, bg, flags, half, &mut buf).unwrap();
        let read_bg = if half { bg.truncate_half() } else { bg };
        let mut out = [0.0f32; 512];
        let mut scratch = Scratch::default();
        let mut c = Cursor::new(&file);
        read_values(&mut c, &mut out, mask, read_bg, flags, half, &mut scratch).unwrap();
        assert_eq!(c.remaining(), 0);
        out.to_vec()
    }

    #[test]
    fn every_code_round_trips() {
        let bg = 0.3f32;
        let mut mask = LeafMask::new();
        for i in (0..512).step_by(3) {
            mask.set_on(i);
        }
        let active = |i: usize| i as f32 * 0.001 - 0.2;
        type Pattern<'a> = Box<dyn Fn(usize) -> f32 + 'a>;
        let cases: Vec<(Pattern, u8)> = vec![
            (Box::new(|_| bg), 0),
            (Box::new(|_| -bg), 1),
            (Box::new(|_| 7.0), 2),
            (Box::new(|i| if i % 2 == 0 { bg } else { -bg }), 3),
            (Box::new(|i| if i % 2 == 0 { -bg } else { bg }), 3),
            (Box::new(|i| if i % 2 == 0 { bg } else { 5.0 }), 4),
            (Box::new(|i| if i % 2 == 0 { 5.0 } else { bg }), 4),
            (Box::new(|i| if i % 2 == 0 { 5.0 } else { 6.0 }), 5),
            (Box::new(|i| (i % 5) as f32), 6),
            (Box::new(|i| if i % 2 == 0 { -0.0 } else { 0.0 }), 5),
        ];
        for (inactive, code) in &cases {
            let values: [f32; 512] = std::array::from_fn(|i| {
                if mask.is_on(i) {
                    active(i)
                } else {
                    inactive(i)
                }
            });
            let (c, _) = classify(&values, &mask, None, bg);
            assert_eq!(c, *code);
            for flags in [0, 2, 3, 6] {
                let back = round_trip(&values, &mask, bg, flags, false);
                assert!(
                    back.iter()
                        .zip(&values)
                        .all(|(a, b)| a.to_bits() == b.to_bits())
                );
                let back = round_trip(&values, &mask, bg, flags, true);
                for i in 0..512 {
                    assert_eq!(
                        back[i].to_bits(),
                        values[i].truncate_half().to_bits(),
                        "flags {flags} i {i}"
                    );
                }
            }
        }
        // All active and all inactive nodes.
        let full = LeafMask::full();
        let values: [f32; 512] = std::array::from_fn(active);
        assert_eq!(round_trip(&values, &full, bg, 3, false), values.to_vec());
        let empty = LeafMask::new();
        let values = [-bg; 512];
        assert_eq!(
            round_trip(&values, &empty, bg, 3, true),
            vec![(-bg).truncate_half(); 512]
        );
    }
}
