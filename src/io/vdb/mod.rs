//! OpenVDB `.vdb` files: a streaming writer and a bounds-checked reader for Whorl's grids.
//!
//! The format is OpenVDB's file version 224 (the layout every OpenVDB since 6.0 reads and
//! writes); docs/vdb-format.md describes it with the traps. This module is Whorl's own
//! code: no C library is involved.
//!
//! # What is supported
//! - Value types: `float` ([`GridData::Float`]), `vec3s` ([`GridData::Vec3`]) and `int32`
//!   ([`GridData::Int`]), stored at full precision or, for the real types, as 16-bit halves
//!   (`_HalfFloat`).
//! - Grid classes `level set`, `fog volume`, `staggered` and `unknown` ([`GridClass`]).
//! - Transforms ([`VdbTransform`]): `UniformScaleMap`, `UniformScaleTranslateMap`, `ScaleMap`,
//!   `ScaleTranslateMap`, `TranslationMap`, `AffineMap` and `UnitaryMap` (read); the first
//!   four and `AffineMap` are written.
//! - Compression: none, active-mask, active-mask + zlib and active-mask + blosc/lz4 (OpenVDB's
//!   default and Whorl's); the reader also takes zlib or blosc without the active mask, and
//!   blosc chunks compressed with lz4 or zlib.
//! - Root tiles, internal tiles, instanced grids, metadata of every OpenVDB type (unknown
//!   types are kept as bytes).
//!
//! # Guarantees
//! - [`write()`] streams: besides the output buffer it holds the encodings of at most 1024
//!   leaves at a time (encoded in parallel, written in file order).
//!   It writes through a temporary name and renames ([`crate::io::write_atomic`]), and the
//!   same grids always give the same bytes (the file's UUID is a hash of its content).
//! - [`read_bytes`] never panics on malformed input: every count and size is checked against
//!   the bytes that remain before anything is allocated for it, and every error says what was
//!   wrong, at which byte and in which grid ([`VdbError`]).
//! - `read_bytes(write(g))` gives back `g` bit for bit (leaf values, masks, tiles, background,
//!   transform); with [`WriteOptions::half`] the real values come back rounded to the nearest
//!   half, exactly as OpenVDB reads them.

#![warn(missing_docs)]

mod compress;
mod cursor;
mod level_set;
mod meta;
mod read;
mod tiled_part;
mod transform;
mod value;
mod values;
mod write;

use std::fmt;
use std::path::Path;

use crate::grid::Grid;

pub use level_set::{
    FOG_NAME, LevelSetFile, LevelSetReadError, Select, TiledWriter, VdbOptions,
    density_from_level_set, level_set_from_file, level_set_grids, read_level_set, write_grids,
    write_level_set, write_level_set_with,
};
pub use meta::{MetaSizeError, MetaValue};
pub use read::{read, read_bytes};
pub use tiled_part::{
    Assembler, MAX_STATS_WORDS, PART_END, PART_HEADER_LEN, PART_MAGIC, PART_TRAILER_LEN,
    PART_VERSION, PartError, PartFile, PartHeader, PartWriter, TileMeta,
};
pub use transform::{TransformError, VdbTransform};
pub use write::{write, write_bytes, write_refs, write_refs_with, write_to};

/// The file format version Whorl writes (OpenVDB's `OPENVDB_FILE_VERSION_MULTIPASS_IO`).
pub const FILE_VERSION: u32 = 224;
/// The oldest file format version the reader accepts (per-grid compression flags, 222).
pub const MIN_FILE_VERSION: u32 = 222;
/// The `creator` metadata Whorl writes: `whorl <version>`.
pub use crate::file::CREATOR;

/// Compression flag: zlib-compressed value blocks (`COMPRESS_ZIP`).
pub const COMPRESS_ZIP: u32 = 0x1;
/// Compression flag: only active values are stored, with a mask where needed
/// (`COMPRESS_ACTIVE_MASK`).
pub const COMPRESS_ACTIVE_MASK: u32 = 0x2;
/// Compression flag: blosc-compressed value blocks (`COMPRESS_BLOSC`).
pub const COMPRESS_BLOSC: u32 = 0x4;

