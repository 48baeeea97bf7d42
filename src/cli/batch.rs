//! `whorl batch JOBS.toml [--resume] [--jobs J] [--quiet]`: run a list of build jobs.
//!
//! A job is one `whorl build` (and optionally one `whorl thickness` on its `.vdb`), run as a
//! child process of this one. Child processes keep jobs apart: a job that fails, panics or runs
//! out of memory cannot take the others down, each job's peak memory is its own, and a killed
//! batch leaves no half-written output (every writer renames a complete temporary file into
//! place; stale temporaries of a killed job are removed when the job runs again).
//!
//! The batch file is TOML, a list of `[[job]]` tables (README, "Batch runs"). Relative paths
//! in it (outputs, `.ron` scenes) are relative to the batch file's folder. After a job succeeds,
//! a manifest `OUTPUT.job.json` beside its first output records the job, the hash of its inputs
//! (the job's settings, Whorl's version and the scene file's bytes) and its outputs; `--resume`
//! skips a job whose manifest hash matches and whose outputs all exist.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, IsTerminal};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

/// Options of `whorl batch`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The batch file: a TOML list of `[[job]]` tables.
    pub jobs_file: PathBuf,
    /// Skip jobs whose outputs exist with a matching recorded input hash.
    #[arg(long)]
    pub resume: bool,
    /// How many jobs run at once (each gets an equal share of the cores unless it sets
    /// `threads`).
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// No progress output (the summary table is still printed).
    #[arg(long)]
    pub quiet: bool,
}

/// The batch file.
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct BatchFile {
    #[serde(default)]
    job: Vec<Job>,
}

/// One job of a batch file.
#[derive(Deserialize, Serialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct Job {
    /// Unique name, used in the summary and the log.
    name: String,
    /// A built-in model name or a path to a `.ron` scene.
    model: String,
    /// Voxels along the longest side of the surface bounding box.
    res: Option<u32>,
    /// Voxel size in world units (instead of `res`).
    voxel_size: Option<f64>,
    /// Narrow-band half width in voxels.
    band: Option<f64>,
    /// Seed of the model's random choices.
    seed: Option<u64>,
    /// The `.vdb` file.
    output: Option<PathBuf>,
    /// A mesh (`.ply`, `.obj` or `.glb`).
    mesh: Option<PathBuf>,
    /// A preview PNG.
    preview: Option<PathBuf>,
    /// The build's JSON report.
    report: Option<PathBuf>,
    /// The thickness report (JSON); needs `output`.
    thickness: Option<PathBuf>,
    /// Also write the `density` fog grid.
    #[serde(default)]
    fog: bool,
    /// Store floats as halves.
    #[serde(default)]
    half: bool,
    /// The `.vdb`'s compression (`blosc`, `zip`, `active-mask`, `none`; default blosc).
    compression: Option<whorl::io::vdb::Compression>,
    /// Worker threads of this job.
    threads: Option<usize>,
    /// Model parameter overrides (`--param key=value`).
    #[serde(default)]
    params: BTreeMap<String, toml::Value>,
}

impl Job {
    /// The files the job writes, in a fixed order (the manifest sits beside the first).
    fn outputs(&self) -> Vec<&PathBuf> {
        [
            &self.output,
            &self.mesh,
            &self.preview,
            &self.report,
            &self.thickness,
        ]
        .into_iter()
        .flatten()
        .collect()
    }

    /// Checks what TOML's types cannot say.
    fn check(&self) -> Result<(), String> {
        if self.name.trim().is_empty() {
            return Err("the job has an empty name".into());
        }
        if self.outputs().is_empty() {
            return Err("the job writes nothing: give at least one of output, mesh, preview, report, thickness".into());
        }
        if self.res.is_some() && self.voxel_size.is_some() {
            return Err("give res or voxel_size, not both".into());
        }
        if self.thickness.is_some() && self.output.is_none() {
            return Err("thickness needs output (the .vdb it measures)".into());
        }
        if (self.fog || self.half || self.compression.is_some()) && self.output.is_none() {
            return Err("fog, half and compression need output".into());
        }
        for (k, v) in &self.params {
            if k.is_empty() || k.contains('=') {
                return Err(format!("bad parameter name '{k}'"));
            }
            if matches!(v, toml::Value::Table(_) | toml::Value::Array(_)) {
                return Err(format!(
                    "parameter {k}: expected a number, string or boolean"
                ));
            }
        }
        Ok(())
    }

