//! Tiled builds with bounded memory: sample, narrow band and export a model a few 128³ blocks
//! at a time, writing the same `.vdb` bytes as the untiled build.
//!
//! A *tile* is a run of consecutive straddling 128³ cells (= internal-16³ nodes) in VDB file
//! order (root children by origin, then internal-32³ slot order). Each tile is sampled with a
//! halo of one leaf from its neighbouring cells ([`Plan::sample_tile`]), which is all the
//! blocked fast marching of its blocks reads (`level_set::blocks`); band pruning is per
//! leaf. So the tile's own internal-16³ nodes come out exactly as in the whole build; the
//! rest (halo) is dropped, and the own nodes go to a [`TiledWriter`], which keeps only their
//! topology in memory. The coarse inside tiles (128³ and 4096³) are added at the end.
//!
//! Memory: the plan (one pruned program per straddling cell), the topology (≈ 64 bytes per
//! leaf and grid, 1 KiB per internal-16³ node), and one tile's sampler and narrow-band
//! arrays with their halo. Peak memory per cell is estimated by [`BYTES_PER_CELL`].

use std::collections::{HashMap, HashSet};
use std::time::Instant;

use glam::IVec3;

use crate::blobtree::Model;
use crate::grid::{Grid, GridValue, TileLevel, internal32_offset, internal32_origin};
use crate::io::vdb::TiledWriter;
use crate::level_set::{LevelSet, NarrowBandOptions, narrow_band, narrow_band_blocks};
use crate::sample::{Counters, Plan};

/// Estimated peak bytes of the untiled build per straddling 128³ cell (sampler grids,
/// narrow-band arrays and output grids of a well-filled cell; measured on `murex` at
/// resolution 1024, see README "Large runs").
pub const BYTES_PER_CELL: u64 = 24 << 20;

/// Estimated peak bytes not proportional to the cells (the plan's programs, the topology,
/// buffers, thread stacks; `murex` at resolution 1024 with one cell per tile peaks at 171 MiB).
pub const BASE_BYTES: u64 = 192 << 20;

/// Estimated peak bytes of the untiled build of `plan`.
pub fn untiled_peak_estimate(plan: &Plan) -> u64 {
    BASE_BYTES + plan.cells().len() as u64 * BYTES_PER_CELL
}

/// The largest tile (in cells, at least 1) whose estimated peak fits `max_memory` bytes: a
/// tile's cell costs about 3 × [`BYTES_PER_CELL`] with its share of the halo (the halo's
/// leaves are sampled and held; `murex` at resolution 1024 measured ≈ 63 MiB per cell of a
/// 9-cell tile).
pub fn tile_blocks_for(max_memory: u64) -> usize {
    let per = 3 * BYTES_PER_CELL;
    (max_memory.saturating_sub(BASE_BYTES) / per).max(1) as usize
}

/// What a tiled build did.
#[derive(Clone, Debug, Default)]
pub struct TiledStats {
    /// The sampler's counters, summed over the tiles and the serial phase: the untiled
    /// build's counters exactly.
    pub counters: Counters,
    /// Active voxels of the surface grid.
    pub active_voxels: u64,
    /// Leaves of the surface grid.
    pub leaf_count: usize,
    /// Tiles built.
    pub tiles: usize,
    /// Cells per tile.
    pub tile_blocks: usize,
    /// Largest leaf count of a tile's sampled grid (own leaves and halo).
    pub max_tile_leaves: usize,
    /// Bytes of topology held at the end.
    pub topology_bytes: usize,
    /// Seconds sampling.
    pub sample_seconds: f64,
    /// Seconds in the narrow band.
    pub level_set_seconds: f64,
    /// Seconds encoding and writing.
    pub write_seconds: f64,
}

/// The straddling cells of `plan` (indices into [`Plan::cells`]) in VDB file order.
pub fn file_order(plan: &Plan) -> Vec<usize> {
    let cells: Vec<IVec3> = plan.cells().collect();
    let mut order: Vec<usize> = (0..cells.len()).collect();
    order.sort_by_key(|&i| {
        let o = cells[i];
        (internal32_origin(o).to_array(), internal32_offset(o))
    });
    order
}

/// Keeps only the internal-16³ nodes of `grid` whose origin is in `own`.
fn keep_own<T: GridValue>(grid: &mut Grid<T>, own: &HashSet<IVec3>) {
    let others: Vec<IVec3> = grid
        .root_children()
        .flat_map(|n32| {
            n32.children()
                .map(|(_, n16)| n16.origin())
                .collect::<Vec<_>>()
        })
        .filter(|o| !own.contains(o))
        .collect();
    let bg = grid.background();
    for o in others {
        grid.set_tile(TileLevel::Tile128, o, bg, false);
    }
}

