//! Sphere tracing on the sparse level set, in index space (one unit = one voxel).
//!
//! # The field
//! φ at a point is the trilinear interpolation of the 8 voxels around it (voxel centres at
//! integer coordinates), using whatever the tree holds there: active band values, the
//! ±background of inactive leaf voxels, tile values, the grid background. It is divided by
//! the voxel size, so distances are in voxels.
//!
//! # The march
//! Each step first asks whether the 8³ leaf cell holding `floor(p)` is *empty*: no leaf, or a
//! leaf or tile whose every value is ≥ the band (the background, +band tiles, leaves of
//! +band only). Then:
//! - not empty: sample φ; step by `0.9 φ` (never less than [`MIN_STEP`]); a sample with
//!   φ ≤ 0 closes a bracket with the previous sample, refined by false position to ~10⁻³
//!   voxel (an inside tile, −band, ends a march like any negative sample);
//! - empty: jump to where the ray leaves the largest empty block holding the cell. With an
//!   [`Occupancy`] pyramid (built once per render from the tree's leaves and tiles) the
//!   blocks are 8³, 16³, 32³, … voxels; without one, the tree's own nodes: an 8³ tile of an
//!   internal-16³ node, a 128³ tile of a root child, a 4096³ root cell. No crossing can be
//!   skipped: φ interpolates only +band values over an empty block, and a valid narrow band
//!   has no surface within one voxel of a voxel outside the band.
//!
//! Cost: steps ≈ empty blocks crossed (a few bit tests each with the pyramid, one tree probe
//! each without) + a few sphere-tracing steps per band leaf crossed; a sample costs 8 reads
//! from a cache of the 2×2×2 leaves last touched (one tree lookup per new leaf).

use glam::{IVec3, Vec3A};

use crate::grid::{Accessor, Grid, LEAF_SIZE, Probe, TileLevel, leaf_offset};

/// The smallest step, in voxels.
pub const MIN_STEP: f32 = 0.05;
/// The fraction of φ stepped (φ of a trilinear distance field is a slight over-estimate in
/// places).
const STEP: f32 = 0.9;
/// How far past a cell's exit a skip lands, in voxels.
const SKIP_EPS: f32 = 1e-3;
/// A ray gives up after this many steps (a miss).
const MAX_STEPS: u32 = 100_000;

/// Work counters of the tracer (sums over rays, so the same at any thread count).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct TraceStats {
    /// Rays traced (camera, shadow and occlusion rays).
    pub rays: u64,
    /// φ samples taken while marching.
    pub steps: u64,
    /// Empty blocks jumped over, by edge: `skips[l]` counts blocks of `8 · 2^l` voxels
    /// (the tree fallback jumps 8, 128 and 4096: `l` = 0, 4, 9).
    pub skips: [u64; 10],
}

impl TraceStats {
    /// Adds another set of counters.
    pub fn add(&mut self, o: &TraceStats) {
        self.rays += o.rays;
        self.steps += o.steps;
        for (a, b) in self.skips.iter_mut().zip(o.skips) {
            *a += b;
        }
    }
}

/// What the march does at a voxel.
enum Cell {
    /// Sample φ.
    Sample,
    /// Jump out of the empty block of edge `dim` at `origin` (`level`: index of
    /// [`TraceStats::skips`]).
    Empty {
        origin: IVec3,
        dim: i32,
        level: usize,
    },
}

/// One bit per block of a level of the [`Occupancy`] pyramid, x-major.
#[derive(Clone, Debug)]
struct BitLevel {
    dims: IVec3,
    bits: Vec<u64>,
}

impl BitLevel {
    fn new(dims: IVec3) -> BitLevel {
        let n = dims.x as usize * dims.y as usize * dims.z as usize;
        BitLevel {
            dims,
            bits: vec![0; n.div_ceil(64)],
        }
    }

    #[inline]
    fn index(&self, c: IVec3) -> Option<usize> {
        if c.cmplt(IVec3::ZERO).any() || c.cmpge(self.dims).any() {
            return None;
        }
        Some(
            (c.x as usize * self.dims.y as usize + c.y as usize) * self.dims.z as usize
                + c.z as usize,
        )
    }

