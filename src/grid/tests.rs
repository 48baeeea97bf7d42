//! Tests of the grid: lookups across node boundaries and negative coordinates, tiles, file
//! order, counts, accessors, linear neighbours, parallel iteration, memory per active voxel,
//! and a random-operations test against a simple reference model.

use std::collections::{HashMap, HashSet};
use std::sync::atomic::{AtomicUsize, Ordering};

use glam::IVec3;
use rayon::prelude::*;

use super::coord::{internal16_slot_to_local, internal32_slot_to_local, leaf_offset_to_local};
use super::*;

/// SplitMix64: a tiny deterministic PRNG for the tests.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `lo..hi`.
    fn range(&mut self, lo: i32, hi: i32) -> i32 {
        lo + (self.next() % (hi - lo) as u64) as i32
    }
    fn coord(&mut self, lo: i32, hi: i32) -> IVec3 {
        IVec3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
    }
    fn bool(&mut self) -> bool {
        self.next() & 1 == 1
    }
}

/// Checks every structural invariant of the tree.
fn check_invariants<T: GridValue>(g: &Grid<T>) {
    let bg = Tile::new(g.background, false);
    for w in g.roots.windows(2) {
        assert!(
            w[0].origin.to_array() < w[1].origin.to_array(),
            "root children sorted"
        );
    }
    for w in g.root_tiles.windows(2) {
        assert!(w[0].0.to_array() < w[1].0.to_array(), "root tiles sorted");
    }
    for (o, t) in &g.root_tiles {
        assert_eq!(*o, internal32_origin(*o));
        assert_ne!(*t, bg, "no background root tile");
        assert!(g.root_pos(*o).is_err(), "root tile over a child");
    }
    let mut seen16 = vec![false; g.nodes16.len()];
    let mut seen_leaf = vec![false; g.leaves.len()];
    for n32 in &g.roots {
        assert_eq!(n32.origin, internal32_origin(n32.origin));
        for (s, &i16) in n32.children.iter() {
            assert!(!n32.tiles.contains(s), "tile at a child slot");
            assert!(
                !std::mem::replace(&mut seen16[i16 as usize], true),
                "node16 reached twice"
            );
            let n16 = &g.nodes16[i16 as usize];
            assert_eq!(n16.origin, n32.origin + internal32_slot_to_local(s));
            assert_eq!(n16.child_mask.count_ones(), n16.children.len());
            for (k, s16) in n16.child_mask.iter_ones().enumerate() {
                let li = n16.child(s16).expect("child");
                assert_eq!(li, n16.children[k], "rank lookup");
                assert!(!n16.tiles.contains(s16), "tile at a child slot");
                assert!(
                    !std::mem::replace(&mut seen_leaf[li as usize], true),
                    "leaf reached twice"
                );
                let leaf = &g.leaves[li as usize];
                assert_eq!(leaf.origin(), n16.origin + internal16_slot_to_local(s16));
                assert_eq!(leaf.parent, i16);
            }
        }
    }
    assert!(seen16.iter().all(|&b| b), "every node16 reachable");
    assert!(seen_leaf.iter().all(|&b| b), "every leaf reachable");
    for i in 0..g.leaf_count() {
        assert_eq!(g.leaf_index(g.leaf(i).origin()), Some(i));
    }
}

#[test]
fn offsets_are_vdb_offsets() {
    let p = IVec3::new(-1, 130, -4097);
    assert_eq!(leaf_origin(p), IVec3::new(-8, 128, -4104));
    assert_eq!(internal16_origin(p), IVec3::new(-128, 128, -4224));
    assert_eq!(internal32_origin(p), IVec3::new(-4096, 0, -8192));
    assert_eq!(leaf_offset(IVec3::new(1, 2, 3)), (1 << 6) | (2 << 3) | 3);
    assert_eq!(leaf_offset(IVec3::new(-1, -1, -1)), 511);
    assert_eq!(
        internal16_offset(IVec3::new(8, 16, 127)),
        (1 << 8) | (2 << 4) | 15
    );
    assert_eq!(
        internal32_offset(IVec3::new(128, 4095, -1)),
        (1 << 10) | (31 << 5) | 31
    );
    let mut rng = Rng(1);
    for _ in 0..1000 {
        let p = rng.coord(-10_000, 10_000);
        assert_eq!(leaf_origin(p) + leaf_offset_to_local(leaf_offset(p)), p);
        assert_eq!(
            internal16_origin(p) + internal16_slot_to_local(internal16_offset(p)),
            leaf_origin(p)
        );
        assert_eq!(
            internal32_origin(p) + internal32_slot_to_local(internal32_offset(p)),
            internal16_origin(p)
        );
    }
}

