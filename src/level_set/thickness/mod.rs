//! Local wall thickness of a level set (docs/math.md §7): the diameter of the largest ball inside
//! the solid that contains the point (Hildebrand & Rüegsegger 1997), per interior voxel and
//! per surface voxel.
//!
//! # Algorithm
//! 1. **Interior distance** (`interior`): D = −φ is known only within the band. The interior
//!    domain is the band's leaves plus the inside tiles split into leaves (all of them, or,
//!    under [`ThicknessOptions::max_thickness`], those within reach); fast marching (second
//!    order, on [`SparseDomain`](crate::grid::SparseDomain)) runs inward from the band's
//!    interior voxels, frozen, until the interior is exhausted or D exceeds the limit.
//! 2. **Distance ridge** (`ridge`): the voxels next to the medial surface, found as kinks of
//!    D along the 26 lattice directions (steep rise from both sides), each with the ball
//!    centred and sized to sub-voxel accuracy at the kink (two one-sided lines meeting).
//!    This is the continuous containment criterion of docs/math.md §7.2 (no neighbour ball holds
//!    the ball) restricted to where it matters, with real-valued radii.
//! 3. **Painting** (`paint`): balls in decreasing radius, each voxel keeps the first
//!    (largest) ball that contains it, τ(x) = 2·max{ r(y) : |x − c(y)| ≤ r(y) + slack }, and
//!    at least its own ball 2·D(x). Parallel over blocks of 32×128×128 voxels with the balls
//!    that reach each block; memory is the balls plus a byte per voxel of a block. The few
//!    voxels no ball reaches take their painted neighbours' value (a clean-up, as Fiji's).
//! 4. **Surface map**: every interior voxel with an exterior axis neighbour is a surface
//!    point, with its thickness (the value where the wall meets the surface) and the surface
//!    area it stands for (Σ h²·|n_axis| over its crossing edges, n the unit normal).
//!
//! # Saturation
//! With a limit L = max_thickness/2, the march stops at L (+2 voxels). Interior voxels with
//! D ≥ L, inside tiles beyond reach, voxels inside a ball of radius ≥ L and ridge balls of
//! radius ≥ L are *saturated*: their thickness is at least `max_thickness`, and they are
//! never reported as values. Without a limit (the default) nothing saturates.
//!
//! # Output
//! [`Thickness::grid`]: a float grid of thickness in world units over the interior, active
//! exactly at the measured voxels; saturated voxels (and the deep tiles) are inactive and hold
//! the lower bound `max_thickness`; exterior voxels are inactive 0 (the background).
//!
//! # Cost
//! The march: O(N log N) for N interior voxels in the domain (serial). Ridge: 26 directions
//! per interior voxel (parallel). Painting: at most Σ over ridge balls of the ball's volume
//! (≈ the ridge voxels × (4/3)π(τ/2)³, about (τ/h)² per wall voxel), much less in practice
//! because painted leaves are skipped (parallel).

#![warn(missing_docs)]

mod blocked;
mod interior;
mod paint;
pub mod report;
mod ridge;

use std::time::Instant;

use glam::{DVec3, IVec3, Vec3};
use rayon::prelude::*;
use serde::Serialize;

use crate::grid::{Accessor, Grid, LEAF_SIZE, TileLevel};
use crate::level_set::LevelSet;

pub use blocked::{
    BYTES_PER_DOMAIN_VOXEL, Blocking, GRAIN, HALO_MARGIN, MemoryEstimate, memory_estimate,
    thickness_blocks, thickness_within,
};
pub use report::{
    PartStats, ProfileRow, Report, ReportOptions, Stats, ThinRegion, part_stats, profile, report,
};

/// Options of [`thickness`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThicknessOptions {
    /// Largest thickness to measure, world units: the march stops at half of it and thicker
    /// places are saturated. `None` (default): march until the interior is exhausted.
    pub max_thickness: Option<f64>,
    /// Tolerance of the ball test, in voxels (default 0.25): a voxel centre within
    /// radius + slack of a ball's centre is in the ball. It covers the spacing (up to about a
    /// voxel) of the ball centres on the medial surface, which voxels next to the surface
    /// would otherwise fall between.
    pub slack: f32,
    /// The least slope of D, per unit length, on both sides of a ridge kink (default 0.5).
    pub min_slope: f32,
}

impl Default for ThicknessOptions {
    fn default() -> Self {
        ThicknessOptions {
            max_thickness: None,
            slack: 0.25,
            min_slope: 0.5,
        }
    }
}

/// A thickness measurement at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Measure {
    /// The local thickness, world units.
    Value(f32),
    /// Thicker than can be measured (the march limit): at least this much, world units.
    Saturated(f32),
}

