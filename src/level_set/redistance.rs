//! From sampled field values to a narrow band: interface voxels from the linear crossings of
//! φ₀ = iso − f (with the slopes of φ₀ on the axes without a crossing, which makes the
//! initialisation second order), then fast marching outward and inward to the band's edge,
//! extending colour and part along the distance (docs/math.md §6.6–6.7).

use fast_marching::{InitMethod, Options, Order};
use rayon::prelude::*;

use super::LevelSet;
use super::blocks::{LeafOut, Sources, march_blocks, pack_output};
use crate::grid::{Grid, LEAF_SIZE, SparseDomain, TileLevel};
use crate::progress::{NoProgress, Progress};
use crate::sample::Sampled;

/// Options of [`narrow_band`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NarrowBandOptions {
    /// Finite-difference order of the march (default second).
    pub order: Order,
    /// March each 128³ block with a one-leaf halo on its own, in parallel (default), instead
    /// of one global march. Both give the same values (see `blocks`).
    pub blocked: bool,
}

impl Default for NarrowBandOptions {
    fn default() -> Self {
        NarrowBandOptions {
            order: Order::Second,
            blocked: true,
        }
    }
}

/// Builds the narrow-band level set of sampled values (see the module doc of
/// [`crate::level_set`] for what the result guarantees).
///
/// Assumes what the sampler guarantees: every voxel within band·h of the surface lies in a
/// leaf and was evaluated; voxels it did not evaluate hold ±∞ by side.
pub fn narrow_band(s: Sampled, opts: &NarrowBandOptions) -> LevelSet {
    narrow_band_of(s, opts, None, &NoProgress)
}

/// [`narrow_band`], reporting to `progress` the stage `"level set"` with a unit per 128³
/// block marched (one unit for a global march).
pub fn narrow_band_with(s: Sampled, opts: &NarrowBandOptions, progress: &dyn Progress) -> LevelSet {
    narrow_band_of(s, opts, None, progress)
}

/// [`narrow_band`] of the 128³ blocks (internal-16³ nodes) whose origins are in `only`
/// alone: the leaves of the other blocks are read by the march (as the halo of these) but
/// left out of the result, which holds no tile of the sampler but those of these blocks.
/// Each block's leaves are those [`narrow_band`] gives (blocked marching, see `blocks`).
pub fn narrow_band_blocks(
    s: Sampled,
    opts: &NarrowBandOptions,
    only: &std::collections::HashSet<glam::IVec3>,
) -> LevelSet {
    narrow_band_of(
        s,
        &NarrowBandOptions {
            blocked: true,
            ..*opts
        },
        Some(only),
        &NoProgress,
    )
}

/// The narrow band of half width `band` voxels (of size `voxel_size`) of any sampled
/// φ₀ = iso − f grid (negative inside), with colour and part extended from the attribute
/// grids; [`narrow_band`] is this for the sampler's grids.
///
/// `phi` must hold φ₀ at every voxel within `band` voxels of the surface and at their axis
/// neighbours (voxels never evaluated may hold ±∞ by side); its negative tiles are inside.
/// `color` and `part` are read at `phi`'s leaves, whatever their own layout (a voxel in no
/// leaf of theirs takes the tile's value or the background).
pub fn narrow_band_of_grids(
    phi: &Grid<f32>,
    color: &Grid<[f32; 3]>,
    part: &Grid<i32>,
    voxel_size: f64,
    band: f64,
    opts: &NarrowBandOptions,
) -> LevelSet {
    narrow_band_grids(phi, color, part, voxel_size, band, opts, None, &NoProgress)
}

fn narrow_band_of(
    s: Sampled,
    opts: &NarrowBandOptions,
    only: Option<&std::collections::HashSet<glam::IVec3>>,
    progress: &dyn Progress,
) -> LevelSet {
    let Sampled {
        phi,
        color,
        part,
        options,
        ..
    } = s;
    narrow_band_grids(
        &phi,
        &color,
        &part,
        options.voxel_size,
        options.band,
        opts,
        only,
        progress,
    )
}