#[test]
fn masks() {
    let mut m = LeafMask::new();
    for n in [0, 5, 63, 64, 300, 511] {
        m.set_on(n);
    }
    assert_eq!(m.count_ones(), 6);
    assert_eq!(
        m.iter_ones().collect::<Vec<_>>(),
        vec![0, 5, 63, 64, 300, 511]
    );
    assert_eq!(m.iter_zeros().count(), 506);
    assert!(m.is_on(300) && !m.is_on(301));
    assert_eq!(m.words()[300 >> 6], 1u64 << (300 & 63));
    m.set_off(300);
    assert_eq!(m.count_ones(), 5);
    assert!(LeafMask::full().is_full() && LeafMask::new().is_empty());
    assert_eq!(Internal32Mask::full().iter_zeros().next(), None);
}

#[test]
fn set_get_across_boundaries_and_negative() {
    let mut g = Grid::new(-1.5f32);
    let mut model = HashMap::new();
    let mut rng = Rng(2);
    // Points straddling leaf, internal-16³ and internal-32³ boundaries, both signs.
    let mut points = vec![];
    for &b in &[0, 8, 128, 4096, -8, -128, -4096, 1 << 20] {
        for d in -2..2 {
            points.push(IVec3::new(b + d, -b + d, b - d));
        }
    }
    for _ in 0..3000 {
        points.push(rng.coord(-9000, 9000));
    }
    points.push(IVec3::splat(i32::MIN));
    points.push(IVec3::splat(i32::MAX));
    for (k, &p) in points.iter().enumerate() {
        g.set(p, k as f32);
        model.insert(p, k as f32);
    }
    check_invariants(&g);
    for (&p, &v) in &model {
        assert_eq!(g.get(p), v);
        assert!(g.is_active(p));
    }
    for _ in 0..3000 {
        let p = rng.coord(-9000, 9000);
        let want = model.get(&p).copied().unwrap_or(-1.5);
        assert_eq!(g.get(p), want);
        assert_eq!(g.is_active(p), model.contains_key(&p));
    }
    assert_eq!(g.active_voxel_count(), model.len() as u64);
    // Values inside new leaves are the background, inactive.
    let p = IVec3::new(-4097, 0, 0);
    assert_eq!(g.get(p + IVec3::X), -1.5);
    g.set_active(p, 7.0, false);
    assert_eq!(g.get(p), 7.0);
    assert!(!g.is_active(p));
}

