//! Helpers shared by the `.vdb` tests: level sets through the real pipeline and exact,
//! structure-independent grid comparison.

#![allow(dead_code)]

use whorl::grid::{Grid, GridValue, TileLevel};
use whorl::level_set::LevelSet;

/// The level set of a built-in model at `res` voxels along its longest side, band 3.
pub fn level_set(model: &str, res: u32) -> LevelSet {
    let opts = whorl::BuildOptions::at_resolution(res).band(3.0);
    whorl::build(&whorl::ModelSpec::builtin(model), &opts)
        .unwrap()
        .into_level_set()
}

/// A value's bits, for exact comparison (NaN equals itself, −0 differs from +0).
pub trait Bits: GridValue {
    /// The bits.
    fn bits(self) -> [u32; 3];
}

impl Bits for f32 {
    fn bits(self) -> [u32; 3] {
        [self.to_bits(), 0, 0]
    }
}

impl Bits for [f32; 3] {
    fn bits(self) -> [u32; 3] {
        self.map(f32::to_bits)
    }
}

impl Bits for i32 {
    fn bits(self) -> [u32; 3] {
        [self as u32, 0, 0]
    }
}

/// Asserts that two grids hold the same voxels bit for bit: background, leaves (origin,
/// mask, all 512 values) in file order, and every tile of either grid resolves to the same
/// tile in the other (so the same values and states everywhere, however tiles are stored).
pub fn assert_same_grid<T: Bits>(a: &Grid<T>, b: &Grid<T>, what: &str) {
    assert_eq!(
        a.background().bits(),
        b.background().bits(),
        "{what}: background"
    );
    assert_eq!(a.leaf_count(), b.leaf_count(), "{what}: leaf count");
    for (la, lb) in a.leaves().zip(b.leaves()) {
        assert_eq!(la.origin(), lb.origin(), "{what}: leaf origin");
        assert_eq!(
            la.value_mask(),
            lb.value_mask(),
            "{what}: mask of leaf {}",
            la.origin()
        );
        for (o, (x, y)) in la.values().iter().zip(lb.values()).enumerate() {
            assert_eq!(
                x.bits(),
                y.bits(),
                "{what}: leaf {} offset {o}: {x:?} vs {y:?}",
                la.origin()
            );
        }
    }
    for (p, q, side) in [(a, b, "first"), (b, a, "second")] {
        for level in TileLevel::ALL {
            for t in p.tiles(level) {
                let probe = q.probe(t.origin);
                assert!(
                    matches!(
                        probe,
                        whorl::grid::Probe::Tile { .. } | whorl::grid::Probe::Background(_)
                    ),
                    "{what}: a {level:?} tile of the {side} grid at {} is a leaf in the other",
                    t.origin
                );
                assert_eq!(
                    (probe.value().bits(), probe.is_active()),
                    (t.tile.value.bits(), t.tile.active),
                    "{what}: {level:?} tile of the {side} grid at {}",
                    t.origin
                );
            }
        }
    }
    assert_eq!(
        a.active_voxel_count(),
        b.active_voxel_count(),
        "{what}: active voxels"
    );
}

/// A small deterministic generator (SplitMix64).
pub struct Rng(pub u64);

impl Rng {
    /// The next 64 random bits.
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A number in `0..n`.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}
