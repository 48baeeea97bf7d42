//! Distributed builds (docs/distributed.md): a tiled build split across processes and
//! machines. [`plan`] fixes the tiles (runs of 128³ blocks in file order) and a hash of
//! everything that fixes the output bytes; [`build_part`] builds a range of tiles into one
//! part file, written atomically; [`assemble`] checks the parts (plan hash, checksums, exact
//! cover of the tiles) and writes the `.vdb` file, byte for byte the untiled build's.
//!
//! Every step recomputes the plan from its model and options and refuses when the hash
//! differs: a part is only ever built and assembled by a binary and model that give the
//! same bytes.

use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::IVec3;
use serde::{Deserialize, Serialize};

use super::{ModelParams, ModelSpec, Resolution, Resolved};
use crate::blobtree::{Aabb, Model};
use crate::io::vdb::{
    Assembler, Compression, PartError, PartFile, PartWriter, TileMeta, VdbError, VdbOptions,
    WriteOptions,
};
use crate::level_set::{NarrowBandOptions, narrow_band};
use crate::sample::{Counters, DEFAULT_BAND, LevelCounters, Plan, SampleOptions, SubLeaf};

/// The plan format this Whorl writes and reads.
pub const PLAN_FORMAT: u32 = 1;

/// The largest plan file read (bytes).
pub const MAX_PLAN_BYTES: u64 = 1 << 28;

/// The model of a plan, as the command line names it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanModel {
    /// A built-in model name or a `.ron` scene file (read by every step: on a cluster, a
    /// path on the shared filesystem).
    pub model: String,
    /// The seed.
    pub seed: u64,
    /// `KEY=VALUE` parameter assignments, in order.
    #[serde(default)]
    pub params: Vec<String>,
    /// A RON file of parameters, applied before the assignments.
    #[serde(default)]
    pub params_file: Option<PathBuf>,
}

impl PlanModel {
    /// A built-in model or scene with seed 1 and no parameters.
    pub fn new(model: &str) -> PlanModel {
        PlanModel {
            model: model.to_string(),
            seed: 1,
            params: Vec::new(),
            params_file: None,
        }
    }

    /// The model as the library builds it.
    pub fn spec(&self) -> Result<ModelSpec, super::Error> {
        ModelSpec::from_arg(
            &self.model,
            self.seed,
            ModelParams {
                file: self.params_file.clone(),
                assignments: self.params.clone(),
            },
        )
    }
}

/// How to build the planned model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanOptions {
    /// Voxels along the longest side of the surface's box (unless `voxel_size`).
    pub res: Option<u32>,
    /// The voxel size in world units (instead of `res`).
    pub voxel_size: Option<f64>,
    /// Half width of the narrow band in voxels.
    pub band: f64,
    /// Sub-leaf culling levels, 0, 1 or 2 (the same bytes at every setting).
    pub sub_leaf: u8,
    /// Also write the `density` fog volume.
    pub fog: bool,
    /// Store real values as halves.
    pub half: bool,
    /// The compression of the value blocks (plans written before this field read as the
    /// default, blosc).
    #[serde(default)]
    pub compression: Compression,
    /// 128³ blocks per tile; `None`: as many as fit `max_memory`.
    pub tile_blocks: Option<usize>,
    /// Peak memory per tile to aim for (default: half of the planning machine's memory);
    /// only used to choose `tile_blocks`.
    pub max_memory: Option<u64>,
}

impl Default for PlanOptions {
    fn default() -> PlanOptions {
        PlanOptions {
            res: Some(256),
            voxel_size: None,
            band: DEFAULT_BAND,
            sub_leaf: 1,
            fog: false,
            half: false,
            compression: Compression::default(),
            tile_blocks: None,
            max_memory: None,
        }
    }
}

impl PlanOptions {
    /// The resolution (an error unless exactly one of `res` and `voxel_size` is given).
    pub fn resolution(&self) -> Result<Resolution, super::Error> {
        match (self.res, self.voxel_size) {
            (Some(n), None) => Ok(Resolution::Voxels(n)),
            (None, Some(h)) => Ok(Resolution::VoxelSize(h)),
            _ => Err(super::Error::Tiling(
                "a plan needs exactly one of a resolution and a voxel size".into(),
            )),
        }
    }