#[test]
fn tiles_shadow_background_at_all_levels() {
    let mut g = Grid::new(0i32);
    g.set_tile(TileLevel::Tile4096, IVec3::new(-5000, 0, 0), 1, true);
    g.set_tile(TileLevel::Tile128, IVec3::new(200, 200, 200), 2, false);
    g.set_tile(TileLevel::Tile8, IVec3::new(-1, -1, -1), 3, true);
    check_invariants(&g);
    assert_eq!(g.leaf_count(), 0);
    // Root tile: [-8192, -4096) x [0, 4096) x [0, 4096).
    assert_eq!(g.get(IVec3::new(-8192, 0, 4095)), 1);
    assert!(g.is_active(IVec3::new(-4097, 4095, 0)));
    assert_eq!(g.get(IVec3::new(-4096, 0, 0)), 0);
    assert_eq!(g.get(IVec3::new(-8193, 0, 0)), 0);
    // Internal-32³ tile: [128, 256)³.
    assert_eq!(g.get(IVec3::splat(128)), 2);
    assert_eq!(g.get(IVec3::splat(255)), 2);
    assert!(!g.is_active(IVec3::splat(130)));
    assert_eq!(g.get(IVec3::splat(256)), 0);
    assert_eq!(g.get(IVec3::splat(127)), 0);
    // Internal-16³ tile: [-8, 0)³.
    assert_eq!(g.get(IVec3::splat(-8)), 3);
    assert_eq!(g.get(IVec3::new(-1, -8, -5)), 3);
    assert_eq!(g.get(IVec3::splat(0)), 0);
    assert_eq!(g.get(IVec3::splat(-9)), 0);
    assert!(matches!(
        g.probe(IVec3::splat(-3)),
        Probe::Tile {
            level: TileLevel::Tile8,
            ..
        }
    ));
    assert!(matches!(
        g.probe(IVec3::splat(-300)),
        Probe::Tile {
            level: TileLevel::Tile128,
            ..
        }
    ));
    assert!(matches!(
        g.probe(IVec3::new(0, 5000, 0)),
        Probe::Background(0)
    ));
    assert_eq!(
        g.active_voxel_count(),
        TileLevel::Tile4096.voxel_count() + 512
    );
    assert_eq!(
        g.active_bbox(),
        Some((IVec3::new(-8192, -8, -8), IVec3::new(-1, 4095, 4095)))
    );
    // Tiles per level, in file order.
    let t8: Vec<_> = g.tiles(TileLevel::Tile8).collect();
    assert_eq!(
        t8,
        vec![TileEntry {
            level: TileLevel::Tile8,
            origin: IVec3::splat(-8),
            tile: Tile::new(3, true)
        }]
    );
    assert_eq!(g.tiles(TileLevel::Tile128).count(), 1);
    assert_eq!(g.tiles(TileLevel::Tile4096).count(), 1);
    // Writing one voxel in a tile creates a leaf that inherits the tile.
    g.set(IVec3::new(-6000, 10, 10), 9);
    g.set(IVec3::splat(140), 8);
    check_invariants(&g);
    assert_eq!(g.leaf_count(), 2);
    assert_eq!(g.get(IVec3::new(-6000, 10, 11)), 1);
    assert!(g.is_active(IVec3::new(-6000, 10, 11)));
    assert_eq!(g.get(IVec3::new(-6000, 10, 10)), 9);
    assert_eq!(g.get(IVec3::splat(141)), 2);
    assert_eq!(g.get(IVec3::new(-6000, 1000, 10)), 1);
    assert_eq!(
        g.active_voxel_count(),
        TileLevel::Tile4096.voxel_count() + 512 + 1
    );
    // Writing what a tile already holds creates nothing.
    g.set(IVec3::new(-7000, 5, 5), 1);
    g.set_active(IVec3::splat(200), 2, false);
    g.set_active(IVec3::splat(-100), 0, false);
    assert_eq!(g.leaf_count(), 2);
    // A tile over leaves drops them.
    g.set_tile(TileLevel::Tile4096, IVec3::new(-5000, 0, 0), 5, false);
    g.set_tile(TileLevel::Tile128, IVec3::splat(140), 0, false);
    check_invariants(&g);
    assert_eq!(g.leaf_count(), 0);
    assert_eq!(g.get(IVec3::new(-6000, 10, 10)), 5);
    assert_eq!(g.get(IVec3::splat(140)), 0);
}

/// The VDB order key of a leaf origin: root origin, then internal-32³ slot, then internal-16³.
fn vdb_key(o: IVec3) -> ([i32; 3], usize, usize) {
    (
        internal32_origin(o).to_array(),
        internal32_offset(o),
        internal16_offset(o),
    )
}

#[test]
fn leaf_iteration_is_vdb_order() {
    let mut g = Grid::new(0.0f32);
    let mut rng = Rng(3);
    let mut origins = HashSet::new();
    for _ in 0..2000 {
        let p = rng.coord(-10_000, 10_000);
        g.set(p, 1.0);
        origins.insert(leaf_origin(p));
    }
    let mut want: Vec<IVec3> = origins.into_iter().collect();
    want.sort_by_key(|&o| vdb_key(o));
    let got: Vec<IVec3> = g.leaves().map(Leaf::origin).collect();
    assert_eq!(got, want);
    // Root children sorted by (x, y, z); internal children in ascending bit order.
    let roots: Vec<[i32; 3]> = g.root_children().map(|r| r.origin().to_array()).collect();
    assert!(roots.windows(2).all(|w| w[0] < w[1]));
    let mut walked = vec![];
    for r in g.root_children() {
        let mask = r.child_mask();
        let slots: Vec<usize> = r.children().map(|(s, _)| s).collect();
        assert_eq!(slots, mask.iter_ones().collect::<Vec<_>>());
        for (_, n16) in r.children() {
            let slots: Vec<usize> = n16.children().map(|(s, _)| s).collect();
            assert_eq!(slots, n16.child_mask().iter_ones().collect::<Vec<_>>());
            walked.extend(n16.children().map(|(_, l)| l.origin()));
        }
    }
    assert_eq!(walked, want);
    // Active voxels follow the same order.
    let av: Vec<IVec3> = g.active_voxels().map(|(p, _)| p).collect();
    let mut sorted = av.clone();
    sorted.sort_by_key(|&p| (vdb_key(p), leaf_offset(p)));
    assert_eq!(av, sorted);
    assert_eq!(av.len() as u64, g.active_voxel_count());
    // Sorting the arena makes index order file order without changing anything else.
    let before: Vec<(IVec3, f32)> = g.active_voxels().collect();
    g.sort_leaves();
    check_invariants(&g);
    assert_eq!(
        g.leaf_indices().collect::<Vec<_>>(),
        (0..g.leaf_count()).collect::<Vec<_>>()
    );
    assert_eq!(g.active_voxels().collect::<Vec<_>>(), before);
}

