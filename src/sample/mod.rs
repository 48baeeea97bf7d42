//! Adaptive sampling of a BlobTree into sparse leaves: the octree descent of docs/design.md, "The sampler".
//!
//! Cells are cubes of 2^k voxels aligned with the 5-4-3 tree (4096 down to 8, then 4 and 2
//! inside a leaf for culling only). For each cell the field of the cell's pruned program is
//! bounded over the cell's voxel centres grown by the band: a cell the bounds put wholly
//! outside stores nothing, one wholly inside becomes inside tiles at the coarsest tree level
//! that holds it, and the rest is subdivided with a program pruned for it. At a leaf, only
//! the voxels of the undecided sub-cells are evaluated, one batch per straddling 4³ sub-cell
//! on the leaf's program pruned with that sub-cell's bounds.
//!
//! Output: [`Sampled`] grids of φ₀ = iso − f (active where evaluated; ±∞ at voxels and tiles
//! the bounds decided), colour and part, all with one leaf layout, and [`Counters`].
//!
//! Cost: cells visited ∝ surface area per level; field evaluations ≈ the band's voxels;
//! primitive evaluations per field evaluation ≈ the primitives whose support holds the voxel.
//! Parallel over the straddling 128³ cells (rayon); results are merged in a fixed order, so
//! the grids are identical at any thread count.

mod counters;
mod extent;
mod octree;

pub use counters::{Counters, LevelCounters};
pub use extent::surface_box;

use glam::{DVec3, IVec3};

use crate::blobtree::{Aabb, Model};
use crate::grid::Grid;

/// The default half width of the narrow band, in voxels.
pub const DEFAULT_BAND: f64 = 3.0;

/// Culling below the 8³ leaves: how many sub-cell levels are bounded before a straddling
/// leaf's remaining voxels are evaluated (one batch per straddling 4³ sub-cell, on a program
/// pruned for it).
///
/// Bounding a sub-cell costs about as much as evaluating a few dozen points with the
/// vectorised evaluator, so the 64 2³ sub-cells cost more than the voxels they save; the
/// eight 4³ sub-cells about break even and keep field evaluations within 2.5 per active
/// voxel. Measured with `whorl build MODEL --res 256 --sub-leaf L` (2 threads, sampling
/// seconds, helix-1000 / murex): whole leaves 0.69 / 10.6, 4³ 0.77 / 9.2, 4³ and 2³
/// 1.51 / 11.5; field evaluations per active voxel 3.28 / 2.31 / 1.81 on helix-1000.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SubLeaf {
    /// Evaluate every voxel of a straddling leaf.
    Whole,
    /// Cull the eight 4³ sub-cells (the default).
    #[default]
    Cells4,
    /// Cull 4³ sub-cells, then the 2³ sub-cells of the straddling ones.
    Cells2,
}

impl SubLeaf {
    /// From the number of culled levels below the leaf: 0, 1 or 2.
    pub fn from_levels(levels: u8) -> Option<SubLeaf> {
        match levels {
            0 => Some(SubLeaf::Whole),
            1 => Some(SubLeaf::Cells4),
            2 => Some(SubLeaf::Cells2),
            _ => None,
        }
    }
}

/// How to sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleOptions {
    /// Voxel size h (world units); voxel (i, j, k) has its centre at (i, j, k)·h.
    pub voxel_size: f64,
    /// Half width of the narrow band in voxels (default 3).
    pub band: f64,
    /// How far below the leaves cells are culled by their bounds before evaluating (default
    /// [`SubLeaf::Cells4`]). The narrow band, and so every output, is the same at every
    /// setting: a culled voxel is more than a band (≥ 1 voxel) from the surface, so it is
    /// never an interface voxel. Only the work differs.
    pub sub_leaf: SubLeaf,
    /// Evaluate colour and part (default on). Off leaves the `color` and `part` grids zero:
    /// field-only sampling, for a caller that needs no attributes (an uncoloured mesh).
    pub attributes: bool,
}