    /// The writer's options.
    pub fn write_options(&self) -> WriteOptions {
        WriteOptions {
            half: self.half,
            compression: self.compression,
            ..WriteOptions::default()
        }
    }

    /// What the `.vdb` file holds and how it is written.
    pub fn vdb_options(&self) -> VdbOptions {
        VdbOptions {
            fog: self.fog,
            write: self.write_options(),
        }
    }
}

/// One tile of a plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanTile {
    /// Origins of its 128³ blocks, in file order.
    pub cells: Vec<[i32; 3]>,
    /// Estimated peak memory of building it (bytes).
    pub estimated_peak_bytes: u64,
}

/// The tiles of a distributed build and the hash of everything that fixes its bytes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TilePlan {
    /// [`PLAN_FORMAT`].
    pub format: u32,
    /// The version of the Whorl that made it.
    pub whorl_version: String,
    /// The model's name for reports.
    pub name: String,
    /// The model.
    pub model: PlanModel,
    /// The options.
    pub options: PlanOptions,
    /// The voxel size the options give.
    pub voxel_size: f64,
    /// 128³ blocks per tile.
    pub tile_blocks: usize,
    /// Estimated peak memory of the untiled build (bytes).
    pub estimated_untiled_peak_bytes: u64,
    /// Straddling 128³ blocks.
    pub cell_count: usize,
    /// The tiles, in file order.
    pub tiles: Vec<PlanTile>,
    /// The surface box within one voxel (min then max corner) the lattice was laid over,
    /// covered by the hash, so that each step plans without searching it again (the search
    /// is most of the serial time). A plan without one is searched for, and refused for its
    /// hash if it was made before the box was stored: plan again.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surface_box: Option<[[f32; 3]; 2]>,
    /// 32 hex digits: FNV-1a (128-bit) of the Whorl version, the model (name, seed,
    /// parameters, and the bytes of its scene and parameter files), the options that fix the
    /// bytes, the voxel size and every tile's blocks.
    pub hash: String,
}

/// Everything that can stop a distributed build step.
#[derive(Debug, thiserror::Error)]
pub enum TilesError {
    /// Resolving, compiling or planning the model failed.
    #[error(transparent)]
    Build(#[from] super::Error),
    /// A file of the model (scene, parameters) or the plan could not be read.
    #[error("cannot read {path}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The plan file is not a plan this Whorl reads.
    #[error("{path} is not a usable tile plan: {what}")]
    PlanFormat {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// The plan was made by another version of Whorl.
    #[error(
        "the plan was made by Whorl {plan}, this is Whorl {this}: make a new plan with this binary"
    )]
    Version {
        /// The plan's version.
        plan: String,
        /// This binary's.
        this: String,
    },
    /// The plan's hash is not what this binary computes for its model and options.
    #[error(
        "the plan's hash {plan} is not {this}, the hash this binary computes for its model and options: the model, its scene or parameter file, or the plan changed since it was made (make a new plan)"
    )]
    Mismatch {
        /// The plan's hash.
        plan: String,
        /// This binary's.
        this: String,
    },
    /// The tile range is empty or beyond the plan's tiles.
    #[error("the tiles {start}..{end} are not a non-empty range within the plan's {count} tiles")]
    Range {
        /// First tile.
        start: usize,
        /// End (exclusive).
        end: usize,
        /// The plan's tile count.
        count: usize,
    },
    /// A part file is unusable.
    #[error(transparent)]
    Part(#[from] PartError),
    /// A part was built for another plan.
    #[error("the part {path} was built for another plan (hash {found}; this plan's is {expected})")]
    Foreign {
        /// The part.
        path: PathBuf,
        /// Its plan hash.
        found: String,
        /// This plan's.
        expected: String,
    },
    /// Some tiles have no part.
    #[error("no part covers the tiles {start}..{end} (of the plan's {count})")]
    Gap {
        /// First missing tile.
        start: usize,
        /// End of the missing run (exclusive).
        end: usize,
        /// The plan's tile count.
        count: usize,
    },
    /// Two parts hold the same tile.
    #[error("the parts {first} and {second} both hold tile {tile}")]
    Overlap {
        /// One part.
        first: PathBuf,
        /// The other.
        second: PathBuf,
        /// A tile both hold.
        tile: usize,
    },
    /// Writing a file failed.
    #[error("cannot write {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Writing the `.vdb` failed.
    #[error("cannot write {path}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: VdbError,
    },
}

