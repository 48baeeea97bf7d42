//! `whorl thickness FILE.vdb|MODEL`: local wall thickness of a level set (read from a file
//! or sampled from a model), with a JSON report, a histogram plot, a `.vdb` with a
//! `thickness` grid beside `surface`, a mesh coloured by thickness and a preview picture
//! with a colour-scale legend.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

use whorl::io::vdb::{
    self, GridClass, GridDataRef, MetaValue, Select, VdbGridRef, VdbTransform, WriteOptions,
};
use whorl::level_set::LevelSet;
use whorl::level_set::thickness::{
    Blocking, Report, ReportOptions, Thickness, ThicknessOptions, part_stats, profile, report,
    thickness_blocks, thickness_with, thickness_within,
};
use whorl::models::murex::GrowthAngle;
use whorl::render::chart::{
    ColorScale, HistogramStyle, legend, lin, surface_colors, write_histogram_png, write_profile_png,
};

use super::args::ModelArgs;

/// Options of `whorl thickness`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A .vdb file with a level set, a built-in model name (see `whorl models`) or a .ron scene.
    pub input: String,
    /// For a model: which one and how finely to sample it.
    #[command(flatten)]
    pub model_args: ModelArgs,
    /// For a .vdb: the level-set grid to measure (default: `surface`, else the file's first
    /// level-set grid).
    #[arg(long)]
    pub grid: Option<String>,
    /// Write a .vdb with the `surface` level set and the `thickness` grid (and, for a
    /// model, `color` and `part`).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Write the JSON report.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Write the histogram plot (PNG).
    #[arg(long)]
    pub histogram: Option<PathBuf>,
    /// Write the surface mesh with vertex colours by thickness (.ply, .obj or .glb).
    #[arg(long)]
    pub mesh: Option<PathBuf>,
    /// Write a preview picture coloured by thickness, with a colour-scale legend (PNG).
    #[arg(long)]
    pub preview: Option<PathBuf>,
    /// Preview size, WIDTHxHEIGHT.
    #[arg(long, default_value = "960x720", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Preview camera azimuth about the y axis, degrees.
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    pub azimuth: f64,
    /// Preview camera elevation, degrees.
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true)]
    pub elevation: f64,
    /// The minimum acceptable thickness (world units): thinner surface regions are
    /// reported (area, place) and drawn on the histogram.
    #[arg(long)]
    pub min: Option<f64>,
    /// The largest thickness to measure (world units): the inward march stops at half of it
    /// and thicker places are reported as saturated (default: measure everything).
    #[arg(long)]
    pub max_thickness: Option<f64>,
    /// About how many histogram bins.
    #[arg(long, default_value_t = 40)]
    pub bins: usize,
    /// Write the thickness profile along the shell's growth (PNG): thickness of the surface
    /// against the helico-spiral angle θ of the murex (a `murex` model, or a .vdb built from
    /// it with the same `--param`/`--params`); the table is in the report (`profile`).
    #[arg(long, value_name = "OUT.png")]
    pub profile: Option<PathBuf>,
    /// Width of the profile's rows in degrees of θ.
    #[arg(long, default_value_t = 10.0, value_name = "DEGREES")]
    pub profile_step: f64,
    /// For a .vdb: also read its `part` (and `color`) grids, for the statistics per part
    /// (a model's parts are always there).
    #[arg(long)]
    pub parts: bool,
    /// Peak memory to aim for in the measurement, e.g. `8G`, `512M` (as `whorl build
    /// --max-memory`). When the untiled measurement is estimated to need more, it runs by
    /// blocks with halos (the same values, bit for bit). Default: no limit (untiled).
    #[arg(long, value_name = "SIZE", value_parser = super::build::parse_size)]
    pub max_memory: Option<u64>,
    /// Always measure by cubic blocks of this edge in voxels (a multiple of 8; for tests and
    /// benchmarks: the values are the same).
    #[arg(long, value_name = "VOXELS", conflicts_with = "max_memory")]
    pub block: Option<u32>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Parses `WIDTHxHEIGHT` (each side 16..=16384).
fn parse_size(s: &str) -> Result<(u32, u32), String> {
    super::parse_size(s, 16, "960x720")
}

/// The report file: the thickness report plus where it came from.
#[derive(Serialize)]
struct FileReport<'a> {
    input: &'a str,
    /// World position of voxel (0, 0, 0).
    origin: [f64; 3],
    #[serde(flatten)]
    report: &'a Report,
    /// How the measurement ran: untiled or by blocks of an edge (voxels).
    blocking: Blocking,
    timings: Timings,
    peak_rss_bytes: Option<u64>,
    outputs: Vec<String>,
}

#[derive(Serialize, Default)]
struct Timings {
    level_set: f64,
    thickness: f64,
    report: f64,
    total: f64,
}

