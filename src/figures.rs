//! The chapter's figures as pictures: the list of figures (id, caption, panels, view), each
//! figure's panels rendered side by side with **one camera** framing the union of their
//! surfaces (so growth and scale read from panel to panel), labelled (a), (b), … with a short
//! note, and the figure's number and caption drawn under them in a built-in bitmap font
//! ([`crate::render::draw_text`]).
//!
//! A panel is a model set-up of [`crate::models::murex::figure_models_with`] (or any built-in
//! model, by name), sampled at [`FigureOptions::res`] × the figure's `scale` through
//! [`crate::build`]. Figure 10.1's panel is the contact pair `anemone`, sampled and fitted to
//! its rock by contact as `whorl build anemone` does; Figure 10.2's is the hollow shell cut
//! through its axis ([`crate::render::section`]); Figure 10.12's panels are the four shell
//! textures drawn flat (u across, v down), not renders. [`contact_sheet`] packs several
//! figures into one overview picture.
//!
//! ```no_run
//! let setups = whorl::models::murex::figure_models();
//! let opts = whorl::figures::FigureOptions::default();
//! for f in whorl::figures::select(&["10.5"])? {
//!     let pic = whorl::figures::figure_picture(&f, &opts, &setups)?;
//!     let path = std::path::PathBuf::from(format!("fig-{}.png", f.id));
//!     whorl::render::write_srgb8_png(&path, pic.width, pic.height, &pic.rgb)?;
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use glam::DVec3;

use crate::blobtree::{Node, Texture, shell_textures};
use crate::color::linear_to_srgb;
use crate::grid::LevelSet;
use crate::render::{
    Frame, Plane, RenderError, RenderGrids, RenderOptions, draw_text, line_height,
    render_grids_framed, section, shoulder, text_width,
};
use crate::{BuildOptions, ModelSpec};

/// Why a figure could not be made.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// No figure has this id.
    #[error("unknown figure '{id}'; the figures are: {}", FIGURES.iter().map(|f| f.id).collect::<Vec<_>>().join(", "))]
    UnknownFigure {
        /// The id asked for.
        id: String,
    },
    /// A panel names neither a figure set-up, a built-in model, a contact pair nor a texture.
    #[error("the figure panel '{0}' is neither a figure set-up nor a built-in model")]
    UnknownPanel(String),
    /// An option is out of its range.
    #[error("{name} must be within [{min}, {max}], got {value}")]
    Option {
        /// The option (`panel_width`, `res`, `samples`, `ao`).
        name: &'static str,
        /// Its value.
        value: u32,
        /// The smallest allowed value.
        min: u32,
        /// The largest allowed value.
        max: u32,
    },
    /// A panel's model could not be built.
    #[error("cannot build the figure panel {panel}")]
    Build {
        /// The panel.
        panel: String,
        /// Why not.
        #[source]
        source: crate::pipeline::Error,
    },
    /// A panel could not be rendered.
    #[error(transparent)]
    Render(#[from] RenderError),
}

/// How the figures are drawn: panel size, sampling, camera and render quality.
#[derive(Clone, Debug, PartialEq)]
pub struct FigureOptions {
    /// Width of one panel in pixels (the height follows the figure's aspect; a figure's
    /// `scale` multiplies it), in [16, 4096].
    pub panel_width: u32,
    /// Voxels along the longest side of each panel's surface bounding box (× the figure's
    /// `scale`), in [8, 4096].
    pub res: u32,
    /// Seed of the model's random choices (the contact pairs' too).
    pub seed: u64,
    /// Camera azimuth for every figure (degrees; `None`: each figure's own view).
    pub azimuth: Option<f64>,
    /// Camera elevation for every figure (degrees; `None`: each figure's own view).
    pub elevation: Option<f64>,
    /// Ambient-occlusion rays per pixel, at most 256.
    pub ao: u32,
    /// Supersamples per axis at edge pixels, in [1, 8].
    pub samples: u32,
}

impl Default for FigureOptions {
    fn default() -> Self {
        FigureOptions {
            panel_width: 400,
            res: 192,
            seed: 1,
            azimuth: None,
            elevation: None,
            ao: 32,
            samples: 3,
        }
    }
}

