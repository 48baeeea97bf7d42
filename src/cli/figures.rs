//! `whorl figures --out DIR`: the chapter's figures, one PNG per figure, its panels (the
//! stages the chapter shows left to right) side by side.
//!
//! Each panel is a model set-up of [`whorl::models::murex::figure_models_with`] (or any
//! built-in model, by name), sampled at `--res`, rendered at `--panel-width` with the
//! figure's own view, and framed on its own surface. The figures and their panels are the
//! table [`FIGURES`]; figure 10.1's panel is the contact pair `anemone`, sampled and fitted
//! to its rock by contact as `whorl build anemone` does.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};

use whorl::blobtree::{Model, Node};
use whorl::level_set::{NarrowBandOptions, narrow_band};
use whorl::render::{RenderOptions, render};
use whorl::sample::{DEFAULT_BAND, SampleOptions, SubLeaf, sample};

/// Options of `whorl figures`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The folder to write the PNGs to (created if needed): fig-10.4.png, fig-10.5.png, …
    #[arg(long)]
    pub out: PathBuf,
    /// Only these figures (comma-separated ids such as `10.5,10.13b`; default: all).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Width of one panel in pixels (the height follows the figure's aspect).
    #[arg(long, default_value_t = 400)]
    pub panel_width: u32,
    /// Voxels along the longest side of each panel's surface bounding box.
    #[arg(long, default_value_t = 160)]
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
    /// Ambient-occlusion rays per pixel.
    #[arg(long, default_value_t = 8)]
    pub ao: u32,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// One figure of the chapter.
#[derive(Clone, Copy, Debug)]
pub struct Figure {
    /// The id (`10.5`), also the file name `fig-<id>.png`.
    pub id: &'static str,
    /// What it shows (the chapter's caption, shortened).
    pub caption: &'static str,
    /// The panels left to right: names of figure set-ups or built-in models.
    pub panels: &'static [&'static str],
    /// Panel height / width.
    pub aspect: f64,
    /// Camera azimuth and elevation (degrees), as for `whorl render`.
    pub view: (f64, f64),
}

/// Every figure `whorl figures` writes, in the chapter's order. A panel that names a
/// contact pair (`anemone`) is sampled and fitted by contact as `whorl build` does.
pub const FIGURES: &[Figure] = &[
    Figure {
        id: "10.1",
        caption: "the sea anemone, its base fitted to a rock by precise contact modelling",
        panels: &["anemone"],
        aspect: 0.75,
        view: (25.0, 35.0),
    },
    Figure {
        id: "10.4",
        caption: "five points on the helico-spiral as their radius grows",
        panels: &[
            "fig-10.4-radius-0.5",
            "fig-10.4-radius-1.0",
            "fig-10.4-radius-1.5",
        ],
        aspect: 1.0,
        view: (-60.0, 15.0),
    },
    Figure {
        id: "10.5",
        caption: "four whorls, twelve sections: all blended (left), controlled blending (right)",
        panels: &["fig-10.5-uncontrolled", "fig-10.5-controlled"],
        aspect: 1.0,
        view: (30.0, 15.0),
    },
    Figure {
        id: "10.6",
        caption: "the generating surface B_g (left) and the whorl it defines (right)",
        panels: &["fig-10.6-generating-surface", "fig-10.6-whorl"],
        aspect: 1.0,
        view: (30.0, 15.0),
    },
    Figure {
        id: "10.7",
        caption: "a varix: spines (left), the ridge (centre), shaped spines and ⊕3 (right)",
        panels: &["fig-10.7-spines", "fig-10.7-ridge", "fig-10.7-final"],
        aspect: 1.0,
        view: (0.0, 15.0),
    },
    Figure {
        id: "10.8",
        caption: "bumps: blended (left), scaled and ⊕3 (centre), jittered and turned (right)",
        panels: &["fig-10.8-plain", "fig-10.8-shaped", "fig-10.8-final"],
        aspect: 1.0,
        view: (-120.0, 35.0),
    },
    Figure {
        id: "10.9",
        caption: "axial rows of 5–6 spines: straight (left), randomly bent (right)",
        panels: &["fig-10.9-straight", "fig-10.9-bent"],
        aspect: 1.0,
        view: (30.0, 10.0),
    },
    Figure {
        id: "10.10",
        caption: "the aperture: B_g_aperture (left), its whorl (centre), minus the previous whorl (right)",
        panels: &[
            "fig-10.10-generating-surface",
            "fig-10.10-apwhorl",
            "fig-10.10-aperture",
        ],
        aspect: 1.0,
        view: (30.0, 15.0),
    },
    Figure {
        id: "10.11",
        caption: "the opening carved by eq 10.20 (left), with the inside wall of eq 10.21 (right)",
        panels: &["fig-10.11-opening", "fig-10.11-inside-wall"],
        aspect: 1.0,
        view: (0.0, 10.0),
    },
    Figure {
        id: "10.13b",
        caption: "the model of Murex cabritii (eq 10.23, with the textures of eq 10.22)",
        panels: &["murex"],
        aspect: 1.25,
        view: (20.0, 15.0),
    },
];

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
    let figures = select(&a.only)?;
    let params = whorl::pipeline::ModelParams {
        file: a.param_file.clone(),
        assignments: a.params.clone(),
    }
    .murex()?;
    let setups = whorl::models::murex::figure_models_with(&params, a.seed);
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create the folder {}", a.out.display()))?;
    for f in &figures {
        let t0 = Instant::now();
        let pw = a.panel_width;
        let ph = ((pw as f64 * f.aspect).round() as u32).max(1);
        let panels: Vec<Vec<u8>> = f
            .panels
            .iter()
            .map(|name| {
                let view = (
                    a.azimuth.unwrap_or(f.view.0),
                    a.elevation.unwrap_or(f.view.1),
                );
                if let Some(pair) = whorl::models::contact_pair(name, a.seed) {
                    return render_contact_panel(&pair, a, pw, ph, view);
                }
                let root = panel_model(&setups, name)?;
                render_panel(&root, name, a, pw, ph, view)
            })
            .collect::<Result<_>>()?;
        let n = panels.len() as u32;
        let width = pw * n;
        let row = (pw * 3) as usize;
        let mut rgb = Vec::with_capacity((width * ph * 3) as usize);
        for y in 0..ph as usize {
            for p in &panels {
                rgb.extend_from_slice(&p[y * row..(y + 1) * row]);
            }
        }
        let path = a.out.join(format!("fig-{}.png", f.id));
        whorl::render::image::write_srgb8_png(&path, width, ph, &rgb)?;
        eprintln!(
            "{}: figure {} ({}), {} panel(s) of {pw}x{ph} at res {}, {:.2} s",
            path.display(),
            f.id,
            f.caption,
            n,
            a.res,
            t0.elapsed().as_secs_f64()
        );
    }
    Ok(())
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

