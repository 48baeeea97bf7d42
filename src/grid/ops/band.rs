//! The grid-level pieces the operations share: a fixed set of 8³ blocks as a fast-marching
//! domain, gathering grid values onto it, rebuilding a narrow band from a field whose sign is
//! right everywhere and whose distance is right on a known set of voxels, and packing the
//! result back into grids (leaves plus the inputs' tiles, combined region by region).

use fast_marching::{Extension, InitMethod, Options, Order};
use glam::IVec3;
use rayon::prelude::*;

use crate::grid::coord::{
    LEAF_DIM, LEAF_SIZE, TileLevel, internal16_slot_to_local, internal32_slot_to_local, leaf_origin,
};
use crate::grid::{
    Grid, GridValue, Leaf, LeafMask, LevelSet, LevelSetParts, Probe, SparseDomain, Transform,
};

/// A fixed set of 8³ blocks (leaf index = position in `origins`) and its fast-marching
/// domain: voxel `o` of block `i` is node `i * 512 + o`.
pub(super) struct Blocks {
    /// Topology only (every voxel 0, inactive).
    pub grid: Grid<f32>,
    pub domain: SparseDomain,
    /// Origin of each block, by leaf index.
    pub origins: Vec<IVec3>,
}

impl Blocks {
    /// The blocks at these leaf origins (duplicates ignored), in sorted order.
    pub fn new(mut origins: Vec<IVec3>) -> Blocks {
        origins.sort_unstable_by_key(|o| o.to_array());
        origins.dedup();
        let mut grid = Grid::new(0.0f32);
        for &o in &origins {
            let li = grid.insert_leaf(Box::new(Leaf::new(o, 0.0, false)));
            debug_assert_eq!(li + 1, grid.leaf_count());
        }
        let domain = SparseDomain::new(&grid);
        Blocks {
            grid,
            domain,
            origins,
        }
    }

    /// Number of voxels (nodes).
    pub fn len(&self) -> usize {
        self.origins.len() * LEAF_SIZE
    }
}

/// Leaf origins of a grid, in leaf index order.
pub(super) fn leaf_origins<T: GridValue>(g: &Grid<T>) -> impl Iterator<Item = IVec3> + '_ {
    g.leaves_by_index().map(|l| l.origin())
}

/// Values and active mask of `grid` over the 8³ block at `origin` (a leaf origin): the leaf's
/// if there is one, else the tile's (or the background) everywhere.
pub(super) fn block<T: GridValue>(grid: &Grid<T>, origin: IVec3) -> ([T; LEAF_SIZE], LeafMask) {
    match grid.probe(origin) {
        Probe::Voxel { leaf, .. } => (*leaf.values(), *leaf.value_mask()),
        Probe::Tile { tile, .. } => {
            let mut m = LeafMask::default();
            m.set_all(tile.active);
            ([tile.value; LEAF_SIZE], m)
        }
        Probe::Background(v) => ([v; LEAF_SIZE], LeafMask::default()),
    }
}

/// The values of `grid` at every node of `blocks`, with their active states.
pub(super) fn gather<T: GridValue>(blocks: &Blocks, grid: &Grid<T>) -> (Vec<T>, Vec<bool>) {
    let n = blocks.len();
    let mut v = vec![T::ZERO; n];
    let mut act = vec![false; n];
    v.par_chunks_mut(LEAF_SIZE)
        .zip(act.par_chunks_mut(LEAF_SIZE))
        .enumerate()
        .for_each(|(li, (vc, ac))| {
            let (vals, mask) = block(grid, blocks.origins[li]);
            vc.copy_from_slice(&vals);
            for (k, a) in ac.iter_mut().enumerate() {
                *a = mask.is_on(k);
            }
        });
    (v, act)
}

/// Fast-marching options of a narrow band of half width `bg` at spacing `h`.
pub(super) fn band_options(h: f64, bg: f32) -> Options {
    Options::new(h as f32)
        .with_order(Order::Second)
        .with_max_distance(bg)
        .with_far_value(bg)
        .with_init(InitMethod::CrossingsAndSlopes)
}

