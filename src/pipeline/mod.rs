//! The whole path from a model to a level set, in one place: what to build ([`ModelSpec`],
//! resolved once by [`ModelSpec::resolve`]), how ([`BuildOptions`]), and the calls
//! [`build`] (a level set in memory) and [`build_vdb`] (a `.vdb` file, built in tiles of
//! 128³ blocks when the untiled build is estimated over the memory budget). Contact pairs
//! (`anemone`) are built by both as two level sets fitted by contact (`pair`). The fast
//! mesh path (one-voxel band, no narrow band, mesh of the sampled field) is [`mesh_model`].
//!
//! The command line is a thin layer over this module: it parses, calls, and prints.

mod pair;
mod spec;
mod tiles;

use std::path::{Path, PathBuf};
use std::time::Instant;

pub use pair::{ContactBuild, contact_grids, pair_options, sample_pair};
pub use spec::{ModelParams, ModelSpec, PARAMETRIC, Resolved};
pub use tiles::{
    AssembleStats, BuiltPart, MAX_PLAN_BYTES, PLAN_FORMAT, PlanModel, PlanOptions, PlanTile,
    TilePlan, TilesError, assemble, build_part, hash_bytes, is_part_temporary, part_name,
    part_paths, plan,
};

use crate::blobtree::{Aabb, CompileError, Model};
use crate::grid::{LevelSet, Transform};
pub use crate::io::vdb::VdbOptions;
use crate::io::vdb::{
    FOG_NAME, GridClass, GridDataRef, TiledWriter, VdbError, density_from_level_set, write_grids,
    write_level_set_with,
};
use crate::level_set::{NarrowBandOptions, narrow_band_with};
use crate::mesh::{Mesh, MeshOptions};
use crate::ops::{ContactReport, OpsError};
use crate::sample::{Counters, DEFAULT_BAND, Plan, SampleError, SampleOptions, SubLeaf};

/// Everything that can stop a build.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The name is not a built-in model.
    #[error(transparent)]
    UnknownModel(#[from] crate::models::UnknownModel),
    /// The scene file could not be read or is not a valid scene.
    #[error(transparent)]
    Scene(#[from] crate::blobtree::scene::SceneError),
    /// A parameter file or assignment is bad, or the parameters cannot make the model.
    #[error(transparent)]
    Params(#[from] crate::models::ParamsError),
    /// Parameters were given to a model that takes none.
    #[error(
        "the model '{0}' has no parameters (--param/--params); the models with parameters are: murex"
    )]
    NoParameters(String),
    /// The tree does not compile.
    #[error("cannot compile {what}")]
    Compile {
        /// What was compiled ("the model murex").
        what: String,
        /// Why not.
        #[source]
        source: CompileError,
    },
    /// An option is out of range, or the surface is empty.
    #[error(transparent)]
    Options(#[from] SampleError),
    /// Sampling could not start.
    #[error("cannot sample {what}")]
    Sample {
        /// What was sampled.
        what: String,
        /// Why not.
        #[source]
        source: SampleError,
    },
    /// The model has no surface at this voxel size.
    #[error("{name} has no surface at voxel size {voxel_size}")]
    NoSurface {
        /// "the model murex", "the first model", …
        name: String,
        /// The voxel size.
        voxel_size: f64,
    },
    /// The contact of a pair failed.
    #[error("cannot model the contact")]
    Contact(#[source] OpsError),
    /// Building a contact pair failed.
    #[error("cannot build {name}")]
    Pair {
        /// The pair's name.
        name: String,
        /// Why.
        #[source]
        source: Box<Error>,
    },
    /// The build cannot be done the way it was asked (e.g. in memory, over the budget).
    #[error("{0}")]
    Tiling(String),
    /// Writing the `.vdb` failed.
    #[error("cannot write {path}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: VdbError,
    },
    /// An input/output error (creating the folder, spill files).
    #[error("cannot write {path}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

/// How finely to sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Resolution {
    /// Voxels along the longest side of the surface's bounding box (of both surfaces, for a
    /// pair).
    Voxels(u32),
    /// The voxel size in world units.
    VoxelSize(f64),
}

/// How to build.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildOptions {
    /// Resolution (default 256 voxels).
    pub resolution: Resolution,
    /// Half width of the narrow band in voxels (default [`DEFAULT_BAND`]).
    pub band: f64,
    /// Sub-leaf culling (the output is the same at every setting).
    pub sub_leaf: SubLeaf,
    /// Peak memory to aim for; `None`: half of the machine's memory
    /// ([`default_max_memory`]). Over it, [`build_vdb`] builds in tiles.
    pub max_memory: Option<u64>,
    /// Always build in tiles of this many 128³ blocks (same bytes; for tests).
    pub tile_blocks: Option<usize>,
}