/// Why sampling could not start.
#[derive(Debug, thiserror::Error)]
pub enum SampleError {
    /// The model has no inside point.
    #[error("the model's surface is empty (its field never exceeds the iso-value 0.5)")]
    EmptySurface,
    /// A parameter is out of range.
    #[error("{0}")]
    BadOption(String),
}

impl SampleOptions {
    /// Options for a voxel size and band.
    pub fn new(voxel_size: f64, band: f64) -> Result<SampleOptions, SampleError> {
        if !(voxel_size.is_finite() && voxel_size > 0.0) {
            return Err(SampleError::BadOption(format!(
                "the voxel size must be > 0, got {voxel_size}"
            )));
        }
        if !(band.is_finite() && (1.0..=64.0).contains(&band)) {
            return Err(SampleError::BadOption(format!(
                "the band must be within [1, 64] voxels, got {band}"
            )));
        }
        Ok(SampleOptions {
            voxel_size,
            band,
            sub_leaf: SubLeaf::default(),
            attributes: true,
        })
    }

    /// Options for `res` voxels along the longest side of the model's surface box.
    pub fn for_resolution(
        model: &Model,
        res: u32,
        band: f64,
    ) -> Result<SampleOptions, SampleError> {
        if !(2..=1 << 20).contains(&res) {
            return Err(SampleError::BadOption(format!(
                "the resolution must be within [2, 1048576], got {res}"
            )));
        }
        // The box within 1/8 voxel: first coarsely (cheap), then to the resolution asked.
        let s = model.support();
        let coarse = model_box(model, (s.max - s.min).max_element() / 256.0)?;
        let side = (coarse.max - coarse.min).max_element();
        let b = model_box(model, side / (8.0 * res as f32))?;
        let side = (b.max - b.min).max_element() as f64;
        SampleOptions::new(side / res as f64, band)
    }
}

/// A box holding the model's surface, exceeding it by at most `tol` per side.
/// A `tol` finer than 1/8 voxel at [`MAX_VOXELS_PER_SIDE`] voxels along the model is refused
/// before the search (whose work grows as size / `tol`), saying how big the build would be.
pub fn model_box(model: &Model, tol: f32) -> Result<Aabb, SampleError> {
    let s = model.support();
    let coarse_tol = (s.max - s.min).max_element() / 256.0;
    if tol < coarse_tol {
        let c = surface_box(model, coarse_tol).ok_or(SampleError::EmptySurface)?;
        let e = (c.max - c.min).as_dvec3() / (8.0 * tol as f64);
        let side = e.max_element();
        if side > MAX_VOXELS_PER_SIDE as f64 {
            return Err(SampleError::BadOption(format!(
                "the voxel size {:.3e} gives {side:.3e} voxels along the model's longest side ({:.3e}), over the limit of {MAX_VOXELS_PER_SIDE}: its surface would need about {:.1e} active voxels",
                8.0 * tol,
                side * 8.0 * tol as f64,
                2.0 * (e.x * e.y + e.y * e.z + e.z * e.x),
            )));
        }
    }
    surface_box(model, tol).ok_or(SampleError::EmptySurface)
}

/// The sampler's output: see the module doc.
#[derive(Debug)]
pub struct Sampled {
    /// φ₀ = iso − f: active where evaluated; ±∞ elsewhere (+ outside, − inside), background +∞.
    pub phi: Grid<f32>,
    /// Colour at the evaluated voxels, same leaf layout.
    pub color: Grid<[f32; 3]>,
    /// Part id at the evaluated voxels, same leaf layout.
    pub part: Grid<i32>,
    /// The options used.
    pub options: SampleOptions,
    /// The counters.
    pub counters: Counters,
    /// Bounding-box voxels × primitive count: what sampling every voxel would cost.
    pub dense_evaluations: u64,
}

/// Samples `model` adaptively (see the module doc).
pub fn sample(model: &Model, opts: &SampleOptions) -> Result<Sampled, SampleError> {
    Ok(plan(model, opts)?.sample_all(model))
}

/// The most voxels along the model's box's longest side (the largest `--res`).
pub const MAX_VOXELS_PER_SIDE: u32 = 1 << 20;

