//! `whorl build MODEL`: sample a model into a narrow-band level set and write what was asked.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use serde::Serialize;

use crate::blobtree::Model;
use crate::level_set::{LevelSet, NarrowBandOptions, narrow_band};
use crate::sample::{Counters, DEFAULT_BAND, SampleOptions, model_box, sample};

/// Options of `whorl build`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A built-in model name (see `whorl models`) or a .ron scene.
    pub model: String,
    /// Voxels along the longest side of the model's surface bounding box.
    #[arg(long, default_value_t = 256, conflicts_with = "voxel_size")]
    pub res: u32,
    /// The voxel size in world units (instead of --res).
    #[arg(long)]
    pub voxel_size: Option<f64>,
    /// Half width of the narrow band, in voxels.
    #[arg(long, default_value_t = DEFAULT_BAND)]
    pub band: f64,
    /// Seed of the model's random choices (models without any ignore it; `murex` draws its
    /// bump jitter and axial spine bends from it).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Override one model parameter, KEY=VALUE with a RON value (repeatable; applied after
    /// --params). Only models with parameters (`murex`) take them.
    #[arg(long = "param", value_name = "KEY=VALUE")]
    pub params: Vec<String>,
    /// A RON file of model parameters (any subset of the fields, e.g. `(w_count: 5)`).
    #[arg(long = "params", value_name = "FILE.ron")]
    pub param_file: Option<PathBuf>,
    /// Write a JSON report of counters and timings.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Evaluate whole leaves instead of culling 4³ and 2³ sub-cells (for comparisons).
    #[arg(long)]
    pub no_sub_leaf: bool,
    /// Write the grids (surface, color, part; density with --fog) to this .vdb file.
    #[arg(short = 'o', long)]
    pub output: Option<PathBuf>,
    /// Also write a `density` fog volume (0..1 across the band) for volume shaders.
    #[arg(long, requires = "output")]
    pub fog: bool,
    /// Store float and vec3 values as 16-bit halves in the .vdb file.
    #[arg(long, requires = "output")]
    pub half: bool,
    /// Render a preview picture of the level set (an 800x600 PNG; see `whorl render`).
    #[arg(long, value_name = "OUT.png")]
    pub preview: Option<PathBuf>,
    /// Write the iso-surface as a mesh with normals, colours and part ids (.ply, .obj or .glb).
    #[arg(long, value_name = "OUT.ply|.obj|.glb")]
    pub mesh: Option<PathBuf>,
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
}