impl Default for BuildOptions {
    fn default() -> BuildOptions {
        BuildOptions {
            resolution: Resolution::Voxels(256),
            band: DEFAULT_BAND,
            sub_leaf: SubLeaf::default(),
            max_memory: None,
            tile_blocks: None,
        }
    }
}

impl BuildOptions {
    /// The default options at `res` voxels along the longest side.
    pub fn at_resolution(res: u32) -> BuildOptions {
        BuildOptions {
            resolution: Resolution::Voxels(res),
            ..BuildOptions::default()
        }
    }

    /// The default options at voxel size `h` (world units).
    pub fn at_voxel_size(h: f64) -> BuildOptions {
        BuildOptions {
            resolution: Resolution::VoxelSize(h),
            ..BuildOptions::default()
        }
    }

    /// These options with a band half width of `band` voxels.
    pub fn band(self, band: f64) -> BuildOptions {
        BuildOptions { band, ..self }
    }
}

/// The memory decision of a build.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct MemoryPlan {
    /// The budget.
    pub max_memory_bytes: u64,
    /// The estimated peak of the untiled build.
    pub estimated_untiled_peak_bytes: u64,
    /// Blocks per tile when built in tiles.
    pub tile_blocks: Option<usize>,
    /// Whether the tiles were forced ([`BuildOptions::tile_blocks`]) rather than chosen by
    /// the budget.
    pub forced: bool,
}

/// What a tiled build did.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct TileStats {
    /// Tiles built.
    pub tiles: usize,
    /// Blocks per tile.
    pub tile_blocks: usize,
    /// The most leaves one tile held.
    pub max_tile_leaves: usize,
    /// Topology bytes the writer held.
    pub topology_bytes: usize,
}

/// Stage times of a build, in seconds.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Timings {
    /// Resolving and compiling the model.
    pub compile: f64,
    /// The surface bounding box.
    pub bounds: f64,
    /// Sampling (with the serial plan).
    pub sample: f64,
    /// The narrow band (for a pair: both bands are in `sample`, the contact here).
    pub level_set: f64,
    /// Writing the `.vdb`, when written.
    pub write: Option<f64>,
}

/// The peak resident memory at the end of one stage.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct StagePeak {
    /// The stage.
    pub stage: &'static str,
    /// Peak resident bytes (VmHWM) when it ended, if known.
    pub bytes: Option<u64>,
}

impl StagePeak {
    /// The peak now, at the end of `stage`.
    pub fn now(stage: &'static str) -> StagePeak {
        StagePeak {
            stage,
            bytes: peak_rss_bytes(),
        }
    }
}

