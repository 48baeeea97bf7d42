//! `whorl figures --out DIR`: the chapter's figures, one PNG per figure, its panels (the
//! stages the chapter shows left to right) side by side, each labelled (a), (b), … with a
//! short note, and the figure's number and caption drawn under them
//! ([`whorl::render::draw_text`], a built-in bitmap font).
//!
//! Each panel is a model set-up of [`whorl::models::murex::figure_models_with`] (or any
//! built-in model, by name), sampled at `--res` (× the figure's `scale`), and all panels of
//! a figure are rendered with **one camera** framing the union of their surfaces, so growth
//! and scale read from panel to panel. Figure 10.1's panel is the contact pair `anemone`,
//! sampled and fitted to its rock by contact as `whorl build anemone` does. Figure 10.12's
//! panels are the four shell textures drawn flat (u across, v down), not renders.
//!
//! `--contact-sheet FILE` also writes every figure written, scaled down and packed in rows,
//! to one PNG (the README's overview).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};

use glam::DVec3;
use whorl::blobtree::{Node, Texture, shell_textures};
use whorl::color::linear_to_srgb;
use whorl::grid::LevelSet;
use whorl::render::{
    Frame, Plane, RenderGrids, RenderOptions, draw_text, line_height, render_grids_framed, section,
    shoulder, text_width,
};
use whorl::{BuildOptions, ModelSpec};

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
    /// Seed of the model's random choices.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Override one murex parameter, KEY=VALUE (repeatable; after --params).
    #[arg(long = "param", value_name = "KEY=VALUE")]
    pub params: Vec<String>,
    /// A RON file of murex parameters.
    #[arg(long = "params", value_name = "FILE.ron")]
    pub param_file: Option<PathBuf>,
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

/// One figure of the chapter.
#[derive(Clone, Copy, Debug)]
pub struct Figure {
    /// The id (`10.5`), also the file name `fig-<id>.png`.
    pub id: &'static str,
    /// What it shows (the chapter's caption, shortened), drawn under the panels.
    pub caption: &'static str,
    /// The panels left to right: names of figure set-ups, built-in models, contact pairs or
    /// `texture-<role>` swatches (10.12).
    pub panels: &'static [&'static str],
    /// A short note per panel, drawn after its label (a), (b), …
    pub labels: &'static [&'static str],
    /// Panel height / width.
    pub aspect: f64,
    /// Camera azimuth and elevation (degrees), as for `whorl render`.
    pub view: (f64, f64),
    /// The panel size and the sampling resolution relative to `--panel-width` and `--res`.
    pub scale: u32,
}