/// FNV-1a with 128-bit state: stable across platforms and releases.
struct Fnv128(u128);

impl Fnv128 {
    fn new() -> Fnv128 {
        Fnv128(0x6c62_272e_07bb_0142_62b8_2175_6295_c58d)
    }

    fn bytes(&mut self, b: &[u8]) {
        const PRIME: u128 = 0x0000_0000_0100_0000_0000_0000_0000_013b;
        for &x in b {
            self.0 = (self.0 ^ u128::from(x)).wrapping_mul(PRIME);
        }
    }

    /// A labelled, length-prefixed field (so fields cannot run into each other).
    fn field(&mut self, label: &str, b: &[u8]) {
        self.bytes(label.as_bytes());
        self.bytes(&(b.len() as u64).to_le_bytes());
        self.bytes(b);
    }
}

/// The hash as 16 bytes, from its hex form.
pub fn hash_bytes(hex: &str) -> Option<[u8; 16]> {
    if hex.len() != 32 {
        return None;
    }
    let v = u128::from_str_radix(hex, 16).ok()?;
    Some(v.to_be_bytes())
}

/// The hex form of a hash.
fn hash_hex(b: &[u8; 16]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

fn read_file(path: &Path) -> Result<Vec<u8>, TilesError> {
    std::fs::read(path).map_err(|source| TilesError::Read {
        path: path.to_path_buf(),
        source,
    })
}

/// A model compiled and planned for tiles: the part of [`super::prepare`] they need (not the
/// surface box to 1/8 voxel of the reports, whose search is most of the serial time).
struct Tiles {
    name: String,
    model: Model,
    plan: Plan,
    sample: SampleOptions,
}

/// Resolves, compiles and plans `spec` as [`super::prepare`] does (the same plan, so the
/// same tiles and bytes); a contact pair is refused.
fn prepare_tiles(
    spec: &ModelSpec,
    resolution: Resolution,
    band: f64,
    sub_leaf: SubLeaf,
    surface_box: Option<Aabb>,
) -> Result<Tiles, super::Error> {
    let (name, resolved) = spec.resolve()?;
    let tree = match resolved {
        Resolved::Tree(t) => t,
        Resolved::Pair(_) => {
            return Err(super::Error::Tiling(format!(
                "{name} is a contact pair: it is built untiled, never in tiles"
            )));
        }
    };
    let model = Model::compile(&tree).map_err(|source| super::Error::Compile {
        what: format!("the model {name}"),
        source,
    })?;
    let sample = match resolution {
        Resolution::VoxelSize(h) => SampleOptions::new(h, band)?,
        Resolution::Voxels(n) => SampleOptions::for_resolution(&model, n, band)?,
    };
    let sample = SampleOptions { sub_leaf, ..sample };
    let plan = match surface_box {
        Some(b) => crate::sample::plan_in_box(&model, &sample, b)?,
        None => crate::sample::plan(&model, &sample)?,
    };
    Ok(Tiles {
        name,
        model,
        plan,
        sample,
    })
}

/// The plan of `model` with `opts`, and the compiled and planned model it was computed from. With
/// `voxel_size` (a plan's, when it is recomputed), the model is prepared at that voxel size
/// rather than searching the surface box for `opts.res` again (the same voxel size, bit for
/// bit; the hash is still that of `opts`).
fn make_plan(
    model: &PlanModel,
    opts: &PlanOptions,
    voxel_size: Option<f64>,
    surface_box: Option<Aabb>,
) -> Result<(TilePlan, Tiles), TilesError> {
    let spec = model.spec()?;
    let sub_leaf = SubLeaf::from_levels(opts.sub_leaf).ok_or_else(|| {
        super::Error::Tiling(format!(
            "sub-leaf levels must be 0, 1 or 2, got {}",
            opts.sub_leaf
        ))
    })?;
    let max_memory = opts.max_memory.unwrap_or_else(super::default_max_memory);
    let k = match opts.tile_blocks {
        Some(0) => {
            return Err(super::Error::Tiling("a tile needs at least one block".into()).into());
        }
        Some(k) => k,
        None => crate::tiled::tile_blocks_for(max_memory),
    };
    let resolution = opts.resolution()?;
    let single = prepare_tiles(
        &spec,
        voxel_size.map_or(resolution, Resolution::VoxelSize),
        opts.band,
        sub_leaf,
        surface_box,
    )?;
    let name = single.name.clone();
    let cells: Vec<IVec3> = single.plan.cells().collect();
    if cells.is_empty() {
        return Err(super::Error::NoSurface {
            name: format!("the model {name}"),
            voxel_size: single.sample.voxel_size,
        }
        .into());
    }
    let order = crate::tiled::file_order(&single.plan);
    let tiles: Vec<PlanTile> = order
        .chunks(k)
        .map(|own| PlanTile {
            cells: own.iter().map(|&i| cells[i].to_array()).collect(),
            estimated_peak_bytes: crate::tiled::tile_peak_estimate(own.len()),
        })
        .collect();
    let mut h = Fnv128::new();
    h.field("format", &PLAN_FORMAT.to_le_bytes());
    h.field("whorl", env!("CARGO_PKG_VERSION").as_bytes());
    h.field("model", model.model.as_bytes());
    h.field("seed", &model.seed.to_le_bytes());
    for p in &model.params {
        h.field("param", p.as_bytes());
    }
    if let Some(f) = &model.params_file {
        h.field("params file", &read_file(f)?);
    }
    if let ModelSpec::Scene(path) = &spec {
        h.field("scene", &read_file(path)?);
    }
    match resolution {
        Resolution::Voxels(n) => h.field("res", &n.to_le_bytes()),
        Resolution::VoxelSize(v) => h.field("voxel size option", &v.to_bits().to_le_bytes()),
    }
    h.field("band", &opts.band.to_bits().to_le_bytes());
    h.field("sub-leaf", &[opts.sub_leaf]);
    h.field("fog", &[u8::from(opts.fog)]);
    h.field("half", &[u8::from(opts.half)]);
    h.field("compression", opts.compression.name().as_bytes());
    h.field("tile blocks", &(k as u64).to_le_bytes());
    h.field(
        "voxel size",
        &single.sample.voxel_size.to_bits().to_le_bytes(),
    );
    let b = single.plan.surface_box();
    let corners = [b.min.to_array(), b.max.to_array()];
    for x in corners.iter().flatten() {
        h.bytes(&x.to_bits().to_le_bytes());
    }
    for t in &tiles {
        h.field("tile", &(t.cells.len() as u64).to_le_bytes());
        for c in &t.cells {
            for x in c {
                h.bytes(&x.to_le_bytes());
            }
        }
    }
    let plan = TilePlan {
        format: PLAN_FORMAT,
        whorl_version: env!("CARGO_PKG_VERSION").to_string(),
        name,
        model: model.clone(),
        options: opts.clone(),
        voxel_size: single.sample.voxel_size,
        tile_blocks: k,
        estimated_untiled_peak_bytes: crate::tiled::untiled_peak_estimate(&single.plan),
        cell_count: cells.len(),
        tiles,
        surface_box: Some(corners),
        hash: hash_hex(&h.0.to_be_bytes()),
    };
    Ok((plan, single))
}

/// Plans the distributed build of `model` with `opts`: resolves and compiles the model, runs
/// the sampler's serial phase, cuts the straddling 128³ blocks in file order into tiles of
/// `opts.tile_blocks` blocks (or as many as fit `opts.max_memory`), and hashes what fixes the
/// output bytes.
pub fn plan(model: &PlanModel, opts: &PlanOptions) -> Result<TilePlan, TilesError> {
    Ok(make_plan(model, opts, None, None)?.0)
}

/// Recomputes `plan` with this binary and its model, and refuses when the hash differs.
fn replan(plan: &TilePlan) -> Result<Tiles, TilesError> {
    if plan.whorl_version != env!("CARGO_PKG_VERSION") {
        return Err(TilesError::Version {
            plan: plan.whorl_version.clone(),
            this: env!("CARGO_PKG_VERSION").to_string(),
        });
    }
    let opts = PlanOptions {
        // The tile size the plan chose (its memory budget was the planning machine's).
        tile_blocks: Some(plan.tile_blocks),
        ..plan.options.clone()
    };
    let known = plan.voxel_size.is_finite().then_some(plan.voxel_size);
    // The stored box (covered by the hash) spares the search; one that is not a box is
    // ignored, and the plan searched for, which the hash then refuses.
    let stored = plan
        .surface_box
        .filter(|[lo, hi]| (0..3).all(|a| lo[a].is_finite() && hi[a].is_finite() && lo[a] <= hi[a]))
        .map(|[lo, hi]| Aabb::new(glam::Vec3A::from(lo), glam::Vec3A::from(hi)));
    let (fresh, single) = make_plan(&plan.model, &opts, known, stored)?;
    // The stored tiles and figures must be the ones the hash covers, too.
    let same = fresh.tiles == plan.tiles
        && fresh.cell_count == plan.cell_count
        && fresh.name == plan.name
        && fresh.voxel_size.to_bits() == plan.voxel_size.to_bits()
        && fresh.surface_box.map(|c| c.map(|v| v.map(f32::to_bits)))
            == plan.surface_box.map(|c| c.map(|v| v.map(f32::to_bits)));
    if fresh.hash != plan.hash || !same {
        return Err(TilesError::Mismatch {
            plan: plan.hash.clone(),
            this: fresh.hash,
        });
    }
    Ok(single)
}

impl TilePlan {
    /// Reads a plan file (at most [`MAX_PLAN_BYTES`]).
    pub fn load(path: &Path) -> Result<TilePlan, TilesError> {
        let bad = |what: String| TilesError::PlanFormat {
            path: path.to_path_buf(),
            what,
        };
        let read = |source| TilesError::Read {
            path: path.to_path_buf(),
            source,
        };
        let meta = std::fs::metadata(path).map_err(read)?;
        if !meta.is_file() {
            return Err(bad("not a regular file".into()));
        }
        if meta.len() > MAX_PLAN_BYTES {
            return Err(bad(format!(
                "{} bytes, over the limit of {MAX_PLAN_BYTES}",
                meta.len()
            )));
        }
        let text = read_file(path)?;
        let plan: TilePlan = serde_json::from_slice(&text).map_err(|e| bad(e.to_string()))?;
        if plan.format != PLAN_FORMAT {
            return Err(bad(format!(
                "plan format {}, this Whorl reads format {PLAN_FORMAT}",
                plan.format
            )));
        }
        if hash_bytes(&plan.hash).is_none() {
            return Err(bad(format!(
                "the hash '{}' is not 32 hex digits",
                plan.hash
            )));
        }
        if plan.tiles.is_empty() || plan.tiles.len() > u32::MAX as usize {
            return Err(bad(format!("{} tiles", plan.tiles.len())));
        }
        Ok(plan)
    }

    /// Writes the plan as JSON (atomically, creating the folder).
    pub fn save(&self, path: &Path) -> Result<(), TilesError> {
        use std::io::Write;
        super::ensure_parent(path)?;
        let text = serde_json::to_string_pretty(self).expect("a plan encodes as JSON");
        crate::io::write_atomic(path, |w| {
            w.write_all(text.as_bytes())?;
            w.write_all(b"\n")
        })
        .map_err(|source| TilesError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// The hash as bytes.
    pub fn hash_bytes(&self) -> [u8; 16] {
        hash_bytes(&self.hash).unwrap_or([0; 16])
    }
}

/// The file name of the part of tiles `range`: `part-AAAAAA-BBBBBB.wpart` (end exclusive).
pub fn part_name(range: &Range<usize>) -> String {
    format!("part-{:06}-{:06}.wpart", range.start, range.end)
}

/// Whether `name` is the name of a part's temporary file (`.part-….wpart.tmp.HOST.PID`):
/// what a driver removes when no build of its own is running.
pub fn is_part_temporary(name: &str) -> bool {
    name.starts_with(".part-") && name.contains(".wpart.tmp.")
}

/// This machine's name for temporary file names (letters, digits, `-`, `_`; `host` if
/// unknown).
fn host_name() -> String {
    let raw = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .unwrap_or_default();
    let s: String = raw
        .trim()
        .chars()
        .filter(|c| c.is_ascii_alphanumeric() || *c == '-' || *c == '_')
        .take(64)
        .collect();
    if s.is_empty() { "host".into() } else { s }
}

/// A part built by [`build_part`].
#[derive(Clone, Debug)]
pub struct BuiltPart {
    /// The part file.
    pub path: PathBuf,
    /// Its tiles.
    pub tiles: Range<usize>,
    /// Its size in bytes.
    pub bytes: u64,
    /// Active voxels of its surface grid.
    pub active_voxels: u64,
    /// Seconds recomputing the plan (compile, bounds and the sampler's serial phase).
    pub plan_seconds: f64,
    /// Seconds sampling, in the narrow band, and encoding and writing.
    pub seconds: [f64; 3],
    /// Largest leaf count of a tile's sampled grid.
    pub max_tile_leaves: usize,
}

/// The sampler's counters as the words of a tile record.
fn counters_to_words(c: &Counters) -> Vec<u64> {
    let mut w = vec![c.levels.len() as u64];
    for l in &c.levels {
        w.extend([
            u64::from(l.size),
            l.visited,
            l.outside,
            l.inside,
            l.straddling,
        ]);
    }
    w.extend([
        c.leaves_evaluated,
        c.field_evaluations,
        c.attribute_evaluations,
        c.attribute_primitive_evaluations,
        c.primitive_evaluations,
        c.supporting_primitives,
        c.interval_evaluations,
        c.leaf_program_primitives,
    ]);
    w
}

/// The counters of a tile record's words (`None` when they do not have the layout of
/// `like`'s levels).
fn counters_from_words(w: &[u64], like: &Counters) -> Option<Counters> {
    let n = *w.first()? as usize;
    if n != like.levels.len() || w.len() != 1 + 5 * n + 8 {
        return None;
    }
    let mut c = Counters::new();
    c.levels = (0..n)
        .map(|i| {
            let l = &w[1 + 5 * i..6 + 5 * i];
            Some(LevelCounters {
                size: u32::try_from(l[0]).ok()?,
                visited: l[1],
                outside: l[2],
                inside: l[3],
                straddling: l[4],
            })
        })
        .collect::<Option<_>>()?;
    if c.levels
        .iter()
        .zip(&like.levels)
        .any(|(a, b)| a.size != b.size)
    {
        return None;
    }
    let s = &w[1 + 5 * n..];
    c.leaves_evaluated = s[0];
    c.field_evaluations = s[1];
    c.attribute_evaluations = s[2];
    c.attribute_primitive_evaluations = s[3];
    c.primitive_evaluations = s[4];
    c.supporting_primitives = s[5];
    c.interval_evaluations = s[6];
    c.leaf_program_primitives = s[7];
    Some(c)
}

/// Builds the tiles `range` of `plan` into one part file in `dir` (created if needed),
/// named [`part_name`]: written under a temporary name carrying the host and process id,
/// synced, then renamed. Refuses a plan whose hash this binary and model do not give.
/// `on_tile(done, total)` is called after each tile.
pub fn build_part(
    plan: &TilePlan,
    range: Range<usize>,
    dir: &Path,
    on_tile: &mut dyn FnMut(usize, usize),
) -> Result<BuiltPart, TilesError> {
    if range.start >= range.end || range.end > plan.tiles.len() {
        return Err(TilesError::Range {
            start: range.start,
            end: range.end,
            count: plan.tiles.len(),
        });
    }
    let t0 = Instant::now();
    let s = replan(plan)?;
    let plan_seconds = t0.elapsed().as_secs_f64();
    std::fs::create_dir_all(dir).map_err(|source| TilesError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let name = part_name(&range);
    let path = dir.join(&name);
    let tmp = dir.join(format!(
        ".{name}.tmp.{}.{}",
        host_name(),
        std::process::id()
    ));
    let io_err = |source| TilesError::Io {
        path: tmp.clone(),
        source,
    };
    let _ = std::fs::remove_file(&tmp);
    let result = (|| {
        let mut w = PartWriter::create(
            &tmp,
            plan.hash_bytes(),
            range.start as u32..range.end as u32,
            plan.options.fog,
            &plan.options.write_options(),
        )
        .map_err(io_err)?;
        let cells: Vec<IVec3> = s.plan.cells().collect();
        let index: HashMap<IVec3, usize> = s.plan.cell_index();
        let nb = NarrowBandOptions::default();
        let mut seconds = [0.0; 3];
        let mut active = 0;
        let mut max_leaves = 0;
        for (done, t) in range.clone().enumerate() {
            let own: Vec<usize> = plan.tiles[t]
                .cells
                .iter()
                .map(|c| index[&IVec3::from_array(*c)])
                .collect();
            let tile = crate::tiled::build_tile(&s.model, &s.plan, &nb, &cells, &index, &own);
            let tw = Instant::now();
            let meta = TileMeta {
                index: t as u32,
                sampled_leaves: tile.sampled_leaves as u64,
                seconds: [tile.sample_seconds, tile.level_set_seconds, 0.0],
                stats: counters_to_words(&tile.counters),
                ..Default::default()
            };
            w.add_tile(&meta, &tile.level_set).map_err(io_err)?;
            active += tile.level_set.surface().active_voxel_count();
            max_leaves = max_leaves.max(tile.sampled_leaves);
            seconds[0] += tile.sample_seconds;
            seconds[1] += tile.level_set_seconds;
            seconds[2] += tw.elapsed().as_secs_f64();
            on_tile(done + 1, range.len());
        }
        let tw = Instant::now();
        let header = w.finish().map_err(io_err)?;
        std::fs::rename(&tmp, &path).map_err(io_err)?;
        seconds[2] += tw.elapsed().as_secs_f64();
        Ok(BuiltPart {
            path: path.clone(),
            tiles: range.clone(),
            bytes: header.payload_len
                + crate::io::vdb::PART_HEADER_LEN
                + crate::io::vdb::PART_TRAILER_LEN,
            active_voxels: active,
            plan_seconds,
            seconds,
            max_tile_leaves: max_leaves,
        })
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// What [`assemble`] did.
#[derive(Clone, Debug)]
pub struct AssembleStats {
    /// The model's name.
    pub name: String,
    /// The voxel size.
    pub voxel_size: f64,
    /// The band half width in voxels.
    pub band: f64,
    /// The sampler's counters: the serial phase's plus every tile's, those of the untiled
    /// build.
    pub counters: Counters,
    /// Active voxels of the surface grid.
    pub active_voxels: u64,
    /// Leaves of the surface grid.
    pub leaf_count: u64,
    /// Tiles.
    pub tiles: usize,
    /// Part files.
    pub parts: usize,
    /// Bytes of the part files.
    pub part_bytes: u64,
    /// Largest leaf count of a tile's sampled grid.
    pub max_tile_leaves: u64,
    /// Topology bytes held while writing.
    pub topology_bytes: usize,
    /// Seconds the tiles took to sample, march and encode (summed over the parts).
    pub tile_seconds: [f64; 3],
    /// Seconds recomputing the plan.
    pub plan_seconds: f64,
    /// Seconds checking the parts (checksums).
    pub check_seconds: f64,
    /// Seconds gathering the parts' records and writing the file.
    pub write_seconds: f64,
}

/// The part files among `paths`: files as given, and in each folder its `part-*.wpart`
/// files (temporaries are skipped).
pub fn part_paths(paths: &[PathBuf]) -> Result<Vec<PathBuf>, TilesError> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let read = |source| TilesError::Read {
                path: p.clone(),
                source,
            };
            let mut found: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(read)?
                .filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|q| {
                    q.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with("part-") && n.ends_with(".wpart"))
                })
                .collect();
            found.sort();
            out.extend(found);
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

/// Checks `parts` against `plan` (this binary and model give its hash; each part's
/// checksum, size and plan hash; every tile in exactly one part) and writes `out`
/// atomically: byte for byte the untiled build of the plan's model and options.
pub fn assemble(
    plan: &TilePlan,
    parts: &[PathBuf],
    out: &Path,
) -> Result<AssembleStats, TilesError> {
    let t0 = Instant::now();
    let s = replan(plan)?;
    let plan_seconds = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let want = plan.hash_bytes();
    let mut files = Vec::with_capacity(parts.len());
    let mut part_bytes = 0;
    for p in parts {
        let f = PartFile::open(p)?;
        if f.header().plan_hash != want {
            return Err(TilesError::Foreign {
                path: p.clone(),
                found: hash_hex(&f.header().plan_hash),
                expected: plan.hash.clone(),
            });
        }
        part_bytes += std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
        files.push(f);
    }
    files.sort_by_key(|f| f.header().tiles);
    let count = plan.tiles.len();
    let mut next = 0usize;
    for (k, f) in files.iter().enumerate() {
        let r = f.header().range();
        if r.start > next {
            return Err(TilesError::Gap {
                start: next,
                end: r.start,
                count,
            });
        }
        if r.start < next {
            return Err(TilesError::Overlap {
                first: files[k - 1].path().to_path_buf(),
                second: f.path().to_path_buf(),
                tile: r.start,
            });
        }
        next = r.end;
    }
    if next < count {
        return Err(TilesError::Gap {
            start: next,
            end: count,
            count,
        });
    }
    if next > count {
        return Err(TilesError::Range {
            start: 0,
            end: next,
            count,
        });
    }
    let check_seconds = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    super::ensure_parent(out)?;
    crate::io::remove_stale_temporaries(out);
    let mut asm =
        Assembler::new(out, &plan.options.vdb_options()).map_err(|source| TilesError::Io {
            path: out.to_path_buf(),
            source,
        })?;
    let mut counters = s.plan.coarse_counters().clone();
    let mut active = 0u64;
    let mut leaves = 0u64;
    let mut max_leaves = 0u64;
    let mut tile_seconds = [0.0; 3];
    for f in &files {
        for m in asm.add(f)? {
            let c = counters_from_words(&m.stats, &counters).ok_or_else(|| PartError::Corrupt {
                path: f.path().to_path_buf(),
                what: format!(
                    "the counters of tile {} do not have the sampler's layout",
                    m.index
                ),
            })?;
            counters.add(&c);
            active += m.active_voxels;
            leaves += m.leaf_count;
            max_leaves = max_leaves.max(m.sampled_leaves);
            for (a, b) in tile_seconds.iter_mut().zip(m.seconds) {
                *a += b;
            }
        }
    }
    let coarse = narrow_band(s.plan.coarse_tiles(), &NarrowBandOptions::default());
    active += coarse.surface().active_voxel_count();
    if active == 0 {
        return Err(super::Error::NoSurface {
            name: format!("the model {}", plan.name),
            voxel_size: s.sample.voxel_size,
        }
        .into());
    }
    let topology_bytes = asm.topology_bytes();
    asm.finish(coarse).map_err(|source| TilesError::Write {
        path: out.to_path_buf(),
        source,
    })?;
    Ok(AssembleStats {
        name: plan.name.clone(),
        voxel_size: s.sample.voxel_size,
        band: s.sample.band,
        counters,
        active_voxels: active,
        leaf_count: leaves,
        tiles: count,
        parts: files.len(),
        part_bytes,
        max_tile_leaves: max_leaves,
        topology_bytes,
        tile_seconds,
        plan_seconds,
        check_seconds,
        write_seconds: t2.elapsed().as_secs_f64(),
    })
}
