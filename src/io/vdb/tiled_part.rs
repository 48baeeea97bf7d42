//! Part files of a distributed build (docs/distributed.md, "The part file"): the encoded
//! internal-16³ nodes of a run of tiles, as [`TiledWriter`] spills them, so that tiles built
//! by different processes assemble into the bytes of the untiled `.vdb` file.
//!
//! A part is a fixed 64-byte header (magic, version, the plan's hash, the tile range, the
//! grids), one record per tile, and a 16-byte trailer (CRC-32 of everything before it and an
//! end magic). Every count and length read is checked against the bytes left in the file
//! before anything is allocated, and the CRC is checked before any record is used.
//!
//! [`PartWriter`] writes one; [`PartFile::open`] checks one; [`Assembler`] gathers the
//! records of checked parts, in file order, into a [`TiledWriter`] that writes the file.

use std::fs::File;
use std::io::{self, BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};

use glam::IVec3;

use super::value::VdbValue;
use super::write::{Spilled, encode_nodes};
use super::{FOG_NAME, TiledWriter, VdbError, WriteOptions, density_from_level_set};
use crate::grid::{Grid, LevelSet};

/// The first 8 bytes of a part file.
pub const PART_MAGIC: [u8; 8] = *b"WHORLPRT";
/// The last 8 bytes of a part file.
pub const PART_END: [u8; 8] = *b"WHORLEND";
/// The format version this Whorl writes and reads.
pub const PART_VERSION: u32 = 1;
/// Bytes of the header.
pub const PART_HEADER_LEN: u64 = 64;
/// Bytes of the trailer.
pub const PART_TRAILER_LEN: u64 = 16;
/// The most statistics words a tile record may carry.
pub const MAX_STATS_WORDS: usize = 1024;

/// The grids of a part, in order (`density` only with fog), with whether each is real-valued
/// (stored as halves with `--half`).
const GRIDS: [(&str, bool); 4] = [
    ("surface", true),
    ("color", true),
    ("part", false),
    (FOG_NAME, true),
];

/// Header flag: the part holds a `density` grid.
const FLAG_FOG: u32 = 1;
/// Header flag: real values are stored as halves.
const FLAG_HALF: u32 = 2;

/// Why a part file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum PartError {
    /// The file could not be read or written.
    #[error("cannot read the part {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: io::Error,
    },
    /// The file does not start with the part magic.
    #[error("{path} is not a Whorl part file (it does not start with the part header)")]
    NotAPart {
        /// The file.
        path: PathBuf,
    },
    /// The part is of another format version.
    #[error("{path} is a part of format version {found}; this Whorl reads version {PART_VERSION}")]
    Version {
        /// The file.
        path: PathBuf,
        /// Its version.
        found: u32,
    },
    /// The file is shorter than its header says (a write that did not finish).
    #[error("the part {path} is truncated: {size} bytes where its header promises {expected}")]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Its size.
        size: u64,
        /// The size its header gives.
        expected: u64,
    },
    /// The checksum or a record is wrong.
    #[error("the part {path} is corrupt: {what}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
}

/// The header of a part file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PartHeader {
    /// The hash of the plan the part was built for.
    pub plan_hash: [u8; 16],
    /// The tiles it holds (indices into the plan's tiles, end exclusive).
    pub tiles: (u32, u32),
    /// Whether it holds a `density` grid.
    pub fog: bool,
    /// Whether real values are stored as halves.
    pub half: bool,
    /// Bytes of tile records.
    pub payload_len: u64,
}

impl PartHeader {
    /// The tile range.
    pub fn range(&self) -> Range<usize> {
        self.tiles.0 as usize..self.tiles.1 as usize
    }

    fn grid_count(&self) -> usize {
        if self.fog { 4 } else { 3 }
    }

    fn to_bytes(self) -> [u8; PART_HEADER_LEN as usize] {
        let mut b = [0u8; PART_HEADER_LEN as usize];
        b[0..8].copy_from_slice(&PART_MAGIC);
        b[8..12].copy_from_slice(&PART_VERSION.to_le_bytes());
        b[12..16].copy_from_slice(&(PART_HEADER_LEN as u32).to_le_bytes());
        b[16..32].copy_from_slice(&self.plan_hash);
        b[32..36].copy_from_slice(&self.tiles.0.to_le_bytes());
        b[36..40].copy_from_slice(&self.tiles.1.to_le_bytes());
        b[40..44].copy_from_slice(&(self.grid_count() as u32).to_le_bytes());
        let flags = if self.fog { FLAG_FOG } else { 0 } | if self.half { FLAG_HALF } else { 0 };
        b[44..48].copy_from_slice(&flags.to_le_bytes());
        b[48..56].copy_from_slice(&self.payload_len.to_le_bytes());
        b
    }
}

