//! Contact pairs (`anemone`): both trees sampled as two level sets on one lattice (the voxel
//! size set by the resolution over the union of both surfaces' boxes, voxel (0, 0, 0) at the
//! origin for both), then [`crate::ops::contact()`] gives the deformed objects and their
//! union. The `.vdb` holds `surface` (the union), `surface_a`, `surface_b`, `color` and
//! `part` (1 for A, 2 for B), as `whorl contact` writes them.

use std::time::Instant;

use super::{Error, Resolution};
use crate::blobtree::{Model, Node};
use crate::grid::LevelSet;
use crate::io::vdb::{GridClass, GridDataRef};
use crate::level_set::{NarrowBandOptions, narrow_band};
use crate::models::ContactPair;
use crate::ops::{Contact, ContactOptions, contact};
use crate::sample::{Counters, SampleOptions, SubLeaf, sample};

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
    /// The sampler's counters of both samplings, summed.
    pub counters: Counters,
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
    sub_leaf: SubLeaf,
) -> Result<ContactBuild, Error> {
    let t0 = Instant::now();
    let compile = |n: &Node, what: &str| {
        Model::compile(n).map_err(|source| Error::Compile {
            what: what.to_string(),
            source,
        })
    };
    let ma = compile(&pair.a, "the first model")?;
    let mb = compile(&pair.b, "the second model")?;
    let opts = match res {
        Resolution::VoxelSize(h) => SampleOptions::new(h, band)?,
        Resolution::Voxels(n) => {
            let both = compile(
                &Node::union(vec![pair.a.clone(), pair.b.clone()]),
                "the pair",
            )?;
            SampleOptions::for_resolution(&both, n, band)?
        }
    };
    let opts = SampleOptions { sub_leaf, ..opts };
    let mut counters = Counters::default();
    let mut level_set = |m: &Model, what: &str| -> Result<LevelSet, Error> {
        let s = sample(m, &opts).map_err(|source| Error::Sample {
            what: what.to_string(),
            source,
        })?;
        counters.add(&s.counters);
        Ok(narrow_band(s, &NarrowBandOptions::default()))
    };
    let a = level_set(&ma, "the first model")?;
    let b = level_set(&mb, "the second model")?;
    for (ls, what) in [(&a, "first"), (&b, "second")] {
        if ls.surface().active_voxel_count() == 0 {
            return Err(Error::NoSurface {
                name: format!("the {what} model"),
                voxel_size: opts.voxel_size,
            });
        }
    }
    let t1 = Instant::now();
    let c = contact(&a, &b, &pair_options(pair)).map_err(Error::Contact)?;
    Ok(ContactBuild {
        a,
        b,
        contact: c,
        voxel_size: opts.voxel_size,
        field_evaluations: counters.field_evaluations,
        counters,
        seconds: [(t1 - t0).as_secs_f64(), t1.elapsed().as_secs_f64()],
    })
}

/// The grids of a contact's output file: `surface` (the union), `surface_a`, `surface_b`
/// (the deformed objects), `color` and `part` (of the union).
pub fn contact_grids(c: &Contact) -> Vec<(&'static str, GridClass, GridDataRef<'_>)> {
    vec![
        (
            "surface",
            GridClass::LevelSet,
            GridDataRef::Float(c.union.surface()),
        ),
        (
            "surface_a",
            GridClass::LevelSet,
            GridDataRef::Float(c.a.surface()),
        ),
        (
            "surface_b",
            GridClass::LevelSet,
            GridDataRef::Float(c.b.surface()),
        ),
        (
            "color",
            GridClass::Unknown,
            GridDataRef::Vec3(c.union.color()),
        ),
        ("part", GridClass::Unknown, GridDataRef::Int(c.union.part())),
    ]
}
