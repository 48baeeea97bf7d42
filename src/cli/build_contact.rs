//! `whorl build` for a built-in that is two models joined by contact (`anemone`): both trees
//! are sampled as two level sets on one lattice (the voxel size set by `--res` over the
//! union of both surfaces' boxes, voxel (0, 0, 0) at the origin for both), then
//! [`crate::grid::ops::contact()`] gives the deformed objects and their union. The `.vdb` holds
//! `surface` (the union), `surface_a`, `surface_b`, `color` and `part` (1 for A, 2 for B),
//! as `whorl contact` writes them. Also the library entry points for the figure of the
//! anemone ([`sample_pair`], [`render_contact`]).

use std::time::Instant;

use anyhow::{Context, Result, bail};
use serde::Serialize;

use super::build::Args;
use super::csg::write_grids;
use crate::blobtree::{Model, Node};
use crate::grid::ops::{Contact, ContactOptions, ContactReport, contact};
use crate::grid::{LevelSet, Transform};
use crate::io::vdb::{FOG_NAME, GridClass, GridDataRef, density_from_level_set};
use crate::level_set::{NarrowBandOptions, narrow_band};
use crate::models::ContactPair;
use crate::render::{Image, RenderOptions};
use crate::sample::{SampleOptions, sample};

/// How finely to sample a pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Resolution {
    /// Voxels along the longest side of the box of both surfaces.
    Voxels(u32),
    /// The voxel size in world units.
    VoxelSize(f64),
}

/// Both objects sampled on one lattice and their contact.
#[derive(Debug)]
pub struct ContactBuild {
    /// Object A as sampled (before contact).
    pub a: LevelSet,
    /// Object B as sampled.
    pub b: LevelSet,
    /// The contact: deformed A and B and their union (part 1 for A, 2 for B).
    pub contact: Contact,
    /// The voxel size.
    pub voxel_size: f64,
    /// Field evaluations of both samplings.
    pub field_evaluations: u64,
    /// Seconds: sampling and narrow bands of both, then the contact.
    pub seconds: [f64; 2],
}

/// The contact options a pair asks for.
pub fn pair_options(pair: &ContactPair) -> ContactOptions {
    ContactOptions {
        width: pair.width,
        alpha: pair.alpha,
        rigid: pair.rigid,
        preserve_volume: pair.preserve_volume,
        ..Default::default()
    }
}

/// Samples both trees of `pair` on one lattice (at `res`, with a band of `band` voxels)
/// and applies the contact. Errors name the failing step.
pub fn sample_pair(
    pair: &ContactPair,
    res: Resolution,
    band: f64,
    sub_leaf: crate::sample::SubLeaf,
) -> Result<ContactBuild> {
    let t0 = Instant::now();
    let compile =
        |n: &Node, what: &str| Model::compile(n).with_context(|| format!("cannot compile {what}"));
    let ma = compile(&pair.a, "the first model")?;
    let mb = compile(&pair.b, "the second model")?;
    let opts = match res {
        Resolution::VoxelSize(h) => SampleOptions::new(h, band)?,
        Resolution::Voxels(n) => {
            let both = Model::compile(&Node::union(vec![pair.a.clone(), pair.b.clone()]))
                .context("cannot compile the pair")?;
            SampleOptions::for_resolution(&both, n, band)?
        }
    };
    let opts = SampleOptions { sub_leaf, ..opts };
    let mut evals = 0;
    let mut level_set = |m: &Model, what: &str| -> Result<LevelSet> {
        let s = sample(m, &opts).with_context(|| format!("cannot sample {what}"))?;
        evals += s.counters.field_evaluations;
        Ok(narrow_band(s, &NarrowBandOptions::default()))
    };
    let a = level_set(&ma, "the first model")?;
    let b = level_set(&mb, "the second model")?;
    for (ls, what) in [(&a, "first"), (&b, "second")] {
        if ls.surface.active_voxel_count() == 0 {
            bail!(
                "the {what} model has no surface at voxel size {}",
                opts.voxel_size
            );
        }
    }
    let t1 = Instant::now();
    let c = contact(&a, &b, &pair_options(pair)).context("cannot model the contact")?;
    Ok(ContactBuild {
        a,
        b,
        contact: c,
        voxel_size: opts.voxel_size,
        field_evaluations: evals,
        seconds: [(t1 - t0).as_secs_f64(), t1.elapsed().as_secs_f64()],
    })
}