#[test]
fn node_views_for_the_writer() {
    let mut g = Grid::new(3.0f32);
    g.set(IVec3::new(1, 2, 3), 1.0);
    g.set(IVec3::new(130, 2, 3), 1.0);
    g.set_tile(TileLevel::Tile8, IVec3::new(16, 0, 0), -3.0, false);
    g.set_tile(TileLevel::Tile8, IVec3::new(24, 0, 0), 5.0, true);
    g.set_tile(TileLevel::Tile128, IVec3::new(0, 128, 0), -3.0, true);
    g.set_tile(TileLevel::Tile4096, IVec3::new(4096, 0, 0), 2.0, true);
    assert_eq!(
        g.root_tiles().collect::<Vec<_>>(),
        vec![(IVec3::new(4096, 0, 0), Tile::new(2.0, true))]
    );
    let roots: Vec<_> = g.root_children().collect();
    assert_eq!(roots.len(), 1);
    let r = roots[0];
    let mut vals = vec![];
    r.slot_values(&mut vals);
    assert_eq!(vals.len(), INTERNAL32_SIZE);
    let cm = r.child_mask();
    let vm = r.value_mask();
    assert_eq!(cm.count_ones(), 2);
    assert_eq!(vm.count_ones(), 1);
    let s = internal32_offset(IVec3::new(0, 128, 0));
    assert!(vm.is_on(s) && vals[s] == -3.0);
    for (slot, _) in r.children() {
        assert_eq!(vals[slot], 0.0);
        assert!(r.tile(slot).is_none());
    }
    assert_eq!(
        vals.iter().filter(|&&v| v == 3.0).count(),
        INTERNAL32_SIZE - 3
    );
    let (_, n16) = r.children().next().expect("child");
    n16.slot_values(&mut vals);
    let cm = n16.child_mask();
    let vm = n16.value_mask();
    assert_eq!(cm.count_ones(), 1);
    assert_eq!(vm.count_ones(), 1);
    let s16 = internal16_offset(IVec3::new(24, 0, 0));
    let s16b = internal16_offset(IVec3::new(16, 0, 0));
    assert!(vm.is_on(s16) && vals[s16] == 5.0 && vals[s16b] == -3.0 && !vm.is_on(s16b));
    assert_eq!(vals[0], 0.0);
    assert_eq!(n16.tile(s16), Some(Tile::new(5.0, true)));
    assert_eq!(n16.all_tiles().count(), INTERNAL16_SIZE - 1);
    let (_, leaf) = n16.children().next().expect("leaf");
    assert_eq!(leaf.value_mask().count_ones(), 1);
    assert!(leaf.value_mask().is_on(leaf_offset(IVec3::new(1, 2, 3))));
}

