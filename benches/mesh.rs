//! Mesh-stage benchmarks: marching cubes on the narrow band of `helix-1000` (the benchmark
//! model shared with the evaluation benches) and of the unit sphere at three resolutions,
//! reported as triangles per second (criterion's element throughput); the setup prints the
//! active voxels, leaves and triangles of each size so that time can be read against
//! active voxels. Also the writers (PLY, glTF) on the middle size and adaptivity 0.5.
//!
//! Run with `cargo bench --bench mesh`; each benchmark is kept short (10 samples, 3 s).
//! For the side-by-side with OpenVDB's mesher on the same `.vdb`, see `tools/mesh_compare.py`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use whorl::level_set::LevelSet;
use whorl::mesh::{self, MeshOptions};
use whorl::pipeline::{BuildOptions, ModelSpec, build};

fn level_set(name: &str, res: u32) -> LevelSet {
    build(&ModelSpec::builtin(name), &BuildOptions::at_resolution(res))
        .unwrap()
        .into_level_set()
}

fn bench_extract(c: &mut Criterion) {
    let mut g = c.benchmark_group("mesh/extract");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1));
    for name in ["helix-1000", "sphere"] {
        for res in [128u32, 256, 512] {
            let ls = level_set(name, res);
            let t = Instant::now();
            let m = mesh::extract_level_set(&ls, &MeshOptions::default());
            let once = t.elapsed().as_secs_f64();
            let active = ls.surface().active_voxel_count();
            eprintln!(
                "{name} res {res}: {active} active voxels, {} leaves, {} triangles, {} vertices; \
                 one run {:.2} ms = {:.1} ns per active voxel, {:.1} M triangles/s ({} threads)",
                ls.surface().leaf_count(),
                m.triangle_count(),
                m.vertex_count(),
                once * 1e3,
                once * 1e9 / active as f64,
                m.triangle_count() as f64 / once / 1e6,
                rayon::current_num_threads()
            );
            g.throughput(Throughput::Elements(m.triangle_count() as u64));
            g.bench_with_input(BenchmarkId::new(name, res), &ls, |b, ls| {
                b.iter(|| mesh::extract_level_set(black_box(ls), &MeshOptions::default()))
            });
        }
    }
    g.finish();
}

fn bench_writers_and_adaptivity(c: &mut Criterion) {
    let ls = level_set("helix-1000", 256);
    let m = mesh::extract_level_set(&ls, &MeshOptions::default());
    let mut g = c.benchmark_group("mesh/output");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1));
    g.throughput(Throughput::Elements(m.triangle_count() as u64));
    g.bench_function("ply", |b| {
        b.iter(|| {
            let mut out = Vec::new();
            mesh::encode(black_box(&m), mesh::Format::Ply, &mut out).unwrap();
            out
        })
    });
    g.bench_function("glb", |b| {
        b.iter(|| {
            let mut out = Vec::new();
            mesh::encode(black_box(&m), mesh::Format::Glb, &mut out).unwrap();
            out
        })
    });
    g.bench_function("adaptivity-0.5", |b| {
        b.iter(|| mesh::simplify(black_box(&m), ls.voxel_size(), 0.5))
    });
    g.finish();
}

criterion_group!(benches, bench_extract, bench_writers_and_adaptivity);
criterion_main!(benches);