/// The compression a writer applies to value blocks. Its names (`none`, `active-mask`,
/// `zip`, `blosc`) are those of `whorl build --compression` and of a tile plan's JSON.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum Compression {
    /// Every value written raw (flags 0).
    None,
    /// Inactive values replaced by a per-node code and at most a mask (flags `ACTIVE_MASK`).
    ActiveMask,
    /// Active mask, then zlib on each value block (flags `ACTIVE_MASK | ZIP`): about 15 times
    /// smaller than [`Compression::None`] for a level set, but about three times slower to
    /// write and 1.5 times slower to read than [`Compression::Blosc`] (zlib's per-stream
    /// Huffman tables cost as much as the data of a leaf's short stream).
    Zip,
    /// Active mask, then blosc (lz4, byte shuffle) on each value block (flags
    /// `ACTIVE_MASK | BLOSC`), what OpenVDB writes by default; the default here too: on a
    /// murex level set at res 1024 it is also about a tenth smaller than [`Compression::Zip`]
    /// (the byte shuffle gathers the exponent bytes, which lz4 then compresses well).
    #[default]
    Blosc,
}

impl Compression {
    /// All variants, for tests and benchmarks.
    pub const ALL: [Compression; 4] = [
        Compression::None,
        Compression::ActiveMask,
        Compression::Zip,
        Compression::Blosc,
    ];

    /// The name of this choice: `none`, `active-mask`, `zip` or `blosc`.
    pub const fn name(self) -> &'static str {
        match self {
            Compression::None => "none",
            Compression::ActiveMask => "active-mask",
            Compression::Zip => "zip",
            Compression::Blosc => "blosc",
        }
    }

    /// The OpenVDB compression flags of this choice.
    pub const fn flags(self) -> u32 {
        match self {
            Compression::None => 0,
            Compression::ActiveMask => COMPRESS_ACTIVE_MASK,
            Compression::Zip => COMPRESS_ACTIVE_MASK | COMPRESS_ZIP,
            Compression::Blosc => COMPRESS_ACTIVE_MASK | COMPRESS_BLOSC,
        }
    }
}

impl std::fmt::Display for Compression {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A compression name that is none of [`Compression::name`]'s.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("'{0}' is not a compression: expected blosc, zip, active-mask or none")]
pub struct UnknownCompression(pub String);

impl std::str::FromStr for Compression {
    type Err = UnknownCompression;

    /// Parses a name of [`Compression::name`] (ASCII case ignored).
    fn from_str(s: &str) -> Result<Compression, UnknownCompression> {
        Compression::ALL
            .into_iter()
            .find(|c| c.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| UnknownCompression(s.to_string()))
    }
}

/// OpenVDB's description of compression flags (`compressionToString`): `none`, or the
/// parts `zip`, `blosc`, `active values` joined by ` + `.
pub fn compression_to_string(flags: u32) -> String {
    if flags == 0 {
        return "none".to_string();
    }
    let mut parts = Vec::new();
    if flags & COMPRESS_ZIP != 0 {
        parts.push("zip");
    }
    if flags & COMPRESS_BLOSC != 0 {
        parts.push("blosc");
    }
    if flags & COMPRESS_ACTIVE_MASK != 0 {
        parts.push("active values");
    }
    parts.join(" + ")
}

/// Options of [`write()`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WriteOptions {
    /// How value blocks are compressed (default [`Compression::Blosc`]).
    pub compression: Compression,
    /// Store `float` and `vec3s` values as 16-bit halves (`int32` grids are unaffected).
    pub half: bool,
    /// File-level metadata (OpenVDB writes none by default).
    pub metadata: Vec<(String, MetaValue)>,
}

/// The class of a grid (`class` metadata), which tells applications how to show it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum GridClass {
    /// A narrow-band signed distance field (`level set`).
    LevelSet,
    /// A density in [0, 1] with background 0 (`fog volume`).
    FogVolume,
    /// A staggered vector field (`staggered`).
    Staggered,
    /// Anything else (`unknown`).
    #[default]
    Unknown,
}

