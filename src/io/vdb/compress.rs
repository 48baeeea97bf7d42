//! Framing and compression of value blocks (OpenVDB's `writeData` / `readData`):
//!
//! - no compression: the raw bytes;
//! - zip: an `i64` size, then a zlib stream; a negative size −n means n raw bytes follow
//!   (written when zlib does not shrink the block, and for an empty block: `0`);
//! - blosc: an `i64` size, then a blosc1 chunk (16-byte header, block starts, per-block
//!   streams compressed with lz4 or zlib, byte shuffle); negative sizes as for zip.
//!
//! The decoders write into a buffer of exactly the expected size and fail, never panic, on
//! anything that does not decode to exactly that many bytes.

use std::io::{self, Write};

use flate2::{Compress, FlushCompress, Status};
use zlib_rs::{Inflate, InflateFlush};

use super::cursor::Cursor;
use super::{COMPRESS_BLOSC, COMPRESS_ZIP, VdbError};

/// Scratch buffers of the reader, reused between blocks.
#[derive(Default)]
pub(crate) struct Scratch {
    /// Raw (uncompressed) bytes of a block.
    pub(crate) raw: Vec<u8>,
    /// Blosc's shuffle buffer.
    pub(crate) shuffle: Vec<u8>,
    /// The zlib decoder (zlib-rs: its table building is several times faster than
    /// miniz_oxide's, and a leaf's stream is short enough for that to be most of the cost),
    /// made at the first zlib stream (its state is costly to create for every block).
    inflate: Option<Box<Inflate>>,
}

/// The zlib level. Level-set and fog values are mostly incompressible mantissa bits: level 1
/// gives the same size as OpenVDB's level 6 (within 0.01 %) in a fraction of the time.
const ZIP_LEVEL: u32 = 1;

/// Buffers and the zlib encoder of the writer, reused between blocks.
pub(crate) struct Packer {
    /// Compressed bytes.
    pub(crate) packed: Vec<u8>,
    /// Blosc's shuffle buffer.
    pub(crate) shuffle: Vec<u8>,
    deflate: Compress,
}

impl Default for Packer {
    fn default() -> Self {
        Packer {
            packed: Vec::new(),
            shuffle: Vec::new(),
            deflate: Compress::new(flate2::Compression::new(ZIP_LEVEL), true),
        }
    }
}

// ----- writing ---------------------------------------------------------------------------

/// Writes one block of raw bytes under the compression `flags` (blosc wins over zip, as in
/// OpenVDB's reader). `type_size` is blosc's shuffle element size.
pub(crate) fn write_block<W: Write>(
    w: &mut W,
    raw: &[u8],
    flags: u32,
    type_size: usize,
    p: &mut Packer,
) -> io::Result<()> {
    if flags & COMPRESS_BLOSC != 0 {
        blosc_compress(raw, type_size, &mut p.packed, &mut p.shuffle);
        framed(w, raw, &p.packed)
    } else if flags & COMPRESS_ZIP != 0 {
        zlib_compress(raw, &mut p.deflate, &mut p.packed)?;
        framed(w, raw, &p.packed)
    } else {
        w.write_all(raw)
    }
}

/// A zlib stream of `raw` (level [`ZIP_LEVEL`]) into `out`.
fn zlib_compress(raw: &[u8], z: &mut Compress, out: &mut Vec<u8>) -> io::Result<()> {
    z.reset();
    out.clear();
    out.reserve(raw.len() + raw.len() / 8 + 64);
    loop {
        let before = z.total_in() as usize;
        let status = z
            .compress_vec(&raw[before..], out, FlushCompress::Finish)
            .map_err(io::Error::other)?;
        if status == Status::StreamEnd {
            return Ok(());
        }
        out.reserve(out.capacity().max(64));
    }
}