/// Rebuilds a narrow band of half width `bg` in place.
///
/// `phi` must have the right sign at every node and the right signed distance at the nodes
/// marked `keep`. Interface nodes (a sign change to an axis neighbour) that are not kept get
/// their distance to the plane through the linear crossings of `phi` (docs/math.md §6.6, with
/// slopes); kept and interface nodes are frozen and every other node is marched (§6.2–6.4),
/// its attributes in `ext` extended along the distance (§6.7). Nodes beyond the band get
/// ±`bg`.
pub(super) fn rebuild<E: Extension>(
    blocks: &Blocks,
    phi: &mut [f32],
    keep: &[bool],
    h: f64,
    bg: f32,
    ext: E,
) {
    let opts = band_options(h, bg);
    let mut init = phi.to_vec();
    let iface = fast_marching::init_interface(&blocks.domain, &mut init, &opts);
    let frozen: Vec<bool> = phi
        .par_iter_mut()
        .zip(init.par_iter())
        .zip(iface.par_iter().zip(keep.par_iter()))
        .map(|((p, &i), (&f, &k))| {
            if !k && f {
                *p = i;
            }
            k || f
        })
        .collect();
    fast_marching::march_signed_with(&blocks.domain, phi, &frozen, &opts, ext);
}

/// Unsigned distance (in world units) from the nodes marked `from` to every node within
/// `reach`; `f32::INFINITY` beyond.
pub(super) fn distance_from(blocks: &Blocks, from: &[bool], h: f64, reach: f32) -> Vec<f32> {
    let mut d: Vec<f32> = from
        .par_iter()
        .map(|&f| if f { 0.0 } else { f32::INFINITY })
        .collect();
    let opts = Options::new(h as f32)
        .with_order(Order::First)
        .with_max_distance(reach)
        .with_far_value(f32::INFINITY);
    fast_marching::march(&blocks.domain, &mut d, from, &opts);
    d
}

/// The three grids of a level set.
pub(super) struct Packed {
    pub surface: Grid<f32>,
    pub color: Grid<[f32; 3]>,
    pub part: Grid<i32>,
}

/// Packs a rebuilt band into grids: every block with an active voxel (|φ| < `bg`) becomes a
/// leaf (inactive voxels ±`bg`, colour and part zero there), a block wholly inside an inactive
/// −`bg` 8³ tile, a block wholly outside nothing. Outside the blocks, `tiles` decides: see
/// [`emit_tiles`].
pub(super) fn pack(
    blocks: &Blocks,
    phi: &[f32],
    color: &[[f32; 3]],
    part: &[i32],
    bg: f32,
    tiles: TileSources<'_>,
) -> Packed {
    let leaves: Vec<(Option<[f32; LEAF_SIZE]>, LeafMask, bool)> = (0..blocks.origins.len())
        .into_par_iter()
        .map(|li| pack_leaf(&phi[li * LEAF_SIZE..(li + 1) * LEAF_SIZE], bg))
        .collect();
    let mut surface = Grid::new(bg);
    let mut color_out = Grid::new([0.0f32; 3]);
    let mut part_out = Grid::new(0i32);
    emit_tiles(tiles, &blocks.grid, &mut surface, bg);
    for (li, (vals, mask, inside)) in leaves.into_iter().enumerate() {
        let origin = blocks.origins[li];
        match vals {
            Some(vals) => {
                surface.insert_leaf(Box::new(Leaf::from_parts(origin, vals, mask)));
                let mut cv = [[0.0f32; 3]; LEAF_SIZE];
                let mut pv = [0i32; LEAF_SIZE];
                for k in mask.iter_ones() {
                    cv[k] = color[li * LEAF_SIZE + k];
                    pv[k] = part[li * LEAF_SIZE + k];
                }
                color_out.insert_leaf(Box::new(Leaf::from_parts(origin, cv, mask)));
                part_out.insert_leaf(Box::new(Leaf::from_parts(origin, pv, mask)));
            }
            None if inside => surface.set_tile(TileLevel::Tile8, origin, -bg, false),
            None => {}
        }
    }
    Packed {
        surface,
        color: color_out,
        part: part_out,
    }
}

