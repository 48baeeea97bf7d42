//! `whorl build MODEL`: sample a model into a narrow-band level set and write what was asked.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Result, bail};
use serde::Serialize;

use whorl::ops::ContactReport;
use whorl::pipeline::{self, BuildOptions, StagePeak, VdbOptions, prepare};
use whorl::sample::Counters;

use super::args::{ModelArgs, WriteArgs};

/// Options of `whorl build`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A built-in model name (see `whorl models`) or a .ron scene (not with --plan).
    #[arg(required_unless_present = "plan")]
    pub model: Option<String>,
    /// The model and how finely to sample it.
    #[command(flatten)]
    pub model_args: ModelArgs,
    /// Write a JSON report of counters and timings.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Sub-cell levels below the 8³ leaves culled by bounds before evaluating: 0 (whole
    /// leaves), 1 (4³ sub-cells) or 2 (4³ and 2³). The output is the same; only the work
    /// differs (for comparisons)
    #[arg(long, default_value = "1", value_parser = parse_sub_leaf)]
    pub sub_leaf: whorl::sample::SubLeaf,
    /// Write the grids (surface, color, part; density with --fog) to this .vdb file.
    #[arg(short = 'o', long)]
    pub output: Option<PathBuf>,
    /// Also write a `density` fog volume (0..1 across the band) for volume shaders.
    #[arg(long, requires = "output")]
    pub fog: bool,
    /// How the .vdb's values are stored.
    #[command(flatten)]
    pub write: WriteArgs,
    /// Render a preview picture of the level set (an 800x600 PNG; see `whorl render`).
    #[arg(long, value_name = "OUT.png")]
    pub preview: Option<PathBuf>,
    /// Write the iso-surface as a mesh with normals, colours and part ids (.ply, .obj or .glb).
    #[arg(long, value_name = "OUT.ply|.obj|.glb")]
    pub mesh: Option<PathBuf>,
    /// Peak memory to aim for, e.g. `8G`, `512M` (K, M, G, T: powers of 1024; plain number:
    /// bytes). When the untiled build is estimated to need more, the .vdb is built in tiles
    /// of 128³ blocks (same bytes). Default: half of the machine's memory.
    #[arg(long, value_name = "SIZE", value_parser = parse_size)]
    pub max_memory: Option<u64>,
    /// Always build in tiles of K 128³ blocks (for tests; the output is the same bytes).
    #[arg(long, value_name = "K", requires = "output", value_parser = clap::value_parser!(u64).range(1..=1 << 30))]
    pub tile_blocks: Option<u64>,
    /// Build tiles of this plan (`whorl plan`) into one part file (with --tiles and
    /// --part-out); the model and options are the plan's.
    #[arg(long, value_name = "plan.json", requires_all = ["tiles", "part_out"],
          conflicts_with_all = ["model", "voxel_size", "params", "param_file", "output", "preview", "mesh", "max_memory", "tile_blocks"])]
    pub plan: Option<PathBuf>,
    /// The plan's tiles to build: A..B (B excluded), A..=B, or A.
    #[arg(long, value_name = "A..B", requires = "plan", value_parser = super::plan::parse_tiles)]
    pub tiles: Option<std::ops::Range<usize>>,
    /// The folder of the part file (`part-AAAAAA-BBBBBB.wpart`).
    #[arg(long, value_name = "DIR", requires = "plan")]
    pub part_out: Option<PathBuf>,
}

/// Parses a memory size: a number (decimals allowed) with an optional K, M, G or T (powers
/// of 1024, case-insensitive, optionally followed by `B` or `iB`); no suffix means bytes.
pub fn parse_size(s: &str) -> std::result::Result<u64, String> {
    let bad = || format!("'{s}' is not a memory size: expected e.g. 8G, 512M, 64K or a byte count");
    let t = s.trim();
    let t = t
        .strip_suffix("iB")
        .or_else(|| t.strip_suffix("ib"))
        .or_else(|| t.strip_suffix(['B', 'b']))
        .unwrap_or(t);
    let (num, mult) = match t.chars().last() {
        Some(c) if c.is_ascii_alphabetic() => {
            let m: u64 = match c.to_ascii_uppercase() {
                'K' => 1 << 10,
                'M' => 1 << 20,
                'G' => 1 << 30,
                'T' => 1 << 40,
                _ => return Err(bad()),
            };
            (&t[..t.len() - 1], m)
        }
        _ => (t, 1),
    };
    if num.is_empty() || !num.chars().all(|c| c.is_ascii_digit() || c == '.') {
        return Err(bad());
    }
    let v: f64 = num.parse().map_err(|_| bad())?;
    let bytes = v * mult as f64;
    if !(bytes >= 1.0 && bytes < u64::MAX as f64) {
        return Err(format!("{}: it must be at least 1 byte", bad()));
    }
    Ok(bytes as u64)
}