    /// Arguments of the `whorl build` child.
    fn build_args(&self, threads: usize) -> Vec<String> {
        let mut a = vec!["build".to_string(), self.model.clone()];
        let mut opt = |k: &str, v: String| {
            a.push(format!("--{k}"));
            a.push(v);
        };
        if let Some(r) = self.res {
            opt("res", r.to_string());
        }
        if let Some(h) = self.voxel_size {
            opt("voxel-size", h.to_string());
        }
        if let Some(b) = self.band {
            opt("band", b.to_string());
        }
        if let Some(s) = self.seed {
            opt("seed", s.to_string());
        }
        opt("threads", self.threads.unwrap_or(threads).to_string());
        let path = |p: &PathBuf| p.to_string_lossy().into_owned();
        if let Some(p) = &self.output {
            opt("output", path(p));
        }
        if let Some(p) = &self.mesh {
            opt("mesh", path(p));
        }
        if let Some(p) = &self.preview {
            opt("preview", path(p));
        }
        if let Some(p) = &self.report {
            opt("report", path(p));
        }
        if let Some(c) = self.compression {
            opt("compression", c.name().to_string());
        }
        for (k, v) in &self.params {
            let v = match v {
                toml::Value::String(s) => s.clone(),
                other => other.to_string(),
            };
            opt("param", format!("{k}={v}"));
        }
        if self.fog {
            a.push("--fog".into());
        }
        if self.half {
            a.push("--half".into());
        }
        a
    }

    /// Arguments of the `whorl thickness` child, if the job measures thickness.
    fn thickness_args(&self, threads: usize) -> Option<Vec<String>> {
        let (vdb, report) = (self.output.as_ref()?, self.thickness.as_ref()?);
        Some(vec![
            "thickness".into(),
            vdb.to_string_lossy().into_owned(),
            "--report".into(),
            report.to_string_lossy().into_owned(),
            "--threads".into(),
            self.threads.unwrap_or(threads).to_string(),
        ])
    }
}

/// The record beside a finished job's first output.
#[derive(Serialize, Deserialize)]
struct Manifest {
    whorl: String,
    input_hash: String,
    job: serde_json::Value,
    outputs: Vec<PathBuf>,
    seconds: f64,
}

/// How one job ended.
#[derive(Clone)]
enum Outcome {
    Done { seconds: f64 },
    Skipped,
    Failed(String),
}

/// Runs `whorl batch`.
pub fn run(a: Args) -> Result<()> {
    if a.jobs == 0 || a.jobs > 256 {
        bail!("--jobs must be within [1, 256], got {}", a.jobs);
    }
    let file = &a.jobs_file;
    let text = std::fs::read_to_string(file)
        .with_context(|| format!("cannot read the batch file {}", file.display()))?;
    let batch: BatchFile = toml::from_str(&text)
        .map_err(|e| anyhow::anyhow!("{}: {}", file.display(), e.to_string().trim_end()))?;
    if batch.job.is_empty() {
        bail!("{}: no [[job]] tables", file.display());
    }
    let mut seen = std::collections::HashSet::new();
    for j in &batch.job {
        if !seen.insert(j.name.as_str()) {
            bail!("{}: two jobs are named '{}'", file.display(), j.name);
        }
    }
    let dir = match file.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    check_overlaps(file, &dir, &batch.job)?;
    let exe = std::env::current_exe().context("cannot find the whorl executable")?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = (cores / a.jobs).max(1);
    let progress = Progress::new(batch.job.len(), a.quiet);

    let outcomes: Vec<Mutex<Option<Outcome>>> =
        batch.job.iter().map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    std::thread::scope(|s| {
        for _ in 0..a.jobs.min(batch.job.len()) {
            s.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(job) = batch.job.get(k) else { break };
                    let o = run_job(job, &dir, &exe, threads, a.resume, &progress);
                    progress.finished(job, &o);
                    *outcomes[k].lock().unwrap() = Some(o);
                }
            });
        }
    });
    progress.clear();

    let outcomes: Vec<Outcome> = outcomes
        .into_iter()
        .map(|m| m.into_inner().unwrap().expect("every job ran"))
        .collect();
    print_summary(&batch.job, &outcomes);
    let failed = outcomes
        .iter()
        .filter(|o| matches!(o, Outcome::Failed(_)))
        .count();
    if failed > 0 {
        bail!("{failed} of {} jobs failed", batch.job.len());
    }
    Ok(())
}

