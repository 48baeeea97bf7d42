//! The `.vdb` codec against itself: exact round trips for every value type, compression and
//! half precision; determinism and atomic writes; and at least 10 000 corrupted inputs that
//! must give errors, never panics, with allocations bounded by what the input can hold.
//!
//! Expected values are the grids that were written (or, for half precision, those grids with
//! every value rounded to the nearest f16 by the `half` crate); the codec only reads them
//! back.

mod vdb_util;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use glam::{DVec3, IVec3};
use half::f16;
use vdb_util::{Rng, assert_same_grid, level_set};
use whorl::grid::{Grid, LEAF_SIZE, LeafMask, TileLevel, Transform};
use whorl::io::vdb::{
    self, Compression, GridClass, GridData, MetaValue, VdbError, VdbGrid, VdbTransform,
    WriteOptions,
};

/// The level-set grids with the fog volume.
fn fog() -> whorl::io::vdb::VdbOptions {
    whorl::io::vdb::VdbOptions {
        fog: true,
        ..Default::default()
    }
}

// ----- a per-thread counting allocator -------------------------------------------------------

struct Counting;

thread_local! {
    static CURRENT: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

fn account(delta: isize) {
    let _ = CURRENT.try_with(|c| {
        let v = c.get() + delta;
        c.set(v);
        let _ = PEAK.try_with(|p| {
            if v > p.get() {
                p.set(v)
            }
        });
    });
}

// SAFETY: every call is forwarded to the system allocator unchanged; only sizes are counted.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            account(l.size() as isize);
        }
        p
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(l) };
        if !p.is_null() {
            account(l.size() as isize);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        account(-(l.size() as isize));
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        let q = unsafe { System.realloc(p, l, new) };
        if !q.is_null() {
            account(new as isize - l.size() as isize);
        }
        q
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// Runs `f` and returns its result and the peak of this thread's extra heap use.
fn peak_bytes<R>(f: impl FnOnce() -> R) -> (R, usize) {
    let start = CURRENT.with(Cell::get);
    PEAK.with(|p| p.set(start));
    let r = f();
    let peak = PEAK.with(Cell::get);
    (r, (peak - start).max(0) as usize)
}

// ----- helpers ----------------------------------------------------------------------------------

fn q(x: f32) -> f32 {
    f16::from_f32(x).to_f32()
}

/// What a grid reads back as when written with `half`: real values rounded to f16.
fn expected(d: &GridData, half: bool) -> GridData {
    match (d, half) {
        (GridData::Float(g), true) => GridData::Float(g.map_values(q)),
        (GridData::Vec3(g), true) => GridData::Vec3(g.map_values(|v| v.map(q))),
        _ => d.clone(),
    }
}

fn assert_same_data(a: &GridData, b: &GridData, what: &str) {
    match (a, b) {
        (GridData::Float(x), GridData::Float(y)) => assert_same_grid(x, y, what),
        (GridData::Vec3(x), GridData::Vec3(y)) => assert_same_grid(x, y, what),
        (GridData::Int(x), GridData::Int(y)) => assert_same_grid(x, y, what),
        _ => panic!("{what}: value types differ"),
    }
}

fn opts(compression: Compression, half: bool) -> WriteOptions {
    WriteOptions {
        compression,
        half,
        ..Default::default()
    }
}

fn bytes_of(grids: &[VdbGrid], o: &WriteOptions) -> Vec<u8> {
    let refs: Vec<_> = grids.iter().map(VdbGrid::as_ref).collect();
    vdb::write_bytes(&refs, o).unwrap()
}

fn check_round_trip(grids: &[VdbGrid], what: &str) {
    for compression in Compression::ALL {
        for half in [false, true] {
            let o = opts(compression, half);
            let bytes = bytes_of(grids, &o);
            let file = vdb::read_bytes(&bytes)
                .unwrap_or_else(|e| panic!("{what} {compression:?} half {half}: {e}"));
            assert_eq!(file.grids.len(), grids.len());
            for ((g, r), s) in grids.iter().zip(&file.grids).zip(&file.storage) {
                let w = format!("{what}/{} {compression:?} half {half}", g.name);
                assert_eq!(r.name, g.name, "{w}");
                assert_eq!(r.class, g.class, "{w}");
                assert_eq!(r.transform, g.transform, "{w}");
                assert_eq!(s.compression, compression.flags(), "{w}");
                assert_eq!(s.half, half && !matches!(g.data, GridData::Int(_)), "{w}");
                assert_same_data(&expected(&g.data, half), &r.data, &w);
                assert_eq!(
                    r.meta("creator").and_then(MetaValue::as_str),
                    Some(vdb::CREATOR)
                );
                assert_eq!(
                    r.meta("file_voxel_count").and_then(MetaValue::as_i64),
                    Some(g.data.active_voxel_count() as i64),
                    "{w}"
                );
                if let Some((lo, hi)) = g.data.active_bbox() {
                    assert_eq!(r.meta("file_bbox_min"), Some(&MetaValue::Vec3i(lo)), "{w}");
                    assert_eq!(r.meta("file_bbox_max"), Some(&MetaValue::Vec3i(hi)), "{w}");
                }
            }
            // Writing what was read gives the same grids again.
            let again = vdb::read_bytes(&bytes_of(&file.grids, &o)).unwrap();
            for (a, b) in file.grids.iter().zip(&again.grids) {
                assert_same_data(
                    &expected(&a.data, half),
                    &b.data,
                    &format!("{what} rewrite"),
                );
            }
        }
    }
}

/// Grids with every structure the format has: root tiles, internal tiles of both levels,
/// active and inactive, leaves with every inactive-value pattern, NaN and −0, negative
/// coordinates, an empty grid.
fn synthetic_grids() -> Vec<VdbGrid> {
    let bg = 0.75f32;
    let mut f = Grid::new(bg);
    f.set_tile(TileLevel::Tile4096, IVec3::new(-8192, 0, 4096), -bg, false);
    f.set_tile(TileLevel::Tile4096, IVec3::new(4096, 4096, 4096), 2.5, true);
    f.set_tile(TileLevel::Tile128, IVec3::new(-128, 0, 0), -bg, false);
    f.set_tile(TileLevel::Tile128, IVec3::new(256, 128, -384), 1.5, true);
    f.set_tile(TileLevel::Tile8, IVec3::new(8, 8, 8), -bg, false);
    f.set_tile(TileLevel::Tile8, IVec3::new(16, 8, 8), 3.0, true);
    f.set_tile(TileLevel::Tile8, IVec3::new(24, 8, 8), 4.0, false);
    let patterns: [&dyn Fn(usize) -> f32; 9] = [
        &|_| bg,
        &|_| -bg,
        &|_| 9.0,
        &|i| if i % 3 == 0 { bg } else { -bg },
        &|i| if i % 5 == 0 { 7.0 } else { bg },
        &|i| if i % 2 == 0 { 7.0 } else { -1.0 },
        &|i| i as f32,
        &|i| if i % 2 == 0 { -0.0 } else { f32::NAN },
        &|i| if i % 4 == 0 { f32::INFINITY } else { -bg },
    ];
    for (k, pat) in patterns.iter().enumerate() {
        for (m, every) in [(0usize, 2usize), (1, 1), (2, 0)] {
            let origin = IVec3::new(-64 + 8 * k as i32, -24 + 8 * m as i32, 4000);
            let mut mask = LeafMask::new();
            if every > 0 {
                for i in (0..LEAF_SIZE).step_by(every) {
                    mask.set_on(i);
                }
            }
            let values: [f32; LEAF_SIZE] = std::array::from_fn(|i| {
                if mask.is_on(i) {
                    (i as f32 * 0.37).sin()
                } else {
                    pat(i)
                }
            });
            f.insert_leaf_values(origin, values, mask);
        }
    }
    f.set(IVec3::new(-4097, 5000, -1), -0.0);
    f.set(IVec3::new(i32::MAX, i32::MIN, 0), 1e30);
    let v = f.map_values(|x| [x, -x, x * 0.5]);
    let mut v2 = v.clone();
    v2.set(IVec3::new(3, 3, 3), [f32::NAN, -0.0, 1.0]);
    let i = f.map_values(|x| {
        if x.is_finite() {
            (x * 100.0) as i32
        } else {
            -7
        }
    });
    let mut only_tiles = Grid::new(0.0f32);
    only_tiles.fill(
        IVec3::new(-200, -200, -200),
        IVec3::new(295, 295, 295),
        1.0,
        true,
    );
    let t = VdbTransform::Uniform(Transform::new(0.1, DVec3::new(1.0, -2.0, 0.5)));
    let mut grids = vec![
        VdbGrid::new("f", GridClass::LevelSet, t, GridData::Float(f)),
        VdbGrid::new(
            "v",
            GridClass::Unknown,
            VdbTransform::uniform(2.0),
            GridData::Vec3(v2),
        ),
        VdbGrid::new(
            "i",
            GridClass::Unknown,
            VdbTransform::Scale {
                scale: DVec3::new(1.0, 2.0, -3.0),
                translation: DVec3::ZERO,
            },
            GridData::Int(i),
        ),
        VdbGrid::new(
            "tiles",
            GridClass::FogVolume,
            VdbTransform::Affine {
                matrix: [
                    0.0, 0.5, 0.0, 0.0, -0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 1.0, 2.0, 3.0, 1.0,
                ],
            },
            GridData::Float(only_tiles),
        ),
        VdbGrid::new(
            "empty",
            GridClass::Staggered,
            VdbTransform::uniform(1.0),
            GridData::Vec3(Grid::new([1.0, 2.0, 3.0])),
        ),
        VdbGrid::new(
            "",
            GridClass::Unknown,
            VdbTransform::uniform(1.0),
            GridData::Int(Grid::new(-5)),
        ),
        VdbGrid::new(
            "f",
            GridClass::Unknown,
            VdbTransform::uniform(1.0),
            GridData::Vec3(v),
        ),
    ];
    grids[0].metadata = vec![
        ("note".into(), MetaValue::String("hand-made".into())),
        (
            "weights".into(),
            MetaValue::Mat4d(std::array::from_fn(|k| k as f64)),
        ),
        (
            "class".into(),
            MetaValue::String("ignored: computed".into()),
        ),
    ];
    grids
}

// ----- round trips --------------------------------------------------------------------------

#[test]
fn level_set_grids_round_trip_exactly() {
    for (model, res) in [("sphere", 32), ("torus", 40)] {
        let ls = level_set(model, res);
        let grids = vdb::level_set_grids(&ls, &fog());
        assert_eq!(
            grids.iter().map(|g| g.name.as_str()).collect::<Vec<_>>(),
            ["surface", "color", "part", "density"]
        );
        check_round_trip(&grids, model);
    }
}

#[test]
fn synthetic_grids_round_trip_exactly() {
    let grids = synthetic_grids();
    check_round_trip(&grids, "synthetic");
    let file = vdb::read_bytes(&bytes_of(&grids, &WriteOptions::default())).unwrap();
    let f = &file.grids[0];
    assert_eq!(f.meta("note"), Some(&MetaValue::String("hand-made".into())));
    assert_eq!(
        f.meta("class"),
        Some(&MetaValue::String("level set".into()))
    );
    assert_eq!(
        file.grids[1]
            .meta("vector_type")
            .and_then(MetaValue::as_str),
        Some("invariant")
    );
    // Repeated and empty names get OpenVDB's unique suffixes; the names come back plain.
    let unique: Vec<&str> = file
        .storage
        .iter()
        .map(|s| s.unique_name.as_str())
        .collect();
    assert_eq!(
        unique,
        ["f\x1e0", "v", "i", "tiles", "empty", "\x1e0", "f\x1e1"]
    );
    assert_eq!(file.grids[6].name, "f");
}

#[test]
fn level_set_conventions_are_written_faithfully() {
    let ls = level_set("sphere", 32);
    let file = vdb::read_bytes(&bytes_of(
        &vdb::level_set_grids(&ls, &fog()),
        &WriteOptions::default(),
    ))
    .unwrap();
    let h = ls.voxel_size();
    let bg = (ls.band() * h) as f32;
    let surface = file.grid("surface").unwrap();
    assert_eq!(surface.class, GridClass::LevelSet);
    assert_eq!(surface.transform.map_type(), "UniformScaleMap");
    assert_eq!(
        surface.transform.as_uniform(),
        Some(Transform::new(h, DVec3::ZERO))
    );
    let GridData::Float(s) = &surface.data else {
        panic!()
    };
    assert_eq!(s.background(), bg);
    assert_eq!(s.get(IVec3::ZERO), -bg, "inside the unit sphere");
    let density = file.grid("density").unwrap();
    assert_eq!(density.class, GridClass::FogVolume);
    let GridData::Float(d) = &density.data else {
        panic!()
    };
    assert_eq!(d.background(), 0.0);
    assert!(
        d.is_active(IVec3::ZERO) && d.get(IVec3::ZERO) == 1.0,
        "the inside is filled"
    );
    let far = (2.0 / h) as i32;
    assert_eq!(d.get(IVec3::new(far, 0, 0)), 0.0);
    for leaf in d.leaves() {
        for (ijk, v) in leaf.active_voxels() {
            let phi = s.get(ijk);
            // 1 inside the band, 0 outside, the smoothstep of (b − φ)/2b across it.
            let t = ((bg - phi) / (2.0 * bg)).clamp(0.0, 1.0);
            assert!((v - t * t * (3.0 - 2.0 * t)).abs() < 1e-6 && v > 0.0 && v <= 1.0);
        }
    }
    assert!(d.active_voxel_count() > s.active_voxel_count());
}

#[test]
fn writes_are_deterministic_and_atomic() {
    let grids = synthetic_grids();
    let a = bytes_of(&grids, &WriteOptions::default());
    let b = bytes_of(&grids, &WriteOptions::default());
    assert!(a == b, "two writes of the same grids differ");
    let file = vdb::read_bytes(&a).unwrap();
    assert_eq!(file.uuid.len(), 36);
    assert_eq!(file.uuid.matches('-').count(), 4);
    let other = vdb::read_bytes(&bytes_of(&grids[..2], &WriteOptions::default())).unwrap();
    assert_ne!(file.uuid, other.uuid, "the UUID follows the content");

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.vdb");
    vdb::write(&path, &grids, &WriteOptions::default()).unwrap();
    assert!(std::fs::read(&path).unwrap() == a);
    let g = vdb::read_grid(&path, "tiles").unwrap();
    assert_eq!(g.class, GridClass::FogVolume);
    assert!(matches!(
        vdb::read_grid(&path, "nope"),
        Err(VdbError::NoSuchGrid(_))
    ));
    // A grid that cannot be written leaves the old file and no temporary behind.
    let mut bad = grids.clone();
    bad[1].transform = VdbTransform::uniform(f64::NAN);
    let e = vdb::write(&path, &bad, &WriteOptions::default()).unwrap_err();
    assert!(
        matches!(&e, VdbError::InvalidGrid { grid, .. } if grid == "v"),
        "{e}"
    );
    assert!(
        std::fs::read(&path).unwrap() == a,
        "the old file is untouched"
    );
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    let e = vdb::write(
        &dir.path().join("no/such/dir/x.vdb"),
        &grids,
        &WriteOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(e, VdbError::Io(_)));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

// ----- malformed input ------------------------------------------------------------------------

/// Reads `data`: must not panic; if it succeeds and `rewrite`, writing what was read and
/// reading that again must give the same grids. Returns whether it was read and the peak
/// heap use.
fn read_any(data: &[u8], rewrite: bool) -> (bool, usize) {
    let (r, peak) = peak_bytes(|| vdb::read_bytes(data));
    match r {
        Ok(file) if !rewrite => {
            drop(file);
            (true, peak)
        }
        Ok(file) => {
            let again = vdb::read_bytes(&bytes_of(&file.grids, &WriteOptions::default())).unwrap();
            for (a, b) in file.grids.iter().zip(&again.grids) {
                assert_same_data(&a.data, &b.data, "re-read of an accepted input");
            }
            (true, peak)
        }
        Err(e) => {
            // Every format error says where it was found.
            assert!(e.offset().is_some() || matches!(e, VdbError::Io(_)), "{e}");
            assert!(e.offset().unwrap_or(0) <= data.len() as u64, "{e}");
            (false, peak)
        }
    }
}

/// The heap a read may use for `len` bytes of input: decoded nodes are at most ~50× their
/// smallest encoding (a vec3 leaf is 6 KiB, its smallest encoding ~130 bytes), plus one
/// node's decode buffers.
fn allowed(len: usize) -> usize {
    96 * len + (4 << 20)
}

/// `g` moved by `by` voxels (leaves and tiles; `by` a multiple of 8).
fn shifted<T: whorl::grid::GridValue>(g: &Grid<T>, by: IVec3) -> Grid<T> {
    let mut out = Grid::new(g.background());
    for level in TileLevel::ALL {
        for t in g.tiles(level) {
            out.set_tile(t.level, t.origin + by, t.tile.value, t.tile.active);
        }
    }
    for leaf in g.leaves() {
        out.insert_leaf_values(leaf.origin() + by, *leaf.values(), *leaf.value_mask());
    }
    out
}

#[test]
fn corrupted_inputs_give_errors_not_panics() {
    // A small sphere moved into one root child (a centred one spans eight, and each
    // internal-32³ node costs 32768 slots to decode), all four kinds of grid.
    let ls = level_set("sphere", 12);
    let by = IVec3::splat(64);
    let grids: Vec<VdbGrid> = vdb::level_set_grids(&ls, &fog())
        .into_iter()
        .map(|mut g| {
            g.data = match &g.data {
                GridData::Float(x) => GridData::Float(shifted(x, by)),
                GridData::Vec3(x) => GridData::Vec3(shifted(x, by)),
                GridData::Int(x) => GridData::Int(shifted(x, by)),
            };
            g
        })
        .collect();
    assert!(
        grids
            .iter()
            .all(|g| g.data.active_bbox().unwrap().0.iter().all(|&c| c >= 0))
    );
    let bases: Vec<Vec<u8>> = [
        (opts(Compression::Zip, false), &grids[..]),
        (opts(Compression::Blosc, false), &grids[..]),
        (opts(Compression::ActiveMask, true), &grids[..]),
        // Without the active mask every slot of every node is written: one grid is enough.
        (opts(Compression::None, true), &grids[..1]),
    ]
    .iter()
    .map(|(o, g)| bytes_of(g, o))
    .collect();
    let mut rng = Rng(0x005e_ed0f_0bad_f11e);
    let (mut cases, mut accepted, mut worst) = (0usize, 0usize, 0f64);
    let mut run = |data: &[u8], cases: &mut usize| {
        let (ok, peak) = read_any(data, *cases % 8 == 0);
        assert!(
            peak <= allowed(data.len()),
            "{} bytes of input used {peak} bytes of heap",
            data.len()
        );
        worst = worst.max(peak as f64 / data.len().max(1) as f64);
        accepted += usize::from(ok);
        *cases += 1;
    };
    for base in &bases {
        let n = base.len();
        eprintln!("base file of {n} bytes");
        let (ok, peak) = read_any(base, true);
        assert!(ok);
        assert!(peak <= allowed(n));
        // Truncations: every length near the start, then evenly spread, then random.
        for len in (0..200.min(n))
            .chain((200..n).step_by((n / 400).max(1)))
            .chain((0..200).map(|_| rng.below(n)))
        {
            run(&base[..len], &mut cases);
        }
        // Single bit flips.
        for _ in 0..1500 {
            let mut d = base.clone();
            let i = rng.below(n);
            d[i] ^= 1 << rng.below(8);
            run(&d, &mut cases);
        }
        // Huge or negative counts, sizes and offsets written over 4 or 8 bytes.
        const WORDS: [u64; 8] = [
            u32::MAX as u64,
            i32::MAX as u64,
            0x8000_0000,
            u64::MAX,
            i64::MAX as u64,
            i64::MIN as u64,
            0x1_0000_0000,
            0x0FFF_FFFF,
        ];
        for _ in 0..500 {
            let mut d = base.clone();
            let w = WORDS[rng.below(WORDS.len())].to_le_bytes();
            let width = if rng.below(2) == 0 { 4 } else { 8 };
            let i = rng.below(n - width);
            d[i..i + width].copy_from_slice(&w[..width]);
            run(&d, &mut cases);
        }
        // Bursts of random bytes.
        for _ in 0..100 {
            let mut d = base.clone();
            let i = rng.below(n - 16);
            for b in &mut d[i..i + 16] {
                *b = rng.next() as u8;
            }
            run(&d, &mut cases);
        }
    }
    assert!(cases >= 10_000, "{cases} cases");
    eprintln!(
        "{cases} corrupted inputs: {accepted} accepted, the rest rejected; peak heap at most {worst:.1} × the input"
    );
}

/// A header with `grids` grids and nothing else.
fn header(grids: i32) -> Vec<u8> {
    let mut d = Vec::new();
    d.extend_from_slice(&0x5644_4220i64.to_le_bytes());
    d.extend_from_slice(&224u32.to_le_bytes());
    d.extend_from_slice(&10u32.to_le_bytes());
    d.extend_from_slice(&0u32.to_le_bytes());
    d.push(1);
    d.extend_from_slice(&[b'0'; 36]);
    d.extend_from_slice(&0u32.to_le_bytes());
    d.extend_from_slice(&grids.to_le_bytes());
    d
}

#[test]
fn huge_counts_are_rejected_before_allocating() {
    // Header fields fail before any allocation beyond a few bytes; grid fields before
    // anything bigger than one node's decode buffer.
    let check_within = |d: &[u8], want: &str, most: usize| {
        let (r, peak) = peak_bytes(|| vdb::read_bytes(d));
        let e = r.unwrap_err();
        assert!(e.to_string().contains(want), "{e} (wanted {want})");
        assert!(peak <= most, "{peak} bytes for a {}-byte input", d.len());
        e
    };
    let check = |d: &[u8], want: &str| check_within(d, want, 4096);
    let e = check(&header(i32::MAX), "grids");
    assert_eq!(e.offset(), Some(61));
    check(&header(-1), "grids");
    let mut d = header(0);
    d[57..61].copy_from_slice(&u32::MAX.to_le_bytes());
    check(&d, "metadata entries");
    let mut d = header(0)[..57].to_vec();
    d.extend_from_slice(&1u32.to_le_bytes());
    d.extend_from_slice(&u32::MAX.to_le_bytes());
    d.extend_from_slice(&[0; 16]);
    let e = check(&d, "metadata name");
    assert!(
        matches!(
            e,
            VdbError::Truncated {
                offset: 61,
                needed: 0xFFFF_FFFF,
                ..
            }
        ),
        "{e}"
    );
    let mut d = header(0);
    d[8..12].copy_from_slice(&221u32.to_le_bytes());
    check(&d, "version 221");
    check(b"not a vdb file at all", "magic");
    check(&[], "the magic number");

    // A grid whose root claims 2³² − 1 children, and one whose zip block claims 2⁶³ bytes.
    let ls = level_set("sphere", 12);
    let grids = vec![VdbGrid::new(
        "s",
        GridClass::LevelSet,
        VdbTransform::uniform(ls.voxel_size()),
        GridData::Float(ls.surface().clone()),
    )];
    let bytes = bytes_of(&grids, &opts(Compression::Zip, false));
    let file = vdb::read_bytes(&bytes).unwrap();
    let s = &file.storage[0];
    // Offsets inside the grid: flags, metadata, transform, then the topology.
    let topo = find_topology(&bytes, s.grid_offset as usize);
    let mut d = bytes.clone();
    d[topo + 12..topo + 16].copy_from_slice(&u32::MAX.to_le_bytes());
    let e = check_within(&d, "root children", 1 << 20);
    assert_eq!(e.grid(), Some("s"));
    let mut d = bytes.clone();
    // The first leaf's buffer: its mask, its code, then (code 3: a selection mask) the block.
    let code_at = s.buffer_offset as usize + 64;
    let block = code_at + 1 + if bytes[code_at] == 3 { 64 } else { 0 };
    assert!(bytes[code_at] == 0 || bytes[code_at] == 1 || bytes[code_at] == 3);
    d[block..block + 8].copy_from_slice(&i64::MAX.to_le_bytes());
    let e = check_within(&d, "zip block", 1 << 20);
    assert_eq!(e.offset(), Some(block as u64));
    assert!(e.to_string().contains("(grid \"s\")"), "{e}");
}

/// Offset of the topology (the buffer count) of the grid whose data starts at `grid_at`:
/// found as the `UniformScaleMap` name plus its five vectors.
fn find_topology(bytes: &[u8], grid_at: usize) -> usize {
    let name = b"UniformScaleMap";
    let i = bytes[grid_at..]
        .windows(name.len())
        .position(|w| w == name)
        .unwrap()
        + grid_at;
    i + name.len() + 5 * 24
}

#[test]
fn a_level_set_keeps_its_transform_through_a_file_and_into_its_mesh() {
    let ls = level_set("sphere", 32);
    let h = ls.voxel_size();
    let t = Transform::new(h, DVec3::new(1.5, -2.25, 0.125));
    let placed = ls.clone().with_transform(t).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("placed.vdb");
    whorl::write_level_set(&path, &placed, &Default::default()).unwrap();
    let file = whorl::read_level_set(&path, &whorl::Select::default()).unwrap();
    assert_eq!(file.level_set.transform(), t);
    assert_eq!(file.transform, t);
    assert_same_grid(file.level_set.surface(), ls.surface(), "surface");
    assert_same_grid(file.level_set.color(), ls.color(), "color");
    // The file says where the grid is: OpenVDB's translate map holds the origin.
    let g = vdb::read_grid(&path, "surface").unwrap();
    assert_eq!(g.transform.map_type(), "UniformScaleTranslateMap");
    assert_eq!(g.transform.index_to_world(DVec3::ZERO), t.origin);
    // The mesh lies where the level set is: the one at the origin moved by the translation.
    let at_origin = whorl::mesh::extract_level_set(&ls, &Default::default());
    let moved = whorl::mesh::extract_level_set(&file.level_set, &Default::default());
    assert_eq!(at_origin.positions.len(), moved.positions.len());
    for (p, q) in at_origin.positions.iter().zip(&moved.positions) {
        for k in 0..3 {
            assert_eq!(q[k], (p[k] as f64 + t.origin[k]) as f32);
        }
    }
}

/// What a read gave, comparable across runs: the grids written back (zip), or the error.
fn read_outcome(data: &[u8]) -> Result<Vec<u8>, String> {
    match vdb::read_bytes(data) {
        Ok(file) => Ok(bytes_of(&file.grids, &WriteOptions::default())),
        Err(e) => Err(e.to_string()),
    }
}

#[test]
fn reading_is_the_same_on_one_thread_and_many() {
    // Grids are read in parallel (and the leaves of each) when the file has several: the
    // grids and the first error must be those of reading one thing after the other. The
    // sphere has more leaves per grid than the reader decodes serially.
    let ls = level_set("sphere", 40);
    assert!(ls.surface().leaf_count() > 64);
    let grids = vdb::level_set_grids(&ls, &fog());
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let mut rng = Rng(0x0123_4567_89ab_cdef);
    for o in [
        opts(Compression::Zip, false),
        opts(Compression::Blosc, true),
    ] {
        let base = bytes_of(&grids, &o);
        let n = base.len();
        let mut cases: Vec<Vec<u8>> = vec![base.clone()];
        cases.extend((0..40).map(|_| base[..rng.below(n)].to_vec()));
        for _ in 0..160 {
            let mut d = base.clone();
            let i = rng.below(n);
            d[i] ^= 1 << rng.below(8);
            cases.push(d);
        }
        for (k, d) in cases.iter().enumerate() {
            let a = one.install(|| read_outcome(d));
            let b = two.install(|| read_outcome(d));
            if k == 0 {
                assert!(a.is_ok(), "{a:?}");
            }
            assert_eq!(a, b, "case {k} of {:?}", o.compression);
        }
    }
}