/// Counters and timings of a build.
#[derive(Clone, Debug)]
pub struct BuildStats {
    /// The voxel size.
    pub voxel_size: f64,
    /// The band half width in voxels.
    pub band: f64,
    /// The surface bounding box (one tree only).
    pub bbox: Option<Aabb>,
    /// Active voxels of the surface (the union, for a pair).
    pub active_voxels: u64,
    /// Leaves of the surface.
    pub leaf_count: usize,
    /// Primitives of the compiled model (0 for a pair).
    pub primitive_count: usize,
    /// Nodes of the compiled model (0 for a pair).
    pub node_count: usize,
    /// The sampler's counters (of both samplings, for a pair).
    pub counters: Counters,
    /// What sampling every voxel would have cost.
    pub dense_evaluations: u64,
    /// Bytes of the surface grid in memory (of the writer's topology, when tiled).
    pub surface_mem_bytes: usize,
    /// Stage times.
    pub timings: Timings,
    /// Peak resident memory after each stage.
    pub peak_rss_after: Vec<StagePeak>,
    /// The memory decision (one tree only).
    pub memory: Option<MemoryPlan>,
    /// What the tiles did (tiled builds only).
    pub tiles: Option<TileStats>,
    /// The contact's findings (pairs only).
    pub contact: Option<ContactReport>,
}

/// What a build gives.
#[derive(Debug)]
// Built once per build and moved, never stored in bulk: the level set stays unboxed.
#[allow(clippy::large_enum_variant)]
pub enum Output {
    /// One tree's level set.
    LevelSet(LevelSet),
    /// A contact pair: both sampled objects and their contact.
    Contact(Box<ContactBuild>),
}

/// A built model.
#[derive(Debug)]
pub struct Built {
    /// The name for reports.
    pub name: String,
    /// The level set(s).
    pub output: Output,
    /// Counters and timings.
    pub stats: BuildStats,
}

impl Built {
    /// The level set to mesh, render or measure: for a pair, the union after contact.
    pub fn level_set(&self) -> &LevelSet {
        match &self.output {
            Output::LevelSet(ls) => ls,
            Output::Contact(c) => &c.contact.union,
        }
    }

    /// [`Built::level_set`], by value.
    pub fn into_level_set(self) -> LevelSet {
        match self.output {
            Output::LevelSet(ls) => ls,
            Output::Contact(c) => c.contact.union,
        }
    }

    /// The names of the grids [`Built::write_vdb`] writes with `out`.
    pub fn grid_names(&self, out: &VdbOptions) -> Vec<&'static str> {
        let mut g = match self.output {
            Output::LevelSet(_) => vec!["surface", "color", "part"],
            Output::Contact(_) => vec!["surface", "surface_a", "surface_b", "color", "part"],
        };
        if out.fog {
            g.push(FOG_NAME);
        }
        g
    }

    /// Writes the `.vdb` file (atomically, creating the folder): `surface`, `color`, `part`
    /// (and, for a pair, `surface_a` and `surface_b`; with fog, `density`).
    pub fn write_vdb(&self, path: &Path, out: &VdbOptions) -> Result<(), Error> {
        self.write_vdb_with(path, out, &crate::progress::NoProgress)
    }

    /// [`Built::write_vdb`], reporting the stage `"write"` of a single level set (a unit per
    /// leaf of every grid) to `progress`.
    pub fn write_vdb_with(
        &self,
        path: &Path,
        out: &VdbOptions,
        progress: &dyn crate::progress::Progress,
    ) -> Result<(), Error> {
        ensure_parent(path)?;
        let wrap = |source| Error::Write {
            path: path.to_path_buf(),
            source,
        };
        match &self.output {
            Output::LevelSet(ls) => write_level_set_with(path, ls, out, progress).map_err(wrap),
            Output::Contact(b) => {
                let c = &b.contact;
                let t = Transform::new(b.voxel_size, glam::DVec3::ZERO);
                let density = out.fog.then(|| density_from_level_set(c.union.surface()));
                let mut list = contact_grids(c);
                if let Some(d) = &density {
                    list.push((FOG_NAME, GridClass::FogVolume, GridDataRef::Float(d)));
                }
                write_grids(path, t, &list, &out.write).map_err(wrap)
            }
        }
    }
}

/// Creates the parent folder of an output path if needed.
pub fn ensure_parent(path: &Path) -> Result<(), Error> {
    if let Some(d) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(d).map_err(|source| Error::Io {
            path: d.to_path_buf(),
            source,
        })?;
    }
    Ok(())
}

