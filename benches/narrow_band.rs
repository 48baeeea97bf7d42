//! The narrow-band stage alone: each case is sampled once, then `narrow_band_of_grids` (the
//! stage `whorl build` runs after sampling) is timed on the sampler's grids, best of
//! `$WHORL_NB_REPEAT` runs (default 3), with CPU time / wall time and active voxels per
//! second.
//!
//! Run with `cargo bench --bench narrow_band`. `$WHORL_NB_CASES` is a comma-separated list of
//! `MODEL@resN` or `MODEL@hSIZE` (default `helix-1000@h0.0078125,murex@res256`);
//! `$WHORL_NB_GLOBAL=1` also times the single global march.

use std::time::Instant;

use whorl::blobtree::Model;
use whorl::ops::{NarrowBandOptions, narrow_band_of_grids};
use whorl::sample::{SampleOptions, sample};

#[path = "util/cpu.rs"]
mod cpu;
use cpu::cpu_seconds;

/// The load average over the last minute.
fn load() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().map(str::to_owned))
        .unwrap_or_else(|| "?".into())
}

fn main() {
    let cases = std::env::var("WHORL_NB_CASES")
        .unwrap_or_else(|_| "helix-1000@h0.0078125,murex@res256".into());
    let repeat: usize = std::env::var("WHORL_NB_REPEAT")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    let global = std::env::var("WHORL_NB_GLOBAL").is_ok_and(|v| v == "1");
    println!(
        "| case | march | input leaves | active voxels | wall (s) | CPU (s) | CPU / wall | M active voxels / s |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for case in cases.split(',').filter(|c| !c.is_empty()) {
        let (name, size) = case
            .split_once('@')
            .expect("cases are MODEL@resN or MODEL@hSIZE");
        let node = whorl::models::builtin(name).expect("a built-in model");
        let model = Model::compile(&node).expect("the model compiles");
        let opts = if let Some(res) = size.strip_prefix("res") {
            SampleOptions::for_resolution(&model, res.parse().expect("a resolution"), 3.0)
        } else {
            let h = size
                .strip_prefix('h')
                .expect("res or h")
                .parse()
                .expect("h");
            SampleOptions::new(h, 3.0)
        }
        .expect("sample options");
        let s = sample(&model, &opts).expect("the model samples");
        let kinds: &[(&str, bool)] = if global {
            &[("blocks", true), ("global", false)]
        } else {
            &[("blocks", true)]
        };
        for &(kind, blocked) in kinds {
            let nb = NarrowBandOptions {
                blocked,
                ..Default::default()
            };
            let mut best: Option<(f64, f64, usize)> = None;
            for _ in 0..repeat.max(1) {
                let (c0, t0) = (cpu_seconds(), Instant::now());
                let ls = narrow_band_of_grids(
                    &s.phi,
                    &s.color,
                    &s.part,
                    opts.voxel_size,
                    opts.band,
                    &nb,
                );
                let active = ls.surface().active_voxel_count() as usize;
                drop(ls);
                let (wall, cpu) = (t0.elapsed().as_secs_f64(), cpu_seconds() - c0);
                if best.is_none_or(|(w, _, _)| wall < w) {
                    best = Some((wall, cpu, active));
                }
            }
            let (wall, cpu, active) = best.expect("one run");
            println!(
                "| {case} | {kind} | {} | {active} | {wall:.3} | {cpu:.2} | {:.2} | {:.2} |",
                s.phi.leaf_count(),
                cpu / wall,
                active as f64 / wall / 1e6
            );
        }
    }
    println!("\nload average {}", load());
}
