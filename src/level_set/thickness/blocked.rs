//! Thickness by blocks: the same measurement as [`thickness`](super::thickness) with the
//! per-interior-voxel work (interior distance, ridge, painting) done one cubic block of the
//! lattice at a time, each with a halo, so that the working memory is that of one block and
//! its halo instead of the whole interior.
//!
//! # Why a halo makes the block exact
//! A voxel's thickness is the diameter of the largest ridge ball that holds it; a ball of
//! radius r holds only voxels within r + slack of its centre, and its centre lies within a
//! voxel of the ridge voxel that found it. The ridge test reads D within three voxels, and D
//! at a voxel is the marched distance from the nearest band voxels, at most D away. With R
//! the largest interior distance (voxels), every input of a block's voxels lies within
//! 2R + slack + 5 voxels of the block; the halo is that plus [`HALO_MARGIN`] for the
//! sideways reach of the second-order march (a marched value also reads its neighbours along
//! the wall). Under a march limit L (`max_thickness`) R = L + 2 everywhere, and the halo also
//! covers the leaf-by-leaf reach test that chooses which inside tiles are split (`interior`).
//!
//! Without a limit, R is local: a first pass marches the interior distance alone, block by
//! block of [`GRAIN`] voxels (several blocks at a time), each with a halo that doubles until the block's largest
//! distance is well inside it, and keeps each grain block's largest distance. A block's halo
//! is then grown until it covers 2R + slack + 5 + margin for the largest R of every grain
//! block it meets (a ball reaching the block comes from within its radius of it), so thin
//! walls get thin halos and only the blocks near thick places pay for them.
//!
//! # Same values as untiled
//! The block's domain is the whole domain's leaves inside the block and its halo, in the same
//! file order, so the march accepts the same voxels in the same order wherever the halo's
//! values agree; the balls are painted in one global order (radius, then centre), and each
//! voxel keeps the first ball that holds it, so the set of balls reaching it, not the others
//! present, decides its value. Each block keeps only its own leaves; the thickness grid is
//! assembled with the untiled grid's tree (the same tiles, nodes and leaf order), so its
//! `.vdb` bytes, its surface points and the report are the untiled ones.
//! `tests/thickness.rs` and `tests/thickness_oracles.rs` check this bit for bit.

use std::collections::{BTreeSet, HashMap};
use std::time::Instant;

use glam::IVec3;
use rayon::prelude::*;

use super::interior::{FAR, Region, interior_distance_in};
use super::{
    SurfacePoint, Thickness, ThicknessError, ThicknessOptions, ThicknessStats, check_options,
    drop_empty_leaves, grid_counts, leaf_surface_points, leaf_thickness, paint, ridge,
};
use crate::grid::{Grid, LEAF_DIM, LEAF_SIZE, Leaf, LeafMask, TileLevel};
use crate::level_set::LevelSet;
use crate::progress::Progress;

/// Voxels added to the halo beyond the reach of a block's inputs (see the module doc).
pub const HALO_MARGIN: i32 = 16;

/// Halo of the first pass (voxels) to start from; it doubles for a block whose largest
/// interior distance comes within [`FIRST_PASS_SLACK`] of it.
const FIRST_HALO: i32 = 32;
const FIRST_PASS_SLACK: f32 = 8.0;

/// Working bytes per voxel of a block's interior domain at the peak of the measurement
/// (distance grid, march values and states, painted thickness and flags, balls): a rounded-up
/// estimate; the hollow murex at res 1024 peaked at about 18 (docs/thickness.md).
pub const BYTES_PER_DOMAIN_VOXEL: u64 = 24;

/// Bytes of one leaf of the finished thickness grid.
const OUTPUT_LEAF_BYTES: u64 = (size_of::<Leaf<f32>>() + size_of::<usize>()) as u64;

/// How [`thickness_within`] measured: untiled, or by blocks of this edge (voxels).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Blocking {
    /// One block: the whole level set at once.
    Untiled,
    /// Cubic blocks of this edge in voxels (a multiple of 8), aligned on multiples of it.
    Blocks(u32),
}