#[allow(clippy::too_many_arguments)]
fn narrow_band_grids(
    phi: &Grid<f32>,
    color: &Grid<[f32; 3]>,
    part: &Grid<i32>,
    h: f64,
    band: f64,
    opts: &NarrowBandOptions,
    only: Option<&std::collections::HashSet<glam::IVec3>>,
    progress: &dyn Progress,
) -> LevelSet {
    let bg = (band * h) as f32;
    // The sampler's attribute grids share φ₀'s leaf layout: copied leaf by leaf; others are
    // read at φ₀'s leaf origins.
    let same = |g_len: usize, origin_of: &(dyn Fn(usize) -> glam::IVec3 + Sync)| {
        g_len == phi.leaf_count() && (0..g_len).all(|li| origin_of(li) == phi.leaf(li).origin())
    };
    let src = Sources {
        phi,
        color,
        part,
        color_same: same(color.leaf_count(), &|li| color.leaf(li).origin()),
        part_same: same(part.leaf_count(), &|li| part.leaf(li).origin()),
    };
    let fm = Options::new(h as f32)
        .with_order(opts.order)
        .with_max_distance(bg)
        .with_far_value(bg)
        .with_init(InitMethod::CrossingsAndSlopes);
    let leaves: Vec<(usize, LeafOut)> = if opts.blocked {
        march_blocks(&src, &fm, bg, only, progress)
    } else {
        global_march(&src, &fm, bg, progress)
    };
    let mut surface = Grid::new(bg);
    let mut color_out = Grid::new([0.0f32; 3]);
    let mut part_out = Grid::new(0i32);
    // Inside tiles of the sampler (−∞ tiles) become −background tiles.
    for level in TileLevel::ALL {
        for t in phi.tiles(level) {
            let own = only.is_none_or(|b| {
                level == TileLevel::Tile8 && b.contains(&crate::grid::internal16_origin(t.origin))
            });
            if t.tile.value < 0.0 && own {
                surface.set_tile(t.level, t.origin, -bg, false);
            }
        }
    }
    for (li, leaf) in leaves {
        match leaf {
            LeafOut::Active(s, c, p) => {
                surface.insert_leaf(s);
                color_out.insert_leaf(c);
                part_out.insert_leaf(p);
            }
            LeafOut::Inside => {
                surface.set_tile(TileLevel::Tile8, phi.leaf(li).origin(), -bg, false)
            }
            LeafOut::Empty => {}
        }
    }
    LevelSet::at_origin_unchecked(surface, color_out, part_out, h, bg as f64 / h)
}