/// What a tile record says besides its grids.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TileMeta {
    /// The tile's index in the plan.
    pub index: u32,
    /// Active voxels of the tile's surface grid.
    pub active_voxels: u64,
    /// Leaves of the tile's surface grid.
    pub leaf_count: u64,
    /// Leaves the tile sampled (own and halo).
    pub sampled_leaves: u64,
    /// Seconds sampling, in the narrow band, and encoding.
    pub seconds: [f64; 3],
    /// The builder's statistics (the sampler's counters), as opaque words.
    pub stats: Vec<u64>,
}

/// Writes a part file: [`PartWriter::create`], one [`PartWriter::add_tile`] per tile of the
/// range in order, then [`PartWriter::finish`]. The caller writes it under a temporary name
/// and renames it when finished.
pub struct PartWriter {
    w: BufWriter<File>,
    header: PartHeader,
    crc: crc32fast::Hasher,
    flags: u32,
    next: u32,
}

impl PartWriter {
    /// A new part file at `path` (which must not exist) for the tiles `tiles` of the plan
    /// whose hash is `plan_hash`, written with `opts` (half, compression); with `fog`, a
    /// `density` grid too.
    pub fn create(
        path: &Path,
        plan_hash: [u8; 16],
        tiles: Range<u32>,
        fog: bool,
        opts: &WriteOptions,
    ) -> io::Result<PartWriter> {
        let f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(path)?;
        let header = PartHeader {
            plan_hash,
            tiles: (tiles.start, tiles.end),
            fog,
            half: opts.half,
            payload_len: 0,
        };
        let mut w = BufWriter::new(f);
        // The payload length is patched in by `finish`: an unfinished part reads as truncated.
        w.write_all(&header.to_bytes())?;
        Ok(PartWriter {
            w,
            header,
            crc: crc32fast::Hasher::new(),
            flags: opts.compression.flags(),
            next: tiles.start,
        })
    }

    fn put(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.w.write_all(bytes)?;
        self.crc.update(bytes);
        self.header.payload_len += bytes.len() as u64;
        Ok(())
    }

    /// Appends the record of the next tile: its level set's own internal-16³ nodes (as
    /// [`TiledWriter::add`] takes them) and `meta` (whose index must be the next tile's, and
    /// whose counts are taken from the level set).
    pub fn add_tile(&mut self, meta: &TileMeta, ls: &LevelSet) -> io::Result<()> {
        if meta.index != self.next || meta.index >= self.header.tiles.1 {
            return Err(io::Error::other(format!(
                "tile {} added to a part expecting tile {} (of {}..{})",
                meta.index, self.next, self.header.tiles.0, self.header.tiles.1
            )));
        }
        if meta.stats.len() > MAX_STATS_WORDS {
            return Err(io::Error::other("too many statistics words for a tile"));
        }
        let t = std::time::Instant::now();
        let half = self.header.half;
        let flags = self.flags;
        let mut grids = vec![
            encode_grid(ls.surface(), flags, half)?,
            encode_grid(ls.color(), flags, half)?,
            encode_grid(ls.part(), flags, false)?,
        ];
        if self.header.fog {
            grids.push(encode_grid(
                &density_from_level_set(ls.surface()),
                flags,
                half,
            )?);
        }
        let encode_seconds = t.elapsed().as_secs_f64();
        let mut rec = Vec::with_capacity(128 + 8 * meta.stats.len());
        rec.extend_from_slice(&meta.index.to_le_bytes());
        rec.extend_from_slice(&ls.surface().active_voxel_count().to_le_bytes());
        rec.extend_from_slice(&(ls.surface().leaf_count() as u64).to_le_bytes());
        rec.extend_from_slice(&meta.sampled_leaves.to_le_bytes());
        for s in [meta.seconds[0], meta.seconds[1], encode_seconds] {
            rec.extend_from_slice(&s.to_le_bytes());
        }
        rec.extend_from_slice(&(meta.stats.len() as u32).to_le_bytes());
        for w in &meta.stats {
            rec.extend_from_slice(&w.to_le_bytes());
        }
        self.put(&rec)?;
        for EncodedGrid {
            nodes,
            buffers: buf,
            bbox,
            active,
        } in grids
        {
            let mut head = Vec::with_capacity(64);
            head.extend_from_slice(&(nodes.len() as u32).to_le_bytes());
            self.put(&head)?;
            for (o, bytes) in &nodes {
                let mut h = Vec::with_capacity(16);
                for c in o.to_array() {
                    h.extend_from_slice(&c.to_le_bytes());
                }
                h.extend_from_slice(&(bytes.len() as u32).to_le_bytes());
                self.put(&h)?;
                self.put(bytes)?;
            }
            let mut tail = Vec::with_capacity(48);
            tail.push(u8::from(bbox.is_some()));
            let (lo, hi) = bbox.unwrap_or((IVec3::ZERO, IVec3::ZERO));
            for c in lo.to_array().into_iter().chain(hi.to_array()) {
                tail.extend_from_slice(&c.to_le_bytes());
            }
            tail.extend_from_slice(&active.to_le_bytes());
            tail.extend_from_slice(&(buf.len() as u64).to_le_bytes());
            self.put(&tail)?;
            self.put(&buf)?;
        }
        self.next += 1;
        Ok(())
    }

