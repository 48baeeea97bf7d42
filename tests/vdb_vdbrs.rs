//! A second, independent reader: vdb-rs 0.6 reads Whorl's float grids (the only type it
//! reads reliably) with the same active voxels and values.
//!
//! vdb-rs reports an active tile as one item of its level (an 8³ tile of an internal-16³
//! node, a 128³ tile of an internal-32³ node) and drops root tiles; the count below expands
//! the tiles it reports.

mod vdb_util;

use std::collections::HashMap;
use std::io::Cursor;

use vdb_rs::{VdbLevel, VdbReader};
use vdb_util::level_set;
use whorl::grid::{Grid, TileLevel};
use whorl::io::vdb::{self, Compression, WriteOptions};

/// The level-set grids with the fog volume.
fn fog() -> whorl::io::vdb::VdbOptions {
    whorl::io::vdb::VdbOptions {
        fog: true,
        ..Default::default()
    }
}

/// Active voxels (tiles expanded) and the leaf voxels with their values, as vdb-rs reads
/// grid `name`.
fn read_with_vdb_rs(bytes: &[u8], name: &str) -> (u64, HashMap<[i32; 3], u32>) {
    let mut reader = VdbReader::new(Cursor::new(bytes)).expect("vdb-rs reads the header");
    let grid = reader
        .read_grid::<f32>(name)
        .expect("vdb-rs reads the grid");
    let mut count = 0u64;
    let mut voxels = HashMap::new();
    for (p, v, level) in grid.iter() {
        match level {
            VdbLevel::Voxel => {
                count += 1;
                voxels.insert([p.x as i32, p.y as i32, p.z as i32], v.to_bits());
            }
            VdbLevel::Node3 => count += TileLevel::Tile8.voxel_count(),
            VdbLevel::Node4 => count += TileLevel::Tile128.voxel_count(),
        }
    }
    (count, voxels)
}

fn check(grid: &Grid<f32>, got: (u64, HashMap<[i32; 3], u32>), what: &str) {
    let (count, voxels) = got;
    assert_eq!(count, grid.active_voxel_count(), "{what}: active voxels");
    assert_eq!(
        voxels.len() as u64,
        grid.active_leaf_voxel_count(),
        "{what}: leaf voxels"
    );
    for (ijk, v) in grid.active_voxels() {
        assert_eq!(
            voxels.get(&ijk.to_array()),
            Some(&v.to_bits()),
            "{what}: voxel {ijk}"
        );
    }
}

#[test]
fn vdb_rs_reads_whorl_float_grids() {
    for (model, res) in [("sphere", 32), ("sphere", 64), ("torus", 48)] {
        let ls = level_set(model, res);
        let density = vdb::density_from_level_set(ls.surface());
        let grids = vdb::level_set_grids(&ls, &fog());
        let refs: Vec<_> = grids.iter().map(|g| g.as_ref()).collect();
        for compression in Compression::ALL {
            let opts = WriteOptions {
                compression,
                ..Default::default()
            };
            let bytes = vdb::write_bytes(&refs, &opts).unwrap();
            let what = format!("{model} res {res} {compression:?}");
            check(
                ls.surface(),
                read_with_vdb_rs(&bytes, "surface"),
                &format!("{what} surface"),
            );
            check(
                &density,
                read_with_vdb_rs(&bytes, "density"),
                &format!("{what} density"),
            );
        }
    }
}
