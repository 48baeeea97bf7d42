//! The reader. Works on the bytes of the whole file, checks every count and size against
//! the bytes that remain before allocating for it, and turns every inconsistency into a
//! [`VdbError`] with the byte offset and the grid.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use glam::IVec3;

use super::compress::Scratch;
use super::cursor::Cursor;
use super::meta::{MetaValue, read_meta_map};
use super::transform::VdbTransform;
use super::value::VdbValue;
use super::values::{read_mask, read_values, skip_values};
use super::write::MAGIC;
use super::{
    COMPRESS_ACTIVE_MASK, COMPRESS_BLOSC, COMPRESS_ZIP, FILE_VERSION, GridClass, GridData,
    GridStorage, MIN_FILE_VERSION, SkippedGrid, VdbError, VdbFile, VdbGrid,
};
use crate::grid::coord::{internal16_slot_to_local, internal32_slot_to_local};
use crate::grid::{
    Grid, INTERNAL16_SIZE, INTERNAL32_DIM, INTERNAL32_SIZE, Internal16Mask, Internal32Mask, Leaf,
    LeafMask, Mask, TileLevel,
};

/// Reads the `.vdb` file at `path`.
pub fn read(path: &Path) -> Result<VdbFile, VdbError> {
    let data = std::fs::read(path)?;
    read_bytes(&data)
}

/// Reads a `.vdb` file from its bytes.
pub fn read_bytes(data: &[u8]) -> Result<VdbFile, VdbError> {
    let mut c = Cursor::new(data);
    let magic = c.i64("the magic number")?;
    if magic != MAGIC {
        return Err(c.malformed_at(0, "not a VDB file (wrong magic number)".into()));
    }
    let at = c.pos();
    let version = c.u32("the file version")?;
    if !(MIN_FILE_VERSION..=FILE_VERSION).contains(&version) {
        return Err(c.unsupported_at(
            at,
            format!("file format version {version} (this reader reads {MIN_FILE_VERSION}–{FILE_VERSION})"),
        ));
    }
    let major = c.u32("the library version")?;
    let minor = c.u32("the library version")?;
    let has_offsets = c.u8("the grid offsets flag")? != 0;
    let uuid = String::from_utf8_lossy(c.bytes(36, "the UUID")?).into_owned();
    let metadata = read_meta_map(&mut c)?;
    let at = c.pos();
    let count = c.i32("the number of grids")?;
    // A grid descriptor alone takes at least 3 lengths and 3 offsets.
    let most = c.remaining() / 36;
    if count < 0 || count as usize > most {
        return Err(c.malformed_at(
            at,
            format!(
                "{count} grids, but the {} bytes left hold at most {most}",
                c.remaining()
            ),
        ));
    }
    let mut file = VdbFile {
        version,
        library_version: (major, minor),
        uuid,
        metadata,
        grids: Vec::new(),
        storage: Vec::new(),
        skipped: Vec::new(),
    };
    let mut by_unique: HashMap<String, usize> = HashMap::new();
    if has_offsets && count > 1 && rayon::current_num_threads() > 1 {
        read_grids_parallel(&mut c, count as usize, &mut file, &mut by_unique)?;
        return Ok(file);
    }
    let mut scratch = Scratch::default();
    for _ in 0..count {
        read_grid(&mut c, has_offsets, &mut file, &mut by_unique, &mut scratch)?;
    }
    Ok(file)
}

/// The value types the reader loads.
#[derive(Clone, Copy, PartialEq, Eq)]
enum ValueKind {
    Float,
    Vec3,
    Int,
}

/// A grid's descriptor: its names, type and (with grid offsets) where its data lies.
struct Descriptor {
    desc_at: usize,
    unique_name: String,
    name: String,
    type_name: String,
    instance_parent: String,
    grid_pos: i64,
    block_pos: i64,
    end_pos: i64,
    /// `None`: a type the reader skips (only with grid offsets).
    kind: Option<ValueKind>,
}