    #[inline]
    fn get(&self, c: IVec3) -> bool {
        self.index(c)
            .is_some_and(|i| self.bits[i >> 6] >> (i & 63) & 1 == 1)
    }

    #[inline]
    fn set(&mut self, c: IVec3) {
        if let Some(i) = self.index(c) {
            self.bits[i >> 6] |= 1 << (i & 63);
        }
    }
}

/// Which 8³ leaf cells of a region are not empty (hold a value below the band), with coarser
/// levels of 16³, 32³, … voxels above (a block is set if any cell below is), so that a ray
/// can jump out of the largest empty block around it. Cells outside the region are empty.
#[derive(Clone, Debug)]
pub struct Occupancy {
    /// Cell coordinate (voxel >> 3) of the region's first cell.
    base: IVec3,
    levels: Vec<BitLevel>,
}

impl Occupancy {
    /// The pyramid of `grid` over the voxel box `[lo, hi]`, a voxel being empty where its
    /// value is ≥ `empty_at`. `None` when the region would need more than `max_cells` bits
    /// at the finest level, or the background itself is not empty.
    pub fn build(
        grid: &Grid<f32>,
        lo: IVec3,
        hi: IVec3,
        empty_at: f32,
        max_cells: u64,
    ) -> Option<Occupancy> {
        if grid.background() < empty_at {
            return None;
        }
        let base = lo >> 3_i32;
        let dims = (hi >> 3_i32) - base + IVec3::ONE;
        if dims.cmple(IVec3::ZERO).any() || dims.as_u64vec3().element_product() > max_cells {
            return None;
        }
        let mut l0 = BitLevel::new(dims);
        for leaf in grid.leaves_by_index() {
            if leaf.values().iter().any(|&v| v < empty_at) {
                l0.set((leaf.origin() >> 3_i32) - base);
            }
        }
        for level in TileLevel::ALL {
            for t in grid.tiles(level).filter(|t| t.tile.value < empty_at) {
                let a = ((t.origin >> 3_i32) - base).max(IVec3::ZERO);
                let b =
                    (((t.origin + IVec3::splat(t.level.dim() - 1)) >> 3_i32) - base).min(dims - 1);
                for x in a.x..=b.x {
                    for y in a.y..=b.y {
                        for z in a.z..=b.z {
                            l0.set(IVec3::new(x, y, z));
                        }
                    }
                }
            }
        }
        let mut levels = vec![l0];
        while levels.len() < 10
            && levels
                .last()
                .is_some_and(|l| l.dims.cmpgt(IVec3::ONE).any())
        {
            let below = levels.last().expect("a level");
            let mut up = BitLevel::new((below.dims + IVec3::ONE) >> 1_i32);
            for x in 0..below.dims.x {
                for y in 0..below.dims.y {
                    for z in 0..below.dims.z {
                        let c = IVec3::new(x, y, z);
                        if below.get(c) {
                            up.set(c >> 1_i32);
                        }
                    }
                }
            }
            levels.push(up);
        }
        Some(Occupancy { base, levels })
    }

    #[inline(always)]
    fn cell(&self, voxel: IVec3) -> Cell {
        let c = (voxel >> 3_i32) - self.base;
        if self.levels[0].get(c) {
            return Cell::Sample;
        }
        let mut l = 0;
        while l + 1 < self.levels.len() && !self.levels[l + 1].get(c >> (l as i32 + 1)) {
            l += 1;
        }
        let s = l as i32;
        Cell::Empty {
            origin: (self.base + ((c >> s) << s)) << 3_i32,
            dim: 8 << s,
            level: l,
        }
    }
}

/// A cached leaf (its values) or tile / background (one value).
#[derive(Clone, Copy)]
enum Block<'a> {
    Leaf(&'a [f32; LEAF_SIZE]),
    Const(f32),
}

/// Trilinear interpolation of corner values (index `dx·4 + dy·2 + dz`) at fraction `f`.
#[inline]
pub fn trilinear<T>(v: [T; 8], f: Vec3A) -> T
where
    T: Copy
        + std::ops::Add<Output = T>
        + std::ops::Sub<Output = T>
        + std::ops::Mul<f32, Output = T>,
{
    let c00 = v[0] + (v[1] - v[0]) * f.z;
    let c01 = v[2] + (v[3] - v[2]) * f.z;
    let c10 = v[4] + (v[5] - v[4]) * f.z;
    let c11 = v[6] + (v[7] - v[6]) * f.z;
    let c0 = c00 + (c01 - c00) * f.y;
    let c1 = c10 + (c11 - c10) * f.y;
    c0 + (c1 - c0) * f.x
}