/// `--sub-leaf`: the number of culled levels below the leaves, 0, 1 or 2.
fn parse_sub_leaf(s: &str) -> Result<whorl::sample::SubLeaf, String> {
    s.parse::<u8>()
        .ok()
        .and_then(whorl::sample::SubLeaf::from_levels)
        .ok_or_else(|| format!("expected 0, 1 or 2 culled levels, got '{s}'"))
}

/// The JSON report (DESIGN.md, command line).
#[derive(Serialize)]
struct Report {
    model: String,
    resolution: Option<u32>,
    voxel_size: f64,
    band_voxels: f64,
    seed: u64,
    threads: usize,
    bbox_min: [f32; 3],
    bbox_max: [f32; 3],
    active_voxels: u64,
    leaf_count: usize,
    primitive_count: usize,
    node_count: usize,
    field_evaluations: u64,
    dense_evaluations: u64,
    primitive_evaluations: u64,
    supporting_primitives_per_evaluation: f64,
    primitives_per_evaluation: f64,
    surface_mem_bytes: usize,
    bytes_per_active_voxel: f64,
    counters: Counters,
    timings: Timings,
    peak_rss_bytes: Option<u64>,
    /// The peak resident memory (VmHWM) at the end of each stage: a stage's own peak is
    /// its value when it is larger than the previous stage's.
    peak_rss_after: Vec<StagePeak>,
    grids: Vec<&'static str>,
    outputs: Vec<String>,
    /// The memory budget and, for a tiled build, its tiles.
    memory: MemoryReport,
}

/// Memory decisions of the build.
#[derive(Serialize)]
struct MemoryReport {
    max_memory_bytes: u64,
    estimated_untiled_peak_bytes: u64,
    tiled: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    tiles: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    tile_blocks: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    max_tile_leaves: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    topology_bytes: Option<usize>,
}

#[derive(Serialize, Default)]
struct Timings {
    compile: f64,
    bounds: f64,
    sample: f64,
    level_set: f64,
    /// Writing the .vdb file.
    #[serde(skip_serializing_if = "Option::is_none")]
    write: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    mesh: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    preview: Option<f64>,
    total: f64,
}

/// The report of a contact pair's build.
#[derive(Serialize)]
struct PairReport<'a> {
    model: &'a str,
    resolution: Option<u32>,
    voxel_size: f64,
    band_voxels: f64,
    seed: u64,
    threads: usize,
    active_voxels: u64,
    leaf_count: usize,
    field_evaluations: u64,
    contact: ContactReport,
    seconds_sample: f64,
    seconds_contact: f64,
    seconds_total: f64,
    peak_rss_bytes: Option<u64>,
    grids: Vec<&'static str>,
    outputs: Vec<String>,
}

/// Runs the build.
pub fn run(a: Args) -> Result<()> {
    let pool = super::thread_pool(a.threads)?;
    if let (Some(plan), Some(tiles), Some(dir)) = (&a.plan, &a.tiles, &a.part_out) {
        return pool.install(|| super::plan::build(plan, tiles.clone(), dir, a.report.as_deref()));
    }
    pool.install(|| build(&a))
}

/// The library's options for `a`.
fn options(a: &Args) -> BuildOptions {
    BuildOptions {
        resolution: a.model_args.resolution(),
        band: a.model_args.band,
        sub_leaf: a.sub_leaf,
        max_memory: a.max_memory,
        tile_blocks: a.tile_blocks.map(|k| k as usize),
    }
}

