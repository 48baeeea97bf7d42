//! `whorl render FILE.vdb|MODEL -o OUT.png`: a preview picture (and EXR layers) of a level
//! set, sampled from a model or read from a file.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Result, bail};

use whorl::io::vdb::{LevelSetFile, Select};
use whorl::level_set::LevelSet;
use whorl::render::{
    Image, RenderGrids, RenderOptions, SectionSpec, centre, render_grids_framed_with, section,
    turntable_views,
};

use super::args::ModelArgs;

/// Options of `whorl render`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A .vdb file, a built-in model name (see `whorl models`) or a .ron scene.
    pub input: String,
    /// The PNG to write (8-bit sRGB).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "800x600", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Camera azimuth about the y axis, degrees (0: looking from +z).
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    pub azimuth: f64,
    /// Camera elevation, degrees (positive: from above), within ±89.
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true)]
    pub elevation: f64,
    /// Vertical field of view, degrees.
    #[arg(long, default_value_t = 30.0)]
    pub fov: f64,
    /// Also write an OpenEXR with layers: beauty RGB, depth.Z, normal.XYZ, part.id (and
    /// thickness.T when the .vdb file has a `thickness` grid).
    #[arg(long)]
    pub exr: Option<PathBuf>,
    /// Write K views turning the azimuth by 360/K degrees each: OUT_000.png, OUT_001.png, …
    #[arg(long, value_name = "K")]
    pub turntable: Option<u32>,
    /// Supersamples per pixel along each axis at edges (antialiasing; 1 = none).
    #[arg(long, default_value_t = 2)]
    pub samples: u32,
    /// Ambient-occlusion rays per pixel (0 = none).
    #[arg(long, default_value_t = 8)]
    pub ao: u32,
    /// No shadows from the key light.
    #[arg(long)]
    pub no_shadows: bool,
    /// For a model: which one and how finely to sample it.
    #[command(flatten)]
    pub model_args: ModelArgs,
    /// Cut the level set with a plane and show the cut face: `x`, `y` or `z` (through the
    /// centre of the surface's box, removing the + side) or `px,py,pz,nx,ny,nz` (a point and
    /// a normal, world units; the side the normal points to is removed). Repeat to keep the
    /// intersection of the half-spaces.
    #[arg(long, value_name = "PLANE", value_parser = SectionSpec::parse, allow_hyphen_values = true)]
    pub section: Vec<SectionSpec>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Parses `WIDTHxHEIGHT` (each side 1..=16384).
fn parse_size(s: &str) -> Result<(u32, u32), String> {
    super::parse_size(s, 1, "800x600")
}

/// Runs the render.
pub fn run(a: Args) -> Result<()> {
    let pool = super::thread_pool(a.threads)?;
    pool.install(|| run_in_pool(&a))
}

/// The options of `a` other than the input.
fn options(a: &Args) -> RenderOptions {
    RenderOptions {
        width: a.size.0,
        height: a.size.1,
        azimuth: a.azimuth,
        elevation: a.elevation,
        fov_y: a.fov,
        samples: a.samples,
        ao_samples: a.ao,
        shadows: !a.no_shadows,
        ..RenderOptions::default()
    }
}

