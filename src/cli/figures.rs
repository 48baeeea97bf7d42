//! `whorl figures --out DIR`: the chapter's figures, one PNG per figure (see
//! [`whorl::figures`], which lists them and draws them), and with `--contact-sheet FILE`
//! every figure written, scaled down and packed in rows, in one PNG (the README's overview).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use whorl::figures::{self, FigureError, FigureOptions};

use super::args::ParamArgs;

/// Options of `whorl figures`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The folder to write the PNGs to (created if needed): fig-10.4.png, fig-10.5.png, …
    #[arg(long)]
    pub out: PathBuf,
    /// Only these figures (comma-separated ids such as `10.5,10.13b`; default: all).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Width of one panel in pixels (the height follows the figure's aspect; 10.13b's
    /// single panel is twice as large).
    #[arg(long, default_value_t = 400)]
    pub panel_width: u32,
    /// Voxels along the longest side of each panel's surface bounding box (10.13b: twice).
    #[arg(long, default_value_t = 192)]
    pub res: u32,
    /// The murex's seed and parameters (every figure of the shell uses them).
    #[command(flatten)]
    pub param: ParamArgs,
    /// Camera azimuth for every figure (degrees; default: each figure's own view).
    #[arg(long, allow_negative_numbers = true)]
    pub azimuth: Option<f64>,
    /// Camera elevation for every figure (degrees; default: each figure's own view).
    #[arg(long, allow_negative_numbers = true)]
    pub elevation: Option<f64>,
    /// Ambient-occlusion rays per pixel (Hammersley points, rotated per pixel).
    #[arg(long, default_value_t = 32)]
    pub ao: u32,
    /// Supersamples per axis at edge pixels (silhouettes, creases, shadow edges).
    #[arg(long, default_value_t = 3)]
    pub samples: u32,
    /// Also write every figure written, scaled down and packed in rows, to this PNG.
    #[arg(long, value_name = "FILE.png")]
    pub contact_sheet: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Runs `whorl figures`.
pub fn run(a: Args) -> Result<()> {
    let pool = super::thread_pool(a.threads)?;
    pool.install(|| run_in_pool(&a))
}

fn run_in_pool(a: &Args) -> Result<()> {
    let opts = FigureOptions {
        panel_width: a.panel_width,
        res: a.res,
        seed: a.param.seed,
        azimuth: a.azimuth,
        elevation: a.elevation,
        ao: a.ao,
        samples: a.samples,
    };
    if let Err(FigureError::Option {
        name,
        value,
        min,
        max,
    }) = opts.check()
    {
        bail!(
            "--{} must be within [{min}, {max}], got {value}",
            name.replace('_', "-")
        );
    }
    if let Some(sheet) = &a.contact_sheet
        && sheet.extension().is_none_or(|e| e != "png")
    {
        bail!(
            "--contact-sheet must name a .png file, got {}",
            sheet.display()
        );
    }
    let figures = figures::select(&a.only)?;
    let params = a.param.model_params().murex()?;
    let setups = whorl::models::murex::figure_models_with(&params, a.param.seed)?;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create the folder {}", a.out.display()))?;
    let mut written = Vec::new();
    for f in &figures {
        let t0 = Instant::now();
        let pic = figures::figure_picture(f, &opts, &setups)?;
        let path = a.out.join(format!("fig-{}.png", f.id));
        whorl::render::write_srgb8_png(&path, pic.width, pic.height, &pic.rgb)?;
        eprintln!(
            "{}: figure {}, {} panel(s), {}x{} px, res {}, ao {}, samples {}, {:.2} s",
            path.display(),
            f.id,
            f.panels.len(),
            pic.width,
            pic.height,
            a.res * f.scale,
            a.ao,
            a.samples,
            t0.elapsed().as_secs_f64()
        );
        if a.contact_sheet.is_some() {
            written.push(pic);
        }
    }
    if let Some(path) = &a.contact_sheet {
        let sheet = figures::contact_sheet(&written, 1200, 240);
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create the folder {}", dir.display()))?;
        }
        whorl::render::write_srgb8_png(path, sheet.width, sheet.height, &sheet.rgb)?;
        eprintln!(
            "{}: contact sheet of {} figure(s), {}x{} px",
            path.display(),
            written.len(),
            sheet.width,
            sheet.height
        );
    }
    Ok(())
}
