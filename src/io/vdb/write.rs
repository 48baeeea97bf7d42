//! The streaming writer: header, then per grid its descriptor (offsets patched once known),
//! compression flags, metadata, transform, topology and leaf buffers.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::io::{self, Seek, SeekFrom, Write};
use std::path::Path;

use super::meta::{MetaValue, write_meta_map, write_string};
use super::value::VdbValue;
use super::values::{EncodeBuffers, write_mask, write_values};
use super::{
    CREATOR, FILE_VERSION, GridDataRef, VdbError, VdbGrid, VdbGridRef, WriteOptions,
    compression_to_string,
};
use glam::IVec3;

use crate::grid::{Grid, LEAF_SIZE};
use crate::progress::{NoProgress, Progress};

/// The library version written in the header: the OpenVDB release whose format Whorl
/// follows (readers use it only for messages).
const LIBRARY_VERSION: (u32, u32) = (10, 0);
/// OpenVDB's magic number.
pub(crate) const MAGIC: i64 = 0x5644_4220;
/// Byte offset of the UUID in the header.
const UUID_OFFSET: u64 = 8 + 4 + 4 + 4 + 1;
/// Metadata the writer computes; entries of these names given by the caller are replaced.
const COMPUTED: [&str; 9] = [
    "class",
    "name",
    "file_bbox_min",
    "file_bbox_max",
    "file_voxel_count",
    "file_mem_bytes",
    "file_compression",
    "is_saved_as_half_float",
    "file_delayed_load",
];

/// Writes `grids` to `path` atomically (a temporary file in the same folder, renamed into
/// place; on error `path` is left as it was).
pub fn write(path: &Path, grids: &[VdbGrid], opts: &WriteOptions) -> Result<(), VdbError> {
    let refs: Vec<VdbGridRef<'_>> = grids.iter().map(VdbGrid::as_ref).collect();
    write_refs(path, &refs, opts)
}