impl Packed {
    /// The packed grids as a level set placed by `transform` (the operations guarantee the
    /// narrow-band invariant of what they pack).
    pub fn into_level_set(self, transform: Transform, band: f64) -> LevelSet {
        LevelSet::new_unchecked(LevelSetParts {
            surface: self.surface,
            color: self.color,
            part: self.part,
            transform,
            band,
        })
    }
}

/// One 8³ block of marched distances as a narrow-band leaf of half width `bg`: the values
/// (|φ| < `bg` kept and active, others ±`bg` by sign, inactive) and the active mask, or `None`
/// when no voxel is active, with whether every voxel is then inside. The one rule both the
/// sampler's narrow band (`level_set::narrow_band`) and the rebuild here pack by.
pub(crate) fn pack_leaf(src: &[f32], bg: f32) -> (Option<[f32; LEAF_SIZE]>, LeafMask, bool) {
    let mut vals = [0.0f32; LEAF_SIZE];
    let mut mask = LeafMask::default();
    let mut all_inside = true;
    for (k, &v) in src.iter().enumerate() {
        if v.abs() < bg {
            vals[k] = v;
            mask.set_on(k);
            all_inside = false;
        } else {
            vals[k] = if v < 0.0 { -bg } else { bg };
            all_inside &= v < 0.0;
        }
    }
    if mask.is_empty() {
        (None, mask, all_inside)
    } else {
        (Some(vals), mask, false)
    }
}

/// Values and active mask of `grid` over the 8³ block at `origin` (see [`block`]), for the
/// narrow band of a φ₀ grid whose attribute grids may have another leaf layout.
pub(crate) fn block_values<T: GridValue>(grid: &Grid<T>, origin: IVec3) -> [T; LEAF_SIZE] {
    block(grid, origin).0
}

/// Where the tiles of a result come from: the inputs' surface grids (on the common index
/// space) and the rule that combines their values into the result's sign (negative: inside).
pub(super) struct TileSources<'a> {
    pub grids: Vec<&'a Grid<f32>>,
    pub combine: &'a (dyn Fn(&[f32]) -> f32 + Sync),
}

/// The value of `g` over the whole cube of `level` at `origin` (aligned), if it is one tile
/// (or the background) there.
fn uniform<T: GridValue>(g: &Grid<T>, origin: IVec3, level: TileLevel) -> Option<T> {
    match g.probe(origin) {
        Probe::Voxel { .. } => None,
        Probe::Tile { level: l, tile } => (l >= level).then_some(tile.value),
        Probe::Background(v) => Some(v),
    }
}

/// Sets the inside tiles of `out` outside the leaves of `exclude`: every region that is one
/// tile (or background) in every source grid and holds no leaf of `exclude` is inside iff
/// `combine` of the sources' values there is negative; it then becomes an inactive −`bg` tile
/// at the coarsest level that fits. Only regions under a tile of some source are visited
/// (elsewhere every source is its background: outside for every operation here), and a
/// region is subdivided only where some grid has finer structure.
pub(super) fn emit_tiles(src: TileSources<'_>, exclude: &Grid<f32>, out: &mut Grid<f32>, bg: f32) {
    let mut starts: Vec<(TileLevel, [i32; 3])> = src
        .grids
        .iter()
        .flat_map(|g| {
            TileLevel::ALL
                .into_iter()
                .flat_map(move |l| g.tiles(l).map(|t| (t.level, t.origin.to_array())))
        })
        .collect();
    starts.sort_unstable_by_key(|&(l, o)| (std::cmp::Reverse(l), o));
    starts.dedup();
    let mut found: Vec<(TileLevel, IVec3)> = Vec::new();
    for (l, o) in starts {
        // A region already emitted at a coarser level needs nothing more.
        let o = IVec3::from_array(o);
        if let Probe::Tile { tile, .. } = out.probe(o)
            && tile.value < 0.0
        {
            continue;
        }
        found.clear();
        visit(&src, exclude, l, o, &mut found);
        for &(l, o) in &found {
            out.set_tile(l, o, -bg, false);
        }
    }
}