/// Refuses a batch whose jobs write over the batch file, a scene they read, or one
/// another's outputs and manifests, before any job starts.
fn check_overlaps(file: &Path, dir: &Path, jobs: &[Job]) -> Result<()> {
    let roles: Vec<[String; 2]> = jobs
        .iter()
        .map(|j| {
            [
                format!("job '{}': an output", j.name),
                format!("job '{}': the manifest", j.name),
            ]
        })
        .collect();
    super::check_outputs(|o| {
        o.input("the batch file", file);
        for j in jobs {
            let scene = dir.join(&j.model);
            if j.model.ends_with(".ron") || scene.is_file() {
                o.input(&format!("the scene of job '{}'", j.name), scene);
            }
        }
        for (j, [out, man]) in jobs.iter().zip(&roles) {
            let outputs: Vec<PathBuf> = j.outputs().into_iter().map(|p| dir.join(p)).collect();
            for p in &outputs {
                o.output(out, p, &[]);
            }
            if let Some(first) = outputs.first() {
                o.output(man, manifest_path(first), &[]);
            }
        }
    })
    .with_context(|| format!("{}", file.display()))
}

/// Runs one job (or skips it on `--resume`).
fn run_job(
    job: &Job,
    dir: &Path,
    exe: &Path,
    threads: usize,
    resume: bool,
    progress: &Progress,
) -> Outcome {
    if let Err(e) = job.check() {
        return Outcome::Failed(e);
    }
    let hash = match input_hash(job, dir) {
        Ok(h) => h,
        Err(e) => return Outcome::Failed(format!("{e:#}")),
    };
    let outputs: Vec<PathBuf> = job.outputs().into_iter().map(|p| dir.join(p)).collect();
    let manifest_path = manifest_path(&outputs[0]);
    if resume && is_complete(&manifest_path, &hash, &outputs) {
        return Outcome::Skipped;
    }
    // A previous run of this job that was killed may have left temporaries: remove them, and
    // the old manifest, which no longer describes the outputs once any of them is rewritten.
    for p in outputs.iter().chain([&manifest_path]) {
        whorl::io::remove_stale_temporaries(p);
    }
    let _ = std::fs::remove_file(&manifest_path);

    let t0 = Instant::now();
    let mut steps = vec![("build", job.build_args(threads))];
    if let Some(t) = job.thickness_args(threads) {
        steps.push(("thickness", t));
    }
    for (stage, args) in steps {
        progress.stage(job, stage);
        match run_child(exe, dir, &args, job, stage, progress) {
            Ok(()) => {}
            Err(e) => return Outcome::Failed(format!("{stage}: {e}")),
        }
    }
    let seconds = t0.elapsed().as_secs_f64();
    let manifest = Manifest {
        whorl: env!("CARGO_PKG_VERSION").to_string(),
        input_hash: hash,
        job: serde_json::to_value(job).unwrap_or_default(),
        outputs: job.outputs().into_iter().cloned().collect(),
        seconds,
    };
    if let Err(e) = super::write_json(&manifest_path, &manifest) {
        return Outcome::Failed(format!("{e:#}"));
    }
    Outcome::Done { seconds }
}

/// Runs one child command; on failure, returns the last line of its error output.
fn run_child(
    exe: &Path,
    dir: &Path,
    args: &[String],
    job: &Job,
    stage: &str,
    progress: &Progress,
) -> Result<(), String> {
    let mut child = Command::new(exe)
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", exe.display()))?;
    let stdout = child.stdout.take().expect("piped");
    let stderr = child.stderr.take().expect("piped");
    let last_error = std::thread::scope(|s| {
        s.spawn(|| {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                progress.log(job, stage, &line);
            }
        });
        let err = s.spawn(|| {
            let mut last = String::new();
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if !line.trim().is_empty() {
                    progress.log(job, stage, &line);
                    last = line;
                }
            }
            last
        });
        err.join().unwrap_or_default()
    });
    let status = child
        .wait()
        .map_err(|e| format!("cannot wait for the job: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        let why = last_error
            .trim_start_matches("whorl: ")
            .trim_start_matches("error: ")
            .to_string();
        Err(match status.code() {
            Some(c) if !why.is_empty() => format!("{why} (exit status {c})"),
            Some(c) => format!("exit status {c}"),
            None => "killed by a signal".into(),
        })
    }
}