/// Reads a grid descriptor, leaving `c` just after it. A type the reader does not load is an
/// error without grid offsets (it could not be skipped).
fn read_descriptor(c: &mut Cursor<'_>, has_offsets: bool) -> Result<Descriptor, VdbError> {
    let desc_at = c.pos();
    let unique_name = c.string("a grid name")?;
    let name = unique_name.split('\x1e').next().unwrap_or("").to_string();
    let type_at = c.pos();
    let type_name = c.string("a grid type").map_err(|e| e.in_grid(&name))?;
    let instance_parent = c
        .string("an instance parent")
        .map_err(|e| e.in_grid(&name))?;
    let grid_pos = c.i64("the grid offset").map_err(|e| e.in_grid(&name))?;
    let block_pos = c.i64("the buffer offset").map_err(|e| e.in_grid(&name))?;
    let end_pos = c.i64("the grid end offset").map_err(|e| e.in_grid(&name))?;
    let here = c.pos() as i64;
    if has_offsets
        && !(here <= grid_pos
            && grid_pos <= block_pos
            && block_pos <= end_pos
            && end_pos <= c.len() as i64)
    {
        return Err(c
            .malformed_at(
                desc_at,
                format!(
                    "grid offsets {grid_pos}, {block_pos}, {end_pos} do not lie in order between byte {here} and the end of the file ({})",
                    c.len()
                ),
            )
            .in_grid(&name));
    }
    let base = type_name.strip_suffix("_HalfFloat").unwrap_or(&type_name);
    let kind = match base {
        "Tree_float_5_4_3" => Some(ValueKind::Float),
        "Tree_vec3s_5_4_3" => Some(ValueKind::Vec3),
        "Tree_int32_5_4_3" => Some(ValueKind::Int),
        _ => None,
    };
    if kind.is_none() && !has_offsets {
        return Err(c
            .unsupported_at(
                type_at,
                format!("the grid type \"{}\"", type_name.escape_debug()),
            )
            .in_grid(&name));
    }
    Ok(Descriptor {
        desc_at,
        unique_name,
        name,
        type_name,
        instance_parent,
        grid_pos,
        block_pos,
        end_pos,
        kind,
    })
}

/// What a grid's data holds, before its instance parent (if any) is looked up.
struct Body {
    data_at: usize,
    flags: u32,
    half: bool,
    class: GridClass,
    transform: VdbTransform,
    metadata: Vec<(String, MetaValue)>,
    /// The tree; `None` for an instanced grid (it has none of its own).
    data: Option<GridData>,
    /// Where the grid's data ends.
    end: usize,
}

/// Reads the data of the grid `d` (of a type the reader loads) from `c`, which is at its
/// start: compression flags, metadata, transform and, unless instanced, the tree.
fn read_body(
    c: &mut Cursor<'_>,
    d: &Descriptor,
    kind: ValueKind,
    has_offsets: bool,
    scratch: &mut Scratch,
) -> Result<Body, VdbError> {
    let name = &d.name;
    let data_at = c.pos();
    let flags = c
        .u32("the compression flags")
        .map_err(|e| e.in_grid(name))?;
    if flags & !(COMPRESS_ZIP | COMPRESS_ACTIVE_MASK | COMPRESS_BLOSC) != 0 {
        return Err(c
            .malformed_at(
                data_at,
                format!("compression flags {flags:#x} (only 0x1, 0x2 and 0x4 are defined)"),
            )
            .in_grid(name));
    }
    let metadata = read_meta_map(c).map_err(|e| e.in_grid(name))?;
    let meta = |k: &str| metadata.iter().rev().find(|(n, _)| n == k).map(|(_, v)| v);
    // OpenVDB reads the precision from this metadata, not from the type name.
    let half = meta("is_saved_as_half_float")
        .and_then(MetaValue::as_bool)
        .unwrap_or(false);
    let class = meta("class")
        .and_then(MetaValue::as_str)
        .map_or(GridClass::Unknown, GridClass::from_name);
    let transform = VdbTransform::read(c).map_err(|e| e.in_grid(name))?;
    let block_pos = d.block_pos;
    let data = if d.instance_parent.is_empty() {
        Some(match kind {
            ValueKind::Float => GridData::Float(
                read_tree::<f32>(c, flags, half, has_offsets, block_pos, scratch)
                    .map_err(|e| e.in_grid(name))?,
            ),
            ValueKind::Vec3 => GridData::Vec3(
                read_tree::<[f32; 3]>(c, flags, half, has_offsets, block_pos, scratch)
                    .map_err(|e| e.in_grid(name))?,
            ),
            ValueKind::Int => GridData::Int(
                read_tree::<i32>(c, flags, half, has_offsets, block_pos, scratch)
                    .map_err(|e| e.in_grid(name))?,
            ),
        })
    } else {
        None
    };
    Ok(Body {
        data_at,
        flags,
        half,
        class,
        transform,
        metadata,
        data,
        end: c.pos(),
    })
}