impl GridClass {
    /// The metadata string: `level set`, `fog volume`, `staggered` or `unknown`.
    pub const fn as_str(self) -> &'static str {
        match self {
            GridClass::LevelSet => "level set",
            GridClass::FogVolume => "fog volume",
            GridClass::Staggered => "staggered",
            GridClass::Unknown => "unknown",
        }
    }

    /// The class named by a metadata string (anything unrecognised is `Unknown`, as in
    /// OpenVDB).
    pub fn from_name(s: &str) -> GridClass {
        match s {
            "level set" => GridClass::LevelSet,
            "fog volume" => GridClass::FogVolume,
            "staggered" => GridClass::Staggered,
            _ => GridClass::Unknown,
        }
    }
}

impl fmt::Display for GridClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The voxels of a grid, by value type.
#[derive(Clone, Debug)]
pub enum GridData {
    /// `Tree_float_5_4_3`.
    Float(Grid<f32>),
    /// `Tree_vec3s_5_4_3`.
    Vec3(Grid<[f32; 3]>),
    /// `Tree_int32_5_4_3`.
    Int(Grid<i32>),
}

impl GridData {
    /// The OpenVDB value type name: `float`, `vec3s` or `int32`.
    pub const fn value_type(&self) -> &'static str {
        match self {
            GridData::Float(_) => "float",
            GridData::Vec3(_) => "vec3s",
            GridData::Int(_) => "int32",
        }
    }

    /// The OpenVDB tree type name, e.g. `Tree_float_5_4_3` (without the `_HalfFloat` suffix).
    pub fn tree_type(&self) -> String {
        format!("Tree_{}_5_4_3", self.value_type())
    }

    /// A borrowed view.
    pub fn as_ref(&self) -> GridDataRef<'_> {
        match self {
            GridData::Float(g) => GridDataRef::Float(g),
            GridData::Vec3(g) => GridDataRef::Vec3(g),
            GridData::Int(g) => GridDataRef::Int(g),
        }
    }

    /// Active voxels, tiles included.
    pub fn active_voxel_count(&self) -> u64 {
        self.as_ref().active_voxel_count()
    }

    /// Number of leaves.
    pub fn leaf_count(&self) -> usize {
        self.as_ref().leaf_count()
    }

    /// Inclusive index-space bounding box of the active voxels, if any.
    pub fn active_bbox(&self) -> Option<([i32; 3], [i32; 3])> {
        self.as_ref().active_bbox()
    }
}

/// A borrowed [`GridData`], so that grids can be written without copying them.
#[derive(Clone, Copy, Debug)]
pub enum GridDataRef<'a> {
    /// `Tree_float_5_4_3`.
    Float(&'a Grid<f32>),
    /// `Tree_vec3s_5_4_3`.
    Vec3(&'a Grid<[f32; 3]>),
    /// `Tree_int32_5_4_3`.
    Int(&'a Grid<i32>),
}

impl GridDataRef<'_> {
    /// The OpenVDB value type name: `float`, `vec3s` or `int32`.
    pub const fn value_type(&self) -> &'static str {
        match self {
            GridDataRef::Float(_) => "float",
            GridDataRef::Vec3(_) => "vec3s",
            GridDataRef::Int(_) => "int32",
        }
    }

    /// Whether the value type is real (so that it can be stored as half).
    pub const fn is_real(&self) -> bool {
        !matches!(self, GridDataRef::Int(_))
    }

    /// Active voxels, tiles included.
    pub fn active_voxel_count(&self) -> u64 {
        match self {
            GridDataRef::Float(g) => g.active_voxel_count(),
            GridDataRef::Vec3(g) => g.active_voxel_count(),
            GridDataRef::Int(g) => g.active_voxel_count(),
        }
    }

    /// Number of leaves.
    pub fn leaf_count(&self) -> usize {
        match self {
            GridDataRef::Float(g) => g.leaf_count(),
            GridDataRef::Vec3(g) => g.leaf_count(),
            GridDataRef::Int(g) => g.leaf_count(),
        }
    }

    /// Inclusive index-space bounding box of the active voxels, if any.
    pub fn active_bbox(&self) -> Option<([i32; 3], [i32; 3])> {
        let b = match self {
            GridDataRef::Float(g) => g.active_bbox(),
            GridDataRef::Vec3(g) => g.active_bbox(),
            GridDataRef::Int(g) => g.active_bbox(),
        };
        b.map(|(lo, hi)| (lo.to_array(), hi.to_array()))
    }

    /// Heap bytes of the grid.
    pub fn mem_bytes(&self) -> usize {
        match self {
            GridDataRef::Float(g) => g.mem_bytes(),
            GridDataRef::Vec3(g) => g.mem_bytes(),
            GridDataRef::Int(g) => g.mem_bytes(),
        }
    }
}