/// Corner `i` (`dx·4 + dy·2 + dz`) of the cell at `base`.
#[inline]
pub fn corner(base: IVec3, i: usize) -> IVec3 {
    base + IVec3::new((i >> 2) as i32 & 1, (i >> 1) as i32 & 1, i as i32 & 1)
}

/// The level set's φ, in voxels, with the tree's structure (or an [`Occupancy`] pyramid)
/// for skipping. Its caches make lookups cheaper, never different.
pub struct Field<'a> {
    acc: Accessor<'a, f32>,
    /// The last leaf (or tile) seen at each of the 8 parities of the leaf origin, so the
    /// 2×2×2 leaves around any cell corner can all be cached at once.
    cache: [(IVec3, Block<'a>); 8],
    occ: Option<&'a Occupancy>,
    /// The leaf cell (voxel >> 3) last found not empty.
    last_sample: IVec3,
    /// 1 / voxel size.
    inv_h: f32,
    /// Values at or above this are empty (the band, less rounding).
    empty_at: f32,
    /// The band in voxels.
    band: f32,
}

/// A leaf origin no leaf has (not a multiple of 8).
const NO_LEAF: IVec3 = IVec3::new(1, 1, 1);

impl<'a> Field<'a> {
    /// The field of a level set grid with voxel size `h`; its background is the band.
    pub fn new(grid: &'a Grid<f32>, h: f64, occ: Option<&'a Occupancy>) -> Field<'a> {
        let bg = grid.background().abs();
        Field {
            acc: grid.accessor(),
            cache: [(NO_LEAF, Block::Const(bg)); 8],
            occ,
            last_sample: IVec3::MIN,
            inv_h: (1.0 / h) as f32,
            empty_at: empty_at(bg),
            band: (bg as f64 / h) as f32,
        }
    }

    /// The leaf or tile at leaf origin `o`.
    #[inline]
    fn block(&mut self, o: IVec3) -> Block<'a> {
        let slot = (((o.x >> 3) & 1) << 2 | ((o.y >> 3) & 1) << 1 | ((o.z >> 3) & 1)) as usize;
        let (co, b) = self.cache[slot];
        if co == o {
            return b;
        }
        let b = match self.acc.probe(o) {
            Probe::Voxel { leaf, .. } => Block::Leaf(leaf.values()),
            p => Block::Const(p.value()),
        };
        self.cache[slot] = (o, b);
        b
    }

    /// The 8 values around the cell at `base` (index `dx·4 + dy·2 + dz`).
    #[inline]
    fn corners(&mut self, base: IVec3) -> [f32; 8] {
        let l = base & 7;
        if l.x < 7 && l.y < 7 && l.z < 7 {
            return match self.block(base - l) {
                Block::Leaf(v) => {
                    let o = leaf_offset(base);
                    [
                        v[o],
                        v[o + 1],
                        v[o + 8],
                        v[o + 9],
                        v[o + 64],
                        v[o + 65],
                        v[o + 72],
                        v[o + 73],
                    ]
                }
                Block::Const(c) => [c; 8],
            };
        }
        self.corners_across(base)
    }

    /// [`Field::corners`] for a cell whose corners lie in more than one leaf.
    #[inline(never)]
    fn corners_across(&mut self, base: IVec3) -> [f32; 8] {
        let mut out = [0.0f32; 8];
        for (i, o) in out.iter_mut().enumerate() {
            let c = corner(base, i);
            *o = match self.block(c & !7) {
                Block::Leaf(v) => v[leaf_offset(c)],
                Block::Const(x) => x,
            };
        }
        out
    }

    /// φ at index-space point `p`, in voxels.
    #[inline(always)]
    pub fn value(&mut self, p: Vec3A) -> f32 {
        let b = p.floor();
        trilinear(self.corners(b.as_ivec3()), p - b) * self.inv_h
    }

    /// The gradient of φ at `p`, smoothed: the tetrahedral stencil over the four points
    /// `p + (±1, ±1, ±1)` with an even number of minus signs (differences across ~1.7
    /// voxels in every direction). Continuous across cells, and it hides the voxel-scale
    /// ripple that the band's distances carry, at four samples.
    pub fn gradient(&mut self, p: Vec3A) -> Vec3A {
        const K: [Vec3A; 4] = [
            Vec3A::new(1.0, -1.0, -1.0),
            Vec3A::new(-1.0, -1.0, 1.0),
            Vec3A::new(-1.0, 1.0, -1.0),
            Vec3A::new(1.0, 1.0, 1.0),
        ];
        K.iter().map(|&k| k * self.value(p + k)).sum::<Vec3A>() * 0.25
    }

    /// The unit normal at `p` (the gradient's direction; +y where it vanishes).
    pub fn normal(&mut self, p: Vec3A) -> Vec3A {
        self.gradient(p).try_normalize().unwrap_or(Vec3A::Y)
    }

    #[inline(always)]
    fn cell(&mut self, base: IVec3) -> Cell {
        let c = base >> 3_i32;
        if c == self.last_sample {
            return Cell::Sample;
        }
        let cell = match self.occ {
            Some(occ) => occ.cell(base),
            None => self.tree_cell(base),
        };
        if let Cell::Sample = cell {
            self.last_sample = c;
        }
        cell
    }

    /// [`Field::cell`] by the tree's nodes (no [`Occupancy`]).
    #[inline(never)]
    fn tree_cell(&mut self, base: IVec3) -> Cell {
        let (value, level) = match self.acc.probe(base) {
            Probe::Voxel { leaf, .. } => {
                let o = leaf.origin();
                let slot =
                    (((o.x >> 3) & 1) << 2 | ((o.y >> 3) & 1) << 1 | ((o.z >> 3) & 1)) as usize;
                self.cache[slot] = (o, Block::Leaf(leaf.values()));
                return Cell::Sample;
            }
            Probe::Tile { level, tile } => (tile.value, level),
            Probe::Background(v) => (v, TileLevel::Tile4096),
        };
        if value >= self.empty_at {
            let dim = level.dim();
            Cell::Empty {
                origin: level.origin(base),
                dim,
                level: dim.trailing_zeros() as usize - 3,
            }
        } else {
            Cell::Sample
        }
    }
}