impl Measure {
    /// The value, `None` when saturated.
    pub fn value(self) -> Option<f32> {
        match self {
            Measure::Value(v) => Some(v),
            Measure::Saturated(_) => None,
        }
    }
}

/// One surface point: an interior voxel with an exterior axis neighbour.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SurfacePoint {
    /// The voxel.
    pub ijk: [i32; 3],
    /// Local thickness there, world units (the lower bound when saturated).
    pub thickness: f32,
    /// Whether the thickness is saturated (not a value).
    pub saturated: bool,
    /// Surface area the voxel stands for, world units².
    pub area: f32,
}

/// Counts and timings of one measurement.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ThicknessStats {
    /// Interior voxels (φ < 0), including the saturated ones and the deep tiles.
    pub interior_voxels: u64,
    /// Interior voxels with a measured thickness.
    pub measured_voxels: u64,
    /// Interior voxels that are saturated.
    pub saturated_voxels: u64,
    /// Interior voxels whose distance came from the band (frozen for the march).
    pub frozen_voxels: u64,
    /// Interior voxels whose distance the march computed.
    pub marched_voxels: u64,
    /// Leaves of the interior domain.
    pub domain_leaves: usize,
    /// Ridge balls painted (unsaturated).
    pub ridge_balls: u64,
    /// Saturated balls painted.
    pub saturated_balls: u64,
    /// Interior voxels that no ridge ball reached, given their neighbours' thickness (or
    /// their own ball's) by the clean-up.
    pub uncovered_voxels: u64,
    /// Surface points.
    pub surface_points: usize,
    /// Seconds: interior distance (domain and march).
    pub t_interior: f64,
    /// Seconds: ridge.
    pub t_ridge: f64,
    /// Seconds: painting.
    pub t_paint: f64,
    /// Seconds: surface map and output grid.
    pub t_surface: f64,
}

/// The result of [`thickness`].
#[derive(Clone, Debug)]
pub struct Thickness {
    /// Thickness in world units over the interior (see the module doc for the states).
    pub grid: Grid<f32>,
    /// Voxel size h of the level set.
    pub voxel_size: f64,
    /// The level set's index-to-world map (its voxel size is `voxel_size`).
    pub transform: crate::grid::Transform,
    /// The saturation bound (`max_thickness`), world units, if a limit was set.
    pub saturation: Option<f32>,
    /// The surface points, in VDB file order of their leaves.
    pub surface: Vec<SurfacePoint>,
    /// Counts and timings.
    pub stats: ThicknessStats,
}

impl Thickness {
    /// The measure at voxel `ijk`: `None` outside the solid.
    pub fn at_voxel(&self, ijk: IVec3) -> Option<Measure> {
        classify(&mut self.grid.accessor(), ijk)
    }

    /// The measure at an index-space point (e.g. a mesh vertex divided by h): the
    /// trilinearly weighted mean over the interior corners of its cell; saturated when the
    /// saturated corners outweigh the measured ones; `None` when no voxel within one voxel
    /// of the point is interior.
    pub fn at_index(&self, p: Vec3) -> Option<Measure> {
        let mut acc = self.grid.accessor();
        let base = p.floor();
        let f = p - base;
        let b = base.as_ivec3();
        let (mut wv, mut sv, mut ws, mut bound) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
        for c in 0..8 {
            let d = IVec3::new(c >> 2 & 1, c >> 1 & 1, c & 1);
            let w = (if d.x == 1 { f.x } else { 1.0 - f.x })
                * (if d.y == 1 { f.y } else { 1.0 - f.y })
                * (if d.z == 1 { f.z } else { 1.0 - f.z });
            match classify(&mut acc, b + d) {
                Some(Measure::Value(v)) => {
                    wv += w.max(1e-6);
                    sv += w.max(1e-6) * v;
                }
                Some(Measure::Saturated(v)) => {
                    ws += w.max(1e-6);
                    bound = v;
                }
                None => {}
            }
        }
        if wv + ws > 0.0 {
            return Some(if ws > wv {
                Measure::Saturated(bound)
            } else {
                Measure::Value(sv / wv)
            });
        }
        // No interior corner: the nearest interior voxel within one voxel.
        let n = p.round().as_ivec3();
        let mut best: Option<(f32, Measure)> = None;
        for x in -1..=1 {
            for y in -1..=1 {
                for z in -1..=1 {
                    let q = n + IVec3::new(x, y, z);
                    if let Some(m) = classify(&mut acc, q) {
                        let d2 = (q.as_vec3() - p).length_squared();
                        if best.is_none_or(|(bd, _)| d2 < bd) {
                            best = Some((d2, m));
                        }
                    }
                }
            }
        }
        best.map(|(_, m)| m)
    }

