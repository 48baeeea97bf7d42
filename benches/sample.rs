//! Benchmarks of the adaptive sampler and the narrow band on `helix-1000`:
//! * `helix-1000/sample+narrow_band/{256,512,1024}`: the whole build of the level set; the
//!   time should grow at most 4.5× per doubling of the resolution (surface-bound work);
//! * `helix-1000/sample/{256,512,1024}`: sampling alone, with the field evaluations as the
//!   throughput (criterion reports evaluations per second);
//! * printed at the end: times per resolution and their ratios, field evaluations per second,
//!   and bytes per active voxel of the surface grid (and of surface + colour + part).
//!
//! Each benchmark takes 10 samples of one iteration (flat sampling): res 1024 takes tens of
//! seconds per iteration on two cores, so a full run takes about a quarter of an hour. Set
//! `WHORL_BENCH_MAX_RES=512` for a quicker run.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, SamplingMode, Throughput};
use whorl::blobtree::Model;
use whorl::level_set::narrow_band;
use whorl::models::builtin;
use whorl::sample::{SampleOptions, sample};

const MODEL: &str = "helix-1000";
const BAND: f64 = 3.0;

/// What one resolution measured: per-iteration times and the build's figures.
#[derive(Default)]
struct Figures {
    pipeline: Vec<f64>,
    sample: Vec<f64>,
    field_evaluations: u64,
    active_voxels: u64,
    leaves: usize,
    surface_bytes: usize,
    all_bytes: usize,
}

thread_local! {
    static FIGURES: RefCell<BTreeMap<u32, Figures>> = const { RefCell::new(BTreeMap::new()) };
}

fn with_figures<R>(res: u32, f: impl FnOnce(&mut Figures) -> R) -> R {
    FIGURES.with(|m| f(m.borrow_mut().entry(res).or_default()))
}

fn setup(res: u32) -> (Model, SampleOptions) {
    let model = Model::compile(&builtin(MODEL).unwrap()).unwrap();
    let opts = SampleOptions::for_resolution(&model, res, BAND).unwrap();
    (model, opts)
}

/// Times `iters` builds of the level set (sample + narrow band); grids are dropped untimed.
fn time_pipeline(model: &Model, opts: &SampleOptions, res: u32, iters: u64) -> Duration {
    let mut total = Duration::ZERO;
    for _ in 0..iters {
        let t = Instant::now();
        let s = sample(model, opts).unwrap();
        let fe = s.counters.field_evaluations;
        let ls = narrow_band(s, &Default::default());
        let dt = t.elapsed();
        total += dt;
        with_figures(res, |f| {
            f.pipeline.push(dt.as_secs_f64());
            if f.active_voxels == 0 {
                f.field_evaluations = fe;
                f.active_voxels = ls.surface().active_voxel_count();
                f.leaves = ls.surface().leaf_count();
                f.surface_bytes = ls.surface().mem_bytes();
                f.all_bytes =
                    ls.surface().mem_bytes() + ls.color().mem_bytes() + ls.part().mem_bytes();
            }
        });
        black_box(&ls);
    }
    total
}

fn time_sample(model: &Model, opts: &SampleOptions, res: u32, iters: u64) -> Duration {
    let mut total = Duration::ZERO;
    for _ in 0..iters {
        let t = Instant::now();
        let s = sample(model, opts).unwrap();
        let dt = t.elapsed();
        total += dt;
        with_figures(res, |f| f.sample.push(dt.as_secs_f64()));
        black_box(&s);
    }
    total
}

/// Measurement time for 10 samples of one iteration of about `secs` each: half the expected
/// total, so that criterion never runs two iterations per sample (it warns instead).
fn budget(secs: f64) -> Duration {
    Duration::from_secs_f64(secs * 5.0)
}

fn resolutions() -> Vec<u32> {
    let max: u32 = std::env::var("WHORL_BENCH_MAX_RES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1024);
    [256, 512, 1024].into_iter().filter(|&r| r <= max).collect()
}

/// Rough per-iteration seconds on two cores (for the measurement budgets only).
fn expected_secs(res: u32) -> (f64, f64) {
    match res {
        256 => (2.0, 0.7),
        512 => (9.0, 3.0),
        _ => (50.0, 9.0),
    }
}

fn bench(c: &mut Criterion) {
    for res in resolutions() {
        let (model, opts) = setup(res);
        let (pipe, samp) = expected_secs(res);
        {
            let mut g = c.benchmark_group(format!("{MODEL}/sample+narrow_band"));
            g.sample_size(10)
                .sampling_mode(SamplingMode::Flat)
                .warm_up_time(Duration::from_millis(1))
                .measurement_time(budget(pipe));
            g.bench_function(BenchmarkId::from_parameter(res), |b| {
                b.iter_custom(|iters| time_pipeline(&model, &opts, res, iters))
            });
            g.finish();
        }
        {
            let mut fe = with_figures(res, |f| f.field_evaluations);
            if fe == 0 {
                fe = sample(&model, &opts).unwrap().counters.field_evaluations;
                with_figures(res, |f| f.field_evaluations = fe);
            }
            let mut g = c.benchmark_group(format!("{MODEL}/sample"));
            g.sample_size(10)
                .sampling_mode(SamplingMode::Flat)
                .warm_up_time(Duration::from_millis(1))
                .measurement_time(budget(samp))
                .throughput(Throughput::Elements(fe));
            g.bench_function(BenchmarkId::from_parameter(res), |b| {
                b.iter_custom(|iters| time_sample(&model, &opts, res, iters))
            });
            g.finish();
        }
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() { 0.0 } else { v[v.len() / 2] }
}

fn summary() {
    FIGURES.with(|m| {
        let m = m.borrow();
        println!("\n{MODEL}, band {BAND}, {} threads", rayon::current_num_threads());
        println!(
            "{:>5} {:>12} {:>8} {:>10} {:>8} {:>14} {:>12} {:>9} {:>10} {:>12} {:>12}",
            "res", "build (s)", "ratio", "sample (s)", "ratio", "evaluations/s", "active", "leaves", "evals/act", "B/active", "B/active all"
        );
        let mut prev: Option<(f64, f64)> = None;
        for (&res, f) in m.iter() {
            let (tp, ts) = (median(&f.pipeline), median(&f.sample));
            let (rp, rs) = prev.map_or((f64::NAN, f64::NAN), |(p, s)| (tp / p, ts / s));
            let act = f.active_voxels.max(1) as f64;
            println!(
                "{res:>5} {tp:>12.3} {rp:>8.2} {ts:>10.3} {rs:>8.2} {:>14.3e} {:>12} {:>9} {:>10.3} {:>12.2} {:>12.2}",
                f.field_evaluations as f64 / ts,
                f.active_voxels,
                f.leaves,
                f.field_evaluations as f64 / act,
                f.surface_bytes as f64 / act,
                f.all_bytes as f64 / act,
            );
            println!(
                "      (means: build {:.3} s over {} runs, sample {:.3} s over {} runs)",
                mean(&f.pipeline),
                f.pipeline.len(),
                mean(&f.sample),
                f.sample.len()
            );
            prev = Some((tp, ts));
        }
        println!("time ratio per doubling (build) should be ≤ 4.5");
    });
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c);
    c.final_summary();
    summary();
}
