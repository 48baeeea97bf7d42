//! `whorl contact A.vdb B.vdb -o OUT.vdb [--width W] [--alpha A] [--rigid]
//! [--preserve-volume]`: precise contact modelling between two level sets (library:
//! [`whorl::ops::contact`]).

use std::path::PathBuf;

use anyhow::{Context, Result};

use super::args::WriteArgs;
use super::csg::{read, write_grids};
use whorl::ops::{ContactOptions, contact};
use whorl::pipeline::contact_grids;

/// Options of `whorl contact`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The first object (.vdb level set); with --rigid, the one that deforms.
    pub a: PathBuf,
    /// The second object, on the same lattice as the first.
    pub b: PathBuf,
    /// Where to write `surface_a`, `surface_b` (the deformed objects), `surface` (their
    /// union), `part` (1 for A, 2 for B) and `color`, with A's transform.
    #[arg(short = 'o', long)]
    pub output: PathBuf,
    /// Width of the propagation band around the contact, in world units (default: twice
    /// the penetration depth, at least 4 voxels).
    #[arg(long, allow_negative_numbers = true)]
    pub width: Option<f64>,
    /// Bulge control: amplitude = alpha × penetration depth (0: no bulge).
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    pub alpha: f64,
    /// Only A deforms, conforming to B's surface.
    #[arg(long)]
    pub rigid: bool,
    /// Choose the bulge amplitude so that each deformed object keeps its volume (overrides
    /// --alpha).
    #[arg(long)]
    pub preserve_volume: bool,
    /// Write what was found and chosen (depths, width, amplitudes, volumes) as JSON.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// How the .vdb's values are stored.
    #[command(flatten)]
    pub write: WriteArgs,
}

/// Runs `whorl contact`.
pub fn run(a: Args) -> Result<()> {
    super::check_outputs(|o| {
        o.input("the first input", &a.a)
            .input("the second input", &a.b)
            .output("-o", &a.output, &[])
            .maybe_output("--report", a.report.as_ref(), &[]);
    })?;
    let fa = read(&a.a)?;
    let fb = read(&a.b)?;
    let opts = ContactOptions {
        width: a.width,
        alpha: a.alpha,
        rigid: a.rigid,
        preserve_volume: a.preserve_volume,
        ..Default::default()
    };
    let c = contact(&fa.level_set, &fb.level_set, &opts).with_context(|| {
        format!(
            "cannot model the contact of {} and {}",
            a.a.display(),
            a.b.display()
        )
    })?;
    write_grids(&a.output, c.union.transform(), &contact_grids(&c), &a.write)?;
    let r = &c.report;
    if r.interpenetration_voxels == 0 {
        eprintln!(
            "contact: the objects do not interpenetrate; written unchanged -> {}",
            a.output.display()
        );
    } else {
        let pct = |after: f64, before: f64| 100.0 * (after - before) / before;
        eprintln!(
            "contact: {} voxels inside both, depth {:.6} (A into B) / {:.6}, width {:.6}, \
             amplitude {:.6} / {:.6}, volume A {:+.3} %, B {:+.3} % -> {}",
            r.interpenetration_voxels,
            r.depth_a,
            r.depth_b,
            r.width,
            r.amplitude_a,
            r.amplitude_b,
            pct(r.volume_a_after, r.volume_a_before),
            pct(r.volume_b_after, r.volume_b_before),
            a.output.display()
        );
    }
    if let Some(path) = &a.report {
        super::write_json(path, r)?;
    }
    Ok(())
}