/// The `i64` size and the compressed bytes, or `-len` and the raw bytes when compression
/// does not shrink the block.
fn framed<W: Write>(w: &mut W, raw: &[u8], packed: &[u8]) -> io::Result<()> {
    if !raw.is_empty() && packed.len() < raw.len() {
        w.write_all(&(packed.len() as i64).to_le_bytes())?;
        w.write_all(packed)
    } else {
        w.write_all(&(-(raw.len() as i64)).to_le_bytes())?;
        w.write_all(raw)
    }
}

/// Blosc1 header flags.
const BLOSC_DOSHUFFLE: u8 = 0x1;
const BLOSC_MEMCPYED: u8 = 0x2;
const BLOSC_DOBITSHUFFLE: u8 = 0x4;
const BLOSC_DODELTA: u8 = 0x8;
const BLOSC_NOSPLIT: u8 = 0x10;
const BLOSC_LZ4: u8 = 1;
const BLOSC_ZLIB: u8 = 3;
/// Blosc splits a block into `typesize` streams only if each has at least this many bytes.
const BLOSC_MIN_SPLIT: usize = 128;
const BLOSC_HEADER: usize = 16;

/// A blosc1 chunk of `raw`: one block, byte shuffle over `type_size`, lz4, split into
/// `type_size` streams where c-blosc would split (so that old and new decoders agree).
fn blosc_compress(raw: &[u8], type_size: usize, out: &mut Vec<u8>, shuffle: &mut Vec<u8>) {
    let n = raw.len();
    out.clear();
    let ts = type_size.clamp(1, 255);
    let header = |out: &mut Vec<u8>, flags: u8, cbytes: usize| {
        out.extend_from_slice(&[2, 1, flags, ts as u8]);
        out.extend_from_slice(&(n as u32).to_le_bytes());
        out.extend_from_slice(&(n as u32).to_le_bytes());
        out.extend_from_slice(&(cbytes as u32).to_le_bytes());
    };
    if n == 0 {
        header(
            out,
            BLOSC_MEMCPYED | BLOSC_DOSHUFFLE | (BLOSC_LZ4 << 5),
            BLOSC_HEADER,
        );
        return;
    }
    // Shuffle: byte j of element i goes to j·(n/ts) + i; a tail of n % ts bytes stays.
    shuffle.clear();
    shuffle.resize(n, 0);
    let elems = n / ts;
    for i in 0..elems {
        for j in 0..ts {
            shuffle[j * elems + i] = raw[i * ts + j];
        }
    }
    shuffle[elems * ts..].copy_from_slice(&raw[elems * ts..]);
    let split = ts > 1 && n % ts == 0 && elems >= BLOSC_MIN_SPLIT && ts <= 16;
    let streams = if split { ts } else { 1 };
    let mut flags = BLOSC_DOSHUFFLE | (BLOSC_LZ4 << 5);
    if !split {
        flags |= BLOSC_NOSPLIT;
    }
    header(out, flags, 0);
    out.extend_from_slice(&((BLOSC_HEADER + 4) as u32).to_le_bytes());
    let len = n / streams;
    for s in 0..streams {
        let src = &shuffle[s * len..(s + 1) * len];
        let at = out.len();
        out.extend_from_slice(&[0; 4]);
        let start = out.len();
        out.resize(start + lz4_flex::block::get_maximum_output_size(len), 0);
        let csize = match lz4_flex::block::compress_into(src, &mut out[start..]) {
            Ok(c) if c < len => c,
            _ => {
                out[start..start + len].copy_from_slice(src);
                len
            }
        };
        out.truncate(start + csize);
        out[at..start].copy_from_slice(&(csize as u32).to_le_bytes());
    }
    let cbytes = out.len() as u32;
    out[12..16].copy_from_slice(&cbytes.to_le_bytes());
}

// ----- reading ---------------------------------------------------------------------------

/// Where a block's bytes are, after its size field (if any) has been read and checked.
enum Block<'a> {
    /// Stored as `n` raw bytes.
    Raw(&'a [u8]),
    /// A compressed stream: the bytes, and the offset of the size field before them.
    Compressed {
        src: &'a [u8],
        at: usize,
        what: &'static str,
    },
}