fn visit(
    src: &TileSources<'_>,
    exclude: &Grid<f32>,
    level: TileLevel,
    origin: IVec3,
    found: &mut Vec<(TileLevel, IVec3)>,
) {
    let mut vals = [0.0f32; 4];
    let mut all = uniform(exclude, origin, level).is_some();
    for (k, g) in src.grids.iter().enumerate() {
        if !all {
            break;
        }
        match uniform(g, origin, level) {
            Some(v) => vals[k] = v,
            None => all = false,
        }
    }
    if all {
        if (src.combine)(&vals[..src.grids.len()]) < 0.0 {
            found.push((level, origin));
        }
        return;
    }
    match level {
        TileLevel::Tile8 => {}
        TileLevel::Tile128 => {
            for s in 0..crate::grid::INTERNAL16_SIZE {
                visit(
                    src,
                    exclude,
                    TileLevel::Tile8,
                    origin + internal16_slot_to_local(s),
                    found,
                );
            }
        }
        TileLevel::Tile4096 => {
            for s in 0..crate::grid::INTERNAL32_SIZE {
                let o = origin + internal32_slot_to_local(s);
                visit(src, exclude, TileLevel::Tile128, o, found);
            }
        }
    }
}

/// Every block within `n` blocks (26-neighbourhood, Chebyshev) of a block of `set` that lies
/// in the voxel box `within` (all of `set` when `None`); duplicates are left to
/// [`Blocks::new`].
pub(super) fn dilate(set: &[IVec3], n: i32, within: Option<(IVec3, IVec3)>) -> Vec<IVec3> {
    let mut out = Vec::new();
    for &o in set {
        if let Some((lo, hi)) = within
            && (o.cmplt(lo - IVec3::splat(LEAF_DIM)).any() || o.cmpgt(hi).any())
        {
            continue;
        }
        for dx in -n..=n {
            for dy in -n..=n {
                for dz in -n..=n {
                    out.push(o + IVec3::new(dx, dy, dz) * LEAF_DIM);
                }
            }
        }
    }
    out
}