/// One march over every leaf of `src.phi` (no halo, serial), packed leaf by leaf.
fn global_march(
    src: &Sources<'_>,
    fm: &Options,
    bg: f32,
    progress: &dyn Progress,
) -> Vec<(usize, LeafOut)> {
    let phi = src.phi;
    let n = phi.linear_len();
    let mut values = Vec::with_capacity(n);
    let mut attrs = Vec::with_capacity(n);
    for li in 0..phi.leaf_count() {
        src.gather(li, &mut values, &mut attrs);
    }
    progress.start("level set", 1);
    let domain = SparseDomain::new(phi);
    fast_marching::redistance_with(&domain, &mut values, fm, &mut attrs[..]);
    progress.inc(1);
    progress.finish();
    (0..phi.leaf_count())
        .into_par_iter()
        .map(|li| {
            let r = li * LEAF_SIZE..(li + 1) * LEAF_SIZE;
            let o = phi.leaf(li).origin();
            (li, pack_output(o, &values[r.clone()], &attrs[r], bg))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blobtree::Model;
    use crate::grid::Leaf;
    use crate::sample::{SampleOptions, sample};

    /// A φ₀ grid made outside the sampler (φ₀ = |x|² − R², not a distance, in leaves around
    /// the sphere; −∞ tiles inside are not needed) with attribute grids of another layout
    /// (colour only a background, part one tile over everything): distances within the
    /// accuracy bound of the exact |x| − R, the attributes carried unchanged.
    #[test]
    fn narrow_band_of_any_phi_grid() {
        let (h, r) = (1.0 / 32.0, 0.6f64);
        let mut phi = Grid::new(f32::INFINITY);
        let n = ((r / h) as i32 / 8 + 2) * 8;
        for x in (-n..n).step_by(8) {
            for y in (-n..n).step_by(8) {
                for z in (-n..n).step_by(8) {
                    let o = glam::IVec3::new(x, y, z);
                    let mut vals = [0.0f32; LEAF_SIZE];
                    let mut near = false;
                    for (k, v) in vals.iter_mut().enumerate() {
                        let c = o + glam::IVec3::new(
                            (k >> 6) as i32,
                            ((k >> 3) & 7) as i32,
                            (k & 7) as i32,
                        );
                        let p = c.as_dvec3() * h;
                        *v = (p.length_squared() - r * r) as f32;
                        near |= (p.length() - r).abs() < 5.0 * h;
                    }
                    if near {
                        let mut mask = crate::grid::LeafMask::default();
                        mask.set_all(true);
                        phi.insert_leaf(Box::new(Leaf::from_parts(o, vals, mask)));
                    }
                }
            }
        }
        let color = Grid::new([0.25f32, 0.5, 0.75]);
        let mut part = Grid::new(0i32);
        for tx in [-4096, 0] {
            for ty in [-4096, 0] {
                for tz in [-4096, 0] {
                    part.set_tile(TileLevel::Tile4096, glam::IVec3::new(tx, ty, tz), 7, true);
                }
            }
        }
        let ls = narrow_band_of_grids(&phi, &color, &part, h, 3.0, &NarrowBandOptions::default());
        let mut worst = 0.0f64;
        let mut count = 0;
        for leaf in ls.surface().leaves() {
            for k in leaf.value_mask().iter_ones() {
                let p = leaf.coord_of(k).as_dvec3() * h;
                worst = worst.max((leaf.get(k) as f64 - (p.length() - r)).abs() / h);
                count += 1;
            }
        }
        assert!(count > 10_000, "{count} active voxels");
        assert!(worst <= 0.2, "max error {worst} voxel");
        for (c, p) in ls.color().leaves().zip(ls.part().leaves()) {
            for k in c.value_mask().iter_ones() {
                // Weighted means of equal values: equal up to rounding.
                let got = c.get(k);
                for (g, e) in got.iter().zip([0.25f32, 0.5, 0.75]) {
                    assert!((g - e).abs() <= 1e-6, "colour {got:?}");
                }
                assert_eq!(p.get(k), 7);
            }
        }
    }

    /// Blocked marching gives the global march's values (the halo covers every dependency);
    /// heap ties broken by different node numbers may change the last bit of a few voxels.
    #[test]
    fn blocks_match_the_global_march() {
        for (name, res) in [("torus", 160), ("helix-200", 200)] {
            let m = Model::compile(&crate::models::builtin(name).unwrap()).unwrap();
            let o = SampleOptions::for_resolution(&m, res, 3.0).unwrap();
            let blocked = narrow_band(sample(&m, &o).unwrap(), &NarrowBandOptions::default());
            let global = narrow_band(
                sample(&m, &o).unwrap(),
                &NarrowBandOptions {
                    blocked: false,
                    ..Default::default()
                },
            );
            assert!(
                blocked.surface().leaf_count() > 64,
                "{name}: several blocks"
            );
            assert_eq!(
                blocked.surface().leaf_count(),
                global.surface().leaf_count()
            );
            let mut differ = 0usize;
            let mut max = 0.0f32;
            for (a, b) in blocked.surface().leaves().zip(global.surface().leaves()) {
                assert_eq!(a.origin(), b.origin());
                for k in 0..LEAF_SIZE {
                    if a.get(k).to_bits() != b.get(k).to_bits() {
                        differ += 1;
                        max = max.max((a.get(k) - b.get(k)).abs());
                    }
                }
                assert_eq!(a.value_mask(), b.value_mask(), "{name}: active masks");
            }
            let h = o.voxel_size as f32;
            assert!(
                max <= 1e-5 * h,
                "{name}: {differ} voxels differ, by up to {max}"
            );
            assert!(
                differ * 1000 <= blocked.surface().active_voxel_count() as usize,
                "{name}: {differ} differ"
            );
        }
    }
}