/// Measures the thickness of `ls` within a memory budget of `max_memory` bytes for the whole
/// measurement (the level set itself, the thickness grid and the working memory): untiled
/// when the estimate fits, else by the largest blocks whose working memory fits. An error
/// when even the smallest blocks do not fit. The values are the same either way.
pub fn thickness_within(
    ls: &LevelSet,
    opts: &ThicknessOptions,
    max_memory: u64,
    progress: &dyn Progress,
) -> Result<(Thickness, Blocking), ThicknessError> {
    check_options(opts)?;
    let counts = CellCounts::of(ls);
    let MemoryEstimate { fixed, untiled } = counts.estimate(ls);
    if fixed + untiled <= max_memory {
        return Ok((
            super::thickness_with(ls, opts, progress)?,
            Blocking::Untiled,
        ));
    }
    let avail = max_memory.saturating_sub(fixed);
    let reach = Reach::of(ls, opts, progress);
    let mut edge = 1024u32;
    while edge >= MIN_BLOCK && counts.need(ls, edge as i32, &reach, opts.slack) > avail {
        edge /= 2;
    }
    if edge < MIN_BLOCK {
        return Err(ThicknessError::BadOption(format!(
            "a memory budget of {} MB is too small: the level set and the thickness grid take \
             {} MB and the smallest blocks need {} MB more",
            max_memory >> 20,
            fixed >> 20,
            counts.need(ls, MIN_BLOCK as i32, &reach, opts.slack) >> 20
        )));
    }
    let t = measure_blocks(ls, opts, edge as i32, &reach, progress);
    Ok((t, Blocking::Blocks(edge)))
}

/// The memory estimate of a measurement that [`thickness_within`] decides by (bytes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct MemoryEstimate {
    /// What any measurement holds: the level set's grids and the thickness grid.
    pub fixed: u64,
    /// The working memory of the untiled measurement (over the whole interior domain).
    pub untiled: u64,
}

/// The memory estimate of measuring `ls` (see [`MemoryEstimate`]).
pub fn memory_estimate(ls: &LevelSet) -> MemoryEstimate {
    CellCounts::of(ls).estimate(ls)
}

/// The smallest block edge [`thickness_within`] chooses.
const MIN_BLOCK: u32 = 64;

/// Measures the thickness of `ls` by cubic blocks of `block` voxels (a multiple of 8, at
/// least 8) with halos (see the module doc): the same [`Thickness`] as
/// [`thickness`](super::thickness), with the working memory of one block and its halo.
/// Reports the stages `"thickness: largest distance"` (the first pass, a unit per block of
/// [`GRAIN`]) and `"thickness"` (a unit per block) to `progress`.
pub fn thickness_blocks(
    ls: &LevelSet,
    opts: &ThicknessOptions,
    block: u32,
    progress: &dyn Progress,
) -> Result<Thickness, ThicknessError> {
    check_options(opts)?;
    if block < LEAF_DIM as u32 || block % LEAF_DIM as u32 != 0 || block > 1 << 20 {
        return Err(ThicknessError::BadOption(format!(
            "the block edge must be a multiple of 8 voxels (8 to 2^20), got {block}"
        )));
    }
    let reach = Reach::of(ls, opts, progress);
    Ok(measure_blocks(ls, opts, block as i32, &reach, progress))
}

/// Edge (voxels) of the blocks of the first pass, whose largest distances give every block's
/// halo.
pub const GRAIN: i32 = 128;

/// The largest interior distance (voxels) per block of [`GRAIN`] voxels (from the first
/// pass), or one bound everywhere (the march limit).
enum Reach {
    Limit(f32),
    Grain(HashMap<[i32; 3], f32>),
}

impl Reach {
    fn of(ls: &LevelSet, opts: &ThicknessOptions, progress: &dyn Progress) -> Reach {
        if opts.max_thickness.is_some() {
            return Reach::Limit(limit_of(ls, opts) + 2.0);
        }
        // The grain blocks in parallel (each march is serial; a few small blocks at a time).
        let list = blocks(ls, GRAIN);
        progress.start("thickness: largest distance", list.len() as u64);
        let map = list
            .par_iter()
            .with_max_len(1)
            .map(|&lo| {
                let r = block_max_distance(ls, lo, GRAIN);
                progress.inc(1);
                (lo.to_array(), r)
            })
            .collect();
        progress.finish();
        Reach::Grain(map)
    }