#[test]
fn accessors_agree_with_direct_lookup() {
    let mut g = Grid::new(0.5f32);
    let mut direct = Grid::new(0.5f32);
    let mut rng = Rng(4);
    {
        let mut acc = g.accessor_mut();
        // Random walks (neighbour-like access) plus jumps, across node boundaries.
        let mut p = IVec3::ZERO;
        for k in 0..20_000 {
            if k % 500 == 0 {
                p = rng.coord(-5000, 5000);
            }
            p += IVec3::new(rng.range(-1, 2), rng.range(-1, 2), rng.range(-1, 2));
            let v = k as f32;
            match rng.next() % 4 {
                0 => {
                    acc.set(p, v);
                    direct.set(p, v);
                }
                1 => {
                    let a = rng.bool();
                    acc.set_active(p, v, a);
                    direct.set_active(p, v, a);
                }
                2 => {
                    acc.set_value_only(p, v);
                    direct.set_value_only(p, v);
                }
                _ => {
                    let a = rng.bool();
                    acc.set_active_state(p, a);
                    direct.set_active_state(p, a);
                }
            }
            assert_eq!(acc.get(p), direct.get(p));
        }
    }
    g.set_tile(TileLevel::Tile128, IVec3::splat(-128), 9.0, true);
    direct.set_tile(TileLevel::Tile128, IVec3::splat(-128), 9.0, true);
    check_invariants(&g);
    let mut acc = g.accessor();
    let mut p = IVec3::ZERO;
    for k in 0..50_000 {
        if k % 300 == 0 {
            p = rng.coord(-5000, 5000);
        }
        p += IVec3::new(rng.range(-2, 3), rng.range(-2, 3), rng.range(-2, 3));
        assert_eq!(acc.get(p), g.get(p));
        assert_eq!(acc.get(p), direct.get(p));
        assert_eq!(acc.is_active(p), g.is_active(p));
        assert_eq!(acc.is_active(p), direct.is_active(p));
        assert_eq!(acc.leaf_index(p), g.leaf_index(p));
    }
    assert_eq!(g.active_voxel_count(), direct.active_voxel_count());
}

#[test]
fn neighbor_across_leaf_boundaries() {
    let mut g = Grid::new(0u8 as i32);
    // A 3 x 3 x 3 block of leaves around the origin (negative side included) crossing
    // internal-16³ and internal-32³ boundaries, plus lone leaves at other boundaries.
    g.fill(IVec3::splat(-12), IVec3::splat(11), 1, true);
    g.set(IVec3::new(127, 0, 0), 2);
    g.set(IVec3::new(128, 0, 0), 2);
    g.set(IVec3::new(4095, 5, 5), 2);
    g.set(IVec3::new(4096, 5, 5), 2);
    g.set(IVec3::new(i32::MAX, 0, 0), 2);
    let table = g.leaf_neighbors();
    for linear in 0..g.linear_len() {
        let p = g.linear_coord(linear);
        assert_eq!(g.linear_index(p), Some(linear));
        for axis in 0..3 {
            for positive in [false, true] {
                let mut q = p;
                let step = if positive { 1 } else { -1 };
                let want = q[axis].checked_add(step).and_then(|v| {
                    q[axis] = v;
                    g.linear_index(q)
                });
                assert_eq!(
                    g.neighbor(linear, axis, positive),
                    want,
                    "{p} axis {axis} {positive}"
                );
                assert_eq!(table.neighbor(linear, axis, positive), want);
            }
        }
    }
}

#[test]
fn parallel_leaves_visit_each_leaf_once_in_file_order() {
    let mut g = Grid::new(0.0f32);
    let mut rng = Rng(5);
    for _ in 0..3000 {
        g.set(rng.coord(-3000, 3000), 1.0);
    }
    let serial: Vec<IVec3> = g.leaves().map(Leaf::origin).collect();
    for threads in [1, 2, 3] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        let par: Vec<IVec3> = pool.install(|| g.par_leaves().map(Leaf::origin).collect());
        assert_eq!(par, serial);
    }
    let visits = AtomicUsize::new(0);
    g.par_leaves_mut().enumerate().for_each(|(i, mut leaf)| {
        visits.fetch_add(1, Ordering::Relaxed);
        leaf.set_value(0, i as f32);
    });
    assert_eq!(visits.into_inner(), g.leaf_count());
    for i in 0..g.leaf_count() {
        assert_eq!(g.leaf(i).get(0), i as f32);
    }
    let seen: HashSet<IVec3> = g
        .par_leaves()
        .map(Leaf::origin)
        .collect::<Vec<_>>()
        .into_iter()
        .collect();
    assert_eq!(seen.len(), g.leaf_count());
}