/// The serial (coarse) phase of [`sample`], done once: the straddling 128³ cells with their
/// pruned programs and the coarse inside tiles. [`Plan::sample_all`] finishes it as
/// [`sample`] does; [`Plan::sample_tile`] samples only some of the cells (tiled builds).
pub struct Plan {
    lat: octree::Lattice,
    coarse: octree::Coarse,
    options: SampleOptions,
    dense_evaluations: u64,
    surface_box: Aabb,
}

/// The serial phase of [`sample`].
pub fn plan(model: &Model, opts: &SampleOptions) -> Result<Plan, SampleError> {
    let b = model_box(model, opts.voxel_size as f32)?;
    plan_in_box(model, opts, b)
}

/// [`plan`] with the surface box at one voxel's tolerance already known: `b` must be
/// [`Plan::surface_box`] of a [`plan`] of the same model and options (as a distributed plan
/// stores it), which this does not search again; then the plan is the same.
pub fn plan_in_box(model: &Model, opts: &SampleOptions, b: Aabb) -> Result<Plan, SampleError> {
    let h = opts.voxel_size;
    // Refuse before allocating: more voxels along the box than `--res` allows.
    let side = (b.max - b.min).max_element() as f64 / h;
    if side > MAX_VOXELS_PER_SIDE as f64 {
        let e = (b.max - b.min).as_dvec3() / h;
        return Err(SampleError::BadOption(format!(
            "the voxel size {h} gives {side:.3e} voxels along the model's longest side ({:.3e}), over the limit of {MAX_VOXELS_PER_SIDE}: its surface would need about {:.1e} active voxels",
            side * h,
            2.0 * (e.x * e.y + e.y * e.z + e.z * e.x),
        )));
    }
    let band = opts.band * h;
    let to_i = |v: f32, up: bool| {
        let x = v as f64 / h;
        let x = if up {
            (x + opts.band).ceil() + 1.0
        } else {
            (x - opts.band).floor() - 1.0
        };
        x.clamp(-1.0e9, 1.0e9) as i32
    };
    let imin = IVec3::new(
        to_i(b.min.x, false),
        to_i(b.min.y, false),
        to_i(b.min.z, false),
    );
    let imax = IVec3::new(
        to_i(b.max.x, true),
        to_i(b.max.y, true),
        to_i(b.max.z, true),
    );
    let lat = octree::Lattice {
        h,
        band,
        sub_leaf: opts.sub_leaf,
        attributes: opts.attributes,
    };
    let coarse = octree::descend_coarse(model, &lat, imin, imax);
    let ext = (imax - imin + IVec3::ONE).as_dvec3();
    let dense = ext.x * ext.y * ext.z * model.primitive_count() as f64;
    Ok(Plan {
        lat,
        coarse,
        options: *opts,
        dense_evaluations: dense.min(u64::MAX as f64) as u64,
        surface_box: b,
    })
}