/// One tile built: its level set (only its own internal-16³ nodes) and what it cost.
#[derive(Debug)]
pub struct Tile {
    /// The tile's own 128³ blocks of the level set, as in the whole build.
    pub level_set: LevelSet,
    /// The sampler's counters of the tile's own cells (halo work not counted).
    pub counters: Counters,
    /// Leaves of the tile's sampled grid (own leaves and halo).
    pub sampled_leaves: usize,
    /// Seconds sampling.
    pub sample_seconds: f64,
    /// Seconds in the narrow band.
    pub level_set_seconds: f64,
}

/// Builds the tile of the cells `own` (indices into [`Plan::cells`], consecutive in
/// [`file_order`]): samples them with their halo, marches the narrow band of their blocks and
/// keeps only their own internal-16³ nodes. `cells` are the plan's cells and `index` is
/// [`Plan::cell_index`].
pub fn build_tile(
    model: &Model,
    plan: &Plan,
    nb: &NarrowBandOptions,
    cells: &[IVec3],
    index: &HashMap<IVec3, usize>,
    own: &[usize],
) -> Tile {
    let t = Instant::now();
    let s = plan.sample_tile(model, own, index);
    let sample_seconds = t.elapsed().as_secs_f64();
    let counters = s.counters.clone();
    let t = Instant::now();
    let sampled_leaves = s.phi.leaf_count();
    let own_set: HashSet<IVec3> = own.iter().map(|&i| cells[i]).collect();
    let mut ls: LevelSet = narrow_band_blocks(s, nb, &own_set);
    // Already so; kept as a guard of the writer's order.
    let (surface, color, part) = ls.grids_mut();
    keep_own(surface, &own_set);
    keep_own(color, &own_set);
    keep_own(part, &own_set);
    Tile {
        level_set: ls,
        counters,
        sampled_leaves,
        sample_seconds,
        level_set_seconds: t.elapsed().as_secs_f64(),
    }
}

/// Estimated peak bytes of building one tile of `cells` cells (see [`tile_blocks_for`]).
pub fn tile_peak_estimate(cells: usize) -> u64 {
    BASE_BYTES + cells as u64 * 3 * BYTES_PER_CELL
}

/// Builds `plan` tile by tile (`tile_blocks` cells per tile) into `writer`, then writes the
/// file. The bytes are those of [`crate::io::vdb::write_level_set`] on the untiled
/// [`narrow_band`] of [`crate::sample::sample`]. `on_tile(done, total)` is called after each
/// tile (for progress).
pub fn build_tiled(
    model: &Model,
    plan: &Plan,
    nb: &NarrowBandOptions,
    tile_blocks: usize,
    mut writer: TiledWriter,
    on_tile: &mut dyn FnMut(usize, usize),
) -> Result<TiledStats, crate::io::vdb::VdbError> {
    let tile_blocks = tile_blocks.max(1);
    let cells: Vec<IVec3> = plan.cells().collect();
    let order = file_order(plan);
    let index = plan.cell_index();
    let mut st = TiledStats {
        counters: plan.coarse_counters().clone(),
        tile_blocks,
        ..Default::default()
    };
    let total = order.len().div_ceil(tile_blocks);
    for own in order.chunks(tile_blocks) {
        let tile = build_tile(model, plan, nb, &cells, &index, own);
        st.sample_seconds += tile.sample_seconds;
        st.level_set_seconds += tile.level_set_seconds;
        st.counters.add(&tile.counters);
        st.max_tile_leaves = st.max_tile_leaves.max(tile.sampled_leaves);
        let ls = tile.level_set;
        let t = Instant::now();
        st.active_voxels += ls.surface().active_voxel_count();
        st.leaf_count += ls.surface().leaf_count();
        writer.add(&ls)?;
        st.write_seconds += t.elapsed().as_secs_f64();
        st.tiles += 1;
        on_tile(st.tiles, total);
    }
    let t = Instant::now();
    let coarse = narrow_band(plan.coarse_tiles(), nb);
    st.active_voxels += coarse.surface().active_voxel_count();
    st.topology_bytes = writer.topology_bytes();
    writer.finish(coarse)?;
    st.write_seconds += t.elapsed().as_secs_f64();
    Ok(st)
}