/// The peak resident memory at the end of one stage.
#[derive(Serialize)]
struct StagePeak {
    stage: &'static str,
    bytes: Option<u64>,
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

/// The built-in models whose tree depends on parameters (and the seed); [`model_source`]
/// builds them, everything else goes to [`super::load_model`].
const PARAMETRIC: &[&str] = &["murex"];

/// The tree of MODEL with its parameters (`--params FILE`, then each `--param KEY=VALUE`) and
/// seed; a model without parameters given any is an error naming the models that take them.
pub(super) fn model_source(
    model: &str,
    seed: u64,
    param_file: Option<&std::path::Path>,
    params: &[String],
) -> Result<super::ModelSource> {
    if model == "murex" {
        let p = murex_params(param_file, params)?;
        return Ok(super::ModelSource {
            name: model.to_string(),
            root: crate::models::murex::murex(&p, seed),
        });
    }
    if !params.is_empty() || param_file.is_some() {
        bail!(
            "the model '{model}' has no parameters (--param/--params); the models with parameters are: {}",
            PARAMETRIC.join(", ")
        );
    }
    super::load_model(model)
}

/// The murex parameters: the defaults, or `param_file`'s (a partial RON struct), then each
/// `KEY=VALUE` of `params` in order; the first bad file, key or value is the error.
pub(super) fn murex_params(
    param_file: Option<&std::path::Path>,
    params: &[String],
) -> Result<crate::models::murex::MurexParams> {
    use crate::models::murex::MurexParams;
    let mut p = match param_file {
        Some(f) => MurexParams::from_ron_file(f).map_err(anyhow::Error::msg)?,
        None => MurexParams::default(),
    };
    for kv in params {
        p.set_assignment(kv).map_err(anyhow::Error::msg)?;
    }
    Ok(p)
}

/// Runs the build.
pub fn run(a: Args) -> Result<()> {
    let pool = super::thread_pool(a.threads)?;
    pool.install(|| build(&a))
}

fn build(a: &Args) -> Result<()> {
    if let Some(pair) = crate::models::contact_pair(&a.model, a.seed) {
        return super::build_contact::build(a, &pair);
    }
    let t0 = Instant::now();
    let src = model_source(&a.model, a.seed, a.param_file.as_deref(), &a.params)?;
    let model = Model::compile(&src.root)
        .with_context(|| format!("cannot compile the model {}", a.model))?;
    let t_compile = t0.elapsed().as_secs_f64();
    let opts = match a.voxel_size {
        Some(h) => SampleOptions::new(h, a.band)?,
        None => SampleOptions::for_resolution(&model, a.res, a.band)?,
    };
    let bbox = model_box(&model, (opts.voxel_size / 8.0) as f32)?;
    let opts = SampleOptions {
        sub_leaf: !a.no_sub_leaf,
        ..opts
    };
    let t_bounds = t0.elapsed().as_secs_f64() - t_compile;
    let peak = |stage| StagePeak {
        stage,
        bytes: super::peak_rss_bytes(),
    };
    let mut peaks = vec![peak("bounds")];
    let t1 = Instant::now();
    let s = sample(&model, &opts)?;
    let t_sample = t1.elapsed().as_secs_f64();
    peaks.push(peak("sample"));
    let counters = s.counters.clone();
    let dense = s.dense_evaluations;
    let t2 = Instant::now();
    let ls: LevelSet = narrow_band(s, &NarrowBandOptions::default());
    let t_ls = t2.elapsed().as_secs_f64();
    peaks.push(peak("level_set"));
    let active = ls.surface.active_voxel_count();
    if active == 0 {
        bail!(
            "the model {} has no surface at voxel size {}",
            src.name,
            opts.voxel_size
        );
    }
    let mut outputs: Vec<String> = Vec::new();
    let mut t_write = None;
    if let Some(path) = &a.output {
        let t = Instant::now();
        super::ensure_parent(path)?;
        let opts = crate::io::vdb::WriteOptions {
            half: a.half,
            ..Default::default()
        };
        crate::io::vdb::write_level_set(path, &ls, a.fog, &opts)
            .with_context(|| format!("cannot write {}", path.display()))?;
        t_write = Some(t.elapsed().as_secs_f64());
        peaks.push(peak("write"));
        outputs.push(path.display().to_string());
    }
    let mut t_mesh = None;
    if let Some(path) = &a.mesh {
        let t = Instant::now();
        super::ensure_parent(path)?;
        let mesh = crate::mesh::extract_level_set(&ls, &Default::default());
        crate::mesh::write(&mesh, path)?;
        t_mesh = Some(t.elapsed().as_secs_f64());
        peaks.push(peak("mesh"));
        outputs.push(path.display().to_string());
    }
    let mut t_preview = None;
    if let Some(path) = &a.preview {
        let t = Instant::now();
        let img = crate::render::render(&ls, &crate::render::RenderOptions::default())?;
        super::render::write(&img, path, None)?;
        t_preview = Some(t.elapsed().as_secs_f64());
        peaks.push(peak("preview"));
        outputs.push(path.display().to_string());
    }
    let mem = ls.surface.mem_bytes();
    eprintln!(
        "{}: voxel size {:.6}, {} active voxels in {} leaves, {} field evaluations ({:.2} per active voxel), {:.2} s",
        src.name,
        opts.voxel_size,
        active,
        ls.surface.leaf_count(),
        counters.field_evaluations,
        counters.field_evaluations as f64 / active as f64,
        t0.elapsed().as_secs_f64()
    );
    if let Some(path) = &a.report {
        let report = Report {
            model: src.name.clone(),
            resolution: a.voxel_size.is_none().then_some(a.res),
            voxel_size: opts.voxel_size,
            band_voxels: opts.band,
            seed: a.seed,
            threads: rayon::current_num_threads(),
            bbox_min: bbox.min.to_array(),
            bbox_max: bbox.max.to_array(),
            active_voxels: active,
            leaf_count: ls.surface.leaf_count(),
            primitive_count: model.primitive_count(),
            node_count: model.node_count(),
            field_evaluations: counters.field_evaluations,
            dense_evaluations: dense,
            primitive_evaluations: counters.primitive_evaluations,
            supporting_primitives_per_evaluation: counters.supporting_per_evaluation(),
            primitives_per_evaluation: counters.primitives_per_evaluation(),
            surface_mem_bytes: mem,
            bytes_per_active_voxel: mem as f64 / active as f64,
            counters,
            timings: Timings {
                compile: t_compile,
                bounds: t_bounds,
                sample: t_sample,
                level_set: t_ls,
                write: t_write,
                mesh: t_mesh,
                preview: t_preview,
                total: t0.elapsed().as_secs_f64(),
            },
            peak_rss_bytes: super::peak_rss_bytes(),
            peak_rss_after: peaks,
            grids: if a.fog {
                vec!["surface", "color", "part", "density"]
            } else {
                vec!["surface", "color", "part"]
            },
            outputs,
        };
        super::write_json(path, &report)?;
    }
    Ok(())
}