    /// Writes the trailer, patches the header and syncs the file; an error unless every
    /// tile of the range was added.
    pub fn finish(mut self) -> io::Result<PartHeader> {
        if self.next != self.header.tiles.1 {
            return Err(io::Error::other(format!(
                "the part ends at tile {} but its range is {}..{}",
                self.next, self.header.tiles.0, self.header.tiles.1
            )));
        }
        let head = self.header.to_bytes();
        let mut crc = crc32fast::Hasher::new();
        crc.update(&head);
        crc.combine(&self.crc);
        let mut trailer = [0u8; PART_TRAILER_LEN as usize];
        trailer[0..4].copy_from_slice(&crc.finalize().to_le_bytes());
        trailer[8..16].copy_from_slice(&PART_END);
        self.w.write_all(&trailer)?;
        self.w.seek(SeekFrom::Start(0))?;
        self.w.write_all(&head)?;
        self.w.flush()?;
        let f = self.w.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        Ok(self.header)
    }
}

/// One grid of a tile, encoded for a part.
struct EncodedGrid {
    nodes: Vec<(IVec3, Vec<u8>)>,
    buffers: Vec<u8>,
    bbox: Option<(IVec3, IVec3)>,
    active: u64,
}

fn encode_grid<T: VdbValue>(g: &Grid<T>, flags: u32, half: bool) -> io::Result<EncodedGrid> {
    let mut nodes = Vec::new();
    let mut buffers = Vec::new();
    encode_nodes(g, flags, half, &mut nodes, &mut buffers)?;
    Ok(EncodedGrid {
        nodes,
        buffers,
        bbox: g.active_bbox(),
        active: g.active_voxel_count(),
    })
}

/// A part file whose header, size and checksum were checked.
#[derive(Clone, Debug)]
pub struct PartFile {
    path: PathBuf,
    header: PartHeader,
}