/// Every figure `whorl figures` writes, in the chapter's order (10.3 and 10.13a are
/// photographs). A panel that names a
/// contact pair (`anemone`) is sampled and fitted by contact as `whorl build` does.
pub const FIGURES: &[Figure] = &[
    Figure {
        id: "10.1",
        caption: "The sea anemone: its base fitted to the rock by precise contact modelling.",
        panels: &["anemone"],
        labels: &[""],
        aspect: 0.75,
        view: (25.0, 22.0),
        scale: 1,
    },
    Figure {
        id: "10.2",
        caption: "One half of a longitudinal cross-section of the hollow shell: the wall coils around the columella.",
        panels: &[whorl::models::murex::SECTION_PANEL],
        labels: &[""],
        aspect: 1.5,
        view: (0.0, 0.0),
        scale: 1,
    },
    Figure {
        id: "10.4",
        caption: "Five point primitives on the helico-spiral; as their radius grows they blend into a whorl section.",
        panels: &[
            "fig-10.4-radius-0.5",
            "fig-10.4-radius-1.0",
            "fig-10.4-radius-1.5",
        ],
        labels: &["radius 0.5 D", "radius 1.0 D", "radius 1.5 D"],
        aspect: 1.0,
        view: (-20.0, 62.0),
        scale: 1,
    },
    Figure {
        id: "10.5",
        caption: "Four whorls, twelve sections: all sections blended (a), controlled blending (b).",
        panels: &["fig-10.5-uncontrolled", "fig-10.5-controlled"],
        labels: &["all blended", "neighbours only"],
        aspect: 1.0,
        view: (30.0, 15.0),
        scale: 1,
    },
    Figure {
        id: "10.6",
        caption: "The generating surface B_g (a) and the whorl it defines (b).",
        panels: &["fig-10.6-generating-surface", "fig-10.6-whorl"],
        labels: &["B_g: point + line", "its whorl"],
        aspect: 1.0,
        view: (30.0, 15.0),
        scale: 1,
    },
    Figure {
        id: "10.7",
        caption: "A varix: spines (a), a toroid ridge joins them (b), widened spine bases and super-elliptic blend n = 3 (c).",
        panels: &["fig-10.7-spines", "fig-10.7-ridge", "fig-10.7-final"],
        labels: &["spines", "+ ridge", "shaped, (+)3"],
        aspect: 1.0,
        view: (60.0, 20.0),
        scale: 1,
    },
    Figure {
        id: "10.8",
        caption: "Bumps: blended (a), scaled and super-elliptic (b), jittered and turned along the spiral (c).",
        panels: &["fig-10.8-plain", "fig-10.8-shaped", "fig-10.8-final"],
        labels: &["sum: over-blended", "scaled, (+)3", "jittered, turned"],
        aspect: 1.0,
        view: (100.0, 25.0),
        scale: 1,
    },
    Figure {
        id: "10.9",
        caption: "Axial rows of 5-6 spines on the canal: straight (a), each randomly bent 3-9 degrees 1-3 times (b).",
        panels: &["fig-10.9-straight", "fig-10.9-bent"],
        labels: &["straight", "bent"],
        aspect: 1.0,
        view: (8.0, 5.0),
        scale: 1,
    },
    Figure {
        id: "10.10",
        caption: "The aperture: B_g_aperture (a), its whorl (b), minus the previous whorl (c).",
        panels: &[
            "fig-10.10-generating-surface",
            "fig-10.10-apwhorl",
            "fig-10.10-aperture",
        ],
        labels: &["point + cone + line", "eq 10.18", "eq 10.19"],
        aspect: 1.0,
        view: (30.0, 15.0),
        scale: 1,
    },
    Figure {
        id: "10.11",
        caption: "The opening cut by eq 10.20 in the last whorl (a); the inside wall of eq 10.21 makes it oval (b).",
        panels: &["fig-10.11-opening", "fig-10.11-inside-wall"],
        labels: &["opening", "+ inside wall"],
        aspect: 1.0,
        view: (25.0, 5.0),
        scale: 1,
    },
    Figure {
        id: "10.12",
        caption: "The textures and their uses: (a) body whorl, (b) varix spines, (c) axial spines, (d) bumps.",
        panels: &[
            "texture-body",
            "texture-varix-spines",
            "texture-canal-spines",
            "texture-bumps",
        ],
        labels: &[
            "main body whorl",
            "spines in varices",
            "axial spine rows",
            "bumps",
        ],
        aspect: 1.0,
        view: (0.0, 0.0),
        scale: 1,
    },
    Figure {
        id: "10.13b",
        caption: "The model of Murex cabritii (eq 10.23, textured as in eq 10.22).",
        panels: &["murex"],
        labels: &[""],
        aspect: 1.25,
        view: (20.0, 15.0),
        scale: 2,
    },
];

/// An 8-bit sRGB picture, `RGBRGB…` rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Picture {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width · height · 3` bytes.
    pub rgb: Vec<u8>,
}

impl Picture {
    /// A picture of one colour.
    pub fn filled(width: u32, height: u32, c: [u8; 3]) -> Picture {
        Picture {
            width,
            height,
            rgb: c.repeat((width * height) as usize),
        }
    }

    /// Copies `src` with its top-left corner at `(x, y)` (clipped to this picture).
    pub fn paste(&mut self, src: &Picture, x: u32, y: u32) {
        for sy in 0..src.height {
            let ty = y + sy;
            if ty >= self.height {
                break;
            }
            let n = src.width.min(self.width.saturating_sub(x)) as usize * 3;
            let s = (sy * src.width) as usize * 3;
            let t = (ty * self.width + x) as usize * 3;
            self.rgb[t..t + n].copy_from_slice(&src.rgb[s..s + n]);
        }
    }

    /// This picture scaled by the area average of the source pixels each target pixel
    /// covers (a box filter; for shrinking).
    pub fn resized(&self, width: u32, height: u32) -> Picture {
        let (sx, sy) = (
            self.width as f64 / width as f64,
            self.height as f64 / height as f64,
        );
        let mut rgb = Vec::with_capacity((width * height * 3) as usize);
        for y in 0..height {
            let (y0, y1) = span(y, sy, self.height);
            for x in 0..width {
                let (x0, x1) = span(x, sx, self.width);
                let mut sum = [0u32; 3];
                for yy in y0..y1 {
                    for xx in x0..x1 {
                        let i = ((yy * self.width + xx) * 3) as usize;
                        for (acc, &v) in sum.iter_mut().zip(&self.rgb[i..i + 3]) {
                            *acc += v as u32;
                        }
                    }
                }
                let n = (y1 - y0) * (x1 - x0);
                rgb.extend(sum.map(|s| ((s + n / 2) / n) as u8));
            }
        }
        Picture { width, height, rgb }
    }
}

