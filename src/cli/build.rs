//! `whorl build MODEL`: sample a model into a narrow-band level set and write what was asked.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use serde::Serialize;

use crate::blobtree::Model;
use crate::level_set::{LevelSet, NarrowBandOptions, narrow_band};
use crate::sample::{Counters, DEFAULT_BAND, SampleOptions, model_box, plan};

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
    /// Sub-cell levels below the 8³ leaves culled by bounds before evaluating: 0 (whole
    /// leaves), 1 (4³ sub-cells) or 2 (4³ and 2³). The output is the same; only the work
    /// differs (for comparisons)
    #[arg(long, default_value = "1", value_parser = parse_sub_leaf)]
    pub sub_leaf: crate::sample::SubLeaf,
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
    /// Peak memory to aim for, e.g. `8G`, `512M` (K, M, G, T: powers of 1024; plain number:
    /// bytes). When the untiled build is estimated to need more, the .vdb is built in tiles
    /// of 128³ blocks (same bytes). Default: half of the machine's memory.
    #[arg(long, value_name = "SIZE", value_parser = parse_size)]
    pub max_memory: Option<u64>,
    /// Always build in tiles of K 128³ blocks (for tests; the output is the same bytes).
    #[arg(long, value_name = "K", requires = "output", value_parser = clap::value_parser!(u64).range(1..=1 << 30))]
    pub tile_blocks: Option<u64>,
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
fn parse_sub_leaf(s: &str) -> Result<crate::sample::SubLeaf, String> {
    s.parse::<u8>()
        .ok()
        .and_then(crate::sample::SubLeaf::from_levels)
        .ok_or_else(|| format!("expected 0, 1 or 2 culled levels, got '{s}'"))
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

/// The JSON report (docs/design.md, "The report").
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
    super::check_outputs(|o| {
        o.maybe_input("the model", super::model_file(&a.model))
            .maybe_input("the parameter file", a.param_file.as_ref())
            .maybe_output("-o", a.output.as_ref(), &[])
            .maybe_output("--report", a.report.as_ref(), &[])
            .maybe_output("--preview", a.preview.as_ref(), &[])
            .maybe_output("--mesh", a.mesh.as_ref(), super::MESH_FORMATS);
    })?;
    if let Some(pair) = crate::models::contact_pair(&a.model, a.seed) {
        if a.tile_blocks.is_some() {
            bail!(
                "--tile-blocks is not supported for the contact pair {} (it is built untiled)",
                a.model
            );
        }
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
        sub_leaf: a.sub_leaf,
        ..opts
    };
    let t_bounds = t0.elapsed().as_secs_f64() - t_compile;
    let peak = |stage| StagePeak {
        stage,
        bytes: super::peak_rss_bytes(),
    };
    let mut peaks = vec![peak("bounds")];
    let t1 = Instant::now();
    let plan = plan(&model, &opts)?;
    let max_memory = a.max_memory.unwrap_or_else(default_max_memory);
    let estimate = crate::tiled::untiled_peak_estimate(&plan);
    let tile_blocks = match a.tile_blocks {
        Some(k) => Some(k as usize),
        None if estimate > max_memory => Some(crate::tiled::tile_blocks_for(max_memory)),
        None => None,
    };
    let mut memory = MemoryReport {
        max_memory_bytes: max_memory,
        estimated_untiled_peak_bytes: estimate,
        tiled: tile_blocks.is_some(),
        tiles: None,
        tile_blocks: None,
        max_tile_leaves: None,
        topology_bytes: None,
    };
    if let Some(k) = tile_blocks {
        let why = if a.tile_blocks.is_some() {
            "--tile-blocks builds in tiles".to_string()
        } else {
            format!(
                "the untiled build is estimated at {} MiB, over --max-memory {} MiB, so it is built in tiles",
                estimate >> 20,
                max_memory >> 20
            )
        };
        if a.mesh.is_some() || a.preview.is_some() {
            bail!(
                "{why}, and a tiled build writes only the .vdb: --mesh and --preview need the whole level set (run them with `whorl mesh` / `whorl render` on the .vdb, or raise --max-memory)"
            );
        }
        let Some(path) = &a.output else {
            bail!("{why}, and a tiled build needs an output file (-o OUT.vdb)");
        };
        super::ensure_parent(path)?;
        let wopts = crate::io::vdb::WriteOptions {
            half: a.half,
            ..Default::default()
        };
        crate::io::remove_stale_temporaries(path);
        let writer = crate::io::vdb::TiledWriter::new(path, a.fog, &wopts)
            .with_context(|| format!("cannot write {}", path.display()))?;
        let mut progress = TileProgress::new(&src.name);
        let st = crate::tiled::build_tiled(
            &model,
            &plan,
            &NarrowBandOptions::default(),
            k,
            writer,
            &mut |done, total| progress.tile(done, total),
        )
        .with_context(|| format!("cannot write {}", path.display()))?;
        let t_plan = t1.elapsed().as_secs_f64()
            - st.sample_seconds
            - st.level_set_seconds
            - st.write_seconds;
        if st.active_voxels == 0 {
            let _ = std::fs::remove_file(path);
            bail!(
                "the model {} has no surface at voxel size {}",
                src.name,
                opts.voxel_size
            );
        }
        memory.tiles = Some(st.tiles);
        memory.tile_blocks = Some(st.tile_blocks);
        memory.max_tile_leaves = Some(st.max_tile_leaves);
        memory.topology_bytes = Some(st.topology_bytes);
        let counters = st.counters.clone();
        let active = st.active_voxels;
        eprintln!(
            "{}: voxel size {:.6}, {} active voxels in {} leaves, {} field evaluations ({:.2} per active voxel), {} tiles of {} blocks, {:.2} s",
            src.name,
            opts.voxel_size,
            active,
            st.leaf_count,
            counters.field_evaluations,
            counters.field_evaluations as f64 / active as f64,
            st.tiles,
            st.tile_blocks,
            t0.elapsed().as_secs_f64()
        );
        if let Some(rp) = &a.report {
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
                leaf_count: st.leaf_count,
                primitive_count: model.primitive_count(),
                node_count: model.node_count(),
                field_evaluations: counters.field_evaluations,
                dense_evaluations: plan.dense_evaluations(),
                primitive_evaluations: counters.primitive_evaluations,
                supporting_primitives_per_evaluation: counters.supporting_per_evaluation(),
                primitives_per_evaluation: counters.primitives_per_evaluation(),
                surface_mem_bytes: st.topology_bytes,
                bytes_per_active_voxel: st.topology_bytes as f64 / active as f64,
                counters,
                timings: Timings {
                    compile: t_compile,
                    bounds: t_bounds,
                    sample: t_plan + st.sample_seconds,
                    level_set: st.level_set_seconds,
                    write: Some(st.write_seconds),
                    mesh: None,
                    preview: None,
                    total: t0.elapsed().as_secs_f64(),
                },
                peak_rss_bytes: super::peak_rss_bytes(),
                // Tiles sample, march and write in turn: one peak for the three.
                peak_rss_after: {
                    peaks.push(peak("tiles"));
                    std::mem::take(&mut peaks)
                },
                grids: if a.fog {
                    vec!["surface", "color", "part", "density"]
                } else {
                    vec!["surface", "color", "part"]
                },
                outputs: vec![path.display().to_string()],
                memory,
            };
            super::write_json(rp, &report)?;
        }
        return Ok(());
    }
    let s = plan.sample_all(&model);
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
            memory,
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