/// [`write()`] for borrowed grids.
pub fn write_refs(
    path: &Path,
    grids: &[VdbGridRef<'_>],
    opts: &WriteOptions,
) -> Result<(), VdbError> {
    write_refs_with(path, grids, opts, &NoProgress)
}

/// [`write_refs`], reporting the stage `"write"` (a unit per leaf of every grid) to
/// `progress`.
pub fn write_refs_with(
    path: &Path,
    grids: &[VdbGridRef<'_>],
    opts: &WriteOptions,
    progress: &dyn Progress,
) -> Result<(), VdbError> {
    validate(grids)?;
    crate::io::write_atomic(path, |w| write_parts(w, grids, opts, None, progress))?;
    Ok(())
}

/// The bytes of a `.vdb` file holding `grids`.
pub fn write_bytes(grids: &[VdbGridRef<'_>], opts: &WriteOptions) -> Result<Vec<u8>, VdbError> {
    let mut c = io::Cursor::new(Vec::new());
    write_to(&mut c, grids, opts)?;
    Ok(c.into_inner())
}

/// Writes a `.vdb` file to any seekable sink, starting at its current position.
pub fn write_to<W: Write + Seek>(
    w: &mut W,
    grids: &[VdbGridRef<'_>],
    opts: &WriteOptions,
) -> Result<(), VdbError> {
    validate(grids)?;
    write_unchecked(w, grids, opts)?;
    Ok(())
}

/// Checks what a writer cannot write.
fn validate(grids: &[VdbGridRef<'_>]) -> Result<(), VdbError> {
    for g in grids {
        g.transform.validate().map_err(|e| VdbError::InvalidGrid {
            grid: g.name.to_string(),
            what: e.to_string(),
        })?;
        if u32::try_from(g.name.len()).is_err() {
            return Err(VdbError::InvalidGrid {
                grid: g.name.chars().take(40).collect(),
                what: "the name is longer than 4 GiB".into(),
            });
        }
    }
    if i32::try_from(grids.len()).is_err() {
        return Err(VdbError::InvalidGrid {
            grid: String::new(),
            what: "more than 2³¹ grids".into(),
        });
    }
    Ok(())
}

/// A sink that counts the bytes written and hashes them (for the content-derived UUID).
struct Out<'w, W: Write + Seek> {
    w: &'w mut W,
    /// Bytes written since the start of the file.
    pos: u64,
    /// Position of the sink at the start of the file.
    base: u64,
    hash: [u64; 2],
}

impl<W: Write + Seek> Write for Out<'_, W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.w.write(buf)?;
        self.absorb(&buf[..n]);
        Ok(n)
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.w.write_all(buf)?;
        self.absorb(buf);
        Ok(())
    }

    fn flush(&mut self) -> io::Result<()> {
        self.w.flush()
    }
}

impl<W: Write + Seek> Out<'_, W> {
    /// FNV-1a, two lanes with different offsets: stable across platforms and releases.
    fn absorb(&mut self, buf: &[u8]) {
        const PRIME: u64 = 0x0000_0100_0000_01b3;
        let [mut a, mut b] = self.hash;
        for &x in buf {
            a = (a ^ u64::from(x)).wrapping_mul(PRIME);
            b = (b ^ u64::from(x ^ 0x5c)).wrapping_mul(PRIME);
        }
        self.hash = [a, b];
        self.pos += buf.len() as u64;
    }

    /// Overwrites bytes at file offset `at` (not hashed), then returns to the end.
    fn patch(&mut self, at: u64, bytes: &[u8]) -> io::Result<()> {
        self.w.seek(SeekFrom::Start(self.base + at))?;
        self.w.write_all(bytes)?;
        self.w.seek(SeekFrom::Start(self.base + self.pos))?;
        Ok(())
    }
}

/// The whole file, grids already validated.
fn write_unchecked<W: Write + Seek>(
    w: &mut W,
    grids: &[VdbGridRef<'_>],
    opts: &WriteOptions,
) -> io::Result<()> {
    write_parts(w, grids, opts, None, &NoProgress)
}

/// The whole file, grids already validated; with `spilled` (one per grid), each grid's
/// internal-16³ nodes and leaf buffers come from it (see [`Spilled`]).
fn write_parts<W: Write + Seek>(
    w: &mut W,
    grids: &[VdbGridRef<'_>],
    opts: &WriteOptions,
    mut spilled: Option<&mut [Spilled]>,
    progress: &dyn Progress,
) -> io::Result<()> {
    // Spilled grids' buffers are copied, not encoded: only whole grids are counted.
    let leaves: usize = match spilled {
        Some(_) => 0,
        None => grids
            .iter()
            .map(|g| match g.data {
                GridDataRef::Float(t) => t.leaf_count(),
                GridDataRef::Vec3(t) => t.leaf_count(),
                GridDataRef::Int(t) => t.leaf_count(),
            })
            .sum(),
    };
    progress.start("write", leaves as u64);
    let base = w.stream_position()?;
    let mut out = Out {
        w,
        pos: 0,
        base,
        hash: [0xcbf2_9ce4_8422_2325, 0x8422_2325_cbf2_9ce4],
    };
    let o = &mut out;
    o.write_all(&MAGIC.to_le_bytes())?;
    o.write_all(&FILE_VERSION.to_le_bytes())?;
    o.write_all(&LIBRARY_VERSION.0.to_le_bytes())?;
    o.write_all(&LIBRARY_VERSION.1.to_le_bytes())?;
    o.write_all(&[1])?; // has grid offsets
    o.write_all(&[b'0'; 36])?; // UUID, patched at the end
    let file_meta: Vec<(&str, &MetaValue)> =
        sorted_unique(opts.metadata.iter().map(|(k, v)| (k.as_str(), v)));
    write_meta_map(o, &file_meta)?;
    o.write_all(&(grids.len() as i32).to_le_bytes())?;
    let names = unique_names(grids);
    let mut buf = EncodeBuffers::default();
    for (k, (g, unique)) in grids.iter().zip(&names).enumerate() {
        let sp = spilled.as_deref_mut().map(|s| &mut s[k]);
        match g.data {
            GridDataRef::Float(t) => write_grid(o, g, unique, t, opts, &mut buf, sp, progress)?,
            GridDataRef::Vec3(t) => write_grid(o, g, unique, t, opts, &mut buf, sp, progress)?,
            GridDataRef::Int(t) => write_grid(o, g, unique, t, opts, &mut buf, sp, progress)?,
        }
    }
    let uuid = uuid_string(out.hash);
    out.patch(UUID_OFFSET, uuid.as_bytes())?;
    out.flush()?;
    progress.finish();
    Ok(())
}

/// OpenVDB's unique names: a name used more than once, or empty, gets `\x1e<n>`.
fn unique_names(grids: &[VdbGridRef<'_>]) -> Vec<String> {
    let mut count: HashMap<&str, usize> = HashMap::new();
    for g in grids {
        *count.entry(g.name).or_default() += 1;
    }
    let mut used: HashSet<String> = HashSet::new();
    grids
        .iter()
        .map(|g| {
            let mut name = if g.name.is_empty() || count[g.name] > 1 {
                format!("{}\x1e0", g.name)
            } else {
                g.name.to_string()
            };
            let mut n = 1;
            while used.contains(&name) {
                name = format!("{}\x1e{n}", g.name);
                n += 1;
            }
            used.insert(name.clone());
            name
        })
        .collect()
}

/// A version-4-shaped UUID from the content hash.
fn uuid_string(h: [u64; 2]) -> String {
    let mut bytes = [0u8; 16];
    bytes[..8].copy_from_slice(&h[0].to_be_bytes());
    bytes[8..].copy_from_slice(&h[1].to_be_bytes());
    bytes[6] = (bytes[6] & 0x0f) | 0x40;
    bytes[8] = (bytes[8] & 0x3f) | 0x80;
    let hex: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
    format!(
        "{}-{}-{}-{}-{}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}

/// Entries sorted by name, the last of equal names kept (as OpenVDB's `std::map`).
fn sorted_unique<'a>(
    entries: impl Iterator<Item = (&'a str, &'a MetaValue)>,
) -> Vec<(&'a str, &'a MetaValue)> {
    let map: BTreeMap<&str, &MetaValue> = entries.collect();
    map.into_iter().collect()
}

/// One grid: descriptor, then its data.
#[allow(clippy::too_many_arguments)]
fn write_grid<W: Write + Seek, T: VdbValue>(
    o: &mut Out<'_, W>,
    g: &VdbGridRef<'_>,
    unique_name: &str,
    grid: &Grid<T>,
    opts: &WriteOptions,
    buf: &mut EncodeBuffers,
    spilled: Option<&mut Spilled>,
    progress: &dyn Progress,
) -> io::Result<()> {
    let half = opts.half && T::IS_REAL;
    let flags = opts.compression.flags();
    write_string(o, unique_name.as_bytes())?;
    let mut type_name = format!("Tree_{}_5_4_3", T::VDB_TYPE_NAME);
    if half {
        type_name.push_str("_HalfFloat");
    }
    write_string(o, type_name.as_bytes())?;
    write_string(o, b"")?; // instance parent
    let offsets_at = o.pos;
    o.write_all(&[0u8; 24])?;
    let grid_pos = o.pos;
    o.write_all(&flags.to_le_bytes())?;
    write_grid_meta(o, g, grid, flags, half, spilled.as_deref())?;
    g.transform.write(o)?;
    write_topology(
        o,
        grid,
        flags,
        half,
        buf,
        spilled.as_deref().map(|s| &s.node16[..]),
    )?;
    let block_pos = o.pos;
    match spilled {
        Some(s) => {
            s.buffers.seek(SeekFrom::Start(0))?;
            io::copy(&mut s.buffers, o)?;
        }
        None => write_buffers(o, grid, flags, half, buf, progress)?,
    }
    let end_pos = o.pos;
    let mut offsets = [0u8; 24];
    offsets[..8].copy_from_slice(&(grid_pos as i64).to_le_bytes());
    offsets[8..16].copy_from_slice(&(block_pos as i64).to_le_bytes());
    offsets[16..].copy_from_slice(&(end_pos as i64).to_le_bytes());
    o.patch(offsets_at, &offsets)
}

/// The grid's metadata: the caller's entries, the defaults and the computed statistics.
fn write_grid_meta<W: Write + Seek, T: VdbValue>(
    o: &mut Out<'_, W>,
    g: &VdbGridRef<'_>,
    grid: &Grid<T>,
    flags: u32,
    half: bool,
    spilled: Option<&Spilled>,
) -> io::Result<()> {
    let mut bbox = grid.active_bbox();
    let mut count = grid.active_voxel_count();
    if let Some(s) = spilled {
        bbox = union_bbox(bbox, s.bbox);
        count += s.active_voxels;
    }
    let (lo, hi) = bbox
        .map(|(a, b)| (a.to_array(), b.to_array()))
        .unwrap_or(([i32::MAX; 3], [i32::MIN; 3]));
    let computed = [
        ("class", MetaValue::String(g.class.as_str().into())),
        ("name", MetaValue::String(g.name.into())),
        ("file_bbox_min", MetaValue::Vec3i(lo)),
        ("file_bbox_max", MetaValue::Vec3i(hi)),
        (
            "file_voxel_count",
            MetaValue::Int64(i64::try_from(count).unwrap_or(i64::MAX)),
        ),
        (
            "file_compression",
            MetaValue::String(compression_to_string(flags)),
        ),
        ("is_saved_as_half_float", MetaValue::Bool(half)),
    ];
    let mut defaults = vec![
        ("creator", MetaValue::String(CREATOR.into())),
        ("is_local_space", MetaValue::Bool(false)),
    ];
    if T::VDB_TYPE_NAME == "vec3s" {
        defaults.push(("vector_type", MetaValue::String("invariant".into())));
    }
    let user = g
        .metadata
        .iter()
        .filter(|(k, _)| !COMPUTED.contains(&k.as_str()))
        .map(|(k, v)| (k.as_str(), v));
    let given: HashSet<&str> = g.metadata.iter().map(|(k, _)| k.as_str()).collect();
    let defaults = defaults
        .iter()
        .filter(|(k, _)| !given.contains(k))
        .map(|(k, v)| (*k, v));
    let entries = sorted_unique(
        defaults
            .chain(user)
            .chain(computed.iter().map(|(k, v)| (*k, v))),
    );
    write_meta_map(o, &entries)
}

/// The background (halved if stored as half), the root tiles and the root children with
/// their internal nodes and leaf masks.
fn write_topology<W: Write, T: VdbValue>(
    o: &mut W,
    grid: &Grid<T>,
    flags: u32,
    half: bool,
    buf: &mut EncodeBuffers,
    node16: Option<&[(IVec3, Vec<u8>)]>,
) -> io::Result<()> {
    let q = |v: T| if half { v.truncate_half() } else { v };
    let mut next16 = 0usize;
    let bg = grid.background();
    let mut b = Vec::with_capacity(64);
    o.write_all(&1i32.to_le_bytes())?; // buffer count
    q(bg).put(&mut b);
    o.write_all(&b)?;
    let tiles = grid.root_tiles();
    let children = grid.root_children();
    o.write_all(&(tiles.len() as u32).to_le_bytes())?;
    o.write_all(&(children.len() as u32).to_le_bytes())?;
    for (origin, tile) in tiles {
        b.clear();
        for c in origin.to_array() {
            b.extend_from_slice(&c.to_le_bytes());
        }
        q(tile.value).put(&mut b);
        b.push(u8::from(tile.active));
        o.write_all(&b)?;
    }
    let mut slots: Vec<T> = Vec::new();
    for n32 in children {
        for c in n32.origin().to_array() {
            o.write_all(&c.to_le_bytes())?;
        }
        let child_mask = n32.child_mask();
        let value_mask = n32.value_mask();
        write_mask(o, &child_mask)?;
        write_mask(o, &value_mask)?;
        n32.slot_values(&mut slots);
        write_values(
            o,
            &slots,
            &value_mask,
            Some(&child_mask),
            bg,
            flags,
            half,
            buf,
        )?;
        for (_, n16) in n32.children() {
            match node16 {
                Some(stored) => {
                    let (origin, bytes) = stored.get(next16).ok_or_else(|| {
                        io::Error::other("tiled write: fewer stored internal nodes than nodes")
                    })?;
                    if *origin != n16.origin() {
                        return Err(io::Error::other(format!(
                            "tiled write: internal node {origin} stored where {} belongs",
                            n16.origin()
                        )));
                    }
                    o.write_all(bytes)?;
                    next16 += 1;
                }
                None => write_node16(o, &n16, bg, flags, half, buf, &mut slots)?,
            }
        }
    }
    if let Some(stored) = node16 {
        if next16 != stored.len() {
            return Err(io::Error::other(
                "tiled write: stored internal nodes missing from the topology",
            ));
        }
    }
    Ok(())
}

/// The topology of one internal-16³ node: masks, slot values and its leaves' value masks.
fn write_node16<W: Write, T: VdbValue>(
    o: &mut W,
    n16: &crate::grid::Internal16Ref<'_, T>,
    bg: T,
    flags: u32,
    half: bool,
    buf: &mut EncodeBuffers,
    slots: &mut Vec<T>,
) -> io::Result<()> {
    let child_mask = n16.child_mask();
    let value_mask = n16.value_mask();
    write_mask(o, child_mask)?;
    write_mask(o, &value_mask)?;
    n16.slot_values(slots);
    write_values(
        o,
        slots,
        &value_mask,
        Some(child_mask),
        bg,
        flags,
        half,
        buf,
    )?;
    for (_, leaf) in n16.children() {
        write_mask(o, leaf.value_mask())?;
    }
    Ok(())
}

/// The union of two optional inclusive boxes.
fn union_bbox(a: Option<(IVec3, IVec3)>, b: Option<(IVec3, IVec3)>) -> Option<(IVec3, IVec3)> {
    match (a, b) {
        (Some(a), Some(b)) => Some((a.0.min(b.0), a.1.max(b.1))),
        (a, None) => a,
        (None, b) => b,
    }
}

/// One grid of a tiled write, gathered part by part ([`Spilled::add`]): the topology of its
/// internal-16³ nodes and the encoded buffers of their leaves (in a spill file), in VDB file
/// order, with the active-voxel statistics of what was added. The file is then written by
/// [`write_spilled`] from a *skeleton* grid that holds the tiles above the internal-16³ level
/// and an empty internal-16³ node for each one added: the bytes are those [`write`] gives for
/// the whole grid.
pub(crate) struct Spilled {
    /// (origin, topology bytes) of each internal-16³ node, in file order.
    node16: Vec<(IVec3, Vec<u8>)>,
    /// The encoded leaf buffers, in file order.
    buffers: std::fs::File,
    /// Active bounding box of what was added.
    bbox: Option<(IVec3, IVec3)>,
    /// Active voxels of what was added.
    active_voxels: u64,
    flags: u32,
    half: bool,
}

impl Spilled {
    /// An empty part list spilling its leaf buffers to `buffers` (a new, empty file), to be
    /// written with `opts`; `is_real` as [`VdbValue::IS_REAL`] of the grid's value type.
    pub(crate) fn new(buffers: std::fs::File, opts: &WriteOptions, is_real: bool) -> Spilled {
        Spilled {
            node16: Vec::new(),
            buffers,
            bbox: None,
            active_voxels: 0,
            flags: opts.compression.flags(),
            half: opts.half && is_real,
        }
    }

    /// Adds every internal-16³ node of `part` (which must follow the nodes added before in
    /// file order and hold nothing above the internal-16³ level but its nodes' parents; its
    /// background is the whole grid's).
    pub(crate) fn add<T: VdbValue>(&mut self, part: &Grid<T>) -> io::Result<()> {
        let mut w = io::BufWriter::new(&mut self.buffers);
        encode_nodes(part, self.flags, self.half, &mut self.node16, &mut w)?;
        w.flush()?;
        drop(w);
        self.bbox = union_bbox(self.bbox, part.active_bbox());
        self.active_voxels += part.active_voxel_count();
        Ok(())
    }

    /// A part list already encoded (by [`encode_nodes`], e.g. read back from part files):
    /// `node16` in file order, their leaf buffers in `buffers` (read from its start), and
    /// the active bounding box and voxel count of what they hold.
    pub(crate) fn from_encoded(
        node16: Vec<(IVec3, Vec<u8>)>,
        buffers: std::fs::File,
        bbox: Option<(IVec3, IVec3)>,
        active_voxels: u64,
        opts: &WriteOptions,
        is_real: bool,
    ) -> Spilled {
        Spilled {
            node16,
            bbox,
            active_voxels,
            ..Spilled::new(buffers, opts, is_real)
        }
    }

    /// Origins of the internal-16³ nodes added, in file order.
    pub(crate) fn node16_origins(&self) -> impl Iterator<Item = IVec3> + '_ {
        self.node16.iter().map(|(o, _)| *o)
    }

    /// Bytes of topology held in memory.
    pub(crate) fn topology_bytes(&self) -> usize {
        self.node16.iter().map(|(_, b)| b.len() + 24).sum()
    }
}

/// Encodes every internal-16³ node of `part` as [`Spilled::add`] does: each node's topology
/// bytes (with its origin) onto `node16`, and its leaves' buffers to `buffers`, with the
/// flags (`WriteOptions::compression`) and `half` (for real-valued grids) of the file.
pub(crate) fn encode_nodes<T: VdbValue, W: Write>(
    part: &Grid<T>,
    flags: u32,
    half: bool,
    node16: &mut Vec<(IVec3, Vec<u8>)>,
    buffers: &mut W,
) -> io::Result<()> {
    let bg = part.background();
    let mut buf = EncodeBuffers::default();
    let mut slots = Vec::new();
    for n32 in part.root_children() {
        for (_, n16) in n32.children() {
            let mut bytes = Vec::new();
            write_node16(&mut bytes, &n16, bg, flags, half, &mut buf, &mut slots)?;
            node16.push((n16.origin(), bytes));
        }
    }
    write_buffers(buffers, part, flags, half, &mut buf, &NoProgress)
}

/// Writes `skeletons` (see [`Spilled`]) with their parts `spilled` (one per grid) to `path`,
/// atomically; the bytes are those of [`write_refs`] for the whole grids.
pub(crate) fn write_spilled(
    path: &Path,
    skeletons: &[VdbGridRef<'_>],
    spilled: &mut [Spilled],
    opts: &WriteOptions,
) -> Result<(), VdbError> {
    validate(skeletons)?;
    if spilled.len() != skeletons.len() {
        return Err(VdbError::InvalidGrid {
            grid: String::new(),
            what: "one spilled part list per grid is needed".into(),
        });
    }
    crate::io::write_atomic(path, |w| {
        write_parts(w, skeletons, opts, Some(spilled), &NoProgress)
    })?;
    Ok(())
}

/// Leaves encoded at once: the encodings of a chunk are made in parallel and written in
/// order (the bytes do not depend on the thread count); a chunk holds about 2 MB.
const LEAF_CHUNK: usize = 1024;

/// Every leaf, in the topology's order: its value mask again, then its values. On more than
/// one thread the leaves are encoded chunk by chunk in parallel, each chunk while the one
/// before it is written (and hashed, see `Out`) on this thread.
fn write_buffers<W: Write, T: VdbValue>(
    o: &mut W,
    grid: &Grid<T>,
    flags: u32,
    half: bool,
    buf: &mut EncodeBuffers,
    progress: &dyn Progress,
) -> io::Result<()> {
    use rayon::prelude::*;
    let bg = grid.background();
    let mut leaves: Vec<&crate::grid::Leaf<T>> = Vec::with_capacity(grid.leaf_count());
    for n32 in grid.root_children() {
        for (_, n16) in n32.children() {
            leaves.extend(n16.children().map(|(_, leaf)| leaf));
        }
    }
    let encode = |w: &mut Vec<u8>, leaf: &crate::grid::Leaf<T>, buf: &mut EncodeBuffers| {
        write_mask(w, leaf.value_mask())?;
        let values: &[T; LEAF_SIZE] = leaf.values();
        write_values(w, values, leaf.value_mask(), None, bg, flags, half, buf)
    };
    if rayon::current_num_threads() == 1 || leaves.len() < 64 {
        let mut w = Vec::new();
        for leaf in &leaves {
            w.clear();
            encode(&mut w, leaf, buf)?;
            o.write_all(&w)?;
            progress.inc(1);
        }
        return Ok(());
    }
    let encode_chunk = |chunk: &[&crate::grid::Leaf<T>]| -> io::Result<Vec<Vec<u8>>> {
        chunk
            .par_iter()
            .map_init(EncodeBuffers::default, |buf, leaf| {
                let mut w = Vec::new();
                encode(&mut w, leaf, buf).map(|()| w)
            })
            .collect()
    };
    let write_chunk = |o: &mut W, encoded: &[Vec<u8>]| -> io::Result<()> {
        for e in encoded {
            o.write_all(e)?;
        }
        progress.inc(encoded.len() as u64);
        Ok(())
    };
    let mut pending: Vec<Vec<u8>> = Vec::new();
    for chunk in leaves.chunks(LEAF_CHUNK) {
        let mut next = None;
        rayon::in_place_scope(|s| {
            s.spawn(|_| next = Some(encode_chunk(chunk)));
            write_chunk(o, &pending)
        })?;
        pending = next.expect("the scope ran the encoding")?;
    }
    write_chunk(o, &pending)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unique_names_follow_openvdb() {
        use super::super::GridClass;
        use crate::grid::Grid;
        let g = Grid::new(0.0f32);
        let mk = |name: &'static str| VdbGridRef {
            name,
            class: GridClass::Unknown,
            transform: Default::default(),
            data: GridDataRef::Float(&g),
            metadata: &[],
        };
        let grids = [mk("a"), mk("b"), mk("a"), mk("")];
        assert_eq!(unique_names(&grids), ["a\x1e0", "b", "a\x1e1", "\x1e0"]);
        assert_eq!(uuid_string([0, 0]).len(), 36);
    }
}