/// The source pixels `[lo, hi)` that target pixel `i` covers at `step` source pixels per
/// target pixel (at least one).
fn span(i: u32, step: f64, len: u32) -> (u32, u32) {
    let lo = ((i as f64 * step).floor() as u32).min(len - 1);
    let hi = (((i + 1) as f64 * step).ceil() as u32).clamp(lo + 1, len);
    (lo, hi)
}

/// Runs `whorl figures`.
pub fn run(a: Args) -> Result<()> {
    let pool = super::thread_pool(a.threads)?;
    pool.install(|| run_in_pool(&a))
}

/// The figures `only` selects (all when empty); an unknown id is an error listing the ids.
pub fn select(only: &[String]) -> Result<Vec<Figure>> {
    if only.is_empty() {
        return Ok(FIGURES.to_vec());
    }
    only.iter()
        .map(|id| {
            let id = id.trim().trim_start_matches("fig-");
            FIGURES
                .iter()
                .find(|f| f.id == id)
                .copied()
                .with_context(|| {
                    let ids: Vec<&str> = FIGURES.iter().map(|f| f.id).collect();
                    format!("unknown figure '{id}'; the figures are: {}", ids.join(", "))
                })
        })
        .collect()
}

fn run_in_pool(a: &Args) -> Result<()> {
    if !(16..=4096).contains(&a.panel_width) {
        bail!(
            "--panel-width must be within [16, 4096], got {}",
            a.panel_width
        );
    }
    if !(8..=4096).contains(&a.res) {
        bail!("--res must be within [8, 4096], got {}", a.res);
    }
    if !(1..=8).contains(&a.samples) {
        bail!("--samples must be within [1, 8], got {}", a.samples);
    }
    if a.ao > 256 {
        bail!("--ao must be at most 256, got {}", a.ao);
    }
    if let Some(sheet) = &a.contact_sheet
        && sheet.extension().is_none_or(|e| e != "png")
    {
        bail!(
            "--contact-sheet must name a .png file, got {}",
            sheet.display()
        );
    }
    let figures = select(&a.only)?;
    let params = whorl::pipeline::ModelParams {
        file: a.param_file.clone(),
        assignments: a.params.clone(),
    }
    .murex()?;
    let setups = whorl::models::murex::figure_models_with(&params, a.seed)?;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create the folder {}", a.out.display()))?;
    let mut written = Vec::new();
    for f in &figures {
        let t0 = Instant::now();
        let pic = figure_picture(f, a, &setups)?;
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
        let sheet = contact_sheet(&written, 1200, 240);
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

/// One figure: its panels (rendered with one shared camera, or drawn as texture swatches)
/// side by side, labelled, over its caption.
pub fn figure_picture(f: &Figure, a: &Args, setups: &[(String, Node)]) -> Result<Picture> {
    let pw = a.panel_width * f.scale;
    let ph = ((pw as f64 * f.aspect).round() as u32).max(1);
    let panels: Vec<Picture> = if f.panels.iter().all(|p| p.starts_with("texture-")) {
        f.panels
            .iter()
            .map(|p| Ok(swatch(texture_for(p)?, pw, ph)))
            .collect::<Result<_>>()?
    } else {
        render_panels(f, a, setups, pw, ph)?
    };
    Ok(compose(f, &panels, a.panel_width))
}

/// The shell texture a `texture-<role>` panel shows.
fn texture_for(panel: &str) -> Result<Texture> {
    let t = shell_textures();
    Ok(match panel {
        "texture-body" => t.body,
        "texture-varix-spines" => t.varix_spines,
        "texture-canal-spines" => t.canal_spines,
        "texture-bumps" => t.bumps,
        _ => bail!("unknown texture panel '{panel}'"),
    })
}

/// A texture drawn flat: u ∈ [0, 1) across, v ∈ [0, 1) down, 3×3 samples per pixel.
pub fn swatch(t: Texture, width: u32, height: u32) -> Picture {
    const N: u32 = 3;
    let mut rgb = Vec::with_capacity((width * height * 3) as usize);
    for y in 0..height {
        for x in 0..width {
            let mut sum = glam::Vec3A::ZERO;
            for k in 0..N * N {
                let u = (x as f32 + ((k % N) as f32 + 0.5) / N as f32) / width as f32;
                let v = (y as f32 + ((k / N) as f32 + 0.5) / N as f32) / height as f32;
                sum += t.color(glam::Vec2::new(u, v));
            }
            let c = sum / (N * N) as f32;
            rgb.extend(
                c.to_array()
                    .map(|l| (linear_to_srgb(shoulder(l)) * 255.0).round() as u8),
            );
        }
    }
    Picture { width, height, rgb }
}

/// Samples every panel's model, frames the union of their surfaces, and renders each panel
/// with that one camera.
fn render_panels(
    f: &Figure,
    a: &Args,
    setups: &[(String, Node)],
    pw: u32,
    ph: u32,
) -> Result<Vec<Picture>> {
    let res = a.res * f.scale;
    let sets: Vec<LevelSet> = f
        .panels
        .iter()
        .map(|name| panel_level_set(setups, name, res, a.seed))
        .collect::<Result<_>>()?;
    let frames: Vec<Frame> = sets
        .iter()
        .map(|ls| RenderGrids::level_set(ls).frame())
        .collect();
    let frame = Frame::union(&frames).context("a figure without panels")?;
    let ro = RenderOptions {
        azimuth: a.azimuth.unwrap_or(f.view.0),
        elevation: a.elevation.unwrap_or(f.view.1),
        ao_samples: a.ao,
        samples: a.samples,
        ..RenderOptions::new(pw, ph)
    };
    sets.iter()
        .zip(f.panels)
        .map(|(ls, name)| {
            let grids = RenderGrids::level_set(ls);
            let img = if *name == whorl::models::murex::SECTION_PANEL {
                let cut = section(&grids, &fig_10_2_planes());
                let cut_grids = RenderGrids {
                    surface: &cut,
                    ..grids
                };
                render_grids_framed(&cut_grids, &ro, Some(&frame))?
            } else {
                render_grids_framed(&grids, &ro, Some(&frame))?
            };
            Ok(Picture {
                width: pw,
                height: ph,
                rgb: img.to_srgb8(),
            })
        })
        .collect()
}

/// The level set of panel `name`: a contact pair (sampled and fitted, their union), a
/// figure set-up or a built-in model.
/// Figure 10.2's cut of the upright shell (axis y through the apex at the origin, aperture
/// toward +z): the plane z = 0 through the axis, seen from +z, and one half, x ≥ 0.
fn fig_10_2_planes() -> [Plane; 2] {
    [
        Plane {
            point: DVec3::ZERO,
            normal: DVec3::Z,
        },
        Plane {
            point: DVec3::ZERO,
            normal: DVec3::NEG_X,
        },
    ]
}

fn panel_level_set(setups: &[(String, Node)], name: &str, res: u32, seed: u64) -> Result<LevelSet> {
    // A contact pair (the anemone) is built as the pipeline builds it for this seed; any other
    // panel is its set-up's tree (a built-in's at its defaults).
    let spec = if whorl::models::contact_pair(name, seed).is_some() {
        ModelSpec::Builtin {
            name: name.to_string(),
            seed,
            params: Default::default(),
        }
    } else {
        ModelSpec::node(name, panel_model(setups, name)?)
    };
    let built = whorl::build(&spec, &BuildOptions::at_resolution(res))
        .with_context(|| format!("cannot build the figure panel {name}"))?;
    Ok(built.into_level_set())
}

/// The tree of panel `name`: a figure set-up, else a built-in model.
fn panel_model(setups: &[(String, Node)], name: &str) -> Result<Node> {
    if let Some((_, n)) = setups.iter().find(|(n, _)| n == name) {
        return Ok(n.clone());
    }
    whorl::models::builtin(name).with_context(|| {
        format!("the figure panel '{name}' is neither a figure set-up nor a built-in model")
    })
}

const INK: [u8; 3] = [240, 238, 232];
const SHADOW: [u8; 3] = [24, 24, 28];
const STRIP: [u8; 3] = [28, 29, 33];

/// The font scale for panels `panel_width` wide (2 at the default 400).
fn font_scale(panel_width: u32) -> u32 {
    (panel_width / 200).max(1)
}

/// `text` broken into lines of at most `max` characters, at spaces.
fn wrap_words(text: &str, max: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > max {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

/// The panels side by side, each labelled "(a) note" at its top left (no letter when the
/// figure has one panel), over a strip with "Fig. <id>. <caption>".
pub fn compose(f: &Figure, panels: &[Picture], panel_width: u32) -> Picture {
    let s = font_scale(panel_width);
    let pw = panels.first().map_or(1, |p| p.width);
    let ph = panels.first().map_or(1, |p| p.height);
    let width = pw * panels.len().max(1) as u32;
    let margin = 6 * s;
    let text = format!("Fig. {}. {}", f.id, f.caption);
    let per_line = ((width.saturating_sub(2 * margin)) / (6 * s)).max(8) as usize;
    let lines = wrap_words(&text, per_line);
    let lh = line_height(s) + 2 * s;
    let strip = lines.len() as u32 * lh + 2 * margin - 2 * s;
    let mut pic = Picture::filled(width, ph + strip, STRIP);
    for (k, p) in panels.iter().enumerate() {
        pic.paste(p, k as u32 * pw, 0);
        let note = f.labels.get(k).copied().unwrap_or("");
        let label = if panels.len() > 1 {
            let letter = (b'a' + k as u8) as char;
            if note.is_empty() {
                format!("({letter})")
            } else {
                format!("({letter}) {note}")
            }
        } else {
            note.to_string()
        };
        if !label.is_empty() {
            let x = (k as u32 * pw + margin) as i64;
            draw_text(
                &mut pic.rgb,
                width,
                (x, margin as i64),
                s,
                &label,
                INK,
                Some(SHADOW),
            );
        }
    }
    for (i, line) in lines.iter().enumerate() {
        let y = ph + margin + i as u32 * lh;
        draw_text(
            &mut pic.rgb,
            width,
            (margin as i64, y as i64),
            s,
            line,
            INK,
            None,
        );
    }
    debug_assert!(lines.iter().all(|l| text_width(l, s) <= width));
    pic
}

/// The pictures scaled to `row_height` (never enlarged, never wider than `width`) and
/// packed left to right in rows `width` wide, each row centred, on the strip colour.
pub fn contact_sheet(pictures: &[Picture], width: u32, row_height: u32) -> Picture {
    let gap = 8u32;
    let scaled: Vec<Picture> = pictures
        .iter()
        .map(|p| {
            let k = (row_height as f64 / p.height as f64)
                .min((width - 2 * gap) as f64 / p.width as f64)
                .min(1.0);
            let (w, h) = (
                ((p.width as f64 * k).round() as u32).max(1),
                ((p.height as f64 * k).round() as u32).max(1),
            );
            p.resized(w, h)
        })
        .collect();
    let mut rows: Vec<Vec<&Picture>> = vec![Vec::new()];
    let mut used = gap;
    for p in &scaled {
        let row = rows.last_mut().expect("a row");
        if !row.is_empty() && used + p.width + gap > width {
            rows.push(Vec::new());
            used = gap;
        }
        rows.last_mut().expect("a row").push(p);
        used += p.width + gap;
    }
    let heights: Vec<u32> = rows
        .iter()
        .map(|r| r.iter().map(|p| p.height).max().unwrap_or(0))
        .collect();
    let total = heights.iter().map(|h| h + gap).sum::<u32>() + gap;
    let mut sheet = Picture::filled(width, total, [18, 18, 21]);
    let mut y = gap;
    for (row, h) in rows.iter().zip(&heights) {
        let w: u32 = row.iter().map(|p| p.width + gap).sum::<u32>() - gap;
        let mut x = (width - w.min(width)) / 2;
        for p in row {
            sheet.paste(p, x, y + (h - p.height) / 2);
            x += p.width + gap;
        }
        y += h + gap;
    }
    sheet
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_panel_is_a_set_up_and_ids_select() {
        let setups = whorl::models::murex::figure_models();
        for f in FIGURES {
            assert_eq!(f.labels.len(), f.panels.len(), "{}", f.id);
            for p in f.panels {
                let pair = whorl::models::contact_pair(p, 1).is_some();
                let swatch = texture_for(p).is_ok();
                assert!(pair || swatch || panel_model(&setups, p).is_ok(), "{p}");
            }
        }
        assert_eq!(select(&[]).unwrap().len(), FIGURES.len());
        let s = select(&["10.5".into(), "fig-10.13b".into()]).unwrap();
        assert_eq!(s.len(), 2);
        assert!(select(&["10.99".into()]).is_err());
    }

    #[test]
    fn words_wrap_within_the_limit() {
        let lines = wrap_words("one two three four five six", 9);
        assert_eq!(lines, vec!["one two", "three", "four five", "six"]);
        assert!(lines.iter().all(|l| l.len() <= 9));
    }

    #[test]
    fn shrinking_averages_areas() {
        // A 4×2 picture of two 2×2 blocks (0 and 200) shrinks to their means.
        let mut p = Picture::filled(4, 2, [0; 3]);
        p.paste(&Picture::filled(2, 2, [200; 3]), 2, 0);
        let q = p.resized(2, 1);
        assert_eq!(q.rgb, vec![0, 0, 0, 200, 200, 200]);
    }
}