/// Adds a grid read to `file`: looks up its instance parent among the earlier grids and
/// checks that its data ends where its descriptor says.
fn add_grid(
    c: &Cursor<'_>,
    d: Descriptor,
    kind: ValueKind,
    body: Body,
    has_offsets: bool,
    file: &mut VdbFile,
    by_unique: &mut HashMap<String, usize>,
) -> Result<(), VdbError> {
    let data = match body.data {
        Some(data) => data,
        None => {
            let parent = by_unique.get(&d.instance_parent).map(|&i| &file.grids[i]);
            match parent {
                Some(p) if p.data.value_type() == data_kind_name(kind) => p.data.clone(),
                _ => {
                    return Err(c
                        .malformed_at(
                            d.desc_at,
                            format!(
                                "the instance parent \"{}\" is not an earlier grid of the same type",
                                d.instance_parent.escape_debug()
                            ),
                        )
                        .in_grid(&d.name));
                }
            }
        }
    };
    if has_offsets && body.end as i64 != d.end_pos {
        return Err(c
            .malformed_at(
                body.end,
                format!(
                    "the grid ends at byte {} but its descriptor says {}",
                    body.end, d.end_pos
                ),
            )
            .in_grid(&d.name));
    }
    by_unique.insert(d.unique_name.clone(), file.grids.len());
    file.storage.push(GridStorage {
        unique_name: d.unique_name,
        type_name: d.type_name,
        compression: body.flags,
        half: body.half && kind != ValueKind::Int,
        instance_parent: d.instance_parent,
        grid_offset: body.data_at as u64,
        buffer_offset: if has_offsets { d.block_pos as u64 } else { 0 },
        end_offset: body.end as u64,
    });
    file.grids.push(VdbGrid {
        name: d.name,
        class: body.class,
        transform: body.transform,
        data,
        metadata: body.metadata,
    });
    Ok(())
}

/// One grid: descriptor, then (at the grid offset) its data.
fn read_grid(
    c: &mut Cursor<'_>,
    has_offsets: bool,
    file: &mut VdbFile,
    by_unique: &mut HashMap<String, usize>,
    scratch: &mut Scratch,
) -> Result<(), VdbError> {
    let d = read_descriptor(c, has_offsets)?;
    let Some(kind) = d.kind else {
        // Only with grid offsets (read_descriptor refuses it otherwise).
        c.seek(d.end_pos as u64, "the grid end offset")?;
        file.skipped.push(SkippedGrid {
            unique_name: d.unique_name,
            type_name: d.type_name,
        });
        return Ok(());
    };
    if has_offsets {
        c.seek(d.grid_pos as u64, "the grid offset")?;
    }
    let body = read_body(c, &d, kind, has_offsets, scratch)?;
    add_grid(c, d, kind, body, has_offsets, file, by_unique)
}

/// Every grid of a file with grid offsets, the grids read in parallel: the descriptors are
/// found one after the other (each grid ends where the next descriptor starts), then each
/// grid's data is read from its own offset. The grids and any error are those of
/// [`read_grid`] one grid after the other: the first grid's error in file order, a
/// descriptor's error after those of the grids before it.
fn read_grids_parallel(
    c: &mut Cursor<'_>,
    count: usize,
    file: &mut VdbFile,
    by_unique: &mut HashMap<String, usize>,
) -> Result<(), VdbError> {
    use rayon::prelude::*;
    let mut descriptors = Vec::new();
    let mut descriptor_error = None;
    for _ in 0..count {
        match read_descriptor(c, true) {
            Ok(d) => {
                // Where read_grid leaves the cursor when the grid is well formed.
                c.seek(d.end_pos as u64, "the grid end offset")?;
                descriptors.push(d);
            }
            Err(e) => {
                descriptor_error = Some(e);
                break;
            }
        }
    }
    let base = c.clone();
    let bodies: Vec<Option<Result<Body, VdbError>>> = descriptors
        .par_iter()
        .map_init(Scratch::default, |scratch, d| {
            let kind = d.kind?;
            let mut gc = base.clone();
            Some(
                gc.seek(d.grid_pos as u64, "the grid offset")
                    .and_then(|()| read_body(&mut gc, d, kind, true, scratch)),
            )
        })
        .collect();
    for (d, body) in descriptors.into_iter().zip(bodies) {
        match (d.kind, body) {
            (Some(kind), Some(body)) => add_grid(c, d, kind, body?, true, file, by_unique)?,
            _ => file.skipped.push(SkippedGrid {
                unique_name: d.unique_name,
                type_name: d.type_name,
            }),
        }
    }
    match descriptor_error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

fn data_kind_name(k: ValueKind) -> &'static str {
    match k {
        ValueKind::Float => "float",
        ValueKind::Vec3 => "vec3s",
        ValueKind::Int => "int32",
    }
}