    /// The measure at a world point (placed by the level set's transform).
    pub fn at_world(&self, p: DVec3) -> Option<Measure> {
        self.at_index(((p - self.transform.origin) / self.voxel_size).as_vec3())
    }
}

/// The measure of one voxel of a thickness grid.
fn classify(acc: &mut Accessor<'_, f32>, ijk: IVec3) -> Option<Measure> {
    let p = acc.probe(ijk);
    let v = p.value();
    if p.is_active() {
        Some(Measure::Value(v))
    } else if v > 0.0 {
        Some(Measure::Saturated(v))
    } else {
        None
    }
}

/// Why a measurement could not start.
#[derive(Debug, thiserror::Error)]
pub enum ThicknessError {
    /// A parameter is out of range.
    #[error("{0}")]
    BadOption(String),
}

/// Checks the ranges of the options.
fn check_options(opts: &ThicknessOptions) -> Result<(), ThicknessError> {
    if let Some(m) = opts.max_thickness
        && !(m.is_finite() && m > 0.0)
    {
        return Err(ThicknessError::BadOption(format!(
            "the maximum thickness must be > 0, got {m}"
        )));
    }
    if !(opts.slack.is_finite() && (0.0..=2.0).contains(&opts.slack)) {
        return Err(ThicknessError::BadOption(format!(
            "the slack must be within [0, 2] voxels, got {}",
            opts.slack
        )));
    }
    if !(opts.min_slope.is_finite() && opts.min_slope > 0.0 && opts.min_slope <= 1.0) {
        return Err(ThicknessError::BadOption(format!(
            "the ridge slope must be within (0, 1], got {}",
            opts.min_slope
        )));
    }
    Ok(())
}

/// Measures the local thickness of `ls` (see the module doc).
pub fn thickness(ls: &LevelSet, opts: &ThicknessOptions) -> Result<Thickness, ThicknessError> {
    thickness_with(ls, opts, &crate::progress::NoProgress)
}

/// [`thickness`], reporting the stage `"thickness"` to `progress`: a unit per step (interior
/// distance, ridge balls, painting, surface points).
pub fn thickness_with(
    ls: &LevelSet,
    opts: &ThicknessOptions,
    progress: &dyn crate::progress::Progress,
) -> Result<Thickness, ThicknessError> {
    let h = ls.voxel_size();
    check_options(opts)?;
    let limit = opts
        .max_thickness
        .map_or(f32::INFINITY, |m| (m / (2.0 * h)) as f32);
    let bound = opts.max_thickness.map(|m| m as f32);

    progress.start("thickness", 4);
    let t0 = Instant::now();
    let interior = interior::interior_distance(ls, limit);
    let t_interior = t0.elapsed().as_secs_f64();
    progress.inc(1);
    let dist = &interior.dist;

    let t1 = Instant::now();
    let (mut balls, counts) = ridge::ridge_balls(dist, limit, opts.min_slope);
    let t_ridge = t1.elapsed().as_secs_f64();
    progress.inc(1);

    let t2 = Instant::now();
    let painted = paint::paint(dist, &mut balls, limit, opts.slack);
    drop(balls);
    let t_paint = t2.elapsed().as_secs_f64();
    progress.inc(1);
    let uncovered = painted.uncovered.len() as u64;

    let t3 = Instant::now();
    let hf = h as f32;
    let surface = surface_points(ls, dist, &painted, hf);
    let bound_or_zero = bound.unwrap_or(0.0);
    let mut grid = dist.map_values(|d| {
        if d == interior::FAR {
            bound_or_zero
        } else {
            0.0
        }
    });
    grid.par_leaves_mut()
        .enumerate()
        .for_each(|(li, mut leaf)| {
            let r = li * LEAF_SIZE..(li + 1) * LEAF_SIZE;
            let (vals, mask) = leaf.parts_mut();
            leaf_thickness(
                dist.leaf(li).values(),
                &painted.tau[r.clone()],
                &painted.saturated[r],
                hf,
                vals,
                mask,
            );
        });
    drop(painted);
    drop_empty_leaves(&mut grid);
    let t_surface = t3.elapsed().as_secs_f64();
    progress.inc(1);
    progress.finish();

    let gc = grid_counts(&grid);
    let stats = ThicknessStats {
        interior_voxels: gc.interior,
        measured_voxels: gc.measured,
        saturated_voxels: gc.saturated,
        frozen_voxels: interior.frozen,
        marched_voxels: interior.marched,
        domain_leaves: dist.leaf_count(),
        ridge_balls: counts.ridge,
        saturated_balls: counts.saturated,
        uncovered_voxels: uncovered,
        surface_points: surface.len(),
        t_interior,
        t_ridge,
        t_paint,
        t_surface,
    };
    Ok(Thickness {
        grid,
        voxel_size: h,
        transform: ls.transform(),
        saturation: bound,
        surface,
        stats,
    })
}

