//! `whorl mesh FILE.vdb -o OUT`: the iso-surface of a level-set grid of a `.vdb` file as a
//! mesh (`.ply`, `.obj` or `.glb`), with vertex colours and part ids when the file has
//! `color` and `part` grids. Prints the counts and the time of each step on stderr.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use serde::Serialize;

use crate::io::vdb::{self, GridData};
use crate::mesh::{self, MeshOptions, MeshReport};

/// Options of `whorl mesh`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The .vdb file.
    pub input: PathBuf,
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
    /// The float grid to mesh (when the file has none of that name: its only level set).
    #[arg(long, default_value = "surface")]
    pub grid: String,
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
    let file = vdb::read(&a.input).with_context(|| format!("cannot read {}", a.input.display()))?;
    let (grid, surface) = super::float_grid(&file, &a.input, &a.grid)?;
    let t = grid.transform.as_uniform().with_context(|| {
        format!(
            "the grid \"{}\" of {} has a non-uniform transform ({}); the mesher needs cubic voxels",
            grid.name,
            a.input.display(),
            grid.transform.map_type()
        )
    })?;
    // Attributes from the grids Whorl writes beside the surface, on the same lattice.
    let same_lattice = |g: &vdb::VdbGrid| g.transform.as_uniform() == Some(t);
    let color = file.grids.iter().find_map(|g| match &g.data {
        GridData::Vec3(c) if g.name == "color" && same_lattice(g) && !a.no_attributes => Some(c),
        _ => None,
    });
    let part = file.grids.iter().find_map(|g| match &g.data {
        GridData::Int(p) if g.name == "part" && same_lattice(g) && !a.no_attributes => Some(p),
        _ => None,
    });
    let t_read = t0.elapsed().as_secs_f64();
    let opts = MeshOptions {
        iso: a.iso,
        adaptivity: a.adaptivity,
    };
    let mut best = f64::INFINITY;
    let mut m = mesh::Mesh::default();
    for _ in 0..a.repeat {
        let t1 = Instant::now();
        m = mesh::extract_with(surface, t.voxel_size, &opts, color, part);
        best = best.min(t1.elapsed().as_secs_f64());
    }
    m.translate(t.origin.to_array());
    let t2 = Instant::now();
    super::ensure_parent(&a.output)?;
    mesh::write(&m, &a.output)?;
    let t_write = t2.elapsed().as_secs_f64();
    let threads = rayon::current_num_threads();
    eprintln!(
        "{}: {} triangles, {} vertices from {} leaves (read {:.3} s, mesh {:.4} s on {} threads, {:.1} M triangles/s, write {:.3} s)",
        a.output.display(),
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
            input: a.input.display().to_string(),
            grid: grid.name.clone(),
            threads,
            voxel_size: t.voxel_size,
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
            outputs: vec![a.output.display().to_string()],
            peak_rss_bytes: super::peak_rss_bytes(),
        };
        super::write_json(path, &report)?;
    }
    Ok(())
}
