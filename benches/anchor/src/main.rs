//! `whorl-anchor`: Whorl against Fidget on `helix-N` (see the crate doc).
//!
//! ```text
//! cargo run --release --manifest-path benches/anchor/Cargo.toml -- \
//!     [--n 1000] [--depths 8,9] [--threads T] [--runs 3] [--check 4000] [--json OUT]
//! ```

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context as _, Result, anyhow, bail, ensure};
use serde_json::json;
use whorl_anchor::{Row, balls, check_agreement, fidget_shape, measure, whorl_helix};

const USAGE: &str = "usage: whorl-anchor [--n N] [--depths D,D,..] [--threads T] [--runs K] \
                     [--check M] [--json OUT]
  --n N          helix-N (default 1000)
  --depths D,..  Fidget octree depths; Whorl's voxel size is 2/2^D (default 8,9)
  --threads T    threads of both (default: all available)
  --runs K       best of K runs each (default 3)
  --check M      random points where both functions must agree to 1e-5·max(1, f) (default 4000)
  --json OUT     also write the table as JSON to OUT";

struct Args {
    n: usize,
    depths: Vec<u8>,
    threads: usize,
    runs: usize,
    check: usize,
    json: Option<PathBuf>,
}

fn parse() -> Result<Option<Args>> {
    let mut a = Args {
        n: 1000,
        depths: vec![8, 9],
        threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
        runs: 3,
        check: 4000,
        json: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        if flag == "-h" || flag == "--help" {
            println!("{USAGE}");
            return Ok(None);
        }
        let value = it
            .next()
            .ok_or_else(|| anyhow!("{flag} needs a value\n{USAGE}"))?;
        let num = |what: &str| -> Result<usize> {
            value
                .parse::<usize>()
                .map_err(|_| anyhow!("{what} must be a positive integer, got '{value}'"))
        };
        match flag.as_str() {
            "--n" => a.n = num("--n")?,
            "--threads" => a.threads = num("--threads")?,
            "--runs" => a.runs = num("--runs")?,
            "--check" => a.check = num("--check")?,
            "--json" => a.json = Some(PathBuf::from(value)),
            "--depths" => {
                a.depths = value
                    .split(',')
                    .map(|d| {
                        d.trim()
                            .parse::<u8>()
                            .ok()
                            .filter(|d| (1..=12).contains(d))
                            .ok_or_else(|| anyhow!("--depths: '{d}' is not a depth in [1, 12]"))
                    })
                    .collect::<Result<_>>()?
            }
            _ => bail!("unknown option '{flag}'\n{USAGE}"),
        }
    }
    ensure!(
        (1..=1_000_000).contains(&a.n),
        "--n must be within [1, 1000000], got {}",
        a.n
    );
    ensure!(
        (1..=1024).contains(&a.threads),
        "--threads must be within [1, 1024]"
    );
    ensure!(
        (1..=100).contains(&a.runs),
        "--runs must be within [1, 100]"
    );
    ensure!(!a.depths.is_empty(), "--depths is empty");
    Ok(Some(a))
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

fn run(a: &Args) -> Result<()> {
    let load_before = loadavg();
    let t = Instant::now();
    let model = whorl_helix(a.n)?;
    let balls = balls(&model)?;
    let whorl_compile = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let shape = fidget_shape(&balls)?;
    let fidget_compile = t.elapsed().as_secs_f64();
    let agree = check_agreement(&model, &balls, &shape, a.check)?;
    ensure!(
        agree.max_scaled_diff <= 1e-5,
        "Whorl's and Fidget's functions disagree by {:.3e} relative to max(1, f) (> 1e-5; \
         absolute {:.3e}) at {} random points",
        agree.max_scaled_diff,
        agree.max_abs_diff,
        agree.points
    );
    println!(
        "helix-{}: {} threads, best of {}; functions agree to {:.2e} (relative to max(1, f) \
         {:.2e}, largest f {:.2}) at {} random points ({} inside some support); setup (not timed below): Whorl compile {:.3} s, Fidget \
         expression + JIT {:.3} s; load average {}",
        a.n,
        a.threads,
        a.runs,
        agree.max_abs_diff,
        agree.max_scaled_diff,
        agree.max_field,
        agree.points,
        agree.nonzero,
        whorl_compile,
        fidget_compile,
        load_before
    );
    let bound = shape
        .try_into()
        .map_err(|e| anyhow!("the Fidget shape has free variables: {e:?}"))?;
    let mut rows: Vec<Row> = Vec::new();
    println!(
        "{:>5} {:>9} {:>9} {:>10} {:>9} {:>10} {:>9} {:>10} {:>8} {:>9} {:>9} {:>8} {:>9} {:>8} {:>9} {:>9}",
        "depth",
        "voxel",
        "fidget s",
        "fidget tri",
        "whorl smp",
        "whorl mesh",
        "whorl s",
        "whorl tri",
        "F/W",
        "F cpu s",
        "W cpu s",
        "F/W cpu",
        "W ls s",
        "F/W ls",
        "F volume",
        "W volume"
    );
    for &d in &a.depths {
        let r = measure(&model, &bound, d, a.threads, a.runs)?;
        println!(
            "{:>5} {:>9.6} {:>9.4} {:>10} {:>9.4} {:>10.4} {:>9.4} {:>10} {:>7.2}x {:>9.3} {:>9.3} {:>7.2}x {:>9.4} {:>7.2}x {:>9.6} {:>9.6}",
            r.depth,
            r.voxel_size,
            r.fidget_s,
            r.fidget.triangles,
            r.whorl_sample_s,
            r.whorl_mesh_s,
            r.whorl_total_s,
            r.whorl.triangles,
            r.ratio(),
            r.fidget_cpu_s,
            r.whorl_cpu_s,
            r.cpu_ratio(),
            r.whorl_level_set_s,
            r.level_set_ratio(),
            r.fidget.volume,
            r.whorl.volume
        );
        rows.push(r);
    }
    let load_after = loadavg();
    println!(
        "mesh check (same surface): per depth, volume F/W and area F/W; load average after: {load_after}"
    );
    for r in &rows {
        println!(
            "  depth {}: volume {:.4}, area {:.4}, triangles {:.3}; vertex distance to the \
             surface (voxels, mean/max): Fidget {:.3}/{:.3}, Whorl {:.3}/{:.3}; Whorl's level-set \
             path {:.3} CPU-s (F/W {:.2}x)",
            r.depth,
            r.fidget.volume / r.whorl.volume,
            r.fidget.area / r.whorl.area,
            r.fidget.triangles as f64 / r.whorl.triangles as f64,
            r.fidget.mean_distance,
            r.fidget.max_distance,
            r.whorl.mean_distance,
            r.whorl.max_distance,
            r.whorl_level_set_cpu_s,
            r.fidget_cpu_s / r.whorl_level_set_cpu_s
        );
    }
    if let Some(path) = &a.json {
        let stats = |s: &whorl_anchor::MeshStats| {
            json!({"triangles": s.triangles, "vertices": s.vertices, "volume": s.volume, "area": s.area,
                   "vertex_distance_voxels": {"mean": s.mean_distance, "max": s.max_distance}})
        };
        let doc = json!({
            "model": format!("helix-{}", a.n),
            "threads": a.threads,
            "runs": a.runs,
            "load_average_before": load_before,
            "load_average_after": load_after,
            "agreement": {"points": agree.points, "nonzero": agree.nonzero, "max_abs_diff": agree.max_abs_diff,
                          "max_scaled_diff": agree.max_scaled_diff, "max_field": agree.max_field},
            "setup_s": {"whorl_compile": whorl_compile, "fidget_expression_and_jit": fidget_compile},
            "rows": rows.iter().map(|r| json!({
                "depth": r.depth,
                "voxel_size": r.voxel_size,
                "fidget_s": r.fidget_s,
                "fidget_mesh": stats(&r.fidget),
                "whorl_sample_s": r.whorl_sample_s,
                "whorl_mesh_s": r.whorl_mesh_s,
                "whorl_total_s": r.whorl_total_s,
                "whorl_mesh": stats(&r.whorl),
                "ratio_fidget_over_whorl": r.ratio(),
                "fidget_cpu_s": r.fidget_cpu_s,
                "whorl_cpu_s": r.whorl_cpu_s,
                "cpu_ratio_fidget_over_whorl": r.cpu_ratio(),
                "whorl_level_set_s": r.whorl_level_set_s,
                "whorl_level_set_cpu_s": r.whorl_level_set_cpu_s,
                "ratio_fidget_over_whorl_level_set": r.level_set_ratio(),
            })).collect::<Vec<_>>(),
        });
        let text = serde_json::to_string_pretty(&doc)?;
        whorl::io::write_atomic(path, |w| {
            use std::io::Write;
            w.write_all(text.as_bytes())?;
            w.write_all(b"\n")
        })
        .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

fn main() -> ExitCode {
    let result = parse().and_then(|a| match a {
        Some(a) => run(&a),
        None => Ok(()),
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