/// Leaves of one root child, by internal-16³ node, in file order.
struct RootTopology {
    origin: IVec3,
    /// Origins of the leaves, internal-16³ nodes in ascending slot order, leaves likewise.
    leaves: Vec<IVec3>,
}

/// The tree: topology (building tiles into the grid as they come), then leaf buffers.
fn read_tree<T: VdbValue>(
    c: &mut Cursor<'_>,
    flags: u32,
    half: bool,
    has_offsets: bool,
    block_pos: i64,
    scratch: &mut Scratch,
) -> Result<Grid<T>, VdbError> {
    let at = c.pos();
    let buffers = c.i32("the buffer count")?;
    if buffers != 1 {
        return Err(c.unsupported_at(
            at,
            format!("{buffers} buffers per leaf (only 1 is supported)"),
        ));
    }
    let background = T::get(c.bytes(T::BYTES, "the background")?);
    let mut grid = Grid::new(background);
    let tile_count = c.count(12 + T::BYTES + 1, "the number of root tiles")?;
    let at = c.pos();
    let child_count = c.u32("the number of root children")? as usize;
    let tiles_bytes = tile_count * (12 + T::BYTES + 1);
    let most = (c.remaining() - tiles_bytes.min(c.remaining())) / (12 + 2 * 4096 + 1);
    if child_count > most {
        return Err(c.malformed_at(
            at,
            format!("{child_count} root children, but the bytes left hold at most {most}"),
        ));
    }
    let mut seen: HashSet<[i32; 3]> = HashSet::with_capacity(tile_count + child_count);
    for _ in 0..tile_count {
        let at = c.pos();
        let o = c.coord("a root tile origin")?;
        let value = T::get(c.bytes(T::BYTES, "a root tile value")?);
        let active = c.u8("a root tile state")? != 0;
        check_root_origin(c, at, o, "root tile", &mut seen)?;
        grid.set_tile(TileLevel::Tile4096, IVec3::from_array(o), value, active);
    }
    let mut roots: Vec<RootTopology> = Vec::with_capacity(child_count);
    let mut slots: Vec<T> = Vec::new();
    for _ in 0..child_count {
        let at = c.pos();
        let o = c.coord("a root child origin")?;
        check_root_origin(c, at, o, "root child", &mut seen)?;
        roots.push(read_internal32(
            c,
            &mut grid,
            IVec3::from_array(o),
            flags,
            half,
            &mut slots,
            scratch,
        )?);
    }
    if has_offsets && c.pos() as i64 != block_pos {
        return Err(c.malformed_at(
            c.pos(),
            format!(
                "the topology ends at byte {} but the descriptor puts the buffers at {block_pos}",
                c.pos()
            ),
        ));
    }
    // Buffers come in OpenVDB's root order: sorted by origin, whatever the topology order.
    roots.sort_unstable_by_key(|r| r.origin.to_array());
    read_leaf_buffers(c, &mut grid, &roots, flags, half, scratch)?;
    Ok(grid)
}

/// Leaf buffers decoded at once (about 2 MB of float values).
const LEAF_CHUNK: usize = 1024;

/// Decodes the leaf buffer at `c` into a new leaf at `origin`: its value mask, then its
/// values.
fn decode_leaf<T: VdbValue>(
    c: &mut Cursor<'_>,
    origin: IVec3,
    background: T,
    flags: u32,
    half: bool,
    scratch: &mut Scratch,
) -> Result<Box<Leaf<T>>, VdbError> {
    let mask: LeafMask = read_mask(c, "a leaf's value mask")?;
    let mut leaf = Box::new(Leaf::new(origin, T::ZERO, false));
    *leaf.value_mask_mut() = mask;
    read_values(
        c,
        &mut leaf.values_mut()[..],
        &mask,
        background,
        flags,
        half,
        scratch,
    )?;
    Ok(leaf)
}