/// Half of the machine's memory (`MemTotal` of /proc/meminfo), or 4 GiB if unknown.
pub fn default_max_memory() -> u64 {
    let total = std::fs::read_to_string("/proc/meminfo").ok().and_then(|s| {
        let line = s.lines().find(|l| l.starts_with("MemTotal:"))?;
        let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
        Some(kb * 1024)
    });
    total.map_or(4 << 30, |t| t / 2)
}

/// Peak resident memory of this process (Linux `VmHWM`), if known.
pub fn peak_rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// A build resolved, compiled and planned, before the work: [`Prepared::tile_blocks`] says
/// whether it will be built in tiles.
pub struct Prepared {
    name: String,
    start: Instant,
    opts: BuildOptions,
    kind: Kind,
}

enum Kind {
    Single(Box<Single>),
    Pair(Box<crate::models::ContactPair>),
}

struct Single {
    model: Model,
    plan: Plan,
    sample: SampleOptions,
    bbox: Aabb,
    memory: MemoryPlan,
    t_compile: f64,
    t_bounds: f64,
    plan_start: Instant,
    peaks: Vec<StagePeak>,
}

/// Resolves, compiles and plans `spec` (the serial phase of the sampler); a contact pair is
/// only resolved.
pub fn prepare(spec: &ModelSpec, opts: &BuildOptions) -> Result<Prepared, Error> {
    let start = Instant::now();
    let (name, resolved) = spec.resolve()?;
    let tree = match resolved {
        Resolved::Pair(pair) => {
            if opts.tile_blocks.is_some() {
                return Err(Error::Tiling(format!(
                    "tiled builds are not supported for the contact pair {name} (it is built untiled)"
                )));
            }
            return Ok(Prepared {
                name,
                start,
                opts: opts.clone(),
                kind: Kind::Pair(pair),
            });
        }
        Resolved::Tree(t) => t,
    };
    let model = Model::compile(&tree).map_err(|source| Error::Compile {
        what: format!("the model {name}"),
        source,
    })?;
    let t_compile = start.elapsed().as_secs_f64();
    let sample = match opts.resolution {
        Resolution::VoxelSize(h) => SampleOptions::new(h, opts.band)?,
        Resolution::Voxels(n) => SampleOptions::for_resolution(&model, n, opts.band)?,
    };
    let bbox = crate::sample::model_box(&model, (sample.voxel_size / 8.0) as f32)?;
    let sample = SampleOptions {
        sub_leaf: opts.sub_leaf,
        ..sample
    };
    let t_bounds = start.elapsed().as_secs_f64() - t_compile;
    let peaks = vec![StagePeak::now("bounds")];
    let plan_start = Instant::now();
    let plan = crate::sample::plan(&model, &sample)?;
    let max_memory = opts.max_memory.unwrap_or_else(default_max_memory);
    let estimate = crate::tiled::untiled_peak_estimate(&plan);
    let tile_blocks = match opts.tile_blocks {
        Some(k) => Some(k),
        None if estimate > max_memory => Some(crate::tiled::tile_blocks_for(max_memory)),
        None => None,
    };
    Ok(Prepared {
        name,
        start,
        opts: opts.clone(),
        kind: Kind::Single(Box::new(Single {
            model,
            plan,
            sample,
            bbox,
            memory: MemoryPlan {
                max_memory_bytes: max_memory,
                estimated_untiled_peak_bytes: estimate,
                tile_blocks,
                forced: opts.tile_blocks.is_some(),
            },
            t_compile,
            t_bounds,
            plan_start,
            peaks,
        })),
    })
}

impl Prepared {
    /// The name for reports.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The memory decision (`None` for a pair, always built in memory).
    pub fn memory(&self) -> Option<&MemoryPlan> {
        match &self.kind {
            Kind::Single(s) => Some(&s.memory),
            Kind::Pair(_) => None,
        }
    }

