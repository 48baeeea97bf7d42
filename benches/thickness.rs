//! Local-thickness benchmarks: the time of `level_set::thickness` (interior march, ridge,
//! painting, surface map) against the number of interior voxels, on level sets made by the
//! real pipeline (outside the timed loop):
//!
//! * a spherical shell, outer radius 1, inner 0.7 (wall 0.3), at resolutions 64, 96, 128 and
//!   192: the interior grows as res³ and the wall thickness in voxels as res, so painting
//!   (≈ (τ/h)² per wall voxel) dominates at the top;
//! * the solid unit sphere at 96 and 128: a deep interior (the march dominates; the ridge is
//!   a few voxels at the centre).
//!
//! Throughput is reported in interior voxels per second. Run with
//! `cargo bench --bench thickness`; each benchmark is kept short (10 samples).

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use whorl::blobtree::Node;
use whorl::level_set::LevelSet;
use whorl::level_set::thickness::{ThicknessOptions, thickness};
use whorl::pipeline::{BuildOptions, ModelSpec, build};

fn level_set(tree: &Node, res: u32) -> LevelSet {
    let spec = ModelSpec::node("bench", tree.clone());
    build(&spec, &BuildOptions::at_resolution(res))
        .expect("builds")
        .into_level_set()
}

fn bench(c: &mut Criterion) {
    let shell = Node::difference(vec![Node::point([0.0; 3], 1.0), Node::point([0.0; 3], 0.7)]);
    let sphere = Node::point([0.0; 3], 1.0);
    let mut g = c.benchmark_group("thickness");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(8))
        .warm_up_time(Duration::from_secs(1));
    let cases: [(&str, &Node, u32); 6] = [
        ("shell", &shell, 64),
        ("shell", &shell, 96),
        ("shell", &shell, 128),
        ("shell", &shell, 192),
        ("sphere", &sphere, 96),
        ("sphere", &sphere, 128),
    ];
    for (name, tree, res) in cases {
        let ls = level_set(tree, res);
        let opts = ThicknessOptions::default();
        let probe = thickness(&ls, &opts).expect("measures");
        let n = probe.stats.interior_voxels;
        eprintln!(
            "{name} res {res}: {n} interior voxels, {} marched, {} ridge balls, stages (s): interior {:.3}, ridge {:.3}, paint {:.3}, surface {:.3}",
            probe.stats.marched_voxels,
            probe.stats.ridge_balls,
            probe.stats.t_interior,
            probe.stats.t_ridge,
            probe.stats.t_paint,
            probe.stats.t_surface
        );
        g.throughput(Throughput::Elements(n));
        g.bench_with_input(
            BenchmarkId::new(name, format!("res{res}_{n}vox")),
            &ls,
            |b, ls| b.iter(|| black_box(thickness(black_box(ls), &opts).expect("measures"))),
        );
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