impl Plan {
    /// The straddling 128³ cells (their origins), in the serial phase's order.
    pub fn cells(&self) -> impl ExactSizeIterator<Item = IVec3> + '_ {
        self.coarse.work.iter().map(|(o, _)| *o)
    }

    /// The options used.
    pub fn options(&self) -> &SampleOptions {
        &self.options
    }

    /// The surface box (within one voxel) the lattice was laid over.
    pub fn surface_box(&self) -> Aabb {
        self.surface_box
    }

    /// The counters of the serial phase alone.
    pub fn coarse_counters(&self) -> &Counters {
        &self.coarse.counters
    }

    /// Bounding-box voxels × primitive count (as [`Sampled::dense_evaluations`]).
    pub fn dense_evaluations(&self) -> u64 {
        self.dense_evaluations
    }

    /// Samples every cell: the result of [`sample`].
    pub fn sample_all(self, model: &Model) -> Sampled {
        self.sample_all_with(model, &crate::progress::NoProgress)
    }

    /// [`Plan::sample_all`], reporting to `progress` the stage `"sample"` with a unit per
    /// straddling 128³ cell.
    pub fn sample_all_with(
        mut self,
        model: &Model,
        progress: &dyn crate::progress::Progress,
    ) -> Sampled {
        let jobs: Vec<octree::CellJob<'_>> = self
            .coarse
            .work
            .iter()
            .map(|(o, p)| octree::CellJob {
                origin: *o,
                program: p,
                clip: None,
            })
            .collect();
        progress.start("sample", jobs.len() as u64);
        let fine = octree::descend_fine(model, &self.lat, &jobs, progress);
        progress.finish();
        drop(jobs);
        let mut counters = self.coarse.counters.clone();
        counters.add(&fine.counters);
        let mut tiles = std::mem::take(&mut self.coarse.tiles);
        tiles.extend(fine.tiles);
        self.finish(fine.leaves, &tiles, counters)
    }

    /// Samples the cells `own` (indices into [`Plan::cells`]) and, around them, a halo of
    /// one leaf from the neighbouring cells: every leaf [`sample`] gives within one leaf of an
    /// own cell, bit for bit, so the narrow band of the own cells' 128³ blocks is the one of
    /// the whole model. The coarse tiles are left out (see [`Plan::coarse_tiles`]); inside
    /// tiles are kept for the own cells only; the counters are the own cells' (halo work is
    /// not counted), so they add up over a partition of the cells to [`sample`]'s minus the
    /// serial phase's ([`Plan::coarse_counters`]).
    ///
    /// `index` maps a cell origin to its index (see [`Plan::cell_index`]).
    pub fn sample_tile(
        &self,
        model: &Model,
        own: &[usize],
        index: &std::collections::HashMap<IVec3, usize>,
    ) -> Sampled {
        let work = &self.coarse.work;
        let own_set: std::collections::HashSet<usize> = own.iter().copied().collect();
        // Halo cells with the own blocks next to each.
        let mut halo: std::collections::BTreeMap<usize, Vec<IVec3>> = Default::default();
        for &i in own {
            let o = work[i].0;
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let n = o + IVec3::new(dx, dy, dz) * 128;
                        if let Some(&j) = index.get(&n) {
                            if !own_set.contains(&j) {
                                halo.entry(j).or_default().push(o);
                            }
                        }
                    }
                }
            }
        }
        let mut jobs: Vec<octree::CellJob<'_>> = own
            .iter()
            .map(|&i| octree::CellJob {
                origin: work[i].0,
                program: &work[i].1,
                clip: None,
            })
            .collect();
        for (j, blocks) in halo {
            jobs.push(octree::CellJob {
                origin: work[j].0,
                program: &work[j].1,
                clip: Some(blocks),
            });
        }
        let fine = octree::descend_fine(model, &self.lat, &jobs, &crate::progress::NoProgress);
        self.finish(fine.leaves, &fine.tiles, fine.counters)
    }

    /// A map from cell origin to its index in [`Plan::cells`].
    pub fn cell_index(&self) -> std::collections::HashMap<IVec3, usize> {
        self.cells().enumerate().map(|(i, o)| (o, i)).collect()
    }

    /// The coarse inside tiles alone, as a [`Sampled`] with no leaf and the serial phase's
    /// counters.
    pub fn coarse_tiles(&self) -> Sampled {
        self.finish(Vec::new(), &self.coarse.tiles, self.coarse.counters.clone())
    }

    fn finish(
        &self,
        leaves: Vec<octree::SampledLeaf>,
        tiles: &[(crate::grid::TileLevel, IVec3)],
        counters: Counters,
    ) -> Sampled {
        let mut phi = Grid::new(f32::INFINITY);
        let mut color = Grid::new([0.0f32; 3]);
        let mut part = Grid::new(0i32);
        for l in leaves {
            phi.insert_leaf(l.phi);
            color.insert_leaf(l.color);
            part.insert_leaf(l.part);
        }
        for &(level, o) in tiles {
            phi.set_tile(level, o, f32::NEG_INFINITY, false);
        }
        Sampled {
            phi,
            color,
            part,
            options: self.options,
            counters,
            dense_evaluations: self.dense_evaluations,
        }
    }
}

/// The world position of voxel `ijk` for voxel size `h`.
pub fn voxel_position(ijk: IVec3, h: f64) -> DVec3 {
    ijk.as_dvec3() * h
}