impl FigureOptions {
    /// Checks every option against its range.
    pub fn check(&self) -> Result<(), FigureError> {
        for (name, value, min, max) in [
            ("panel_width", self.panel_width, 16, 4096),
            ("res", self.res, 8, 4096),
            ("samples", self.samples, 1, 8),
            ("ao", self.ao, 0, 256),
        ] {
            if !(min..=max).contains(&value) {
                return Err(FigureError::Option {
                    name,
                    value,
                    min,
                    max,
                });
            }
        }
        Ok(())
    }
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
        panels: &[crate::models::murex::SECTION_PANEL],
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
        view: (15.0, 20.0),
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
        aspect: 1.5,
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

/// The figures `only` selects, in the order given (all, in the chapter's order, when empty);
/// an id may carry the file prefix `fig-`. An unknown id is an error listing the ids.
pub fn select<S: AsRef<str>>(only: &[S]) -> Result<Vec<Figure>, FigureError> {
    if only.is_empty() {
        return Ok(FIGURES.to_vec());
    }
    only.iter()
        .map(|id| {
            let id = id.as_ref().trim().trim_start_matches("fig-");
            FIGURES
                .iter()
                .find(|f| f.id == id)
                .copied()
                .ok_or_else(|| FigureError::UnknownFigure { id: id.to_string() })
        })
        .collect()
}

/// One figure: its panels (rendered with one shared camera, or drawn as texture swatches)
/// side by side, labelled, over its caption.
///
/// `setups` are the named trees panels may refer to (usually
/// [`crate::models::murex::figure_models_with`]); other panels are built-in models or contact
/// pairs.
pub fn figure_picture(
    f: &Figure,
    opts: &FigureOptions,
    setups: &[(String, Node)],
) -> Result<Picture, FigureError> {
    opts.check()?;
    let pw = opts.panel_width * f.scale;
    let ph = ((pw as f64 * f.aspect).round() as u32).max(1);
    let panels: Vec<Picture> = if f.panels.iter().all(|p| p.starts_with("texture-")) {
        f.panels
            .iter()
            .map(|p| Ok(swatch(texture_for(p)?, pw, ph)))
            .collect::<Result<_, FigureError>>()?
    } else {
        render_panels(f, opts, setups, pw, ph)?
    };
    Ok(compose(f, &panels, opts.panel_width))
}

/// The shell texture a `texture-<role>` panel shows.
fn texture_for(panel: &str) -> Result<Texture, FigureError> {
    let t = shell_textures();
    Ok(match panel {
        "texture-body" => t.body,
        "texture-varix-spines" => t.varix_spines,
        "texture-canal-spines" => t.canal_spines,
        "texture-bumps" => t.bumps,
        _ => return Err(FigureError::UnknownPanel(panel.to_string())),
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
    opts: &FigureOptions,
    setups: &[(String, Node)],
    pw: u32,
    ph: u32,
) -> Result<Vec<Picture>, FigureError> {
    let res = opts.res * f.scale;
    let sets: Vec<LevelSet> = f
        .panels
        .iter()
        .map(|name| panel_level_set(setups, name, res, opts.seed))
        .collect::<Result<_, FigureError>>()?;
    let frames: Vec<Frame> = sets
        .iter()
        .map(|ls| RenderGrids::level_set(ls).frame())
        .collect();
    let Some(frame) = Frame::union(&frames) else {
        return Ok(Vec::new());
    };
    let ro = RenderOptions {
        azimuth: opts.azimuth.unwrap_or(f.view.0),
        elevation: opts.elevation.unwrap_or(f.view.1),
        ao_samples: opts.ao,
        samples: opts.samples,
        ..RenderOptions::new(pw, ph)
    };
    sets.iter()
        .zip(f.panels)
        .map(|(ls, name)| {
            let grids = RenderGrids::level_set(ls);
            let img = if *name == crate::models::murex::SECTION_PANEL {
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

/// The level set of panel `name`: a contact pair (sampled and fitted, their union), a
/// figure set-up or a built-in model.
fn panel_level_set(
    setups: &[(String, Node)],
    name: &str,
    res: u32,
    seed: u64,
) -> Result<LevelSet, FigureError> {
    // A contact pair (the anemone) is built as the pipeline builds it for this seed; any other
    // panel is its set-up's tree (a built-in's at its defaults).
    let spec = if crate::models::contact_pair(name, seed).is_some() {
        ModelSpec::Builtin {
            name: name.to_string(),
            seed,
            params: Default::default(),
        }
    } else {
        ModelSpec::node(name, panel_model(setups, name)?)
    };
    let built = crate::build(&spec, &BuildOptions::at_resolution(res)).map_err(|source| {
        FigureError::Build {
            panel: name.to_string(),
            source,
        }
    })?;
    Ok(built.into_level_set())
}

/// The tree of panel `name`: a figure set-up, else a built-in model.
fn panel_model(setups: &[(String, Node)], name: &str) -> Result<Node, FigureError> {
    if let Some((_, n)) = setups.iter().find(|(n, _)| n == name) {
        return Ok(n.clone());
    }
    crate::models::builtin(name).map_err(|_| FigureError::UnknownPanel(name.to_string()))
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
        let setups = crate::models::murex::figure_models();
        for f in FIGURES {
            assert_eq!(f.labels.len(), f.panels.len(), "{}", f.id);
            for p in f.panels {
                let pair = crate::models::contact_pair(p, 1).is_some();
                let swatch = texture_for(p).is_ok();
                assert!(pair || swatch || panel_model(&setups, p).is_ok(), "{p}");
            }
        }
        assert_eq!(select::<&str>(&[]).unwrap().len(), FIGURES.len());
        let s = select(&["10.5", "fig-10.13b"]).unwrap();
        assert_eq!(s.len(), 2);
        assert!(matches!(
            select(&["10.99"]),
            Err(FigureError::UnknownFigure { .. })
        ));
        let too_small = FigureOptions {
            res: 4,
            ..Default::default()
        };
        assert!(matches!(
            too_small.check(),
            Err(FigureError::Option { name: "res", .. })
        ));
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