/// Samples and renders one panel; its 8-bit sRGB pixels.
fn render_panel(
    root: &Node,
    name: &str,
    a: &Args,
    width: u32,
    height: u32,
    (azimuth, elevation): (f64, f64),
) -> Result<Vec<u8>> {
    let m = Model::compile(root).with_context(|| format!("cannot compile the panel {name}"))?;
    let opts = SampleOptions::for_resolution(&m, a.res, DEFAULT_BAND)?;
    let s = sample(&m, &opts).with_context(|| format!("cannot sample the panel {name}"))?;
    let ls = narrow_band(s, &NarrowBandOptions::default());
    if ls.surface.active_voxel_count() == 0 {
        bail!("the figure panel {name} has no surface at res {}", a.res);
    }
    let ro = RenderOptions {
        azimuth,
        elevation,
        ao_samples: a.ao,
        ..RenderOptions::new(width, height)
    };
    let img = render(&ls, &ro)?;
    Ok(img.to_srgb8())
}

/// Samples a contact pair, fits it by contact and renders the union; its sRGB pixels.
fn render_contact_panel(
    pair: &whorl::models::ContactPair,
    a: &Args,
    width: u32,
    height: u32,
    (azimuth, elevation): (f64, f64),
) -> Result<Vec<u8>> {
    use whorl::pipeline::{Resolution, sample_pair};
    let b = sample_pair(
        pair,
        Resolution::Voxels(a.res),
        DEFAULT_BAND,
        SubLeaf::default(),
    )?;
    let ro = RenderOptions {
        azimuth,
        elevation,
        ao_samples: a.ao,
        ..RenderOptions::new(width, height)
    };
    Ok(render(&b.contact.union, &ro)?.to_srgb8())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_panel_is_a_set_up_and_ids_select() {
        let setups = whorl::models::murex::figure_models();
        for f in FIGURES {
            for p in f.panels {
                let pair = whorl::models::contact_pair(p, 1).is_some();
                assert!(pair || panel_model(&setups, p).is_ok(), "{p}");
            }
        }
        assert_eq!(select(&[]).unwrap().len(), FIGURES.len());
        let s = select(&["10.5".into(), "fig-10.13b".into()]).unwrap();
        assert_eq!(s.len(), 2);
        assert!(select(&["10.99".into()]).is_err());
    }
}
