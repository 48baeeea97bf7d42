//! Preview rendering benchmark: a 1024×1024 image of helix-1000 sampled at resolution 512
//! (the level set is built once, outside the timing), with the default options: 2×2
//! supersamples, key-light shadows and 8 occlusion rays per pixel.
//!
//! Run with `cargo bench --bench render`; the tracing counters of one render (rays, φ
//! samples and empty-block jumps per ray) and its wall and CPU time are printed first. A
//! second benchmark times the camera rays alone (one per pixel, no shadows or occlusion).

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use whorl::render::{RenderOptions, render};
use whorl::{BuildOptions, ModelSpec};

/// CPU seconds used by this process so far (user + system; Linux only), for a number less
/// sensitive than wall time to other load on the machine.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let fields: Vec<&str> = stat.rsplit(')').next()?.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn bench(c: &mut Criterion) {
    let opts = BuildOptions::at_resolution(512).band(3.0);
    let ls = whorl::build(&ModelSpec::builtin("helix-1000"), &opts)
        .expect("builds")
        .into_level_set();
    let ro = RenderOptions {
        azimuth: 60.0,
        elevation: 35.0,
        ..RenderOptions::new(1024, 1024)
    };
    let (c0, t0) = (cpu_seconds(), std::time::Instant::now());
    let img = render(&ls, &ro).expect("renders");
    let (cpu, wall) = (
        cpu_seconds().zip(c0).map(|(a, b)| a - b),
        t0.elapsed().as_secs_f64(),
    );
    let s = img.stats;
    let jumps: u64 = s.skips.iter().sum();
    eprintln!(
        "helix-1000 res 512, 1024x1024: {} leaves, {} of {} pixels hit, {} rays, {:.2} samples and {:.2} jumps per ray, jumps by block edge 8..4096: {:?}; one render: {wall:.2} s wall, {} CPU s on {} threads",
        ls.surface().leaf_count(),
        img.hit_count(),
        img.width * img.height,
        s.rays,
        s.steps as f64 / s.rays as f64,
        jumps as f64 / s.rays as f64,
        s.skips,
        cpu.map_or_else(|| "?".to_string(), |c| format!("{c:.2}")),
        rayon::current_num_threads()
    );
    let mut g = c.benchmark_group("render");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.bench_function("helix-1000_res512_1024x1024", |b| {
        b.iter(|| black_box(render(&ls, &ro).expect("renders")))
    });
    let fast = RenderOptions {
        samples: 1,
        ao_samples: 0,
        shadows: false,
        ..ro
    };
    g.bench_function("helix-1000_res512_1024x1024_primary_only", |b| {
        b.iter(|| black_box(render(&ls, &fast).expect("renders")))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