/// Drops the leaves of a thickness grid with no interior voxel (outside the solid), as
/// inactive 0 tiles, in leaf order. No other pruning: a leaf of one measured value must stay
/// voxels, not become an active tile.
fn drop_empty_leaves(grid: &mut Grid<f32>) {
    let empty: Vec<IVec3> = grid
        .leaves_by_index()
        .filter(|l| l.value_mask().is_empty() && l.values().iter().all(|&v| v == 0.0))
        .map(|l| l.origin())
        .collect();
    for o in empty {
        grid.set_tile(TileLevel::Tile8, o, 0.0, false);
    }
}

/// Voxel counts of a finished thickness grid.
struct GridCounts {
    interior: u64,
    measured: u64,
    saturated: u64,
}

fn grid_counts(grid: &Grid<f32>) -> GridCounts {
    let measured = grid.active_leaf_voxel_count();
    let (sat_leaf, interior_leaf) = grid
        .par_leaves()
        .map(|l| {
            let sat = l
                .value_mask()
                .iter_zeros()
                .filter(|&o| l.get(o) > 0.0)
                .count() as u64;
            (sat, sat + l.active_count() as u64)
        })
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    let sat_tiles: u64 = TileLevel::ALL
        .into_iter()
        .flat_map(|l| grid.tiles(l))
        .filter(|t| !t.tile.active && t.tile.value > 0.0)
        .map(|t| t.level.voxel_count())
        .sum();
    GridCounts {
        interior: interior_leaf + sat_tiles,
        measured,
        saturated: sat_leaf + sat_tiles,
    }
}

/// The surface points: interior voxels of the band with an exterior axis neighbour.
fn surface_points(
    ls: &LevelSet,
    dist: &Grid<f32>,
    painted: &paint::Painted,
    h: f32,
) -> Vec<SurfacePoint> {
    let surface = &ls.surface();
    let per_leaf: Vec<Vec<SurfacePoint>> = (0..dist.leaf_count())
        .into_par_iter()
        .map_init(
            || surface.accessor(),
            |acc, li| {
                let r = li * LEAF_SIZE..(li + 1) * LEAF_SIZE;
                leaf_surface_points(
                    surface,
                    acc,
                    dist.leaf(li).origin(),
                    &painted.tau[r.clone()],
                    &painted.saturated[r],
                    h,
                )
            },
        )
        .collect();
    per_leaf.into_iter().flatten().collect()
}

/// The surface points of the leaf at `origin` (`tau`, `saturated`: its painted voxels in
/// offset order).
fn leaf_surface_points(
    surface: &Grid<f32>,
    acc: &mut Accessor<'_, f32>,
    origin: IVec3,
    tau: &[f32],
    saturated: &[bool],
    h: f32,
) -> Vec<SurfacePoint> {
    let mut out = Vec::new();
    let Some(sl) = surface.probe_leaf(origin) else {
        return out;
    };
    for o in 0..LEAF_SIZE {
        let phi = sl.get(o);
        if phi >= 0.0 {
            continue;
        }
        let p = sl.coord_of(o);
        let mut nb = [0.0f32; 6];
        let mut crossing = false;
        for (k, v) in nb.iter_mut().enumerate() {
            let mut q = p;
            q[k / 2] += if k % 2 == 1 { 1 } else { -1 };
            *v = acc.get(q);
            crossing |= *v >= 0.0;
        }
        if !crossing {
            continue;
        }
        // Unit normal from central differences of φ (one-sided where a
        // neighbour is clamped at the band's edge would not occur here).
        let g = Vec3::new(nb[1] - nb[0], nb[3] - nb[2], nb[5] - nb[4]);
        let n = g.normalize_or_zero();
        let mut area = 0.0f32;
        for (k, &v) in nb.iter().enumerate() {
            if v >= 0.0 {
                area += h * h * n[k / 2].abs();
            }
        }
        out.push(SurfacePoint {
            ijk: p.to_array(),
            thickness: tau[o] * h,
            saturated: saturated[o],
            area,
        });
    }
    out
}

/// The thickness grid's values and active mask of one leaf from its interior distances `d`
/// and painted voxels (`tau` in voxels, `saturated`), in offset order: τ·h, active unless
/// saturated, at interior voxels (d > 0); inactive 0 elsewhere.
fn leaf_thickness(
    d: &[f32],
    tau: &[f32],
    saturated: &[bool],
    h: f32,
    vals: &mut [f32],
    mask: &mut crate::grid::LeafMask,
) {
    for o in 0..LEAF_SIZE {
        if d[o] > 0.0 {
            vals[o] = tau[o] * h;
            mask.set(o, !saturated[o]);
        } else {
            vals[o] = 0.0;
            mask.set(o, false);
        }
    }
}