/// Reads the size field of a block of `n` decoded bytes under `flags` and moves `c` past the
/// block, with the checks every reader of blocks shares: raw blocks hold exactly `n` bytes,
/// a compressed size is within what the file holds.
fn next_block<'a>(c: &mut Cursor<'a>, n: usize, flags: u32) -> Result<Block<'a>, VdbError> {
    if flags & (COMPRESS_BLOSC | COMPRESS_ZIP) == 0 {
        return c.bytes(n, "a block of values").map(Block::Raw);
    }
    let what = if flags & COMPRESS_BLOSC != 0 {
        "a blosc block"
    } else {
        "a zip block"
    };
    let at = c.pos();
    let size = c.i64(what)?;
    if size <= 0 {
        let m = size.unsigned_abs();
        if m != n as u64 {
            return Err(c.malformed_at(
                at,
                format!("{what} of {m} raw bytes where {n} bytes are expected"),
            ));
        }
        return c.bytes(n, what).map(Block::Raw);
    }
    if size as u64 > c.remaining() as u64 {
        // Reported at the size field, which is what is wrong.
        return Err(c.truncated_at(at, size as u64 + 8, what));
    }
    let src = c.bytes(size as usize, what)?;
    Ok(Block::Compressed { src, at, what })
}

/// Reads one block that decodes to exactly `n` bytes under the compression `flags`.
/// Returns the bytes (borrowed from the file when stored raw, else from `scratch.raw`).
pub(crate) fn read_block<'b, 'a: 'b>(
    c: &mut Cursor<'a>,
    n: usize,
    flags: u32,
    scratch: &'b mut Scratch,
) -> Result<&'b [u8], VdbError> {
    let (src, at, what) = match next_block(c, n, flags)? {
        Block::Raw(bytes) => return Ok(bytes),
        Block::Compressed { src, at, what } => (src, at, what),
    };
    let blosc = flags & COMPRESS_BLOSC != 0;
    let Scratch {
        raw,
        shuffle,
        inflate,
    } = scratch;
    raw.clear();
    raw.resize(n, 0);
    let inflate = inflate.get_or_insert_with(|| Box::new(Inflate::new(true, 15)));
    let result = if blosc {
        blosc_decompress(src, raw, shuffle, inflate)
    } else {
        zlib_decompress(src, raw, inflate)
    };
    result.map_err(|e| c.malformed_at(at + 8, format!("{what}: {e}")))?;
    Ok(&raw[..])
}

/// Moves `c` past a block of `n` raw bytes as [`read_block`] reads it, with the same checks
/// of its size field, without decompressing it.
pub(crate) fn skip_block(c: &mut Cursor<'_>, n: usize, flags: u32) -> Result<(), VdbError> {
    next_block(c, n, flags).map(|_| ())
}

/// Inflates a zlib stream into exactly `out.len()` bytes.
fn zlib_decompress(src: &[u8], out: &mut [u8], d: &mut Inflate) -> Result<(), String> {
    d.reset(true);
    let status = d
        .decompress(src, out, InflateFlush::Finish)
        .map_err(|e| format!("the zlib stream is corrupt ({})", e.as_str()))?;
    let got = d.total_out() as usize;
    match status {
        zlib_rs::Status::StreamEnd if got == out.len() => Ok(()),
        zlib_rs::Status::StreamEnd => Err(format!(
            "the zlib stream holds {got} bytes where {} are expected",
            out.len()
        )),
        _ if got == out.len() => Err(format!(
            "the zlib stream holds more than the {} bytes expected",
            out.len()
        )),
        _ => Err(format!(
            "the zlib stream ends after {got} of {} bytes",
            out.len()
        )),
    }
}

fn le32(b: &[u8], i: usize) -> usize {
    u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]) as usize
}