/// The manifest of a job whose first output is `first`.
fn manifest_path(first: &Path) -> PathBuf {
    let mut s = first.as_os_str().to_owned();
    s.push(".job.json");
    PathBuf::from(s)
}

/// Whether a previous run finished this job with the same inputs.
fn is_complete(manifest: &Path, hash: &str, outputs: &[PathBuf]) -> bool {
    let Ok(text) = std::fs::read_to_string(manifest) else {
        return false;
    };
    let Ok(m) = serde_json::from_str::<Manifest>(&text) else {
        return false;
    };
    m.input_hash == hash && outputs.iter().all(|p| p.is_file())
}

/// A 64-bit FNV-1a hash of the job's settings, Whorl's version and the scene file, as hex.
/// (Change detection, not security.)
fn input_hash(job: &Job, dir: &Path) -> Result<String> {
    let mut h = Fnv::default();
    h.write(env!("CARGO_PKG_VERSION").as_bytes());
    h.write(&[0]);
    h.write(serde_json::to_string(job)?.as_bytes());
    let scene = dir.join(&job.model);
    if job.model.ends_with(".ron") || scene.is_file() {
        let bytes = std::fs::read(&scene)
            .with_context(|| format!("cannot read the scene {}", scene.display()))?;
        h.write(&[0]);
        h.write(&bytes);
    }
    Ok(format!("{:016x}", h.0))
}

/// FNV-1a, 64 bits.
struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }
}

/// Progress: an indicatif bar on a terminal, plain log lines otherwise, nothing with `--quiet`.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    plain: bool,
}

impl Progress {
    fn new(jobs: usize, quiet: bool) -> Progress {
        if quiet {
            return Progress {
                bar: None,
                plain: false,
            };
        }
        if std::io::stderr().is_terminal() {
            let bar = indicatif::ProgressBar::new(jobs as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:30}] {pos}/{len} jobs, ETA {eta} {wide_msg}",
                )
                .expect("a valid template")
                .progress_chars("=> "),
            );
            bar.enable_steady_tick(std::time::Duration::from_millis(250));
            Progress {
                bar: Some(bar),
                plain: false,
            }
        } else {
            Progress {
                bar: None,
                plain: true,
            }
        }
    }

    fn stage(&self, job: &Job, stage: &str) {
        if let Some(b) = &self.bar {
            b.set_message(format!("{}: {stage}", job.name));
        } else if self.plain {
            eprintln!("[{}] {stage} ...", job.name);
        }
    }

    fn log(&self, job: &Job, stage: &str, line: &str) {
        if let Some(b) = &self.bar {
            b.set_message(format!("{}: {stage}: {line}", job.name));
        } else if self.plain {
            eprintln!("[{}] {line}", job.name);
        }
    }

    fn finished(&self, job: &Job, o: &Outcome) {
        let what = match o {
            Outcome::Done { seconds, .. } => format!("done in {seconds:.1} s"),
            Outcome::Skipped => "skipped (outputs up to date)".into(),
            Outcome::Failed(e) => format!("FAILED: {e}"),
        };
        if let Some(b) = &self.bar {
            b.inc(1);
            b.println(format!("[{}] {what}", job.name));
        } else if self.plain {
            eprintln!("[{}] {what}", job.name);
        }
    }

    fn clear(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// The table printed after the batch.
fn print_summary(jobs: &[Job], outcomes: &[Outcome]) {
    let w = jobs.iter().map(|j| j.name.len()).max().unwrap_or(4).max(4);
    println!("{:<w$}  {:<7}  {:>9}  detail", "job", "status", "seconds");
    for (j, o) in jobs.iter().zip(outcomes) {
        let (status, secs, detail) = match o {
            Outcome::Done { seconds } => (
                "ok",
                format!("{seconds:.1}"),
                j.outputs()
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
            ),
            Outcome::Skipped => ("skipped", "-".into(), "outputs up to date".into()),
            Outcome::Failed(e) => ("FAILED", "-".into(), e.clone()),
        };
        println!("{:<w$}  {status:<7}  {secs:>9}  {detail}", j.name);
    }
}