/// One grid of a `.vdb` file: name, class, transform, voxels and metadata.
#[derive(Clone, Debug)]
pub struct VdbGrid {
    /// The grid's name (`surface`, `density`, `color`, `part`…).
    pub name: String,
    /// Its class.
    pub class: GridClass,
    /// Index-to-world map.
    pub transform: VdbTransform,
    /// The voxels.
    pub data: GridData,
    /// Other metadata. On write, the entries the writer computes (`class`, `name`,
    /// `file_bbox_min`, `file_bbox_max`, `file_voxel_count`, `file_mem_bytes` (dropped),
    /// `file_compression`, `is_saved_as_half_float`, `file_delayed_load`) are replaced;
    /// `creator` (default `whorl <version>`), `is_local_space` (default false) and, for
    /// `vec3s` grids, `vector_type` (default `invariant`) are written when absent. On read,
    /// every entry of the file is here.
    pub metadata: Vec<(String, MetaValue)>,
}

impl VdbGrid {
    /// A grid with no extra metadata.
    pub fn new(
        name: impl Into<String>,
        class: GridClass,
        transform: VdbTransform,
        data: GridData,
    ) -> VdbGrid {
        VdbGrid {
            name: name.into(),
            class,
            transform,
            data,
            metadata: Vec::new(),
        }
    }

    /// A borrowed view for [`write_refs`].
    pub fn as_ref(&self) -> VdbGridRef<'_> {
        VdbGridRef {
            name: &self.name,
            class: self.class,
            transform: self.transform,
            data: self.data.as_ref(),
            metadata: &self.metadata,
        }
    }

    /// The metadata entry named `key`, if any.
    pub fn meta(&self, key: &str) -> Option<&MetaValue> {
        self.metadata.iter().find(|(k, _)| k == key).map(|(_, v)| v)
    }
}

/// A borrowed [`VdbGrid`]: what the writer takes.
#[derive(Clone, Copy, Debug)]
pub struct VdbGridRef<'a> {
    /// The grid's name.
    pub name: &'a str,
    /// Its class.
    pub class: GridClass,
    /// Index-to-world map.
    pub transform: VdbTransform,
    /// The voxels.
    pub data: GridDataRef<'a>,
    /// Extra metadata (see [`VdbGrid::metadata`]).
    pub metadata: &'a [(String, MetaValue)],
}

/// How a grid was stored in the file it was read from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GridStorage {
    /// The grid's unique name in the file (OpenVDB appends `\x1e<n>` to repeated names).
    pub unique_name: String,
    /// The tree type as written, e.g. `Tree_float_5_4_3_HalfFloat`.
    pub type_name: String,
    /// The compression flags of the grid (see [`compression_to_string`]).
    pub compression: u32,
    /// Whether real values were stored as halves.
    pub half: bool,
    /// The grid this one shares its tree with (empty unless instanced).
    pub instance_parent: String,
    /// Byte offset of the grid's data (its compression flags).
    pub grid_offset: u64,
    /// Byte offset of the grid's leaf buffers.
    pub buffer_offset: u64,
    /// Byte offset just past the grid.
    pub end_offset: u64,
}

/// A grid the reader recognised but does not load (another value type, e.g. `bool`,
/// `double` or points), skipped thanks to the file's grid offsets.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SkippedGrid {
    /// Its unique name.
    pub unique_name: String,
    /// Its tree type.
    pub type_name: String,
}