    /// The largest distance over the grain blocks meeting the box `[lo, hi]` (voxels).
    fn max_in(&self, lo: IVec3, hi: IVec3) -> f32 {
        match self {
            Reach::Limit(r) => *r,
            Reach::Grain(map) => {
                let a = lo.div_euclid(IVec3::splat(GRAIN));
                let b = hi.div_euclid(IVec3::splat(GRAIN));
                let span = (b - a + IVec3::ONE).as_i64vec3();
                let mut m = 0.0f32;
                if (span.x * span.y * span.z) as usize > map.len() {
                    for (k, &r) in map {
                        let c = IVec3::from_array(*k) / GRAIN;
                        if c.cmpge(a).all() && c.cmple(b).all() {
                            m = m.max(r);
                        }
                    }
                    return m;
                }
                for x in a.x..=b.x {
                    for y in a.y..=b.y {
                        for z in a.z..=b.z {
                            if let Some(&r) = map.get(&[x * GRAIN, y * GRAIN, z * GRAIN]) {
                                m = m.max(r);
                            }
                        }
                    }
                }
                m
            }
        }
    }

    /// The halo of the block at `lo` of edge `edge`: grown until it covers twice the largest
    /// distance of every grain block it meets (see the module doc).
    fn halo(&self, lo: IVec3, edge: i32, slack: f32) -> i32 {
        let hi = lo + IVec3::splat(edge - 1);
        let mut halo = halo_for(self.max_in(lo, hi), slack);
        loop {
            let next = halo_for(self.max_in(lo - halo, hi + halo), slack);
            if next <= halo {
                return halo;
            }
            halo = next;
        }
    }
}

fn limit_of(ls: &LevelSet, opts: &ThicknessOptions) -> f32 {
    opts.max_thickness
        .map_or(f32::INFINITY, |m| (m / (2.0 * ls.voxel_size())) as f32)
}

/// The halo (voxels, a multiple of the leaf edge) for a largest interior distance `r`.
fn halo_for(r: f32, slack: f32) -> i32 {
    let need = (2.0 * r + slack + 5.0).ceil() as i32 + HALO_MARGIN;
    // The reach test of the inside tiles walks up to ⌈(L + 4)/8⌉ + 1 leaves from the band.
    let reach = ((r + 4.0) / LEAF_DIM as f32).ceil() as i32 * LEAF_DIM + 3 * LEAF_DIM;
    round_up(need.max(reach), LEAF_DIM)
}

fn round_up(v: i32, m: i32) -> i32 {
    (v + m - 1) / m * m
}

/// Heap bytes of the level set's grids.
fn ls_bytes(ls: &LevelSet) -> u64 {
    (ls.surface().mem_bytes() + ls.color().mem_bytes() + ls.part().mem_bytes()) as u64
}

/// Interior-domain leaves per cell of [`CELL`] voxels: the band's leaves and the inside tiles'
/// leaves (an over-estimate under a march limit, which splits only the tiles within reach).
struct CellCounts {
    cells: HashMap<[i32; 3], u64>,
    /// All of them.
    total: u64,
}

/// Edge of a counting cell (voxels).
const CELL: i32 = 32;

impl CellCounts {
    fn of(ls: &LevelSet) -> CellCounts {
        let surface = ls.surface();
        let mut cells: HashMap<[i32; 3], u64> = HashMap::new();
        let key = |o: IVec3| (o.div_euclid(IVec3::splat(CELL))).to_array();
        for leaf in surface.leaves() {
            *cells.entry(key(leaf.origin())).or_default() += 1;
        }
        for level in TileLevel::ALL {
            for t in surface.tiles(level) {
                if t.tile.value >= 0.0 {
                    continue;
                }
                let dim = level.dim();
                if dim <= CELL {
                    *cells.entry(key(t.origin)).or_default() += 1;
                    continue;
                }
                let n = dim / CELL;
                let per = ((CELL / LEAF_DIM) as u64).pow(3);
                for i in 0..n {
                    for j in 0..n {
                        for k in 0..n {
                            let o = t.origin + IVec3::new(i, j, k) * CELL;
                            *cells.entry(key(o)).or_default() += per;
                        }
                    }
                }
            }
        }
        let total = cells.values().sum();
        CellCounts { cells, total }
    }