    /// Blocks per tile when the build goes in tiles (only [`Prepared::write_vdb`] can).
    pub fn tile_blocks(&self) -> Option<usize> {
        self.memory().and_then(|m| m.tile_blocks)
    }

    /// Why the build goes in tiles, in words (`None` when it does not).
    pub fn tiling_reason(&self) -> Option<String> {
        let m = self.memory()?;
        m.tile_blocks?;
        Some(if m.forced {
            "--tile-blocks builds in tiles".to_string()
        } else {
            format!(
                "the untiled build is estimated at {} MiB, over --max-memory {} MiB, so it is built in tiles",
                m.estimated_untiled_peak_bytes >> 20,
                m.max_memory_bytes >> 20
            )
        })
    }

    /// Builds the level set in memory. An error when the build must go in tiles
    /// ([`Prepared::tile_blocks`]): use [`Prepared::write_vdb`] then.
    pub fn build(self) -> Result<Built, Error> {
        self.build_with(&crate::progress::NoProgress)
    }

    /// [`Prepared::build`], reporting its stages (`"sample"`, `"level set"`) to `progress`.
    pub fn build_with(self, progress: &dyn crate::progress::Progress) -> Result<Built, Error> {
        if let Some(why) = self.tiling_reason() {
            return Err(Error::Tiling(format!(
                "{why}, and a tiled build writes only a .vdb file"
            )));
        }
        let Prepared {
            name,
            start: _,
            opts,
            kind,
        } = self;
        match kind {
            Kind::Pair(pair) => {
                let b =
                    sample_pair(&pair, opts.resolution, opts.band, opts.sub_leaf).map_err(|e| {
                        Error::Pair {
                            name: name.clone(),
                            source: Box::new(e),
                        }
                    })?;
                let u = &b.contact.union.surface();
                let stats = BuildStats {
                    voxel_size: b.voxel_size,
                    band: opts.band,
                    bbox: None,
                    active_voxels: u.active_voxel_count(),
                    leaf_count: u.leaf_count(),
                    primitive_count: 0,
                    node_count: 0,
                    counters: b.counters.clone(),
                    dense_evaluations: 0,
                    surface_mem_bytes: u.mem_bytes(),
                    timings: Timings {
                        sample: b.seconds[0],
                        level_set: b.seconds[1],
                        compile: 0.0,
                        bounds: 0.0,
                        write: None,
                    },
                    peak_rss_after: vec![StagePeak::now("contact")],
                    memory: None,
                    tiles: None,
                    contact: Some(b.contact.report),
                };
                Ok(Built {
                    name,
                    output: Output::Contact(Box::new(b)),
                    stats,
                })
            }
            Kind::Single(s) => {
                let mut s = *s;
                let sampled = s.plan.sample_all_with(&s.model, progress);
                let t_sample = s.plan_start.elapsed().as_secs_f64();
                s.peaks.push(StagePeak::now("sample"));
                let counters = sampled.counters.clone();
                let dense = sampled.dense_evaluations;
                let t2 = Instant::now();
                let ls = narrow_band_with(sampled, &NarrowBandOptions::default(), progress);
                let t_ls = t2.elapsed().as_secs_f64();
                s.peaks.push(StagePeak::now("level_set"));
                let active = ls.surface().active_voxel_count();
                if active == 0 {
                    return Err(Error::NoSurface {
                        name: format!("the model {name}"),
                        voxel_size: s.sample.voxel_size,
                    });
                }
                let stats = BuildStats {
                    voxel_size: s.sample.voxel_size,
                    band: s.sample.band,
                    bbox: Some(s.bbox),
                    active_voxels: active,
                    leaf_count: ls.surface().leaf_count(),
                    primitive_count: s.model.primitive_count(),
                    node_count: s.model.node_count(),
                    counters,
                    dense_evaluations: dense,
                    surface_mem_bytes: ls.surface().mem_bytes(),
                    timings: Timings {
                        compile: s.t_compile,
                        bounds: s.t_bounds,
                        sample: t_sample,
                        level_set: t_ls,
                        write: None,
                    },
                    peak_rss_after: s.peaks,
                    memory: Some(s.memory),
                    tiles: None,
                    contact: None,
                };
                Ok(Built {
                    name,
                    output: Output::LevelSet(ls),
                    stats,
                })
            }
        }
    }