fn run_in_pool(a: &Args) -> Result<()> {
    super::check_outputs(|o| {
        o.maybe_input(
            "the input",
            Path::new(&a.input).is_file().then_some(&a.input),
        )
        .output("-o", &a.output, &[])
        .maybe_output("--exr", a.exr.as_ref(), &["exr"]);
    })?;
    let opts = options(a);
    opts.validate()?;
    if a.turntable == Some(0) {
        bail!("--turntable needs at least 1 view");
    }
    let t0 = Instant::now();
    let source = if a.input.ends_with(".vdb") {
        Source::File(Box::new(super::read_level_set(
            Path::new(&a.input),
            &Select::default(),
        )?))
    } else {
        Source::Model(Box::new(sample_model(&a.input, &a.model_args)?))
    };
    let t_ls = t0.elapsed().as_secs_f64();
    let grids = source.grids();
    let Some(c) = centre(&grids) else {
        bail!("{} has no surface to render", a.input);
    };
    let planes: Vec<_> = a.section.iter().map(|s| s.plane(c)).collect();
    let cut = (!planes.is_empty()).then(|| section(&grids, &planes));
    let grids = match &cut {
        Some(g) => RenderGrids {
            surface: g,
            ..grids
        },
        None => grids,
    };
    if grids.inside_box().is_none() {
        bail!("{}: the section leaves no surface to render", a.input);
    }
    let t1 = Instant::now();
    let views = match a.turntable {
        Some(k) => turntable_views(&grids, &opts, k),
        None => vec![opts],
    };
    let mut stats = whorl::render::TraceStats::default();
    let stages = super::progress::StageBars::new(&a.input);
    for (i, v) in views.iter().enumerate() {
        let img = render_grids_framed_with(&grids, v, None, &stages)?;
        stats.add(&img.stats);
        let (png, exr) = match a.turntable {
            Some(_) => (
                numbered(&a.output, i),
                a.exr.as_deref().map(|e| numbered(e, i)),
            ),
            None => (a.output.clone(), a.exr.clone()),
        };
        write(&img, &png, exr.as_deref())?;
    }
    eprintln!(
        "{}: {} image(s) of {}x{} in {:.2} s (level set {:.2} s to {}); {} rays, {:.1} φ samples and {:.1} empty-block jumps per ray (jumps by block edge 8, 16, 32, …: {:?})",
        a.input,
        views.len(),
        opts.width,
        opts.height,
        t1.elapsed().as_secs_f64(),
        t_ls,
        if matches!(source, Source::File(_)) {
            "read"
        } else {
            "sample"
        },
        stats.rays,
        stats.steps as f64 / stats.rays.max(1) as f64,
        stats.skips.iter().sum::<u64>() as f64 / stats.rays.max(1) as f64,
        stats.skips,
    );
    Ok(())
}

/// Where the level set comes from.
enum Source {
    /// Sampled from a model.
    Model(Box<LevelSet>),
    /// Read from a `.vdb` file.
    File(Box<LevelSetFile>),
}

impl Source {
    /// The grids to render: the level set with the file's `color`, `part` and `thickness`
    /// grids of the same transform when it has them.
    fn grids(&self) -> RenderGrids<'_> {
        match self {
            Source::Model(ls) => RenderGrids::level_set(ls),
            Source::File(f) => RenderGrids {
                color: f.has_color.then_some(f.level_set.color()),
                part: f.has_part.then_some(f.level_set.part()),
                thickness: f.other_float("thickness"),
                ..RenderGrids::level_set(&f.level_set)
            },
        }
    }
}

/// Builds a model (built-in name or scene, with its seed and parameters) into a level set
/// by the library's one path ([`whorl::pipeline::build`]): a contact pair comes out fitted.
pub(super) fn sample_model(model: &str, m: &ModelArgs) -> Result<LevelSet> {
    Ok(whorl::pipeline::build(&m.spec(model)?, &m.build_options())?.into_level_set())
}

/// Writes the PNG and, if asked, the EXR of an image.
pub(super) fn write(img: &Image, png: &Path, exr: Option<&Path>) -> Result<()> {
    super::ensure_parent(png)?;
    img.write_png(png)?;
    if let Some(e) = exr {
        super::ensure_parent(e)?;
        img.write_exr(e)?;
    }
    Ok(())
}

/// `out.png` → `out_007.png` (view `i` of a turntable).
fn numbered(path: &Path, i: usize) -> PathBuf {
    let stem = path
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let name = match path.extension() {
        Some(ext) => format!("{stem}_{i:03}.{}", ext.to_string_lossy()),
        None => format!("{stem}_{i:03}"),
    };
    path.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_names() {
        assert_eq!(parse_size("640x480"), Ok((640, 480)));
        assert!(parse_size("640").is_err() && parse_size("0x10").is_err());
        assert_eq!(
            numbered(Path::new("a/out.png"), 7),
            PathBuf::from("a/out_007.png")
        );
    }
}