    fn estimate(&self, ls: &LevelSet) -> MemoryEstimate {
        MemoryEstimate {
            fixed: ls_bytes(ls) + self.total * OUTPUT_LEAF_BYTES,
            untiled: self.total * LEAF_SIZE as u64 * BYTES_PER_DOMAIN_VOXEL,
        }
    }

    /// Domain leaves (over-estimated) in the box `[lo, hi]` (voxels, inclusive).
    fn leaves_in(&self, lo: IVec3, hi: IVec3) -> u64 {
        let a = lo.div_euclid(IVec3::splat(CELL));
        let b = hi.div_euclid(IVec3::splat(CELL));
        let span = (b - a + IVec3::ONE).as_i64vec3();
        if (span.x * span.y * span.z) as usize > self.cells.len() {
            return self
                .cells
                .iter()
                .filter(|(k, _)| {
                    let c = IVec3::from_array(**k);
                    c.cmpge(a).all() && c.cmple(b).all()
                })
                .map(|(_, &n)| n)
                .sum();
        }
        let mut n = 0;
        for x in a.x..=b.x {
            for y in a.y..=b.y {
                for z in a.z..=b.z {
                    n += self.cells.get(&[x, y, z]).copied().unwrap_or(0);
                }
            }
        }
        n
    }

    /// The working bytes of the fullest block of edge `edge`, each with its halo.
    fn need(&self, ls: &LevelSet, edge: i32, reach: &Reach, slack: f32) -> u64 {
        blocks(ls, edge)
            .into_iter()
            .map(|lo| {
                let halo = reach.halo(lo, edge, slack);
                self.leaves_in(lo - halo, lo + IVec3::splat(edge - 1) + halo)
            })
            .max()
            .unwrap_or(0)
            * LEAF_SIZE as u64
            * BYTES_PER_DOMAIN_VOXEL
    }
}

/// The blocks (their least corners) that hold a leaf of the interior domain.
fn blocks(ls: &LevelSet, edge: i32) -> Vec<IVec3> {
    let surface = ls.surface();
    let key = |o: IVec3| o.div_euclid(IVec3::splat(edge)) * edge;
    let mut set: BTreeSet<[i32; 3]> = BTreeSet::new();
    for leaf in surface.leaves() {
        set.insert(key(leaf.origin()).to_array());
    }
    for level in TileLevel::ALL {
        for t in surface.tiles(level) {
            if t.tile.value >= 0.0 {
                continue;
            }
            let (a, b) = (key(t.origin), key(t.origin + IVec3::splat(level.dim() - 1)));
            let mut x = a.x;
            while x <= b.x {
                let mut y = a.y;
                while y <= b.y {
                    let mut z = a.z;
                    while z <= b.z {
                        set.insert([x, y, z]);
                        z += edge;
                    }
                    y += edge;
                }
                x += edge;
            }
        }
    }
    set.into_iter().map(IVec3::from_array).collect()
}

/// The region of leaf origins of the block at `lo` with a halo of `halo` voxels.
fn region(lo: IVec3, edge: i32, halo: i32) -> Region {
    Region {
        lo: lo - halo,
        hi: lo + IVec3::splat(edge - LEAF_DIM) + halo,
    }
}

/// What one block contributes: its leaves of the thickness grid, its surface points per leaf,
/// and its counts.
#[derive(Default)]
struct BlockOut {
    /// Boxed as the grid keeps them (inserted without a copy).
    #[allow(clippy::vec_box)]
    leaves: Vec<Box<Leaf<f32>>>,
    surface: Vec<(IVec3, Vec<SurfacePoint>)>,
    frozen: u64,
    marched: u64,
    ridge: u64,
    saturated_balls: u64,
    uncovered: u64,
    t_interior: f64,
    t_ridge: f64,
    t_paint: f64,
    t_surface: f64,
}