/// A narrow band of half width 3 around a sphere of radius `r`, written voxel by voxel.
fn sphere_shell(r: f32) -> Grid<f32> {
    let mut g = Grid::new(3.0f32);
    let n = r as i32 + 4;
    let mut acc = g.accessor_mut();
    for x in -n..=n {
        for y in -n..=n {
            for z in -n..=n {
                let d = IVec3::new(x, y, z).as_vec3().length() - r;
                if d.abs() < 3.0 {
                    acc.set(IVec3::new(x, y, z), d);
                }
            }
        }
    }
    g
}

#[test]
fn memory_per_active_voxel_of_a_narrow_band() {
    for r in [40.0, 100.0] {
        let g = sphere_shell(r);
        check_invariants(&g);
        let active = g.active_voxel_count();
        let per_voxel = g.mem_bytes() as f64 / active as f64;
        println!(
            "sphere shell r={r}: {active} active voxels, {} leaves, {:?}, {} bytes, {per_voxel:.2} bytes per active voxel",
            g.leaf_count(),
            g.node_counts(),
            g.mem_bytes()
        );
        assert!(per_voxel <= 12.0, "{per_voxel} bytes per active voxel");
        // Every active voxel and its sign agrees with the analytic distance.
        for (p, v) in g.active_voxels() {
            let d = p.as_vec3().length() - r;
            assert_eq!(v, d);
        }
        let (lo, hi) = g.active_bbox().expect("active");
        assert_eq!(lo, IVec3::splat(-(r as i32) - 2));
        assert_eq!(hi, IVec3::splat(r as i32 + 2));
    }
}

#[test]
fn fill_uses_coarsest_tiles() {
    let mut g = Grid::new(0.0f32);
    let (lo, hi) = (IVec3::new(-300, -5, 0), IVec3::new(260, 140, 4200));
    g.fill(lo, hi, -1.0, false);
    check_invariants(&g);
    // x in [-256, 256) holds 4 tiles of 128; y in [0, 128) one; z in [0, 4096) 32 + [4096, 4224) 1.
    let t128 = g.tiles(TileLevel::Tile128).count();
    assert_eq!(t128, 4 * 33 - 4);
    let mut rng = Rng(6);
    for _ in 0..20_000 {
        let p = rng.coord(-400, 4300);
        let inside = p.cmpge(lo).all() && p.cmple(hi).all();
        assert_eq!(g.get(p), if inside { -1.0 } else { 0.0 }, "{p}");
        assert!(!g.is_active(p));
    }
    // Active fill of a whole root block becomes one root tile.
    g.fill(IVec3::splat(-4096), IVec3::splat(-1), 2.0, true);
    assert_eq!(g.root_tiles().count(), 1);
    assert_eq!(g.active_voxel_count(), TileLevel::Tile4096.voxel_count());
    // Filling with the background where nothing is leaves the tree unchanged.
    let counts = g.node_counts();
    g.fill(IVec3::splat(10_000), IVec3::splat(10_100), 0.0, false);
    assert_eq!(g.node_counts(), counts);
}

#[test]
fn prune_collapses_uniform_nodes() {
    let mut g = Grid::new(0.0f32);
    g.fill(IVec3::splat(0), IVec3::splat(255), 1.0, true);
    g.fill(IVec3::splat(-16), IVec3::splat(-1), 0.0, false);
    // Voxel writes that together make whole leaves and a whole internal-16³ node uniform.
    let mut acc = g.accessor_mut();
    for x in 128..256 {
        for y in 0..128 {
            for z in 512..640 {
                acc.set(IVec3::new(x, y, z), 4.0);
            }
        }
    }
    g.set(IVec3::new(300, 300, 300), 5.0);
    let leaves_before = g.leaf_count();
    let mut rng = Rng(7);
    let probes: Vec<IVec3> = (0..5000).map(|_| rng.coord(-50, 700)).collect();
    let before: Vec<(f32, bool)> = probes.iter().map(|&p| (g.get(p), g.is_active(p))).collect();
    let active = g.active_voxel_count();
    g.prune();
    check_invariants(&g);
    let after: Vec<(f32, bool)> = probes.iter().map(|&p| (g.get(p), g.is_active(p))).collect();
    assert_eq!(before, after);
    assert_eq!(g.active_voxel_count(), active);
    assert!(leaves_before > 2000);
    assert_eq!(g.leaf_count(), 1);
    assert_eq!(g.node_counts().internal16, 1);
    g.set_active(IVec3::new(300, 300, 300), 0.0, false);
    g.prune();
    assert_eq!(g.leaf_count(), 0);
    g.fill(IVec3::splat(0), IVec3::splat(4095), 0.0, false);
    g.prune();
    assert!(g.is_empty(), "{g:?}");
}