/// The threshold at and above which a value counts as empty, for a band (background) `bg`.
#[inline]
pub fn empty_at(bg: f32) -> f32 {
    bg * (1.0 - 1e-4)
}

/// The march's next parameter `next` after `t`, or the next `f32` above `t` when the step
/// was lost to rounding (far from the origin a step below the precision of `t` would leave
/// the ray where it is until the step limit: each ray then cost the limit, not its length).
#[inline]
fn advance(t: f32, next: f32) -> f32 {
    if next > t || !(t > 0.0 && t.is_finite()) {
        next
    } else {
        // The next f32 up (`f32::next_up` is newer than the crate's MSRV).
        f32::from_bits(t.to_bits() + 1)
    }
}

/// Parameter where the ray `o + t d` leaves the box `[origin, origin + dim]`.
#[inline]
fn exit(o: Vec3A, d: Vec3A, origin: IVec3, dim: i32) -> f32 {
    let lo = origin.as_vec3a();
    let hi = lo + Vec3A::splat(dim as f32);
    let far = Vec3A::select(d.cmpgt(Vec3A::ZERO), hi, lo);
    let t = (far - o) / d;
    // Axes with d = 0 give ±∞ or NaN; neither bounds the exit.
    let t = Vec3A::select(d.cmpeq(Vec3A::ZERO), Vec3A::splat(f32::INFINITY), t);
    t.min_element()
}