impl PartFile {
    /// Checks the part at `path`: its magic, version, header, size, trailer and checksum
    /// (one pass over the file).
    pub fn open(path: &Path) -> Result<PartFile, PartError> {
        let io_err = |source| PartError::Io {
            path: path.to_path_buf(),
            source,
        };
        let corrupt = |what: String| PartError::Corrupt {
            path: path.to_path_buf(),
            what,
        };
        let mut f = File::open(path).map_err(io_err)?;
        let size = f.metadata().map_err(io_err)?.len();
        let mut head = [0u8; PART_HEADER_LEN as usize];
        let got = read_up_to(&mut f, &mut head).map_err(io_err)?;
        if got < 8 || head[0..8] != PART_MAGIC {
            return Err(PartError::NotAPart {
                path: path.to_path_buf(),
            });
        }
        if got < 12 {
            return Err(PartError::Truncated {
                path: path.to_path_buf(),
                size,
                expected: PART_HEADER_LEN + PART_TRAILER_LEN,
            });
        }
        let u32_at = |i: usize| u32::from_le_bytes(head[i..i + 4].try_into().expect("4 bytes"));
        let version = u32_at(8);
        if version != PART_VERSION {
            return Err(PartError::Version {
                path: path.to_path_buf(),
                found: version,
            });
        }
        if (got as u64) < PART_HEADER_LEN {
            return Err(PartError::Truncated {
                path: path.to_path_buf(),
                size,
                expected: PART_HEADER_LEN + PART_TRAILER_LEN,
            });
        }
        if u64::from(u32_at(12)) != PART_HEADER_LEN {
            return Err(corrupt(format!(
                "its header length is {}, not {PART_HEADER_LEN}",
                u32_at(12)
            )));
        }
        let flags = u32_at(44);
        let grids = u32_at(40);
        let fog = flags & FLAG_FOG != 0;
        if flags & !(FLAG_FOG | FLAG_HALF) != 0 || grids != if fog { 4 } else { 3 } {
            return Err(corrupt(format!(
                "unknown flags {flags:#x} or grid count {grids}"
            )));
        }
        let mut hash = [0u8; 16];
        hash.copy_from_slice(&head[16..32]);
        let header = PartHeader {
            plan_hash: hash,
            tiles: (u32_at(32), u32_at(36)),
            fog,
            half: flags & FLAG_HALF != 0,
            payload_len: u64::from_le_bytes(head[48..56].try_into().expect("8 bytes")),
        };
        if header.tiles.0 >= header.tiles.1 {
            return Err(corrupt(format!(
                "its tile range {}..{} is empty",
                header.tiles.0, header.tiles.1
            )));
        }
        let expected = PART_HEADER_LEN
            .saturating_add(header.payload_len)
            .saturating_add(PART_TRAILER_LEN);
        if size < expected || header.payload_len == 0 {
            return Err(PartError::Truncated {
                path: path.to_path_buf(),
                size,
                expected: expected.max(size + 1),
            });
        }
        if size > expected {
            return Err(corrupt(format!(
                "{} bytes after the end its header gives",
                size - expected
            )));
        }
        let mut crc = crc32fast::Hasher::new();
        crc.update(&head);
        let mut r = BufReader::with_capacity(1 << 20, (&mut f).take(header.payload_len));
        let mut buf = vec![0u8; 1 << 20];
        loop {
            let n = r.read(&mut buf).map_err(io_err)?;
            if n == 0 {
                break;
            }
            crc.update(&buf[..n]);
        }
        let mut trailer = [0u8; PART_TRAILER_LEN as usize];
        f.read_exact(&mut trailer).map_err(io_err)?;
        if trailer[8..16] != PART_END {
            return Err(corrupt("its trailer has no end mark".into()));
        }
        let stored = u32::from_le_bytes(trailer[0..4].try_into().expect("4 bytes"));
        let computed = crc.finalize();
        if stored != computed {
            return Err(corrupt(format!(
                "its checksum is {stored:08x} but its bytes give {computed:08x}"
            )));
        }
        Ok(PartFile {
            path: path.to_path_buf(),
            header,
        })
    }

    /// The checked header.
    pub fn header(&self) -> &PartHeader {
        &self.header
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Reads as much of `buf` as the file has.
fn read_up_to(f: &mut File, buf: &mut [u8]) -> io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match f.read(&mut buf[n..])? {
            0 => break,
            k => n += k,
        }
    }
    Ok(n)
}

/// A reader of a part's payload that refuses to read past its end.
struct Payload<'a> {
    r: BufReader<io::Take<File>>,
    left: u64,
    path: &'a Path,
}

impl Payload<'_> {
    fn corrupt(&self, what: impl Into<String>) -> PartError {
        PartError::Corrupt {
            path: self.path.to_path_buf(),
            what: what.into(),
        }
    }

    fn need(&self, n: u64, what: &str) -> Result<(), PartError> {
        if n > self.left {
            return Err(self.corrupt(format!(
                "{what} of {n} bytes runs past the end of the records ({} bytes left)",
                self.left
            )));
        }
        Ok(())
    }

    fn bytes(&mut self, n: u64, what: &str) -> Result<Vec<u8>, PartError> {
        self.need(n, what)?;
        let mut v = vec![0u8; n as usize];
        self.r.read_exact(&mut v).map_err(|source| PartError::Io {
            path: self.path.to_path_buf(),
            source,
        })?;
        self.left -= n;
        Ok(v)
    }

    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], PartError> {
        let v = self.bytes(N as u64, what)?;
        Ok(v.try_into().expect("N bytes"))
    }

    fn u32(&mut self, what: &str) -> Result<u32, PartError> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }

    fn u64(&mut self, what: &str) -> Result<u64, PartError> {
        Ok(u64::from_le_bytes(self.array(what)?))
    }

    fn i32(&mut self, what: &str) -> Result<i32, PartError> {
        Ok(i32::from_le_bytes(self.array(what)?))
    }

    fn copy_to(&mut self, n: u64, sink: &mut impl Write, what: &str) -> Result<(), PartError> {
        self.need(n, what)?;
        let copied =
            io::copy(&mut (&mut self.r).take(n), sink).map_err(|source| PartError::Io {
                path: self.path.to_path_buf(),
                source,
            })?;
        if copied != n {
            return Err(self.corrupt(format!("{what} ends early")));
        }
        self.left -= n;
        Ok(())
    }
}

