//! `.vdb` writer and reader throughput on the level set of the sphere at 128 voxels across
//! (≈ 3·10⁵ active voxels), and the bytes per active voxel on disk.
//!
//! * `vdb/write/<compression>`: the `surface` grid written to memory, in active voxels per
//!   second, for each compression (and zip with halves).
//! * `vdb/write_all/zip`: the four grids of `whorl build --fog` (surface, color, part,
//!   density).
//! * `vdb/read/<compression>`: reading the `surface` file back.
//!
//! Before the timings it prints the file sizes and bytes per active voxel, writes
//! `target/vdb-bench/sphere128.vdb` and, when Debian's `/usr/bin/python3` has `pyopenvdb`,
//! runs `tools/vdb_openvdb.py bench` on that file so that OpenVDB's own writer (blosc, its
//! default) is timed on the same grid next to Whorl's.
//!
//! Run with `cargo bench --bench vdb`.

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use whorl::io::vdb::{self, Compression, GridClass, GridData, VdbGrid, VdbTransform, WriteOptions};
use whorl::level_set::LevelSet;

/// The level-set grids with the fog volume.
fn fog() -> whorl::io::vdb::VdbOptions {
    whorl::io::vdb::VdbOptions {
        fog: true,
        ..Default::default()
    }
}

fn level_set() -> LevelSet {
    let opts = whorl::BuildOptions::at_resolution(128).band(3.0);
    whorl::build(&whorl::ModelSpec::builtin("sphere"), &opts)
        .unwrap()
        .into_level_set()
}

fn opts(compression: Compression, half: bool) -> WriteOptions {
    WriteOptions {
        compression,
        half,
        ..Default::default()
    }
}

fn bench(c: &mut Criterion) {
    let ls = level_set();
    let active = ls.surface().active_voxel_count();
    let surface = [VdbGrid::new(
        "surface",
        GridClass::LevelSet,
        VdbTransform::uniform(ls.voxel_size()),
        GridData::Float(ls.surface().clone()),
    )];
    let surface: Vec<_> = surface.iter().map(VdbGrid::as_ref).collect();
    let all = vdb::level_set_grids(&ls, &fog());
    let all: Vec<_> = all.iter().map(VdbGrid::as_ref).collect();

    let variants = [
        ("none", opts(Compression::None, false)),
        ("active_mask", opts(Compression::ActiveMask, false)),
        ("zip", opts(Compression::Zip, false)),
        ("zip_half", opts(Compression::Zip, true)),
        ("blosc", opts(Compression::Blosc, false)),
    ];
    println!(
        "sphere at 128 voxels: {active} active voxels in {} leaves",
        ls.surface().leaf_count()
    );
    for (name, o) in &variants {
        let n = vdb::write_bytes(&surface, o).unwrap().len();
        println!(
            "  surface, {name:<12} {n:>9} bytes, {:.2} bytes per active voxel",
            n as f64 / active as f64
        );
    }
    let n = vdb::write_bytes(&all, &WriteOptions::default())
        .unwrap()
        .len();
    println!(
        "  4 grids, zip        {n:>9} bytes, {:.2} bytes per active surface voxel",
        n as f64 / active as f64
    );

    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/vdb-bench");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("sphere128.vdb");
    vdb::write_level_set(&path, &ls, &Default::default()).unwrap();
    let tool = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/vdb_openvdb.py");
    match std::process::Command::new("/usr/bin/python3")
        .arg(&tool)
        .args(["bench", path.to_str().unwrap(), "surface"])
        .output()
    {
        Ok(out) if out.status.success() => {
            println!(
                "pyopenvdb on the same surface grid: {}",
                String::from_utf8_lossy(&out.stdout).trim()
            )
        }
        _ => println!(
            "(pyopenvdb is not available: run tools/vdb_openvdb.py bench {} surface)",
            path.display()
        ),
    }

    let mut g = c.benchmark_group("vdb/write");
    g.throughput(Throughput::Elements(active));
    for (name, o) in &variants {
        g.bench_function(*name, |b| {
            b.iter(|| black_box(vdb::write_bytes(&surface, o).unwrap()))
        });
    }
    g.finish();

    let mut g = c.benchmark_group("vdb/write_all");
    g.throughput(Throughput::Elements(active));
    g.bench_function("zip", |b| {
        b.iter(|| black_box(vdb::write_bytes(&all, &WriteOptions::default()).unwrap()))
    });
    g.finish();

    let mut g = c.benchmark_group("vdb/read");
    g.throughput(Throughput::Elements(active));
    for (name, o) in &variants {
        let bytes = vdb::write_bytes(&surface, o).unwrap();
        g.bench_function(*name, |b| {
            b.iter(|| black_box(vdb::read_bytes(&bytes).unwrap()))
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1));
    targets = bench
}
criterion_main!(benches);