/// Renders the union of a contact (colours of the deciding side) with `opts`.
pub fn render_contact(c: &Contact, opts: &RenderOptions) -> Result<Image> {
    Ok(crate::render::render(&c.union, opts)?)
}

#[derive(Serialize)]
struct Report<'a> {
    model: &'a str,
    resolution: Option<u32>,
    voxel_size: f64,
    band_voxels: f64,
    seed: u64,
    threads: usize,
    active_voxels: u64,
    leaf_count: usize,
    field_evaluations: u64,
    contact: ContactReport,
    seconds_sample: f64,
    seconds_contact: f64,
    seconds_total: f64,
    peak_rss_bytes: Option<u64>,
    grids: Vec<&'static str>,
    outputs: Vec<String>,
}

/// `whorl build` of a contact pair (called by the build pipeline for such built-ins).
pub(super) fn build(a: &Args, pair: &ContactPair) -> Result<()> {
    let t0 = Instant::now();
    let res = match a.voxel_size {
        Some(h) => Resolution::VoxelSize(h),
        None => Resolution::Voxels(a.res),
    };
    let b = sample_pair(pair, res, a.band, a.sub_leaf)
        .with_context(|| format!("cannot build {}", a.model))?;
    let c = &b.contact;
    let mut outputs = Vec::new();
    let mut grids = vec!["surface", "surface_a", "surface_b", "color", "part"];
    if let Some(path) = &a.output {
        let t = Transform::new(b.voxel_size, glam::DVec3::ZERO);
        let density = a.fog.then(|| density_from_level_set(&c.union.surface));
        let mut list = super::contact::contact_grids(c);
        if let Some(d) = &density {
            list.push((FOG_NAME, GridClass::FogVolume, GridDataRef::Float(d)));
            grids.push(FOG_NAME);
        }
        write_grids(path, t, &list, a.half)?;
        outputs.push(path.display().to_string());
    }
    if let Some(path) = &a.mesh {
        super::ensure_parent(path)?;
        let mesh = crate::mesh::extract_level_set(&c.union, &Default::default());
        crate::mesh::write(&mesh, path)?;
        outputs.push(path.display().to_string());
    }
    if let Some(path) = &a.preview {
        let img = render_contact(c, &RenderOptions::default())?;
        super::render::write(&img, path, None)?;
        outputs.push(path.display().to_string());
    }
    let active = c.union.surface.active_voxel_count();
    let r = &c.report;
    eprintln!(
        "{}: voxel size {:.6}, {} active voxels in {} leaves (union), {} field evaluations; \
         contact: {} voxels inside both, depth {:.6}, width {:.6}, amplitude {:.6}; {:.2} s",
        a.model,
        b.voxel_size,
        active,
        c.union.surface.leaf_count(),
        b.field_evaluations,
        r.interpenetration_voxels,
        r.depth_a,
        r.width,
        r.amplitude_a,
        t0.elapsed().as_secs_f64()
    );
    if let Some(path) = &a.report {
        let report = Report {
            model: &a.model,
            resolution: a.voxel_size.is_none().then_some(a.res),
            voxel_size: b.voxel_size,
            band_voxels: a.band,
            seed: a.seed,
            threads: rayon::current_num_threads(),
            active_voxels: active,
            leaf_count: c.union.surface.leaf_count(),
            field_evaluations: b.field_evaluations,
            contact: *r,
            seconds_sample: b.seconds[0],
            seconds_contact: b.seconds[1],
            seconds_total: t0.elapsed().as_secs_f64(),
            peak_rss_bytes: super::peak_rss_bytes(),
            grids,
            outputs,
        };
        super::write_json(path, &report)?;
    }
    Ok(())
}