#[test]
fn other_value_types_share_the_topology() {
    let mut g = sphere_shell(20.0);
    g.set_tile(TileLevel::Tile8, IVec3::splat(-8), -3.0, false);
    let colour: Grid<[f32; 3]> = g.topology_copy([0.0, 0.0, 1.0]);
    assert!(g.same_leaf_layout(&colour));
    assert_eq!(colour.active_voxel_count(), g.active_voxel_count());
    let part: Grid<i32> = g.map_values(|v| if v < 0.0 { 1 } else { 0 });
    assert!(part.same_leaf_layout(&g));
    for linear in (0..g.linear_len()).step_by(7) {
        assert_eq!(part.value_at(linear), (g.value_at(linear) < 0.0) as i32);
        assert_eq!(part.is_active_at(linear), g.is_active_at(linear));
        assert_eq!(colour.value_at(linear), [0.0, 0.0, 1.0]);
    }
    assert_eq!(part.get(IVec3::splat(-5)), 1);
    assert_eq!(part.background(), 0);
    check_invariants(&part);
    assert_eq!(f32::VDB_TYPE_NAME, "float");
    assert_eq!(<[f32; 3]>::VDB_TYPE_NAME, "vec3s");
    assert_eq!(i32::VDB_TYPE_NAME, "int32");
}

#[test]
fn set_background_changes_inactive_background_values() {
    let mut g = Grid::new(3.0f32);
    g.set(IVec3::ZERO, 1.0);
    g.set_tile(TileLevel::Tile128, IVec3::splat(128), 3.0, true);
    g.set_tile(TileLevel::Tile8, IVec3::splat(-8), -3.0, false);
    g.set_background(0.5);
    assert_eq!(g.get(IVec3::ZERO), 1.0);
    assert_eq!(g.get(IVec3::new(0, 0, 1)), 0.5);
    assert_eq!(g.get(IVec3::splat(9000)), 0.5);
    assert_eq!(g.get(IVec3::splat(200)), 3.0);
    assert_eq!(g.get(IVec3::splat(-1)), -3.0);
    assert_eq!(g.get(IVec3::splat(-100)), 0.5);
    check_invariants(&g);
}

#[test]
fn transform_maps_voxel_centres() {
    let t = Transform::new(0.5, glam::DVec3::new(1.0, 2.0, 3.0));
    assert!(t.is_valid());
    assert_eq!(
        t.index_to_world(IVec3::new(2, -2, 0)),
        glam::DVec3::new(2.0, 1.0, 3.0)
    );
    assert_eq!(
        t.world_to_nearest_voxel(glam::DVec3::new(2.1, 0.9, 3.0)),
        IVec3::new(2, -2, 0)
    );
    assert_eq!(
        t.world_box_to_index(glam::DVec3::ZERO, glam::DVec3::splat(2.0)),
        (IVec3::new(-2, -4, -6), IVec3::new(2, 0, -2))
    );
}

/// One operation of the random test, with the box it affects (inclusive) and what it writes.
#[derive(Clone, Copy, Debug)]
struct Op {
    lo: IVec3,
    hi: IVec3,
    value: Option<i32>,
    active: Option<bool>,
}

/// The reference model: the last operation touching `p` decides its value and its state.
fn model_at(ops: &[Op], p: IVec3, bg: i32) -> (i32, bool) {
    let inside = |op: &&Op| p.cmpge(op.lo).all() && p.cmple(op.hi).all();
    let value = ops
        .iter()
        .rev()
        .filter(inside)
        .find_map(|op| op.value)
        .unwrap_or(bg);
    let active = ops
        .iter()
        .rev()
        .filter(inside)
        .find_map(|op| op.active)
        .unwrap_or(false);
    (value, active)
}