/// Where the ray `o + t d` (index space, `d` unit) first meets φ = 0 for `t` in `[0, t_end]`:
/// `Some(t)` or `None` (a miss). A ray starting inside hits at 0.
pub fn trace(
    f: &mut Field<'_>,
    o: Vec3A,
    d: Vec3A,
    t_end: f32,
    st: &mut TraceStats,
) -> Option<f32> {
    st.rays += 1;
    let mut t = 0.0f32;
    let mut prev: Option<(f32, f32)> = None;
    for _ in 0..MAX_STEPS {
        if t > t_end {
            return None;
        }
        let p = o + d * t;
        let base = p.floor().as_ivec3();
        match f.cell(base) {
            Cell::Empty { origin, dim, level } => {
                st.skips[level] += 1;
                t = advance(t, exit(o, d, origin, dim).max(t) + SKIP_EPS);
                prev = None;
                continue;
            }
            Cell::Sample => {}
        }
        st.steps += 1;
        let phi = f.value(p);
        if phi <= 0.0 {
            return Some(match prev {
                Some((ta, fa)) => refine(f, o, d, (ta, fa), (t, phi), st),
                None => t,
            });
        }
        prev = Some((t, phi));
        t = advance(t, t + (phi * STEP).max(MIN_STEP));
    }
    None
}

/// Refines a bracket `a` (φ > 0) – `b` (φ ≤ 0) by false position (Illinois variant).
fn refine(
    f: &mut Field<'_>,
    o: Vec3A,
    d: Vec3A,
    a: (f32, f32),
    b: (f32, f32),
    st: &mut TraceStats,
) -> f32 {
    let ((mut ta, mut fa), (mut tb, mut fb)) = (a, b);
    let mut side = 0i8;
    for _ in 0..12 {
        // A NaN or reversed bracket ends the refinement too.
        let width = tb - ta;
        if width.is_nan() || width < 1e-4 {
            break;
        }
        // False position; the midpoint when it is not strictly inside the bracket (NaN or
        // huge values, e.g. from a corrupt grid, make it NaN or ±inf; `clamp` would panic on
        // a NaN bound).
        let fp = (ta * fb - tb * fa) / (fb - fa);
        let t = if fp > ta && fp < tb {
            fp
        } else {
            0.5 * (ta + tb)
        };
        st.steps += 1;
        let ft = f.value(o + d * t);
        if ft > 0.0 {
            (ta, fa) = (t, ft);
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        } else {
            (tb, fb) = (t, ft);
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        }
        if ft.abs() < 1e-5 {
            return t;
        }
    }
    // The last bracket's end on the surface side: the reported point is inside or on φ = 0.
    if fb.abs() < fa.abs() { tb } else { ta }
}

/// How much of a light at direction `d` the point `o` sees, in `[0, 1]`: 0 if the ray hits
/// within `t_end`, else the smallest `φ / w(t)` along it, `w(t) = min(t · slope, band)`
/// (a penumbra that widens with distance, limited to the band where φ is known).
pub fn visibility(
    f: &mut Field<'_>,
    o: Vec3A,
    d: Vec3A,
    t_end: f32,
    slope: f32,
    st: &mut TraceStats,
) -> f32 {
    st.rays += 1;
    let band = f.band * 0.95;
    let mut vis = 1.0f32;
    let mut t = 0.0f32;
    for _ in 0..MAX_STEPS {
        if t > t_end {
            break;
        }
        let p = o + d * t;
        let base = p.floor().as_ivec3();
        match f.cell(base) {
            Cell::Empty { origin, dim, level } => {
                st.skips[level] += 1;
                t = advance(t, exit(o, d, origin, dim).max(t) + SKIP_EPS);
                continue;
            }
            Cell::Sample => {}
        }
        st.steps += 1;
        let phi = f.value(p);
        if phi <= 0.0 {
            return 0.0;
        }
        let w = (t * slope).min(band);
        if w > 0.0 {
            vis = vis.min(phi / w);
        }
        t = advance(t, t + (phi * STEP).max(MIN_STEP * 4.0));
    }
    let v = vis.clamp(0.0, 1.0);
    v * v * (3.0 - 2.0 * v)
}