/// Reads every leaf buffer, in the order of `roots`: one serial pass finds where each starts
/// (checking the structure as it goes), then the buffers are decompressed in parallel, chunk
/// by chunk, and inserted in order. The grid and any error are those of reading the leaves
/// one by one: the first failing leaf's error, decode errors before a later structural one.
fn read_leaf_buffers<T: VdbValue>(
    c: &mut Cursor<'_>,
    grid: &mut Grid<T>,
    roots: &[RootTopology],
    flags: u32,
    half: bool,
    scratch: &mut Scratch,
) -> Result<(), VdbError> {
    use rayon::prelude::*;
    let background = grid.background();
    let origins: Vec<IVec3> = roots
        .iter()
        .flat_map(|r| r.leaves.iter().copied())
        .collect();
    if rayon::current_num_threads() == 1 || origins.len() < 64 {
        for &origin in &origins {
            grid.insert_leaf(decode_leaf(c, origin, background, flags, half, scratch)?);
        }
        return Ok(());
    }
    let mut starts = Vec::with_capacity(origins.len());
    let mut structural = None;
    for _ in &origins {
        let at = c.pos();
        let scanned = read_mask::<8>(c, "a leaf's value mask")
            .and_then(|mask| skip_values::<T, 8>(c, &mask, flags, half));
        if let Err(e) = scanned {
            structural = Some(e);
            break;
        }
        starts.push(at);
    }
    let base = c.clone();
    for (ch, chunk) in starts.chunks(LEAF_CHUNK).enumerate() {
        let decoded: Vec<Result<Box<Leaf<T>>, VdbError>> = chunk
            .par_iter()
            .enumerate()
            .map_init(Scratch::default, |scratch, (k, &at)| {
                let mut lc = base.clone();
                lc.seek(at as u64, "a leaf buffer")?;
                let origin = origins[ch * LEAF_CHUNK + k];
                decode_leaf(&mut lc, origin, background, flags, half, scratch)
            })
            .collect();
        for leaf in decoded {
            grid.insert_leaf(leaf?);
        }
    }
    match structural {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// A root origin must be a multiple of 4096 (Whorl's tree, like OpenVDB's, is aligned) and
/// appear once.
fn check_root_origin(
    c: &Cursor<'_>,
    at: usize,
    o: [i32; 3],
    what: &str,
    seen: &mut HashSet<[i32; 3]>,
) -> Result<(), VdbError> {
    if o.iter().any(|&v| v & (INTERNAL32_DIM - 1) != 0) {
        return Err(c.malformed_at(at, format!("{what} origin {o:?} is not a multiple of 4096")));
    }
    if !seen.insert(o) {
        return Err(c.malformed_at(at, format!("a second root entry at origin {o:?}")));
    }
    Ok(())
}

/// The most frequent tile among the slots that are not children (ties: the first seen);
/// `None` if every slot is a child.
fn majority<T: VdbValue>(
    slots: &[T],
    active: impl Fn(usize) -> bool,
    child: impl Fn(usize) -> bool,
) -> Option<(T, bool)> {
    type Key = ([u32; 3], bool);
    // Nodes rarely hold more than a few distinct tiles: count those in a small array.
    let mut few: Vec<(Key, usize, usize)> = Vec::with_capacity(4);
    let mut many: Option<HashMap<Key, (usize, usize)>> = None;
    for (s, v) in slots.iter().enumerate() {
        if child(s) {
            continue;
        }
        let k = (v.key(), active(s));
        if let Some(m) = many.as_mut() {
            m.entry(k).or_insert((0, s)).0 += 1;
        } else if let Some(e) = few.iter_mut().find(|e| e.0 == k) {
            e.1 += 1;
        } else if few.len() < 4 {
            few.push((k, 1, s));
        } else {
            let mut m: HashMap<Key, (usize, usize)> =
                few.iter().map(|&(k, n, f)| (k, (n, f))).collect();
            m.insert(k, (1, s));
            many = Some(m);
        }
    }
    let best = match many {
        Some(m) => m
            .into_values()
            .max_by_key(|&(n, first)| (n, std::cmp::Reverse(first))),
        None => few
            .into_iter()
            .map(|(_, n, f)| (n, f))
            .max_by_key(|&(n, first)| (n, std::cmp::Reverse(first))),
    };
    best.map(|(_, s)| (slots[s], active(s)))
}

/// An internal-32³ node: masks, slot values (set as tiles), then its internal-16³ children.
#[allow(clippy::too_many_arguments)]
fn read_internal32<T: VdbValue>(
    c: &mut Cursor<'_>,
    grid: &mut Grid<T>,
    origin: IVec3,
    flags: u32,
    half: bool,
    slots: &mut Vec<T>,
    scratch: &mut Scratch,
) -> Result<RootTopology, VdbError> {
    let child_mask: Internal32Mask = read_mask(c, "an internal node's child mask")?;
    let value_mask: Internal32Mask = read_mask(c, "an internal node's value mask")?;
    slots.clear();
    slots.resize(INTERNAL32_SIZE, T::ZERO);
    let uniform = read_values(
        c,
        slots,
        &value_mask,
        grid.background(),
        flags,
        half,
        scratch,
    )?;
    let node = Node {
        origin,
        slots,
        value_mask: &value_mask,
        child_mask: &child_mask,
        uniform,
    };
    node.set_tiles(
        grid,
        TileLevel::Tile4096,
        TileLevel::Tile128,
        internal32_slot_to_local,
    );
    let mut leaves = Vec::new();
    for s in child_mask.iter_ones() {
        let o16 = origin + internal32_slot_to_local(s);
        let child16: Internal16Mask = read_mask(c, "an internal node's child mask")?;
        let value16: Internal16Mask = read_mask(c, "an internal node's value mask")?;
        slots.clear();
        slots.resize(INTERNAL16_SIZE, T::ZERO);
        let uniform = read_values(c, slots, &value16, grid.background(), flags, half, scratch)?;
        let node = Node {
            origin: o16,
            slots,
            value_mask: &value16,
            child_mask: &child16,
            uniform,
        };
        node.set_tiles(
            grid,
            TileLevel::Tile128,
            TileLevel::Tile8,
            internal16_slot_to_local,
        );
        for l in child16.iter_ones() {
            // The topology's leaf mask; the buffers repeat it and that copy is the one used.
            c.bytes(64, "a leaf's value mask")?;
            leaves.push(o16 + internal16_slot_to_local(l));
        }
    }
    Ok(RootTopology { origin, leaves })
}

/// The decoded slots of an internal node.
struct Node<'a, T, const N: usize> {
    origin: IVec3,
    slots: &'a [T],
    value_mask: &'a Mask<N>,
    child_mask: &'a Mask<N>,
    /// The value of every inactive slot, when the node's code says they all hold one.
    uniform: Option<T>,
}

impl<T: VdbValue, const N: usize> Node<'_, T, N> {
    /// Puts the tiles of the node into the grid: the most frequent one as the node's own
    /// tile (one level up), then the slots that differ from it.
    fn set_tiles(
        &self,
        grid: &mut Grid<T>,
        node_level: TileLevel,
        slot_level: TileLevel,
        slot_to_local: fn(usize) -> IVec3,
    ) {
        let (slots, vm, cm) = (self.slots, self.value_mask, self.child_mask);
        // What the node's region holds now: the background, or the parent's tile there.
        let probe = grid.probe(self.origin);
        let current = (probe.value(), probe.is_active());
        let same = |a: (T, bool), b: (T, bool)| a.1 == b.1 && T::same(a.0, b.0);
        let put = |grid: &mut Grid<T>, s: usize, t: (T, bool)| {
            grid.set_tile(slot_level, self.origin + slot_to_local(s), t.0, t.1);
        };
        if let Some(v) = self.uniform {
            // Inactive slots all hold `v`: if they are the majority, only the active ones
            // differ (the common case, scanned through the mask's set bits alone).
            let active: Vec<usize> = vm.iter_ones().filter(|&s| !cm.is_on(s)).collect();
            let tiles = Mask::<N>::BITS - cm.count_ones();
            if 2 * active.len() <= tiles {
                let fill = (v, false);
                if tiles > active.len() && !same(fill, current) {
                    grid.set_tile(node_level, self.origin, fill.0, fill.1);
                } else if tiles == active.len() {
                    // No inactive tile at all: the slots keep what the region holds.
                    for &s in &active {
                        if !same((slots[s], true), current) {
                            put(grid, s, (slots[s], true));
                        }
                    }
                    return;
                }
                for &s in &active {
                    put(grid, s, (slots[s], true));
                }
                return;
            }
        }
        let fill = majority(slots, |s| vm.is_on(s), |s| cm.is_on(s)).unwrap_or(current);
        if !same(fill, current) {
            grid.set_tile(node_level, self.origin, fill.0, fill.1);
        }
        for s in cm.iter_zeros() {
            let t = (slots[s], vm.is_on(s));
            if !same(t, fill) {
                put(grid, s, t);
            }
        }
    }
}
