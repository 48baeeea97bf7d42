//! `whorl thickness FILE.vdb|MODEL`: local wall thickness of a level set (read from a file
//! or sampled from a model), with a JSON report, a histogram plot, a `.vdb` with a
//! `thickness` grid beside `surface`, a mesh coloured by thickness and a preview picture
//! with a colour-scale legend.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use glam::{DVec3, IVec3, Vec3};
use rayon::prelude::*;
use serde::Serialize;

use crate::grid::{Grid, Transform};
use crate::io::vdb::{
    self, GridClass, GridDataRef, MetaValue, VdbGridRef, VdbTransform, WriteOptions,
};
use crate::level_set::LevelSet;
use crate::level_set::thickness::histogram::Image as Plot;
use crate::level_set::thickness::{
    HistogramStyle, Measure, Report, ReportOptions, Thickness, ThicknessOptions, report, thickness,
    write_histogram_png,
};
use crate::sample::DEFAULT_BAND;

/// Options of `whorl thickness`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A .vdb file with a level set, a built-in model name (see `whorl models`) or a .ron scene.
    pub input: String,
    /// For a model: voxels along the longest side of its surface bounding box.
    #[arg(long, default_value_t = 256, conflicts_with = "voxel_size")]
    pub res: u32,
    /// For a model: the voxel size in world units (instead of --res).
    #[arg(long)]
    pub voxel_size: Option<f64>,
    /// For a model: half width of the narrow band, in voxels.
    #[arg(long, default_value_t = DEFAULT_BAND)]
    pub band: f64,
    /// For a .vdb: the level-set grid to measure.
    #[arg(long, default_value = "surface")]
    pub grid: String,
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
        .maybe_output("--preview", a.preview.as_ref(), &[]);
    })?;
    let pool = super::thread_pool(a.threads)?;
    pool.install(|| measure(&a))
}

/// A level set with its index-to-world map.
struct Input {
    ls: LevelSet,
    transform: Transform,
    /// Whether the colour and part grids hold data (a sampled model).
    attributes: bool,
}

fn load(a: &Args) -> Result<Input> {
    if a.input.ends_with(".vdb") {
        let path = Path::new(&a.input);
        let ls = read_level_set(path, &a.grid)?;
        return Ok(Input {
            transform: ls.1,
            ls: ls.0,
            attributes: false,
        });
    }
    let ls = super::render::sample_model(&a.input, a.res, a.voxel_size, a.band)?;
    let h = ls.voxel_size;
    Ok(Input {
        ls,
        transform: Transform::new(h, DVec3::ZERO),
        attributes: true,
    })
}

/// Reads a level set from a `.vdb` file: the float grid `name` (or, when the file has no
/// grid of that name, its only level-set grid), with a uniform transform.
pub fn read_level_set(path: &Path, name: &str) -> Result<(LevelSet, Transform)> {
    let file =
        vdb::read(path).map_err(|e| anyhow::anyhow!("cannot read {}: {e}", path.display()))?;
    let (grid, surface) = super::float_grid(&file, path, name)?;
    let t = grid.transform.as_uniform().with_context(|| {
        format!(
            "the grid \"{}\" of {} has a non-uniform transform ({}); thickness needs cubic voxels",
            grid.name,
            path.display(),
            grid.transform.map_type()
        )
    })?;
    let bg = surface.background();
    if !(bg.is_finite() && bg > 0.0) {
        bail!(
            "the grid \"{}\" of {} is not a level set: its background is {bg} (expected the band's half width, > 0)",
            grid.name,
            path.display()
        );
    }
    let h = t.voxel_size;
    let ls = LevelSet {
        color: surface.topology_copy([0.0f32; 3]),
        part: surface.topology_copy(0i32),
        surface: surface.clone(),
        voxel_size: h,
        band: bg as f64 / h,
    };
    Ok((ls, t))
}