/// One grid of the file being assembled.
struct Gathered {
    node16: Vec<(IVec3, Vec<u8>)>,
    spill: BufWriter<File>,
    bbox: Option<(IVec3, IVec3)>,
    active_voxels: u64,
}

/// Gathers the records of checked parts, in file order, and writes the `.vdb` file with
/// [`Assembler::finish`]: byte for byte what [`TiledWriter`] writes for the same tiles.
/// The leaf buffers go to one spill file per grid next to the output (removed at the end,
/// or when the assembler is dropped); only the topology stays in memory.
pub struct Assembler {
    path: PathBuf,
    fog: bool,
    opts: WriteOptions,
    spill_paths: Vec<PathBuf>,
    grids: Vec<Gathered>,
    leaves: usize,
    next_tile: u32,
}

impl Assembler {
    /// An assembler of `path` with the parts' options (the half floats and the fog must be
    /// theirs).
    pub fn new(path: &Path, vdb: &super::VdbOptions) -> io::Result<Assembler> {
        let (fog, opts) = (vdb.fog, &vdb.write);
        let dir = crate::io::temporary_folder(path);
        let name = path.file_name().ok_or_else(|| {
            io::Error::new(
                io::ErrorKind::InvalidInput,
                "the output path has no file name",
            )
        })?;
        let mut a = Assembler {
            path: path.to_path_buf(),
            fog,
            opts: opts.clone(),
            spill_paths: Vec::new(),
            grids: Vec::new(),
            leaves: 0,
            next_tile: 0,
        };
        for (grid, _) in &GRIDS[..if fog { 4 } else { 3 }] {
            let (p, f) = super::level_set::spill_file(&dir, name, grid)?;
            a.spill_paths.push(p);
            a.grids.push(Gathered {
                node16: Vec::new(),
                spill: BufWriter::with_capacity(1 << 20, f),
                bbox: None,
                active_voxels: 0,
            });
        }
        Ok(a)
    }