/// Runs the measurement.
pub fn run(a: Args) -> Result<()> {
    super::check_outputs(|o| {
        o.maybe_input(
            "the input",
            Path::new(&a.input).is_file().then_some(&a.input),
        )
        .maybe_output("-o", a.output.as_ref(), &[])
        .maybe_output("--report", a.report.as_ref(), &[])
        .maybe_output("--histogram", a.histogram.as_ref(), &[])
        .maybe_output("--mesh", a.mesh.as_ref(), super::MESH_FORMATS)
        .maybe_output("--preview", a.preview.as_ref(), &[])
        .maybe_output("--profile", a.profile.as_ref(), &[]);
    })?;
    let pool = super::thread_pool(a.threads)?;
    pool.install(|| measure(&a))
}

/// The level set to measure.
struct Input {
    ls: LevelSet,
    /// Whether the colour and part grids hold data (a sampled model).
    attributes: bool,
}

fn load(a: &Args) -> Result<Input> {
    if a.input.ends_with(".vdb") {
        let path = Path::new(&a.input);
        // The measure needs the distance only; the output file holds no attributes.
        let select = Select {
            grid: a.grid.clone(),
            attributes: a.parts,
        };
        let f = super::read_level_set(path, &select)?;
        return Ok(Input {
            ls: f.level_set,
            attributes: false,
        });
    }
    let ls = super::render::sample_model(&a.input, &a.model_args)?;
    Ok(Input {
        ls,
        attributes: true,
    })
}

fn measure(a: &Args) -> Result<()> {
    let t0 = Instant::now();
    let input = load(a)?;
    let t_ls = t0.elapsed().as_secs_f64();
    let ls = &input.ls;
    if ls.surface().active_voxel_count() == 0 {
        bail!("{} has no surface", a.input);
    }
    if let Some(m) = a.min
        && !(m.is_finite() && m > 0.0)
    {
        bail!("--min must be a thickness > 0, got {m}");
    }
    if !(a.profile_step.is_finite() && a.profile_step > 0.0 && a.profile_step <= 360.0) {
        bail!(
            "--profile-step must be within (0, 360] degrees, got {}",
            a.profile_step
        );
    }
    // The spiral of the profile (checked before the measurement).
    let growth = match &a.profile {
        Some(_) => Some(growth_angle(&a.input, &a.model_args)?),
        None => None,
    };
    let t1 = Instant::now();
    let opts = ThicknessOptions {
        max_thickness: a.max_thickness,
        ..ThicknessOptions::default()
    };
    let bars = super::progress::StageBars::new(&a.input);
    let (th, blocking) = match (a.max_memory, a.block) {
        (Some(m), _) => thickness_within(ls, &opts, m, &bars)?,
        (None, Some(b)) => (thickness_blocks(ls, &opts, b, &bars)?, Blocking::Blocks(b)),
        (None, None) => (thickness_with(ls, &opts, &bars)?, Blocking::Untiled),
    };
    let t_th = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let mut rep = report(
        &th,
        &ReportOptions {
            min_thickness: a.min,
            bins: a.bins,
        },
    );
    if input.attributes || a.parts {
        let names = if is_murex(&a.input) {
            whorl::models::murex::part::NAMES
        } else {
            &[]
        };
        rep.parts = part_stats(&th, ls.part(), names, rep.bin_width);
    }
    if let Some(g) = &growth {
        rep.profile = profile(&th, a.profile_step, |w| g.theta(w));
    }
    let t_rep = t2.elapsed().as_secs_f64();
    let mut outputs = Vec::new();

    if let Some(p) = &a.histogram {
        super::ensure_parent(p)?;
        let style = HistogramStyle {
            title: format!("LOCAL THICKNESS: {}", display_name(&a.input)),
            ..HistogramStyle::default()
        };
        write_histogram_png(p, &rep, &style)
            .with_context(|| format!("cannot write {}", p.display()))?;
        outputs.push(p.display().to_string());
    }
    if let Some(p) = &a.profile {
        super::ensure_parent(p)?;
        let style = HistogramStyle {
            title: format!(
                "THICKNESS ALONG THE GROWTH ANGLE: {}",
                display_name(&a.input)
            ),
            ..HistogramStyle::default()
        };
        write_profile_png(p, &rep.profile, &style)
            .with_context(|| format!("cannot write {}", p.display()))?;
        outputs.push(p.display().to_string());
    }
    if let Some(p) = &a.output {
        super::ensure_parent(p)?;
        write_vdb(p, &input, &th)?;
        outputs.push(p.display().to_string());
    }
    let scale = ColorScale::of(&rep);
    if let Some(p) = &a.mesh {
        super::ensure_parent(p)?;
        let mut mesh = whorl::mesh::extract_level_set_with(
            ls,
            &Default::default(),
            whorl::mesh::MeshAttributes::NONE,
        );
        mesh.colors = mesh
            .positions
            .par_iter()
            .map(|q| scale.color(th.at_world(DVec3::from(q.map(|v| v as f64)))))
            .collect();
        whorl::mesh::write(&mesh, p)?;
        outputs.push(p.display().to_string());
    }
    if let Some(p) = &a.preview {
        super::ensure_parent(p)?;
        preview(a, &input, &th, &scale, p)?;
        outputs.push(p.display().to_string());
    }
    let fmt = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.5}"));
    eprintln!(
        "{}: thickness min {} mean {} std {} max {} (world units) over {} voxels, {} saturated{}; {} thin regions{}; {:.2} s",
        a.input,
        fmt(rep.min),
        fmt(rep.mean),
        fmt(rep.std),
        fmt(rep.max),
        rep.measured_voxels,
        rep.saturated.voxels,
        rep.saturated
            .at_least
            .map_or(String::new(), |b| format!(" (>= {b})")),
        rep.thin_regions.len(),
        rep.area_below_min
            .map_or(String::new(), |ar| format!(", area below --min {ar:.5}")),
        t0.elapsed().as_secs_f64()
    );
    if let Some(p) = &a.report {
        outputs.push(p.display().to_string());
        let fr = FileReport {
            input: &a.input,
            origin: input.ls.transform().origin.to_array(),
            report: &rep,
            blocking,
            timings: Timings {
                level_set: t_ls,
                thickness: t_th,
                report: t_rep,
                total: t0.elapsed().as_secs_f64(),
            },
            peak_rss_bytes: super::peak_rss_bytes(),
            outputs,
        };
        super::write_json(p, &fr)?;
    }
    Ok(())
}