    /// Builds into the `.vdb` file `path`, in tiles when [`Prepared::tile_blocks`] says so
    /// (the same bytes either way); `progress(done, total)` is called after each tile.
    /// Returns the level set too when it was built in memory.
    pub fn write_vdb(
        self,
        path: &Path,
        out: &VdbOptions,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<(BuildStats, Option<Built>), Error> {
        self.write_vdb_with(path, out, progress, &crate::progress::NoProgress)
    }

    /// [`Prepared::write_vdb`], reporting the stages of an untiled build (`"sample"`,
    /// `"level set"`, `"write"`) to `stages`.
    pub fn write_vdb_with(
        self,
        path: &Path,
        out: &VdbOptions,
        progress: &mut dyn FnMut(usize, usize),
        stages: &dyn crate::progress::Progress,
    ) -> Result<(BuildStats, Option<Built>), Error> {
        let Some(k) = self.tile_blocks() else {
            let mut built = self.build_with(stages)?;
            let t = Instant::now();
            built.write_vdb_with(path, out, stages)?;
            built.stats.timings.write = Some(t.elapsed().as_secs_f64());
            built.stats.peak_rss_after.push(StagePeak::now("write"));
            return Ok((built.stats.clone(), Some(built)));
        };
        let Prepared { name, kind, .. } = self;
        let Kind::Single(s) = kind else {
            unreachable!("pairs are never tiled")
        };
        let mut s = *s;
        ensure_parent(path)?;
        crate::io::remove_stale_temporaries(path);
        let writer = TiledWriter::new(path, out).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let st = crate::tiled::build_tiled(
            &s.model,
            &s.plan,
            &NarrowBandOptions::default(),
            k,
            writer,
            progress,
        )
        .map_err(|source| Error::Write {
            path: path.to_path_buf(),
            source,
        })?;
        let t_plan = s.plan_start.elapsed().as_secs_f64()
            - st.sample_seconds
            - st.level_set_seconds
            - st.write_seconds;
        if st.active_voxels == 0 {
            let _ = std::fs::remove_file(path);
            return Err(Error::NoSurface {
                name: format!("the model {name}"),
                voxel_size: s.sample.voxel_size,
            });
        }
        // Tiles sample, march and write in turn: one peak for the three.
        s.peaks.push(StagePeak::now("tiles"));
        Ok((
            BuildStats {
                voxel_size: s.sample.voxel_size,
                band: s.sample.band,
                bbox: Some(s.bbox),
                active_voxels: st.active_voxels,
                leaf_count: st.leaf_count,
                primitive_count: s.model.primitive_count(),
                node_count: s.model.node_count(),
                counters: st.counters.clone(),
                dense_evaluations: s.plan.dense_evaluations(),
                surface_mem_bytes: st.topology_bytes,
                timings: Timings {
                    compile: s.t_compile,
                    bounds: s.t_bounds,
                    sample: t_plan + st.sample_seconds,
                    level_set: st.level_set_seconds,
                    write: Some(st.write_seconds),
                },
                peak_rss_after: s.peaks,
                memory: Some(s.memory),
                tiles: Some(TileStats {
                    tiles: st.tiles,
                    tile_blocks: st.tile_blocks,
                    max_tile_leaves: st.max_tile_leaves,
                    topology_bytes: st.topology_bytes,
                }),
                contact: None,
            },
            None,
        ))
    }

    /// Seconds since [`prepare`] began.
    pub fn elapsed(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }
}

/// Builds `spec` into a level set in memory (an error when it is estimated over the memory
/// budget: build it into a file with [`build_vdb`] then).
pub fn build(spec: &ModelSpec, opts: &BuildOptions) -> Result<Built, Error> {
    prepare(spec, opts)?.build()
}

/// Builds `spec` into the `.vdb` file `path`, untiled or in tiles under the memory budget
/// (the same bytes either way).
pub fn build_vdb(
    spec: &ModelSpec,
    opts: &BuildOptions,
    path: &Path,
    out: &VdbOptions,
) -> Result<BuildStats, Error> {
    Ok(prepare(spec, opts)?.write_vdb(path, out, &mut |_, _| {})?.0)
}

/// Options of the fast mesh path ([`mesh_model`]).
#[derive(Clone, Debug, PartialEq)]
pub struct FastMeshOptions {
    /// Resolution (default 256 voxels).
    pub resolution: Resolution,
    /// Evaluate colour and part for the vertices (default off: positions and normals only).
    pub attributes: bool,
    /// The mesher's options.
    pub mesh: MeshOptions,
}

impl Default for FastMeshOptions {
    fn default() -> FastMeshOptions {
        FastMeshOptions {
            resolution: Resolution::Voxels(256),
            attributes: false,
            mesh: MeshOptions::default(),
        }
    }
}

/// What the fast mesh path did.
#[derive(Clone, Debug)]
pub struct FastMeshStats {
    /// The voxel size.
    pub voxel_size: f64,
    /// The sampler's counters.
    pub counters: Counters,
    /// Leaves of the sampled field.
    pub leaf_count: usize,
    /// Seconds: compile + bounds, sample, mesh.
    pub seconds: [f64; 3],
}

/// The fast mesh path: the model sampled with a one-voxel band (field only unless
/// `attributes`, whole leaves), and the mesh of the sampled field φ₀ = iso − f itself, with
/// no narrow band. The surface is the model's iso-surface as marching cubes on the sampled
/// values sees it (the level-set path meshes the fast-marched distance instead). A contact
/// pair has no fast path (its contact needs the narrow bands): an error.
pub fn mesh_model(
    spec: &ModelSpec,
    opts: &FastMeshOptions,
) -> Result<(Mesh, FastMeshStats), Error> {
    let t0 = Instant::now();
    let (name, resolved) = spec.resolve()?;
    let Resolved::Tree(tree) = resolved else {
        return Err(Error::Tiling(format!(
            "{name} is a contact pair: it has no fast mesh path (mesh it with `whorl build {name} --mesh OUT`)"
        )));
    };
    let model = Model::compile(&tree).map_err(|source| Error::Compile {
        what: format!("the model {name}"),
        source,
    })?;
    let band = 1.0;
    let sample = match opts.resolution {
        Resolution::VoxelSize(h) => SampleOptions::new(h, band)?,
        Resolution::Voxels(n) => SampleOptions::for_resolution(&model, n, band)?,
    };
    let sample = SampleOptions {
        attributes: opts.attributes,
        sub_leaf: SubLeaf::Whole,
        ..sample
    };
    let t_compile = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let s = crate::sample::sample(&model, &sample).map_err(|source| Error::Sample {
        what: format!("the model {name}"),
        source,
    })?;
    let t_sample = t1.elapsed().as_secs_f64();
    if s.phi.active_voxel_count() == 0 {
        return Err(Error::NoSurface {
            name: format!("the model {name}"),
            voxel_size: sample.voxel_size,
        });
    }
    let t2 = Instant::now();
    let h = sample.voxel_size;
    let mesh = if opts.attributes {
        crate::mesh::extract_with(&s.phi, h, &opts.mesh, Some(&s.color), Some(&s.part))
    } else {
        crate::mesh::extract(&s.phi, h, &opts.mesh)
    };
    let stats = FastMeshStats {
        voxel_size: h,
        counters: s.counters,
        leaf_count: s.phi.leaf_count(),
        seconds: [t_compile, t_sample, t2.elapsed().as_secs_f64()],
    };
    Ok((mesh, stats))
}