fn measure_blocks(
    ls: &LevelSet,
    opts: &ThicknessOptions,
    edge: i32,
    reach: &Reach,
    progress: &dyn Progress,
) -> Thickness {
    let h = ls.voxel_size();
    let hf = h as f32;
    let limit = limit_of(ls, opts);
    let bound = opts.max_thickness.map(|m| m as f32);
    let list = blocks(ls, edge);
    let mut outs = Vec::with_capacity(list.len());
    progress.start("thickness", list.len() as u64);
    for &lo in &list {
        let halo = reach.halo(lo, edge, opts.slack);
        outs.push(measure_block(ls, opts, limit, hf, lo, edge, halo));
        progress.inc(1);
    }
    progress.finish();

    // Assembly with the untiled grid's tree: the inside tiles (as FAR) and the node path of
    // every leaf, then the values mapped as the untiled grid's are, then the leaves.
    let t3 = Instant::now();
    let band = ls.band() as f32;
    let mut skel: Grid<f32> = Grid::new(-band);
    for level in TileLevel::ALL {
        for t in ls.surface().tiles(level) {
            if t.tile.value < 0.0 {
                skel.set_tile(t.level, t.origin, FAR, false);
            }
        }
    }
    for o in outs
        .iter()
        .flat_map(|b| b.leaves.iter().map(|l| l.origin()))
    {
        skel.touch_internal16(o);
    }
    let bound_or_zero = bound.unwrap_or(0.0);
    let mut grid = skel.map_values(|d| if d == FAR { bound_or_zero } else { 0.0 });
    drop(skel);
    let mut stats = ThicknessStats::default();
    let mut per_leaf_surface = Vec::new();
    for b in outs {
        stats.frozen_voxels += b.frozen;
        stats.marched_voxels += b.marched;
        stats.ridge_balls += b.ridge;
        stats.saturated_balls += b.saturated_balls;
        stats.uncovered_voxels += b.uncovered;
        stats.domain_leaves += b.leaves.len();
        stats.t_interior += b.t_interior;
        stats.t_ridge += b.t_ridge;
        stats.t_paint += b.t_paint;
        stats.t_surface += b.t_surface;
        for l in b.leaves {
            grid.insert_leaf(l);
        }
        per_leaf_surface.extend(b.surface);
    }
    grid.sort_leaves();
    // Surface points in the file order of their leaves (the untiled order).
    per_leaf_surface.sort_unstable_by_key(|(o, _)| grid.leaf_index(*o));
    let surface: Vec<SurfacePoint> = per_leaf_surface.into_iter().flat_map(|(_, v)| v).collect();
    drop_empty_leaves(&mut grid);
    let gc = grid_counts(&grid);
    stats.interior_voxels = gc.interior;
    stats.measured_voxels = gc.measured;
    stats.saturated_voxels = gc.saturated;
    stats.surface_points = surface.len();
    stats.t_surface += t3.elapsed().as_secs_f64();
    Thickness {
        grid,
        voxel_size: h,
        transform: ls.transform(),
        saturation: bound,
        surface,
        stats,
    }
}

/// The largest interior distance (voxels) of the block at `lo`, marched with a halo that
/// doubles until that distance lies well inside it (or the halo covers the level set).
fn block_max_distance(ls: &LevelSet, lo: IVec3, edge: i32) -> f32 {
    let mut halo = FIRST_HALO;
    let extent = ls
        .surface()
        .active_bbox()
        .map_or(0, |(a, b)| (b - a).max_element() + 2 * LEAF_DIM);
    loop {
        let reg = region(lo, edge, halo);
        let interior = interior_distance_in(ls, f32::INFINITY, Some(reg));
        let own = Region {
            lo,
            hi: lo + IVec3::splat(edge - LEAF_DIM),
        };
        let m = interior
            .dist
            .par_leaves()
            .filter(|l| own.contains(l.origin()))
            .map(|l| {
                l.value_mask()
                    .iter_ones()
                    .map(|o| l.get(o))
                    .fold(0.0f32, f32::max)
            })
            .reduce(|| 0.0, f32::max);
        if m + FIRST_PASS_SLACK <= halo as f32 || halo > extent {
            return m;
        }
        halo *= 2;
    }
}

