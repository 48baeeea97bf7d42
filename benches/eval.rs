//! Evaluation benchmarks on the helix-1000 model (1000 summed Wyvill points on a conical helix).
//!
//! * Point evaluations per second through the batch API, 512 points per batch (an 8×8×8 grid in
//!   a sampler-leaf-sized box on the helix): with the full program, and with the program pruned
//!   to that box as the sampler does; field only, and field + gradient + attributes.
//! * Interval evaluations per second: `Model::bounds` over boxes whose edge is 1/8, 1/64 and
//!   1/512 of the model's support edge, centred on the helix (16 boxes per iteration).
//!
//! * The textured murex (its default, textures on) at leaf-sized batches on its surface: the
//!   attribute batches the sampler runs (field, colour and part on the leaf's pruned
//!   program: gradient traces, helico-spiral parameterisations, texture lookups) against the
//!   same batch of the untextured murex (`textures: false`) and against the field alone.
//!
//! Run with `cargo bench --bench eval`; each benchmark is kept short (20 samples, 3 s).

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3A;
use whorl::blobtree::{Aabb, Batch, Evaluator, Model, Want};
use whorl::models::helix;

const N: usize = 1000;
const BATCH: usize = 512;
const BOXES: usize = 16;

/// The helix skeleton at parameter t ∈ [0, 1) (the formula documented on `models::helix`).
fn helix_point(t: f64) -> Vec3A {
    let rho = 0.15 + 0.6 * t;
    let a = 6.0 * std::f64::consts::PI * t;
    Vec3A::new(
        (rho * a.cos()) as f32,
        (rho * a.sin()) as f32,
        (-0.8 + 1.2 * t) as f32,
    )
}

/// The model and its support edge (the longest side of its support box).
fn model() -> (Model, f32) {
    let model = Model::compile(&helix(N)).expect("helix compiles");
    let s = model.support();
    (model, (s.max - s.min).max_element())
}

/// An 8×8×8 grid of cell centres in `b`.
fn grid(b: &Aabb) -> Vec<Vec3A> {
    let step = (b.max - b.min) / 8.0;
    let mut pts = Vec::with_capacity(BATCH);
    for i in 0..8 {
        for j in 0..8 {
            for k in 0..8 {
                pts.push(b.min + step * (Vec3A::new(i as f32, j as f32, k as f32) + 0.5));
            }
        }
    }
    pts
}

fn points(c: &mut Criterion) {
    let (model, edge) = model();
    // A sampler leaf: 1/64 of the support edge, centred on the helix half-way along it.
    let leaf = Aabb::from_center(helix_point(0.5), Vec3A::splat(edge / 64.0 / 2.0));
    let pts = grid(&leaf);
    let pruned = model.program().prune(&model, &leaf);
    eprintln!(
        "helix-{N}: support edge {edge:.3}; leaf box edge {:.4}; pruned program {} of {} instructions",
        edge / 64.0,
        pruned.len(),
        model.program().len()
    );
    let mut g = c.benchmark_group(format!("helix-{N} points"));
    g.throughput(Throughput::Elements(BATCH as u64));
    for (name, program, want) in [
        ("full program, field", model.program(), Want::FIELD),
        ("full program, all", model.program(), Want::ALL),
        ("pruned to leaf, field", &pruned, Want::FIELD),
        ("pruned to leaf, all", &pruned, Want::ALL),
    ] {
        let mut ev = Evaluator::new();
        let mut out = Batch::default();
        g.bench_function(name, |b| {
            b.iter(|| {
                ev.eval_batch(&model, program, black_box(&pts), want, &mut out);
                black_box(&out.field);
            })
        });
    }
    g.finish();
}

fn intervals(c: &mut Criterion) {
    let (model, edge) = model();
    let mut g = c.benchmark_group(format!("helix-{N} intervals"));
    g.throughput(Throughput::Elements(BOXES as u64));
    for div in [8u32, 64, 512] {
        let h = edge / div as f32 / 2.0;
        let boxes: Vec<Aabb> = (0..BOXES)
            .map(|i| {
                Aabb::from_center(
                    helix_point((i as f64 + 0.5) / BOXES as f64),
                    Vec3A::splat(h),
                )
            })
            .collect();
        g.bench_function(format!("box edge 1/{div}"), |b| {
            b.iter(|| {
                for bx in &boxes {
                    black_box(model.bounds(model.program(), black_box(bx)));
                }
            })
        });
    }
    g.finish();
}

/// A point of the murex surface: the first sign change of f − 0.5 between neighbours of a
/// 32³ lattice over the model's support box (x fastest), refined by 40 bisections.
fn murex_surface_point(model: &Model) -> Vec3A {
    let s = model.support();
    let step = (s.max - s.min) / 32.0;
    let at = |i: u32, j: u32, k: u32| s.min + step * Vec3A::new(i as f32, j as f32, k as f32);
    for k in 0..=32 {
        for j in 0..=32 {
            for i in 0..32 {
                let (a, b) = (at(i, j, k), at(i + 1, j, k));
                let (fa, fb) = (model.field(a) - 0.5, model.field(b) - 0.5);
                if (fa > 0.0) != (fb > 0.0) {
                    let (mut lo, mut hi) = if fa > 0.0 { (a, b) } else { (b, a) };
                    for _ in 0..40 {
                        let m = (lo + hi) * 0.5;
                        if model.field(m) > 0.5 {
                            lo = m;
                        } else {
                            hi = m;
                        }
                    }
                    return lo;
                }
            }
        }
    }
    panic!("the murex has a surface")
}

fn textures(c: &mut Criterion) {
    use whorl::models::murex::{MurexParams, murex};
    let textured = Model::compile(&murex(&MurexParams::default(), 1).expect("murex")).unwrap();
    let plain_params = MurexParams {
        textures: false,
        ..MurexParams::default()
    };
    let plain = Model::compile(&murex(&plain_params, 1).expect("murex")).unwrap();
    let s = textured.support();
    // A leaf at res 256: 8 voxels of 1/256 of the longest side, centred on the surface.
    let edge = (s.max - s.min).max_element() / 256.0 * 8.0;
    let leaf = Aabb::from_center(murex_surface_point(&textured), Vec3A::splat(edge / 2.0));
    let pts = grid(&leaf);
    let attributes = Want {
        gradient: false,
        attributes: true,
    };
    let mut g = c.benchmark_group("murex textures");
    g.throughput(Throughput::Elements(BATCH as u64));
    for (name, model, want) in [
        ("textured, attributes", &textured, attributes),
        ("untextured, attributes", &plain, attributes),
        ("textured, field", &textured, Want::FIELD),
    ] {
        let program = model.program().prune(model, &leaf);
        let mut ev = Evaluator::new();
        let mut out = Batch::default();
        g.bench_function(name, |b| {
            b.iter(|| {
                ev.eval_batch(model, &program, black_box(&pts), want, &mut out);
                black_box(&out.color);
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    targets = points, intervals, textures
}
criterion_main!(benches);