/// The content of a `.vdb` file.
#[derive(Clone, Debug)]
pub struct VdbFile {
    /// File format version (222–224).
    pub version: u32,
    /// The version of the library that wrote the file (major, minor).
    pub library_version: (u32, u32),
    /// The file's UUID (36 ASCII characters).
    pub uuid: String,
    /// File-level metadata.
    pub metadata: Vec<(String, MetaValue)>,
    /// The grids, in file order.
    pub grids: Vec<VdbGrid>,
    /// How each grid of `grids` was stored (same order).
    pub storage: Vec<GridStorage>,
    /// Grids of other value types, skipped.
    pub skipped: Vec<SkippedGrid>,
}

impl VdbFile {
    /// The first grid named `name`.
    pub fn grid(&self, name: &str) -> Option<&VdbGrid> {
        self.grids.iter().find(|g| g.name == name)
    }
}

/// Why a `.vdb` file could not be read or written. Format errors carry the byte offset where
/// the problem was found and the grid being read.
#[derive(Debug, thiserror::Error)]
pub enum VdbError {
    /// Opening, reading, writing or renaming a file failed.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// The file ends before a field that must be there.
    #[error("the file ends at byte {available_end} but {what} needs {needed} bytes from byte {offset}{}", in_grid(.grid))]
    Truncated {
        /// Where the field starts.
        offset: u64,
        /// Bytes the field needs.
        needed: u64,
        /// The file's length.
        available_end: u64,
        /// What was being read.
        what: &'static str,
        /// The grid being read, if any.
        grid: Option<String>,
    },
    /// A field holds a value that no valid file has.
    #[error("{what} at byte {offset}{}", in_grid(.grid))]
    Malformed {
        /// Where the field starts.
        offset: u64,
        /// What is wrong.
        what: String,
        /// The grid being read, if any.
        grid: Option<String>,
    },
    /// A valid OpenVDB feature that this reader does not implement.
    #[error("unsupported: {what} at byte {offset}{}", in_grid(.grid))]
    Unsupported {
        /// Where the field starts.
        offset: u64,
        /// What is not supported.
        what: String,
        /// The grid being read, if any.
        grid: Option<String>,
    },
    /// The file has no grid of that name.
    #[error("the file has no grid named \"{}\"", .0.escape_debug())]
    NoSuchGrid(String),
    /// A grid given to the writer cannot be written.
    #[error("cannot write grid \"{grid}\": {what}")]
    InvalidGrid {
        /// The grid's name.
        grid: String,
        /// Why.
        what: String,
    },
}

fn in_grid(grid: &Option<String>) -> String {
    match grid {
        Some(g) => format!(" (grid \"{}\")", g.escape_debug()),
        None => String::new(),
    }
}

impl VdbError {
    /// The byte offset of a format error.
    pub fn offset(&self) -> Option<u64> {
        match self {
            VdbError::Truncated { offset, .. }
            | VdbError::Malformed { offset, .. }
            | VdbError::Unsupported { offset, .. } => Some(*offset),
            _ => None,
        }
    }

    /// The grid a format error was found in.
    pub fn grid(&self) -> Option<&str> {
        match self {
            VdbError::Truncated { grid, .. }
            | VdbError::Malformed { grid, .. }
            | VdbError::Unsupported { grid, .. } => grid.as_deref(),
            VdbError::InvalidGrid { grid, .. } | VdbError::NoSuchGrid(grid) => Some(grid),
            VdbError::Io(_) => None,
        }
    }

    /// The same error, attributed to `name` if it has no grid yet.
    pub(crate) fn in_grid(mut self, name: &str) -> VdbError {
        if let VdbError::Truncated { grid, .. }
        | VdbError::Malformed { grid, .. }
        | VdbError::Unsupported { grid, .. } = &mut self
            && grid.is_none()
        {
            *grid = Some(name.to_string());
        }
        self
    }
}

/// Reads the file at `path` and returns the first grid named `name`.
pub fn read_grid(path: &Path, name: &str) -> Result<VdbGrid, VdbError> {
    let mut file = read(path)?;
    let i = file
        .grids
        .iter()
        .position(|g| g.name == name)
        .ok_or_else(|| VdbError::NoSuchGrid(name.to_string()))?;
    Ok(file.grids.swap_remove(i))
}