/// The ray's parameter range inside the box `[min, max]` (index space), if it meets it.
pub fn clip(
    o: glam::DVec3,
    d: glam::DVec3,
    min: glam::DVec3,
    max: glam::DVec3,
) -> Option<(f64, f64)> {
    let inv = d.recip();
    let a = (min - o) * inv;
    let b = (max - o) * inv;
    let lo = a.min(b);
    let hi = a.max(b);
    // NaN (0 · ∞ on an axis the ray runs along, on the face) is ignored by max/min below.
    let t0 = lo.x.max(lo.y).max(lo.z).max(0.0);
    let t1 = hi.x.min(hi.y).min(hi.z);
    (t0 <= t1).then_some((t0, t1))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ball(r: f32, band: f32) -> Grid<f32> {
        let mut g = Grid::new(band);
        let n = (r + band + 2.0) as i32;
        for x in -n..=n {
            for y in -n..=n {
                for z in -n..=n {
                    let p = IVec3::new(x, y, z);
                    let d = p.as_vec3().length() - r;
                    if d.abs() < band {
                        g.set(p, d);
                    } else if d < 0.0 {
                        g.set_active(p, -band, false);
                    }
                }
            }
        }
        g
    }

    #[test]
    fn hits_a_ball_where_it_should() {
        let g = ball(20.0, 3.0);
        let occ = Occupancy::build(
            &g,
            IVec3::splat(-30),
            IVec3::splat(30),
            empty_at(3.0),
            1 << 20,
        );
        for occ in [None, Some(occ.as_ref().unwrap())] {
            let mut f = Field::new(&g, 1.0, occ);
            let mut st = TraceStats::default();
            for (o, d) in [
                (Vec3A::new(-100.0, 0.3, 0.2), Vec3A::X),
                (Vec3A::new(0.0, 500.0, 0.0), -Vec3A::Y),
                (Vec3A::new(40.0, 40.0, 40.0), -Vec3A::ONE.normalize()),
            ] {
                let t = trace(&mut f, o, d, 10_000.0, &mut st).expect("a hit");
                let p = o + d * t;
                assert!((p.length() - 20.0).abs() < 0.1, "{p} at {}", p.length());
            }
            let miss = trace(
                &mut f,
                Vec3A::new(-100.0, 30.0, 0.0),
                Vec3A::X,
                1e4,
                &mut st,
            );
            assert!(miss.is_none());
            assert!(
                st.skips[0] > 0 && st.skips.iter().sum::<u64>() > st.skips[0],
                "{st:?}"
            );
            let o = Vec3A::new(-100.0, 0.0, 0.0);
            assert_eq!(visibility(&mut f, o, Vec3A::X, 1e4, 0.05, &mut st), 0.0);
        }
    }

    /// Far from the origin a sphere-tracing step is below the precision of `t` (the f32 spacing
    /// at 3·10⁷ is 2 voxels, the steps near the band are under one): each step must still move
    /// the ray, so it reaches the ball in a few steps instead of spending `MAX_STEPS` in place.
    #[test]
    fn steps_lost_to_rounding_still_move_the_ray() {
        for t in [1.0f32, 3e7, 1e30] {
            assert!(advance(t, t + 0.25) > t, "{t}");
        }
        // Non-finite or non-positive parameters take the computed value as it is.
        assert_eq!(advance(0.0, 0.0), 0.0);
        assert!(advance(f32::INFINITY, f32::INFINITY).is_infinite());

        let g = ball(20.0, 3.0);
        let mut f = Field::new(&g, 1.0, None);
        let mut st = TraceStats::default();
        let o = Vec3A::new(-3e7, 0.3, 0.2);
        let t = trace(&mut f, o, Vec3A::X, 1e8, &mut st).expect("the ball is hit");
        let x = o.x + t;
        // The hit is as exact as f32 can place it at this distance (a few spacings).
        assert!((x + 20.0).abs() <= 8.0, "hit at x = {x}");
        assert!(st.steps < 1_000, "{st:?}");
    }

    #[test]
    fn exit_and_clip() {
        let t = exit(Vec3A::new(1.5, 2.0, 3.0), Vec3A::X, IVec3::ZERO, 8);
        assert_eq!(t, 6.5);
        let t = exit(Vec3A::new(1.5, 2.0, 3.0), -Vec3A::Y, IVec3::ZERO, 8);
        assert_eq!(t, 2.0);
        let c = clip(
            glam::DVec3::new(-5.0, 0.5, 0.5),
            glam::DVec3::X,
            glam::DVec3::ZERO,
            glam::DVec3::ONE,
        );
        assert_eq!(c, Some((5.0, 6.0)));
        assert_eq!(
            clip(
                glam::DVec3::new(-5.0, 2.0, 0.5),
                glam::DVec3::X,
                glam::DVec3::ZERO,
                glam::DVec3::ONE
            ),
            None
        );
    }
}
