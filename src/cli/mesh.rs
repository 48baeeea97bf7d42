//! `whorl mesh FILE.vdb -o OUT`: the iso-surface of a level-set grid of a `.vdb` file as a
//! mesh (`.ply`, `.obj` or `.glb`), with vertex colours and part ids when the file has
//! `color` and `part` grids. `whorl mesh MODEL -o OUT [--res N | --voxel-size H]`: the fast
//! mesh path of a model ([`whorl::pipeline::mesh_model`]: one-voxel band, no narrow band, no
//! attributes unless `--colors`). Prints the counts and the time of each step on stderr.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Result, bail};
use serde::Serialize;

use whorl::io::vdb::Select;
use whorl::mesh::{self, MeshOptions, MeshReport};
use whorl::pipeline::{FastMeshOptions, Resolution, mesh_model};

/// Options of `whorl mesh`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A .vdb file, or a built-in model name (see `whorl models`) or a .ron scene for the
    /// fast mesh path.
    pub input: String,
    /// The mesh to write: .ply, .obj or .glb.
    #[arg(short, long)]
    pub output: PathBuf,
    /// 0 keeps every triangle; up to 1 merges triangles where the surface is flat (the mesh
    /// stays closed).
    #[arg(long, default_value_t = 0.0)]
    pub adaptivity: f32,
    /// The iso-value of the distance, in world units.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub iso: f32,
    /// The float grid to mesh (default: `surface`, else the file's first level-set grid).
    #[arg(long)]
    pub grid: Option<String>,
    /// For a model: voxels along the longest side of its surface bounding box.
    #[arg(long, default_value_t = 256, conflicts_with = "voxel_size")]
    pub res: u32,
    /// For a model: the voxel size in world units (instead of --res).
    #[arg(long)]
    pub voxel_size: Option<f64>,
    /// For a model: also evaluate colours and part ids for the vertices (costs the colour
    /// evaluations; a .vdb file's `color` and `part` grids are used unless --no-attributes).
    #[arg(long)]
    pub colors: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Ignore the file's `color` and `part` grids (positions and normals only).
    #[arg(long)]
    pub no_attributes: bool,
    /// Extract this many times and report the fastest (for timing comparisons).
    #[arg(long, default_value_t = 1)]
    pub repeat: u32,
    /// Write a JSON report: counts, timings and the topology check.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

#[derive(Serialize)]
struct Report {
    input: String,
    grid: String,
    threads: usize,
    voxel_size: f64,
    leaf_count: usize,
    active_voxels: u64,
    vertices: usize,
    triangles: usize,
    adaptivity: f32,
    timings: Timings,
    triangles_per_second: f64,
    check: MeshReport,
    outputs: Vec<String>,
    /// Peak resident memory of the process (VmHWM), if known.
    peak_rss_bytes: Option<u64>,
}

#[derive(Serialize)]
struct Timings {
    read: f64,
    mesh: f64,
    write: f64,
}

/// Runs `whorl mesh`.
pub fn run(a: Args) -> Result<()> {
    if !(0.0..=1.0).contains(&a.adaptivity) {
        bail!("--adaptivity must be within [0, 1], got {}", a.adaptivity);
    }
    if a.repeat == 0 {
        bail!("--repeat must be at least 1");
    }
    if mesh::Format::from_path(&a.output).is_none() {
        bail!(
            "{}: the output must be a .ply, .obj or .glb file",
            a.output.display()
        );
    }
    let pool = super::thread_pool(a.threads)?;
    pool.install(|| run_in_pool(&a))
}