fn measure(a: &Args) -> Result<()> {
    let t0 = Instant::now();
    let input = load(a)?;
    let t_ls = t0.elapsed().as_secs_f64();
    let ls = &input.ls;
    if ls.surface.active_voxel_count() == 0 {
        bail!("{} has no surface", a.input);
    }
    if let Some(m) = a.min
        && !(m.is_finite() && m > 0.0)
    {
        bail!("--min must be a thickness > 0, got {m}");
    }
    let t1 = Instant::now();
    let opts = ThicknessOptions {
        max_thickness: a.max_thickness,
        ..ThicknessOptions::default()
    };
    let th = thickness(ls, &opts)?;
    let t_th = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let rep = report(
        &th,
        &ReportOptions {
            min_thickness: a.min,
            bins: a.bins,
            origin: input.transform.origin.to_array(),
        },
    );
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
    if let Some(p) = &a.output {
        super::ensure_parent(p)?;
        write_vdb(p, &input, &th)?;
        outputs.push(p.display().to_string());
    }
    let scale = ColorScale::of(&rep);
    if let Some(p) = &a.mesh {
        super::ensure_parent(p)?;
        let mut mesh = crate::mesh::extract(&ls.surface, ls.voxel_size, &Default::default());
        mesh.colors = mesh
            .positions
            .par_iter()
            .map(|q| scale.color(th.at_world(DVec3::from(q.map(|v| v as f64)))))
            .collect();
        mesh.translate(input.transform.origin.to_array());
        crate::mesh::write(&mesh, p)?;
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
            origin: input.transform.origin.to_array(),
            report: &rep,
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

fn display_name(input: &str) -> String {
    Path::new(input)
        .file_name()
        .map_or_else(|| input.to_string(), |s| s.to_string_lossy().into_owned())
}

fn write_vdb(path: &Path, input: &Input, th: &Thickness) -> Result<()> {
    let t = VdbTransform::Uniform(input.transform);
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
        GridDataRef::Float(&input.ls.surface),
        &[][..],
    )];
    if input.attributes {
        grids.push(mk(
            "color",
            GridClass::Unknown,
            GridDataRef::Vec3(&input.ls.color),
            &[][..],
        ));
        grids.push(mk(
            "part",
            GridClass::Unknown,
            GridDataRef::Int(&input.ls.part),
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

/// The colour scale of the pictures: thin red, through yellow and green, to thick blue;
/// saturated places purple.
#[derive(Clone, Copy, Debug)]
struct ColorScale {
    lo: f64,
    hi: f64,
}

/// sRGB control points of the scale, thin to thick.
const STOPS: [[f32; 3]; 5] = [
    [0.80, 0.10, 0.10],
    [0.96, 0.55, 0.12],
    [0.96, 0.88, 0.30],
    [0.35, 0.75, 0.55],
    [0.15, 0.35, 0.80],
];
/// sRGB colour of saturated places.
const SATURATED: [f32; 3] = [0.55, 0.30, 0.65];
/// sRGB colour where no thickness was found.
const NONE: [f32; 3] = [0.6, 0.6, 0.6];

fn lin(c: [f32; 3]) -> [f32; 3] {
    c.map(crate::color::srgb_to_linear)
}

impl ColorScale {
    /// From the surface map's range (the interior's if the surface has none).
    fn of(r: &Report) -> ColorScale {
        let lo = r.surface.min.or(r.min).unwrap_or(0.0);
        let hi = r.surface.max.or(r.max).unwrap_or(1.0).max(1e-12);
        // At least half the maximum wide, so that a nearly uniform wall does not show its
        // round-off as colours.
        let lo = lo.min(hi * 0.5).max(0.0);
        ColorScale { lo, hi }
    }

    /// sRGB colour at fraction `f` in [0, 1] of the scale.
    fn srgb_at(f: f64) -> [f32; 3] {
        let x = f.clamp(0.0, 1.0) as f32 * (STOPS.len() - 1) as f32;
        let i = (x.floor() as usize).min(STOPS.len() - 2);
        let u = x - i as f32;
        let (a, b) = (STOPS[i], STOPS[i + 1]);
        [
            a[0] + (b[0] - a[0]) * u,
            a[1] + (b[1] - a[1]) * u,
            a[2] + (b[2] - a[2]) * u,
        ]
    }

    /// Linear RGB colour of a measure.
    fn color(&self, m: Option<Measure>) -> [f32; 3] {
        lin(match m {
            Some(Measure::Value(v)) => Self::srgb_at((v as f64 - self.lo) / (self.hi - self.lo)),
            Some(Measure::Saturated(_)) => SATURATED,
            None => NONE,
        })
    }
}

/// Colours at the surface's active voxels: the thickness half a voxel inside the surface,
/// along the normal.
fn surface_colors(ls: &LevelSet, th: &Thickness, scale: &ColorScale) -> Grid<[f32; 3]> {
    let mut colors = ls.surface.topology_copy([0.0f32; 3]);
    let inv_h = (1.0 / ls.voxel_size) as f32;
    let surface = &ls.surface;
    colors.par_leaves_mut().enumerate().for_each_init(
        || surface.accessor(),
        |acc, (li, mut leaf)| {
            let src = surface.leaf(li);
            for o in src.value_mask().iter_ones() {
                let p = src.coord_of(o);
                let g = Vec3::new(
                    acc.get(p + IVec3::X) - acc.get(p - IVec3::X),
                    acc.get(p + IVec3::Y) - acc.get(p - IVec3::Y),
                    acc.get(p + IVec3::Z) - acc.get(p - IVec3::Z),
                )
                .normalize_or_zero();
                let q = p.as_vec3() - g * (src.get(o) * inv_h + 0.5);
                leaf.set_value(o, scale.color(th.at_index(q)));
            }
        },
    );
    colors
}

fn preview(a: &Args, input: &Input, th: &Thickness, scale: &ColorScale, path: &Path) -> Result<()> {
    use crate::render::{RenderGrids, RenderOptions, render_grids};
    let colors = surface_colors(&input.ls, th, scale);
    let grids = RenderGrids {
        surface: &input.ls.surface,
        transform: input.transform,
        color: Some(&colors),
        part: Some(&input.ls.part),
        thickness: Some(&th.grid),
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

/// The colour-scale legend: a vertical bar, thick at the top, with 5 labelled ticks in world
/// units, and the saturated swatch when a limit was set.
fn legend(scale: &ColorScale, saturation: Option<f32>, image_height: u32) -> Plot {
    let s = if image_height >= 600 { 2 } else { 1 };
    let bar_h = (image_height as i32 / 2).max(80);
    let (w, h) = (
        70 * s + 40,
        bar_h + 40 * s + if saturation.is_some() { 20 * s } else { 0 },
    );
    let mut img = Plot::blank(w as u32, h as u32, [255, 255, 255]);
    let black = [20, 20, 20];
    img.draw_text(6, 4, "THICKNESS", s, black);
    let (bx, by, bw) = (8, 14 * s, 14 * s);
    for y in 0..bar_h {
        let f = 1.0 - y as f64 / (bar_h - 1) as f64;
        let c = ColorScale::srgb_at(f).map(|v| (v * 255.0).round() as u8);
        img.fill_rect(bx, by + y, bx + bw, by + y, c);
    }
    let step = crate::level_set::thickness::report::nice_step((scale.hi - scale.lo) / 50.0);
    for k in 0..5 {
        let f = k as f64 / 4.0;
        let v = scale.lo + f * (scale.hi - scale.lo);
        let y = by + ((1.0 - f) * (bar_h - 1) as f64).round() as i32;
        img.fill_rect(bx + bw, y, bx + bw + 4 * s, y + s - 1, black);
        let decimals = if step >= 1.0 {
            0
        } else {
            (-step.log10().floor()) as usize
        };
        img.draw_text(
            bx + bw + 6 * s,
            y - 3 * s,
            &format!("{v:.decimals$}"),
            s,
            black,
        );
    }
    if let Some(b) = saturation {
        let y = by + bar_h + 8 * s;
        let c = SATURATED.map(|v| (v * 255.0).round() as u8);
        img.fill_rect(bx, y, bx + bw, y + 8 * s, c);
        img.draw_text(bx + bw + 6 * s, y, &format!(">= {b:.4}"), s, black);
    }
    img
}