#[test]
fn random_operations_match_a_reference_model() {
    let bg = -7;
    for seed in 0..6u64 {
        let mut rng = Rng(100 + seed);
        let mut g = Grid::new(bg);
        let mut ops: Vec<Op> = vec![];
        let centre = rng.coord(-4200, 4200);
        for k in 0..300 {
            let p = centre + rng.coord(-300, 300);
            let v = rng.range(-3, 4);
            let a = rng.bool();
            let op = match rng.next() % 10 {
                0 => {
                    let level = TileLevel::ALL[(rng.next() % 3) as usize];
                    let level = if level == TileLevel::Tile4096 && k % 7 != 0 {
                        TileLevel::Tile128
                    } else {
                        level
                    };
                    g.set_tile(level, p, v, a);
                    let o = level.origin(p);
                    Op {
                        lo: o,
                        hi: o + IVec3::splat(level.dim() - 1),
                        value: Some(v),
                        active: Some(a),
                    }
                }
                1 => {
                    let hi = p + rng.coord(0, 140);
                    g.fill(p, hi, v, a);
                    Op {
                        lo: p,
                        hi,
                        value: Some(v),
                        active: Some(a),
                    }
                }
                2 => {
                    g.set_value_only(p, v);
                    Op {
                        lo: p,
                        hi: p,
                        value: Some(v),
                        active: None,
                    }
                }
                3 => {
                    g.set_active_state(p, a);
                    Op {
                        lo: p,
                        hi: p,
                        value: None,
                        active: Some(a),
                    }
                }
                4 if k % 5 == 0 => {
                    g.prune();
                    continue;
                }
                _ => {
                    g.set_active(p, v, a);
                    Op {
                        lo: p,
                        hi: p,
                        value: Some(v),
                        active: Some(a),
                    }
                }
            };
            ops.push(op);
        }
        check_invariants(&g);
        let mut acc = g.accessor();
        for _ in 0..4000 {
            let op = ops[(rng.next() % ops.len() as u64) as usize];
            let p = op.lo
                + rng.coord(-2, 3)
                + IVec3::new(rng.range(0, 2), rng.range(0, 2), rng.range(0, 2)) * (op.hi - op.lo);
            let want = model_at(&ops, p, bg);
            assert_eq!((g.get(p), g.is_active(p)), want, "seed {seed} at {p}");
            assert_eq!((acc.get(p), acc.is_active(p)), want);
        }
        let counts = g.active_voxel_count();
        let mut pruned = g.clone();
        pruned.prune();
        check_invariants(&pruned);
        assert_eq!(pruned.active_voxel_count(), counts);
    }
}

#[test]
fn insert_leaf_replaces_in_place() {
    let mut g = Grid::new(0.0f32);
    let mut mask = LeafMask::new();
    mask.set_on(5);
    let a = g.insert_leaf_values(IVec3::new(-8, 0, 8), [1.0; LEAF_SIZE], mask);
    let b = g.insert_leaf(Box::new(Leaf::new(IVec3::new(100, 100, 100), 2.0, true)));
    assert_eq!((a, b), (0, 1));
    assert_eq!(g.get(IVec3::new(-8, 0, 8)), 1.0);
    assert!(g.is_active(IVec3::new(-8, 0, 13)));
    assert!(!g.is_active(IVec3::new(-8, 0, 12)));
    assert_eq!(g.active_voxel_count(), 513);
    let c = g.insert_leaf(Box::new(Leaf::new(IVec3::new(-3, 3, 15), 4.0, false)));
    assert_eq!(c, 0);
    assert_eq!(g.get(IVec3::new(-8, 0, 8)), 4.0);
    assert_eq!(g.leaf_count(), 2);
    assert_eq!(
        g.probe_leaf(IVec3::new(101, 102, 103)).map(Leaf::origin),
        Some(IVec3::splat(96))
    );
    check_invariants(&g);
}

mod prop {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn set_then_get(points in proptest::collection::vec((-5000i32..5000, -5000i32..5000, -5000i32..5000, -100i32..100), 1..200)) {
            let mut g = Grid::new(i32::MIN);
            let mut model = HashMap::new();
            for &(x, y, z, v) in &points {
                g.set(IVec3::new(x, y, z), v);
                model.insert(IVec3::new(x, y, z), v);
            }
            for (&p, &v) in &model {
                prop_assert_eq!(g.get(p), v);
                prop_assert_eq!(g.get(p + IVec3::X), model.get(&(p + IVec3::X)).copied().unwrap_or(i32::MIN));
            }
            prop_assert_eq!(g.active_voxel_count(), model.len() as u64);
        }
    }
}