/// Decodes a blosc1 chunk into exactly `out.len()` bytes.
fn blosc_decompress(
    src: &[u8],
    out: &mut [u8],
    tmp: &mut Vec<u8>,
    inflate: &mut Inflate,
) -> Result<(), String> {
    if src.len() < BLOSC_HEADER {
        return Err(format!(
            "a {}-byte chunk is shorter than its header",
            src.len()
        ));
    }
    let flags = src[2];
    let ts = usize::from(src[3]);
    let nbytes = le32(src, 4);
    let blocksize = le32(src, 8);
    let cbytes = le32(src, 12);
    if nbytes != out.len() {
        return Err(format!(
            "the chunk holds {nbytes} bytes where {} are expected",
            out.len()
        ));
    }
    if cbytes > src.len() || cbytes < BLOSC_HEADER {
        return Err(format!(
            "the chunk says it has {cbytes} bytes, the block has {}",
            src.len()
        ));
    }
    let src = &src[..cbytes];
    if nbytes == 0 {
        return Ok(());
    }
    if flags & BLOSC_MEMCPYED != 0 {
        if cbytes < BLOSC_HEADER + nbytes {
            return Err(format!(
                "a stored chunk of {nbytes} bytes has only {cbytes}"
            ));
        }
        out.copy_from_slice(&src[BLOSC_HEADER..BLOSC_HEADER + nbytes]);
        return Ok(());
    }
    if flags & (BLOSC_DOSHUFFLE | BLOSC_DOBITSHUFFLE) == (BLOSC_DOSHUFFLE | BLOSC_DOBITSHUFFLE) {
        return Err("blosc2 extended headers are not supported".into());
    }
    if flags & BLOSC_DOBITSHUFFLE != 0 {
        return Err("bit shuffle is not supported".into());
    }
    if flags & BLOSC_DODELTA != 0 {
        return Err("the delta filter is not supported".into());
    }
    let codec = flags >> 5;
    if codec != BLOSC_LZ4 && codec != BLOSC_ZLIB {
        return Err(format!(
            "blosc codec {codec} is not supported (only lz4 and zlib)"
        ));
    }
    if ts == 0 || blocksize == 0 {
        return Err(format!("type size {ts} and block size {blocksize}"));
    }
    let nblocks = nbytes.div_ceil(blocksize);
    let starts_end = BLOSC_HEADER + 4 * nblocks;
    if starts_end > cbytes {
        return Err(format!(
            "{nblocks} block starts do not fit in {cbytes} bytes"
        ));
    }
    let shuffle = flags & BLOSC_DOSHUFFLE != 0 && ts > 1;
    if shuffle {
        tmp.clear();
        tmp.resize(blocksize.min(nbytes), 0);
    }
    for b in 0..nblocks {
        let start = le32(src, BLOSC_HEADER + 4 * b);
        if start < starts_end || start >= cbytes {
            return Err(format!("block {b} starts at {start}, outside the chunk"));
        }
        let lo = b * blocksize;
        let bsize = blocksize.min(nbytes - lo);
        let leftover = bsize < blocksize;
        let dest = &mut out[lo..lo + bsize];
        let target: &mut [u8] = if shuffle { &mut tmp[..bsize] } else { dest };
        // Chunks say when they are not split; older ones split where it pays off.
        let no_split = flags & BLOSC_NOSPLIT != 0;
        let split = !no_split && !leftover && ts <= 16 && bsize / ts >= BLOSC_MIN_SPLIT;
        let first = if split { ts } else { 1 };
        let ok = decode_block(&src[start..], target, first, codec, inflate);
        if let Err(e) = ok {
            // An unmarked chunk from a writer that split anyway (or not): try the other way.
            let other = if split { 1 } else { ts };
            if no_split
                || other == first
                || decode_block(&src[start..], target, other, codec, inflate).is_err()
            {
                return Err(format!("block {b}: {e}"));
            }
        }
        if shuffle {
            let elems = bsize / ts;
            let dest = &mut out[lo..lo + bsize];
            for i in 0..elems {
                for j in 0..ts {
                    dest[i * ts + j] = tmp[j * elems + i];
                }
            }
            dest[elems * ts..].copy_from_slice(&tmp[elems * ts..bsize]);
        }
    }
    Ok(())
}

