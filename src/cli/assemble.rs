//! `whorl assemble plan.json PARTS… -o OUT.vdb`: check the parts of a distributed build and
//! write the `.vdb` file (docs/distributed.md).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use serde::Serialize;

use whorl::pipeline::{TilePlan, assemble, part_paths};
use whorl::sample::Counters;

/// Options of `whorl assemble`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The plan (`whorl plan … -o plan.json`).
    pub plan: PathBuf,
    /// The part files (`whorl build --plan … --part-out DIR`), or folders of them.
    #[arg(required = true)]
    pub parts: Vec<PathBuf>,
    /// The .vdb file to write.
    #[arg(short = 'o', long)]
    pub output: PathBuf,
    /// Write a JSON report of counters and timings.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// The JSON report.
#[derive(Serialize)]
struct Report {
    model: String,
    voxel_size: f64,
    band_voxels: f64,
    active_voxels: u64,
    leaf_count: u64,
    field_evaluations: u64,
    primitive_evaluations: u64,
    counters: Counters,
    tiles: usize,
    parts: usize,
    part_bytes: u64,
    max_tile_leaves: u64,
    topology_bytes: usize,
    timings: Timings,
    peak_rss_bytes: Option<u64>,
    outputs: Vec<String>,
}

#[derive(Serialize)]
struct Timings {
    /// Recomputing the plan (compile, bounds, the sampler's serial phase).
    plan: f64,
    /// Checking the parts.
    check: f64,
    /// Gathering the parts and writing the file.
    write: f64,
    /// The tiles' sampling, summed over the parts.
    tiles_sample: f64,
    /// The tiles' narrow bands, summed over the parts.
    tiles_level_set: f64,
    /// The tiles' encoding, summed over the parts.
    tiles_encode: f64,
    total: f64,
}

/// Runs `whorl assemble`.
pub fn run(a: Args) -> Result<()> {
    super::check_outputs(|o| {
        o.input("the plan", &a.plan);
        for p in &a.parts {
            o.input("a part", p);
        }
        o.output("-o", &a.output, &["vdb"])
            .maybe_output("--report", a.report.as_ref(), &[]);
    })?;
    let pool = super::thread_pool(a.threads)?;
    let t0 = Instant::now();
    let plan = TilePlan::load(&a.plan)?;
    let parts = part_paths(&a.parts)?;
    let st = pool
        .install(|| assemble(&plan, &parts, &a.output))
        .with_context(|| format!("cannot assemble {}", a.output.display()))?;
    eprintln!(
        "{}: {} tiles from {} parts ({} bytes), {} active voxels in {} leaves, {} field evaluations, into {}; {:.2} s",
        st.name,
        st.tiles,
        st.parts,
        st.part_bytes,
        st.active_voxels,
        st.leaf_count,
        st.counters.field_evaluations,
        a.output.display(),
        t0.elapsed().as_secs_f64()
    );
    if let Some(r) = &a.report {
        super::write_json(
            r,
            &Report {
                model: st.name.clone(),
                voxel_size: st.voxel_size,
                band_voxels: st.band,
                active_voxels: st.active_voxels,
                leaf_count: st.leaf_count,
                field_evaluations: st.counters.field_evaluations,
                primitive_evaluations: st.counters.primitive_evaluations,
                counters: st.counters.clone(),
                tiles: st.tiles,
                parts: st.parts,
                part_bytes: st.part_bytes,
                max_tile_leaves: st.max_tile_leaves,
                topology_bytes: st.topology_bytes,
                timings: Timings {
                    plan: st.plan_seconds,
                    check: st.check_seconds,
                    write: st.write_seconds,
                    tiles_sample: st.tile_seconds[0],
                    tiles_level_set: st.tile_seconds[1],
                    tiles_encode: st.tile_seconds[2],
                    total: t0.elapsed().as_secs_f64(),
                },
                peak_rss_bytes: super::peak_rss_bytes(),
                outputs: vec![a.output.display().to_string()],
            },
        )?;
    }
    Ok(())
}