/// Whether the input is the built-in murex.
fn is_murex(input: &str) -> bool {
    input == "murex"
}

/// The murex's θ of growth for `--profile` (docs/thickness.md): the input must be the
/// murex, or a `.vdb` built from it with the same parameters.
fn growth_angle(input: &str, m: &ModelArgs) -> Result<GrowthAngle> {
    if !input.ends_with(".vdb") && !is_murex(input) {
        bail!(
            "--profile measures along the murex's growth: the input must be `murex` or a .vdb built from it (with the same --param/--params), got {input}"
        );
    }
    Ok(GrowthAngle::new(&m.param.model_params().murex()?))
}

fn display_name(input: &str) -> String {
    Path::new(input)
        .file_name()
        .map_or_else(|| input.to_string(), |s| s.to_string_lossy().into_owned())
}

fn write_vdb(path: &Path, input: &Input, th: &Thickness) -> Result<()> {
    let t = VdbTransform::Uniform(input.ls.transform());
    let mut meta = vec![
        ("units".to_string(), MetaValue::String("world".to_string())),
        (
            "description".to_string(),
            MetaValue::String(
                "local thickness (diameter of the largest inscribed ball containing the voxel); active = measured; inactive > 0 = saturated (at least that value)"
                    .to_string(),
            ),
        ),
    ];
    if let Some(b) = th.saturation {
        meta.push(("saturated_at_least".to_string(), MetaValue::Float(b)));
    }
    let mk = |name, class, data, metadata| VdbGridRef {
        name,
        class,
        transform: t,
        data,
        metadata,
    };
    let mut grids = vec![mk(
        "surface",
        GridClass::LevelSet,
        GridDataRef::Float(input.ls.surface()),
        &[][..],
    )];
    if input.attributes {
        grids.push(mk(
            "color",
            GridClass::Unknown,
            GridDataRef::Vec3(input.ls.color()),
            &[][..],
        ));
        grids.push(mk(
            "part",
            GridClass::Unknown,
            GridDataRef::Int(input.ls.part()),
            &[][..],
        ));
    }
    grids.push(mk(
        "thickness",
        GridClass::Unknown,
        GridDataRef::Float(&th.grid),
        &meta[..],
    ));
    vdb::write_refs(path, &grids, &WriteOptions::default())
        .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))
}

fn preview(a: &Args, input: &Input, th: &Thickness, scale: &ColorScale, path: &Path) -> Result<()> {
    use whorl::render::{RenderGrids, RenderOptions, render_grids};
    let colors = surface_colors(&input.ls, th, scale);
    let grids = RenderGrids {
        color: Some(&colors),
        thickness: Some(&th.grid),
        ..RenderGrids::level_set(&input.ls)
    };
    let opts = RenderOptions {
        width: a.size.0,
        height: a.size.1,
        azimuth: a.azimuth,
        elevation: a.elevation,
        fill: 0.8,
        ..RenderOptions::default()
    };
    let mut img = render_grids(&grids, &opts)?;
    // The legend, drawn in sRGB and composited into the linear beauty.
    let legend = legend(scale, th.saturation, img.height);
    let x0 = img.width.saturating_sub(legend.width + 8);
    let y0 = 8u32.min(img.height.saturating_sub(legend.height));
    for y in 0..legend.height.min(img.height) {
        for x in 0..legend.width.min(img.width) {
            let c = legend.pixel(x, y);
            let i = img.index(x0 + x, y0 + y);
            img.beauty[i] = lin(c.map(|v| v as f32 / 255.0));
        }
    }
    img.write_png(path)?;
    Ok(())
}