/// `g` with voxel `i` moved to `i − d`: tiles through [`Grid::fill`] (coarsest tiles that fit,
/// leaves along unaligned boundaries), leaves moved whole when `d` is a multiple of 8 and
/// voxel by voxel otherwise.
pub(super) fn shift<T: GridValue>(g: &Grid<T>, d: IVec3) -> Grid<T> {
    if d == IVec3::ZERO {
        return g.clone();
    }
    let mut out = Grid::new(g.background());
    for level in TileLevel::ALL {
        for t in g.tiles(level) {
            let lo = t.origin - d;
            out.fill(
                lo,
                lo + IVec3::splat(level.dim() - 1),
                t.tile.value,
                t.tile.active,
            );
        }
    }
    let aligned = (d % LEAF_DIM) == IVec3::ZERO;
    if aligned {
        for leaf in g.leaves() {
            out.insert_leaf(Box::new(Leaf::from_parts(
                leaf.origin() - d,
                *leaf.values(),
                *leaf.value_mask(),
            )));
        }
    } else {
        let mut acc = out.accessor_mut();
        for leaf in g.leaves() {
            for o in 0..LEAF_SIZE {
                let ijk = leaf.coord_of(o) - d;
                acc.set_active(ijk, leaf.get(o), leaf.is_active(o));
            }
        }
    }
    debug_assert!(out.leaves().all(|l| l.origin() == leaf_origin(l.origin())));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::ops::CsgOp;

    const BG: f32 = 3.0;

    /// A grid with inside tiles and all-inside leaves (their values do not matter here).
    fn grid(tiles: &[(TileLevel, [i32; 3])], leaves: &[[i32; 3]]) -> Grid<f32> {
        let mut g = Grid::new(BG);
        for &(l, o) in tiles {
            g.set_tile(l, IVec3::from_array(o), -BG, false);
        }
        for &o in leaves {
            g.insert_leaf(Box::new(Leaf::new(IVec3::from_array(o), -BG, false)));
        }
        g
    }

    fn tiles_of(op: CsgOp, a: &Grid<f32>, b: &Grid<f32>) -> Grid<f32> {
        let blocks = Blocks::new(leaf_origins(a).chain(leaf_origins(b)).collect());
        let combine = move |v: &[f32]| op.apply(v[0], v[1]).0;
        let mut out = Grid::new(BG);
        let src = TileSources {
            grids: vec![a, b],
            combine: &combine,
        };
        emit_tiles(src, &blocks.grid, &mut out, BG);
        out
    }

    fn inside(g: &Grid<f32>, p: [i32; 3]) -> bool {
        g.get(IVec3::from_array(p)) < 0.0
    }

    #[test]
    fn tiles_combine_region_by_region() {
        // A: the 128³ tile at the origin. B: 8³ tiles at (16, 0, 0) (inside A's tile) and
        // (200, 0, 0), and a leaf at (8, 8, 8) (inside A's tile; its block is the leaves').
        let a = grid(&[(TileLevel::Tile128, [0, 0, 0])], &[]);
        let b = grid(
            &[
                (TileLevel::Tile8, [16, 0, 0]),
                (TileLevel::Tile8, [200, 0, 0]),
            ],
            &[[8, 8, 8]],
        );
        let pts = [
            [0, 0, 0],
            [16, 0, 0],
            [8, 8, 8],
            [200, 0, 0],
            [300, 0, 0],
            [127, 127, 127],
        ];
        for (op, expect) in [
            (CsgOp::Union, [true, true, false, true, false, true]),
            (
                CsgOp::Intersection,
                [false, true, false, false, false, false],
            ),
            (CsgOp::Difference, [true, false, false, false, false, true]),
        ] {
            let out = tiles_of(op, &a, &b);
            let got = pts.map(|p| inside(&out, p));
            assert_eq!(got, expect, "{op:?}");
            assert_eq!(out.leaf_count(), 0);
            assert!(
                out.tiles(TileLevel::Tile8)
                    .all(|t| t.tile == crate::grid::Tile::new(-BG, false))
            );
        }
        // The union: every 8³ block of A's tile but the leaf's, and B's outer tile.
        let u = tiles_of(CsgOp::Union, &a, &b);
        assert_eq!(u.tiles(TileLevel::Tile8).count(), 4095 + 1);
        // Where nothing else is there, a 128³ tile stays one tile.
        let empty = Grid::new(BG);
        let u = tiles_of(CsgOp::Union, &a, &empty);
        assert_eq!(u.tiles(TileLevel::Tile128).count(), 1);
        assert_eq!(u.tiles(TileLevel::Tile8).count(), 0);
        let d = tiles_of(CsgOp::Difference, &empty, &a);
        assert!(d.is_empty());
    }

    #[test]
    fn shift_moves_every_voxel_tile_and_state() {
        let mut g = Grid::new(BG);
        g.set_tile(TileLevel::Tile128, IVec3::new(128, 0, 0), -BG, false);
        g.set_tile(TileLevel::Tile8, IVec3::new(8, 0, 0), -BG, false);
        let mut mask = LeafMask::default();
        let mut vals = [0.0f32; LEAF_SIZE];
        for (o, v) in vals.iter_mut().enumerate() {
            *v = o as f32 * 0.001;
            mask.set(o, o % 3 == 0);
        }
        g.insert_leaf_values(IVec3::new(0, 0, 8), vals, mask);
        for d in [IVec3::new(8, -16, 128), IVec3::new(3, -5, 130)] {
            let s = shift(&g, d);
            let (mut ga, mut sa) = (g.accessor(), s.accessor());
            for x in (-8..300).step_by(3) {
                for y in (-8..140).step_by(5) {
                    for z in (-8..140).step_by(7) {
                        let p = IVec3::new(x, y, z);
                        assert_eq!(sa.get(p - d), ga.get(p), "{p} by {d}");
                        assert_eq!(sa.is_active(p - d), ga.is_active(p), "{p} by {d}");
                    }
                }
            }
            for (o, &val) in vals.iter().enumerate().take(LEAF_SIZE) {
                let p = IVec3::new(0, 0, 8) + crate::grid::coord::leaf_offset_to_local(o);
                assert_eq!(sa.get(p - d), val);
                assert_eq!(sa.is_active(p - d), o % 3 == 0);
            }
        }
    }
}