/// One leaf of a block: its thickness leaf, its surface points, its frozen and marched counts.
struct LeafOut {
    leaf: Box<Leaf<f32>>,
    surface: (IVec3, Vec<SurfacePoint>),
    frozen: u64,
    marched: u64,
}

/// Measures the block at `lo` (see the module doc) and keeps its own leaves.
fn measure_block(
    ls: &LevelSet,
    opts: &ThicknessOptions,
    limit: f32,
    hf: f32,
    lo: IVec3,
    edge: i32,
    halo: i32,
) -> BlockOut {
    let own = Region {
        lo,
        hi: lo + IVec3::splat(edge - LEAF_DIM),
    };
    let t0 = Instant::now();
    let interior = interior_distance_in(ls, limit, Some(region(lo, edge, halo)));
    let dist = &interior.dist;
    let t_interior = t0.elapsed().as_secs_f64();

    let t1 = Instant::now();
    let per_leaf = ridge::ridge_balls_per_leaf(dist, limit, opts.min_slope);
    let (mut ridge_n, mut sat_n) = (0u64, 0u64);
    for (li, balls) in per_leaf.iter().enumerate() {
        if own.contains(dist.leaf(li).origin()) {
            for b in balls {
                if b.saturated {
                    sat_n += 1;
                } else {
                    ridge_n += 1;
                }
            }
        }
    }
    let (mut balls, _) = ridge::flatten(per_leaf);
    let t_ridge = t1.elapsed().as_secs_f64();

    let t2 = Instant::now();
    let painted = paint::paint(dist, &mut balls, limit, opts.slack);
    drop(balls);
    let t_paint = t2.elapsed().as_secs_f64();

    let t3 = Instant::now();
    let own_leaves: Vec<usize> = (0..dist.leaf_count())
        .filter(|&li| own.contains(dist.leaf(li).origin()))
        .collect();
    let uncovered = painted
        .uncovered
        .iter()
        .filter(|&&k| own.contains(dist.leaf(k / LEAF_SIZE).origin()))
        .count() as u64;
    let surface = ls.surface();
    let parts: Vec<LeafOut> = own_leaves
        .par_iter()
        .map_init(
            || surface.accessor(),
            |acc, &li| {
                let dl = dist.leaf(li);
                let o = dl.origin();
                let r = li * LEAF_SIZE..(li + 1) * LEAF_SIZE;
                let (tau, sat) = (&painted.tau[r.clone()], &painted.saturated[r]);
                let mut vals = [0.0f32; LEAF_SIZE];
                let mut mask = LeafMask::default();
                leaf_thickness(dl.values(), tau, sat, hf, &mut vals, &mut mask);
                let pts = leaf_surface_points(surface, acc, o, tau, sat, hf);
                // Frozen: interior voxels active in the band; marched: the other interior
                // voxels the march reached.
                let sl = surface.probe_leaf(o);
                let (mut frozen, mut marched) = (0u64, 0u64);
                for off in dl.value_mask().iter_ones() {
                    if dl.get(off) == FAR {
                        continue;
                    }
                    if sl.is_some_and(|s| s.is_active(off) && s.get(off) < 0.0) {
                        frozen += 1;
                    } else {
                        marched += 1;
                    }
                }
                LeafOut {
                    leaf: Box::new(Leaf::from_parts(o, vals, mask)),
                    surface: (o, pts),
                    frozen,
                    marched,
                }
            },
        )
        .collect();
    drop(painted);
    let mut out = BlockOut {
        ridge: ridge_n,
        saturated_balls: sat_n,
        uncovered,
        t_interior,
        t_ridge,
        t_paint,
        ..BlockOut::default()
    };
    for p in parts {
        out.leaves.push(p.leaf);
        if !p.surface.1.is_empty() {
            out.surface.push(p.surface);
        }
        out.frozen += p.frozen;
        out.marched += p.marched;
    }
    out.t_surface = t3.elapsed().as_secs_f64();
    out
}
