//! `whorl plan MODEL … -o plan.json` (the tiles of a distributed build) and
//! `whorl build --plan plan.json --tiles A..B --part-out DIR` (one part of it): see
//! docs/distributed.md.

use std::ops::Range;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use serde::Serialize;

use whorl::pipeline::{PlanModel, PlanOptions, TilePlan, build_part, plan};

use super::args::{ModelArgs, WriteArgs};

/// Options of `whorl plan`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A built-in model name (see `whorl models`) or a .ron scene (read again by every
    /// `whorl build --plan` and `whorl assemble`: on a cluster, a path they all see).
    pub model: String,
    /// The model and how finely to sample it.
    #[command(flatten)]
    pub model_args: ModelArgs,
    /// Sub-cell culling levels below the leaves, 0, 1 or 2 (the same bytes at every setting).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(0..=2))]
    pub sub_leaf: u8,
    /// The .vdb will also hold a `density` fog volume.
    #[arg(long)]
    pub fog: bool,
    /// How the .vdb will store its values.
    #[command(flatten)]
    pub write: WriteArgs,
    /// 128³ blocks per tile.
    #[arg(long, value_name = "K", conflicts_with = "max_memory", value_parser = clap::value_parser!(u64).range(1..=1 << 30))]
    pub tile_blocks: Option<u64>,
    /// Peak memory of building one tile to aim for, e.g. `2G` (default: half of this
    /// machine's memory); chooses the blocks per tile.
    #[arg(long, value_name = "SIZE", value_parser = super::build::parse_size)]
    pub max_memory: Option<u64>,
    /// The plan file to write (JSON).
    #[arg(short = 'o', long, value_name = "plan.json")]
    pub output: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Runs `whorl plan`.
pub fn run(a: Args) -> Result<()> {
    super::check_outputs(|o| {
        o.maybe_input("the model", super::model_file(&a.model))
            .maybe_input("the parameter file", a.model_args.param_file())
            .output("-o", &a.output, &["json"]);
    })?;
    let pool = super::thread_pool(a.threads)?;
    let t0 = Instant::now();
    let model = PlanModel {
        model: a.model.clone(),
        seed: a.model_args.param.seed,
        params: a.model_args.param.params.clone(),
        params_file: a.model_args.param.param_file.clone(),
    };
    let opts = PlanOptions {
        res: a.model_args.res_given(),
        voxel_size: a.model_args.voxel_size,
        band: a.model_args.band,
        sub_leaf: a.sub_leaf,
        fog: a.fog,
        half: a.write.half,
        compression: a.write.compression,
        tile_blocks: a.tile_blocks.map(|k| k as usize),
        max_memory: a.max_memory,
    };
    let p = pool.install(|| plan(&model, &opts))?;
    p.save(&a.output)?;
    let peak = p
        .tiles
        .iter()
        .map(|t| t.estimated_peak_bytes)
        .max()
        .unwrap_or(0);
    eprintln!(
        "{}: voxel size {:.6}, {} blocks in {} tiles of up to {} blocks (estimated peak {} MiB per tile), hash {}; {:.2} s",
        p.name,
        p.voxel_size,
        p.cell_count,
        p.tiles.len(),
        p.tile_blocks,
        peak >> 20,
        p.hash,
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Parses a tile range: `A..B` (B excluded), `A..=B` (B included) or one tile `A`.
pub fn parse_tiles(s: &str) -> std::result::Result<Range<usize>, String> {
    let bad = || format!("'{s}' is not a tile range: expected A..B (B excluded), A..=B or A");
    let num = |t: &str| t.trim().parse::<usize>().map_err(|_| bad());
    let r = if let Some((a, b)) = s.split_once("..=") {
        num(a)?..num(b)?.checked_add(1).ok_or_else(bad)?
    } else if let Some((a, b)) = s.split_once("..") {
        num(a)?..num(b)?
    } else {
        let a = num(s)?;
        a..a + 1
    };
    if r.start >= r.end {
        return Err(format!("the tile range '{s}' is empty"));
    }
    Ok(r)
}

/// The report of `whorl build --plan`.
#[derive(Serialize)]
struct PartReport {
    plan: String,
    part: String,
    tiles: [usize; 2],
    bytes: u64,
    active_voxels: u64,
    max_tile_leaves: usize,
    seconds_plan: f64,
    seconds_sample: f64,
    seconds_level_set: f64,
    seconds_write: f64,
    seconds_total: f64,
    threads: usize,
    peak_rss_bytes: Option<u64>,
}

/// `whorl build --plan PLAN --tiles A..B --part-out DIR [--report R.json]`.
pub fn build(
    plan_path: &std::path::Path,
    tiles: Range<usize>,
    dir: &std::path::Path,
    report: Option<&std::path::Path>,
) -> Result<()> {
    super::check_outputs(|o| {
        o.input("--plan", plan_path)
            .maybe_output("--report", report, &[]);
    })?;
    let t0 = Instant::now();
    let p = TilePlan::load(plan_path)?;
    let name = p.name.clone();
    let start = Instant::now();
    let quiet = !std::io::IsTerminal::is_terminal(&std::io::stderr());
    let part = build_part(&p, tiles, dir, &mut |d, t| {
        if quiet {
            eprintln!(
                "{name}: tile {d}/{t} of the part ({:.1} s)",
                start.elapsed().as_secs_f64()
            );
        }
    })
    .with_context(|| format!("cannot build the tiles of {}", plan_path.display()))?;
    eprintln!(
        "{}: tiles {}..{} into {} ({} bytes, {} active voxels), {:.2} s",
        name,
        part.tiles.start,
        part.tiles.end,
        part.path.display(),
        part.bytes,
        part.active_voxels,
        t0.elapsed().as_secs_f64()
    );
    if let Some(r) = report {
        super::write_json(
            r,
            &PartReport {
                plan: plan_path.display().to_string(),
                part: part.path.display().to_string(),
                tiles: [part.tiles.start, part.tiles.end],
                bytes: part.bytes,
                active_voxels: part.active_voxels,
                max_tile_leaves: part.max_tile_leaves,
                seconds_plan: part.plan_seconds,
                seconds_sample: part.seconds[0],
                seconds_level_set: part.seconds[1],
                seconds_write: part.seconds[2],
                seconds_total: t0.elapsed().as_secs_f64(),
                threads: rayon::current_num_threads(),
                peak_rss_bytes: super::peak_rss_bytes(),
            },
        )?;
    }
    Ok(())
}