fn build(a: &Args) -> Result<()> {
    let model = a.model.as_deref().unwrap_or_default();
    super::check_outputs(|o| {
        o.maybe_input("the model", super::model_file(model))
            .maybe_input("the parameter file", a.model_args.param_file())
            .maybe_output("-o", a.output.as_ref(), &[])
            .maybe_output("--report", a.report.as_ref(), &[])
            .maybe_output("--preview", a.preview.as_ref(), &[])
            .maybe_output("--mesh", a.mesh.as_ref(), super::MESH_FORMATS);
    })?;
    let t0 = Instant::now();
    let spec = a.model_args.spec(model)?;
    let prepared = prepare(&spec, &options(a)).map_err(|e| match e {
        pipeline::Error::Tiling(m) if a.tile_blocks.is_some() => {
            anyhow::anyhow!("--tile-blocks: {m}")
        }
        e => e.into(),
    })?;
    let name = prepared.name().to_string();
    if let Some(why) = prepared.tiling_reason() {
        if a.mesh.is_some() || a.preview.is_some() {
            bail!(
                "{why}, and a tiled build writes only the .vdb: --mesh and --preview need the whole level set (run them with `whorl mesh` / `whorl render` on the .vdb, or raise --max-memory)"
            );
        }
        if a.output.is_none() {
            bail!("{why}, and a tiled build needs an output file (-o OUT.vdb)");
        }
    }
    let vdb_opts = VdbOptions {
        fog: a.fog,
        write: a.write.options(),
    };
    let mut outputs: Vec<String> = Vec::new();
    let stages = super::progress::StageBars::new(&name);
    let (mut stats, built) = match &a.output {
        Some(path) => {
            let mut progress = TileProgress::new(&name);
            let (stats, built) = prepared.write_vdb_with(
                path,
                &vdb_opts,
                &mut |d, t| progress.tile(d, t),
                &stages,
            )?;
            outputs.push(path.display().to_string());
            (stats, built)
        }
        None => {
            let built = prepared.build_with(&stages)?;
            (built.stats.clone(), Some(built))
        }
    };
    let mut t_mesh = None;
    let mut t_preview = None;
    if let Some(built) = &built {
        let ls = built.level_set();
        if let Some(path) = &a.mesh {
            let t = Instant::now();
            super::ensure_parent(path)?;
            let mesh = whorl::mesh::extract_level_set_progress(
                ls,
                &Default::default(),
                whorl::mesh::MeshAttributes::ALL,
                &stages,
            );
            whorl::mesh::write(&mesh, path)?;
            t_mesh = Some(t.elapsed().as_secs_f64());
            stats.peak_rss_after.push(StagePeak::now("mesh"));
            outputs.push(path.display().to_string());
        }
        if let Some(path) = &a.preview {
            let t = Instant::now();
            let img =
                whorl::render::render_with(ls, &whorl::render::RenderOptions::default(), &stages)?;
            super::render::write(&img, path, None)?;
            t_preview = Some(t.elapsed().as_secs_f64());
            stats.peak_rss_after.push(StagePeak::now("preview"));
            outputs.push(path.display().to_string());
        }
    }
    let grids = match &built {
        Some(b) => b.grid_names(&vdb_opts),
        None if a.fog => vec!["surface", "color", "part", "density"],
        None => vec!["surface", "color", "part"],
    };
    let resolution = a.model_args.res_given();
    if let Some(r) = &stats.contact {
        let active = stats.active_voxels;
        eprintln!(
            "{}: voxel size {:.6}, {} active voxels in {} leaves (union), {} field evaluations; \
             contact: {} voxels inside both, depth {:.6}, width {:.6}, amplitude {:.6}; {:.2} s",
            name,
            stats.voxel_size,
            active,
            stats.leaf_count,
            stats.counters.field_evaluations,
            r.interpenetration_voxels,
            r.depth_a,
            r.width,
            r.amplitude_a,
            t0.elapsed().as_secs_f64()
        );
        if let Some(path) = &a.report {
            let report = PairReport {
                model,
                resolution,
                voxel_size: stats.voxel_size,
                band_voxels: a.model_args.band,
                seed: a.model_args.param.seed,
                threads: rayon::current_num_threads(),
                active_voxels: active,
                leaf_count: stats.leaf_count,
                field_evaluations: stats.counters.field_evaluations,
                contact: *r,
                seconds_sample: stats.timings.sample,
                seconds_contact: stats.timings.level_set,
                seconds_total: t0.elapsed().as_secs_f64(),
                peak_rss_bytes: super::peak_rss_bytes(),
                grids,
                outputs,
            };
            super::write_json(path, &report)?;
        }
        return Ok(());
    }
    let active = stats.active_voxels;
    let counters = &stats.counters;
    let tiles = stats
        .tiles
        .as_ref()
        .map(|st| format!(", {} tiles of {} blocks", st.tiles, st.tile_blocks))
        .unwrap_or_default();
    eprintln!(
        "{}: voxel size {:.6}, {} active voxels in {} leaves, {} field evaluations ({:.2} per active voxel){tiles}, {:.2} s",
        name,
        stats.voxel_size,
        active,
        stats.leaf_count,
        counters.field_evaluations,
        counters.field_evaluations as f64 / active as f64,
        t0.elapsed().as_secs_f64()
    );
    if let Some(path) = &a.report {
        let m = stats.memory.expect("a single model has a memory plan");
        let bbox = stats.bbox.expect("a single model has a box");
        let report = Report {
            model: name.clone(),
            resolution,
            voxel_size: stats.voxel_size,
            band_voxels: stats.band,
            seed: a.model_args.param.seed,
            threads: rayon::current_num_threads(),
            bbox_min: bbox.min.to_array(),
            bbox_max: bbox.max.to_array(),
            active_voxels: active,
            leaf_count: stats.leaf_count,
            primitive_count: stats.primitive_count,
            node_count: stats.node_count,
            field_evaluations: counters.field_evaluations,
            dense_evaluations: stats.dense_evaluations,
            primitive_evaluations: counters.primitive_evaluations,
            supporting_primitives_per_evaluation: counters.supporting_per_evaluation(),
            primitives_per_evaluation: counters.primitives_per_evaluation(),
            surface_mem_bytes: stats.surface_mem_bytes,
            bytes_per_active_voxel: stats.surface_mem_bytes as f64 / active as f64,
            counters: counters.clone(),
            timings: Timings {
                compile: stats.timings.compile,
                bounds: stats.timings.bounds,
                sample: stats.timings.sample,
                level_set: stats.timings.level_set,
                write: stats.timings.write,
                mesh: t_mesh,
                preview: t_preview,
                total: t0.elapsed().as_secs_f64(),
            },
            peak_rss_bytes: super::peak_rss_bytes(),
            peak_rss_after: stats.peak_rss_after.clone(),
            grids,
            outputs,
            memory: MemoryReport {
                max_memory_bytes: m.max_memory_bytes,
                estimated_untiled_peak_bytes: m.estimated_untiled_peak_bytes,
                tiled: stats.tiles.is_some(),
                tiles: stats.tiles.map(|t| t.tiles),
                tile_blocks: stats.tiles.map(|t| t.tile_blocks),
                max_tile_leaves: stats.tiles.map(|t| t.max_tile_leaves),
                topology_bytes: stats.tiles.map(|t| t.topology_bytes),
            },
        };
        super::write_json(path, &report)?;
    }
    Ok(())
}

/// Progress of a tiled build: an indicatif bar with an ETA on a terminal, a plain line per
/// tile otherwise (which `whorl batch` shows as the job's progress).
struct TileProgress {
    name: String,
    bar: Option<indicatif::ProgressBar>,
    start: Instant,
}

impl TileProgress {
    fn new(name: &str) -> TileProgress {
        use std::io::IsTerminal;
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = indicatif::ProgressBar::new(0);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:30}] {pos}/{len} tiles, ETA {eta} {msg}",
                )
                .expect("a valid template")
                .progress_chars("=> "),
            );
            b
        });
        TileProgress {
            name: name.to_string(),
            bar,
            start: Instant::now(),
        }
    }

    fn tile(&mut self, done: usize, total: usize) {
        match &self.bar {
            Some(b) => {
                b.set_length(total as u64);
                b.set_position(done as u64);
                if done == total {
                    b.finish_and_clear();
                }
            }
            None => eprintln!(
                "{}: tile {done}/{total} ({:.1} s)",
                self.name,
                self.start.elapsed().as_secs_f64()
            ),
        }
    }
}