    /// Adds every tile record of `part`, which must hold the tiles that follow the ones
    /// added before and have this assembler's options; returns the records' metadata.
    pub fn add(&mut self, part: &PartFile) -> Result<Vec<TileMeta>, PartError> {
        let h = part.header;
        let path = part.path.as_path();
        let io_err = |source| PartError::Io {
            path: path.to_path_buf(),
            source,
        };
        if h.fog != self.fog || h.half != self.opts.half {
            return Err(PartError::Corrupt {
                path: path.to_path_buf(),
                what: format!(
                    "built with fog {} and half {}, the plan has fog {} and half {}",
                    h.fog, h.half, self.fog, self.opts.half
                ),
            });
        }
        if h.tiles.0 != self.next_tile {
            return Err(PartError::Corrupt {
                path: path.to_path_buf(),
                what: format!(
                    "it starts at tile {} where tile {} comes next",
                    h.tiles.0, self.next_tile
                ),
            });
        }
        let mut f = File::open(path).map_err(io_err)?;
        f.seek(SeekFrom::Start(PART_HEADER_LEN)).map_err(io_err)?;
        let mut p = Payload {
            r: BufReader::with_capacity(1 << 20, f.take(h.payload_len)),
            left: h.payload_len,
            path,
        };
        let mut metas = Vec::new();
        for want in h.tiles.0..h.tiles.1 {
            let index = p.u32("a tile index")?;
            if index != want {
                return Err(p.corrupt(format!("record of tile {index} where tile {want} belongs")));
            }
            let mut meta = TileMeta {
                index,
                active_voxels: p.u64("a voxel count")?,
                leaf_count: p.u64("a leaf count")?,
                sampled_leaves: p.u64("a leaf count")?,
                ..Default::default()
            };
            for s in &mut meta.seconds {
                *s = f64::from_bits(p.u64("a time")?);
            }
            let words = p.u32("a statistics count")? as usize;
            if words > MAX_STATS_WORDS {
                return Err(p.corrupt(format!(
                    "{words} statistics words (at most {MAX_STATS_WORDS})"
                )));
            }
            p.need(words as u64 * 8, "the statistics")?;
            for _ in 0..words {
                meta.stats.push(p.u64("a statistics word")?);
            }
            for g in &mut self.grids {
                let nodes = p.u32("a node count")? as u64;
                p.need(nodes * 16, "the internal nodes")?;
                for _ in 0..nodes {
                    let o = IVec3::new(
                        p.i32("an origin")?,
                        p.i32("an origin")?,
                        p.i32("an origin")?,
                    );
                    if o.to_array().iter().any(|c| c.rem_euclid(128) != 0) {
                        return Err(p.corrupt(format!(
                            "internal node origin {o} is not a multiple of 128"
                        )));
                    }
                    if let Some((last, _)) = g.node16.last() {
                        let key = |v: IVec3| {
                            (
                                crate::grid::internal32_origin(v).to_array(),
                                crate::grid::internal32_offset(v),
                            )
                        };
                        if key(*last) >= key(o) {
                            return Err(p.corrupt(format!(
                                "internal node {o} does not follow {last} in file order"
                            )));
                        }
                    }
                    let len = p.u32("a node length")? as u64;
                    let bytes = p.bytes(len, "an internal node")?;
                    g.node16.push((o, bytes));
                }
                let has_bbox = p.array::<1>("a box flag")?[0];
                let mut c = [0i32; 6];
                for x in &mut c {
                    *x = p.i32("a box corner")?;
                }
                let bbox = match has_bbox {
                    0 => None,
                    1 => Some((IVec3::new(c[0], c[1], c[2]), IVec3::new(c[3], c[4], c[5]))),
                    _ => return Err(p.corrupt(format!("box flag {has_bbox}"))),
                };
                g.bbox = match (g.bbox, bbox) {
                    (Some(a), Some(b)) => Some((a.0.min(b.0), a.1.max(b.1))),
                    (a, None) => a,
                    (None, b) => b,
                };
                g.active_voxels = g.active_voxels.saturating_add(p.u64("a voxel count")?);
                let len = p.u64("a buffer length")?;
                p.copy_to(len, &mut g.spill, "the leaf buffers")
                    .map_err(|e| match e {
                        PartError::Io { source, .. } => PartError::Io {
                            path: self.path.clone(),
                            source,
                        },
                        e => e,
                    })?;
            }
            self.leaves += meta.leaf_count as usize;
            metas.push(meta);
        }
        if p.left != 0 {
            return Err(p.corrupt(format!("{} bytes after the last tile record", p.left)));
        }
        self.next_tile = h.tiles.1;
        Ok(metas)
    }

    /// The tiles added so far (`0..n`).
    pub fn tiles(&self) -> usize {
        self.next_tile as usize
    }

    /// Bytes of topology held in memory.
    pub fn topology_bytes(&self) -> usize {
        self.grids
            .iter()
            .flat_map(|g| &g.node16)
            .map(|(_, b)| b.len() + 24)
            .sum()
    }

    /// Writes the file (atomically): `coarse` is the level set above the internal-16³
    /// level, as for [`TiledWriter::finish`].
    pub fn finish(mut self, coarse: LevelSet) -> Result<(), VdbError> {
        let mut spilled = Vec::new();
        for (k, g) in std::mem::take(&mut self.grids).into_iter().enumerate() {
            let f = g
                .spill
                .into_inner()
                .map_err(|e| VdbError::from(e.into_error()))?;
            spilled.push(Spilled::from_encoded(
                g.node16,
                f,
                g.bbox,
                g.active_voxels,
                &self.opts,
                GRIDS[k].1,
            ));
        }
        let writer = TiledWriter::from_spilled(
            &self.path,
            self.fog,
            &self.opts,
            std::mem::take(&mut self.spill_paths),
            spilled,
            self.leaves,
        );
        writer.finish(coarse)
    }
}

impl Drop for Assembler {
    fn drop(&mut self) {
        for p in &self.spill_paths {
            let _ = std::fs::remove_file(p);
        }
    }
}