/// Decodes one blosc block of `out.len()` bytes made of `streams` streams.
fn decode_block(
    src: &[u8],
    out: &mut [u8],
    streams: usize,
    codec: u8,
    inflate: &mut Inflate,
) -> Result<(), String> {
    let bsize = out.len();
    if bsize % streams != 0 {
        return Err(format!("{bsize} bytes do not split into {streams} streams"));
    }
    let len = bsize / streams;
    let mut p = 0usize;
    for s in 0..streams {
        if p + 4 > src.len() {
            return Err("a stream size runs past the chunk".into());
        }
        let csize = le32(src, p);
        p += 4;
        if csize > src.len() - p {
            return Err(format!("a stream of {csize} bytes runs past the chunk"));
        }
        let data = &src[p..p + csize];
        p += csize;
        let dest = &mut out[s * len..(s + 1) * len];
        if csize == len {
            dest.copy_from_slice(data);
            continue;
        }
        match codec {
            BLOSC_LZ4 => {
                let got = lz4_flex::block::decompress_into(data, dest)
                    .map_err(|e| format!("lz4: {e}"))?;
                if got != len {
                    return Err(format!("lz4 gave {got} bytes where {len} are expected"));
                }
            }
            _ => zlib_decompress(data, dest, inflate)?,
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round_trip(raw: &[u8], flags: u32, ts: usize) {
        let mut file = Vec::new();
        write_block(&mut file, raw, flags, ts, &mut Packer::default()).unwrap();
        file.push(0xAB); // something after the block
        let mut c = Cursor::new(&file);
        let mut scratch = Scratch::default();
        let back = read_block(&mut c, raw.len(), flags, &mut scratch).unwrap();
        assert_eq!(back, raw, "flags {flags} ts {ts} len {}", raw.len());
        assert_eq!(c.remaining(), 1);
    }

    #[test]
    fn blocks_round_trip() {
        let smooth: Vec<u8> = (0..2048u32)
            .flat_map(|i| ((i / 7) as f32).to_le_bytes())
            .collect();
        let noise: Vec<u8> = (0..3000u32)
            .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
            .collect();
        for flags in [0, COMPRESS_ZIP, COMPRESS_BLOSC] {
            for ts in [1, 2, 4, 12] {
                for raw in [
                    &smooth[..],
                    &noise[..],
                    &smooth[..6],
                    &[][..],
                    &noise[..514],
                ] {
                    round_trip(raw, flags, ts);
                }
            }
        }
    }

    #[test]
    fn corrupt_blocks_fail() {
        let raw: Vec<u8> = (0..512u32).flat_map(|i| (i as f32).to_le_bytes()).collect();
        for flags in [COMPRESS_ZIP, COMPRESS_BLOSC] {
            let mut file = Vec::new();
            write_block(&mut file, &raw, flags, 4, &mut Packer::default()).unwrap();
            for cut in 0..file.len() {
                let mut scratch = Scratch::default();
                assert!(
                    read_block(
                        &mut Cursor::new(&file[..cut]),
                        raw.len(),
                        flags,
                        &mut scratch
                    )
                    .is_err()
                );
            }
            for i in 8..file.len() {
                let mut bad = file.clone();
                bad[i] ^= 0x5A;
                let mut scratch = Scratch::default();
                let _ = read_block(&mut Cursor::new(&bad), raw.len(), flags, &mut scratch);
            }
            let mut scratch = Scratch::default();
            assert!(
                read_block(&mut Cursor::new(&file), raw.len() - 4, flags, &mut scratch).is_err()
            );
        }
    }
}