fn run_in_pool(a: &Args) -> Result<()> {
    super::check_outputs(|o| {
        o.input("the input", &a.input)
            .output("-o", &a.output, super::MESH_FORMATS)
            .maybe_output("--report", a.report.as_ref(), &[]);
    })?;
    let t0 = Instant::now();
    let opts = MeshOptions {
        iso: a.iso,
        adaptivity: a.adaptivity,
    };
    let output = a.output.as_path();
    if !a.input.ends_with(".vdb") {
        return fast_path(a, &opts);
    }
    let input = Path::new(&a.input);
    let select = Select {
        grid: a.grid.clone(),
        attributes: !a.no_attributes,
    };
    let file = super::read_level_set(input, &select)?;
    let ls = &file.level_set;
    let surface = ls.surface();
    let attrs = mesh::MeshAttributes {
        color: file.has_color,
        part: file.has_part,
    };
    let t_read = t0.elapsed().as_secs_f64();
    let mut best = f64::INFINITY;
    let mut m = mesh::Mesh::default();
    let stages = super::progress::StageBars::new(&a.input);
    for _ in 0..a.repeat {
        let t1 = Instant::now();
        m = mesh::extract_level_set_progress(ls, &opts, attrs, &stages);
        best = best.min(t1.elapsed().as_secs_f64());
    }
    let t2 = Instant::now();
    super::ensure_parent(&a.output)?;
    mesh::write(&m, &a.output)?;
    let t_write = t2.elapsed().as_secs_f64();
    let threads = rayon::current_num_threads();
    eprintln!(
        "{}: {} triangles, {} vertices from {} leaves (read {:.3} s, mesh {:.4} s on {} threads, {:.1} M triangles/s, write {:.3} s)",
        output.display(),
        m.triangle_count(),
        m.vertex_count(),
        surface.leaf_count(),
        t_read,
        best,
        threads,
        m.triangle_count() as f64 / best / 1e6,
        t_write
    );
    if let Some(path) = &a.report {
        let report = Report {
            input: a.input.clone(),
            grid: file.grid.clone(),
            threads,
            voxel_size: ls.voxel_size(),
            leaf_count: surface.leaf_count(),
            active_voxels: surface.active_voxel_count(),
            vertices: m.vertex_count(),
            triangles: m.triangle_count(),
            adaptivity: a.adaptivity,
            timings: Timings {
                read: t_read,
                mesh: best,
                write: t_write,
            },
            triangles_per_second: m.triangle_count() as f64 / best,
            check: mesh::check(&m),
            outputs: vec![output.display().to_string()],
            peak_rss_bytes: super::peak_rss_bytes(),
        };
        super::write_json(path, &report)?;
    }
    Ok(())
}

/// `whorl mesh MODEL`: the fast mesh path.
fn fast_path(a: &Args, opts: &MeshOptions) -> Result<()> {
    if a.grid.is_some() {
        bail!(
            "--grid chooses a grid of a .vdb file; {} is a model",
            a.input
        );
    }
    let spec = super::model_spec(&a.input)?;
    let fo = FastMeshOptions {
        resolution: match a.voxel_size {
            Some(h) => Resolution::VoxelSize(h),
            None => Resolution::Voxels(a.res),
        },
        attributes: a.colors,
        mesh: *opts,
    };
    let (m, st) = mesh_model(&spec, &fo)?;
    let t2 = Instant::now();
    super::ensure_parent(&a.output)?;
    mesh::write(&m, &a.output)?;
    let t_write = t2.elapsed().as_secs_f64();
    let [t_compile, t_sample, t_mesh] = st.seconds;
    eprintln!(
        "{}: {} triangles, {} vertices from {} leaves at voxel size {:.6} (fast path: compile {:.3} s, sample {:.3} s, {} field evaluations, mesh {:.4} s on {} threads, write {:.3} s)",
        a.output.display(),
        m.triangle_count(),
        m.vertex_count(),
        st.leaf_count,
        st.voxel_size,
        t_compile,
        t_sample,
        st.counters.field_evaluations,
        t_mesh,
        rayon::current_num_threads(),
        t_write
    );
    if let Some(path) = &a.report {
        let report = FastReport {
            input: &a.input,
            threads: rayon::current_num_threads(),
            voxel_size: st.voxel_size,
            leaf_count: st.leaf_count,
            field_evaluations: st.counters.field_evaluations,
            vertices: m.vertex_count(),
            triangles: m.triangle_count(),
            adaptivity: a.adaptivity,
            timings: FastTimings {
                compile: t_compile,
                sample: t_sample,
                mesh: t_mesh,
                write: t_write,
            },
            check: mesh::check(&m),
            outputs: vec![a.output.display().to_string()],
            peak_rss_bytes: super::peak_rss_bytes(),
        };
        super::write_json(path, &report)?;
    }
    Ok(())
}

/// The report of the fast path.
#[derive(Serialize)]
struct FastReport<'a> {
    input: &'a str,
    threads: usize,
    voxel_size: f64,
    leaf_count: usize,
    field_evaluations: u64,
    vertices: usize,
    triangles: usize,
    adaptivity: f32,
    timings: FastTimings,
    check: MeshReport,
    outputs: Vec<String>,
    peak_rss_bytes: Option<u64>,
}

#[derive(Serialize)]
struct FastTimings {
    compile: f64,
    sample: f64,
    mesh: f64,
    write: f64,
}
