//! Fuzzing with a deterministic seeded mutator: scene text → load → compile → a small build,
//! and decoded level-set grids → every stage (narrow band, mesh, render, thickness, CSG,
//! contact, the writer and the reader again).
//!
//! Every input runs in a child of this test binary (the test re-executes itself with
//! [`CHILD`] naming the target and the seed) under a watchdog (`timeout -s KILL`) and an
//! address-space cap (`ulimit -v`), so a panic, an abort, a hang or a runaway allocation fails
//! the test and names the seed instead of taking the machine. Seed `s` always makes the same
//! input, so a failure replays with
//! `WHORL_FUZZ_CHILD=scene:s cargo test --release --test fuzz fuzz_scenes -- --exact --nocapture`.
//!
//! * `WHORL_FUZZ_SECONDS`: the time for the whole file, shared by the two targets (default
//!   40: the file takes under a minute on two cores); set it higher for a longer run.
//! * `WHORL_FUZZ_SEED`: the first seed (default 0); each target counts up from it.
//!
//! Each target prints how many inputs it tried, how many were refused with an error (that is
//! a pass: a clear error is the right answer to most mutations) and how many went through.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use glam::IVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use whorl::blobtree::Scene;
use whorl::blobtree::{Node, Texture, shell_textures};
use whorl::io::vdb::{self, GridData, Select, VdbTransform, WriteOptions};
use whorl::mesh::{MeshOptions, extract_level_set};
use whorl::ops::{ContactOptions, CsgOp};
use whorl::render::{RenderGrids, RenderOptions, render_grids};
use whorl::{BuildOptions, LevelSet, ModelSpec, Transform, VdbOptions};

/// Set in a child: `scene:SEED` or `grid:SEED`, the one input it runs.
const CHILD: &str = "WHORL_FUZZ_CHILD";
/// Set in a grid child: the folder of the base `.vdb` files.
const BASES: &str = "WHORL_FUZZ_BASES";
/// Address-space cap of a child, KiB (4 GiB).
const AS_LIMIT_KB: u64 = 4 << 20;
/// Watchdog of one input, seconds. Most inputs take milliseconds; the slowest seen (grid seed
/// 44, a mutated base grid) 5.5 s on one thread at load 9, 4.6 s
/// of it in thickness. A stage whose work is not bounded by its input's size takes longer and is
/// killed here.
const INPUT_SECONDS: u32 = 15;
/// The line a child prints when its input ran to the end.
const DONE: &str = "fuzz input done:";
/// The longest scene text tried, bytes (keeps every build small: a few hundred nodes).
const MAX_SCENE_BYTES: usize = 24 << 10;
/// Failures collected before a target stops early.
const MAX_FAILURES: usize = 10;

// ---- the driver ---------------------------------------------------------------------------

/// This target's share of `WHORL_FUZZ_SECONDS`.
fn budget() -> Duration {
    let total = std::env::var("WHORL_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s >= 0.0)
        .unwrap_or(40.0);
    Duration::from_secs_f64(total / 2.0)
}

fn first_seed() -> u64 {
    std::env::var("WHORL_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0)
}

/// In a child for `target`: its seed.
fn child_seed(target: &str) -> Option<u64> {
    let v = std::env::var(CHILD).ok()?;
    let (t, seed) = v.split_once(':')?;
    (t == target).then(|| seed.parse().expect("a numeric seed"))
}

/// How one input ended in its child.
enum Outcome {
    /// Ran to the end; the child's summary word (`refused …` or `built …`).
    Done(String),
    /// Anything else: the reason and the child's output.
    Failed(String),
}

/// Runs input `seed` of `target` (the test `test`) in a child under the watchdog and the cap.
fn run_child(test: &str, target: &str, seed: u64, envs: &[(&str, &str)]) -> Outcome {
    let exe = std::env::current_exe().expect("the test binary");
    let out = Command::new("timeout")
        .args(["-s", "KILL", &INPUT_SECONDS.to_string(), "sh", "-c"])
        .arg(format!("ulimit -v {AS_LIMIT_KB}; exec \"$0\" \"$@\""))
        .arg(&exe)
        .args([test, "--exact", "--nocapture", "--test-threads", "1"])
        .env(CHILD, format!("{target}:{seed}"))
        .env("RAYON_NUM_THREADS", "1")
        .envs(envs.iter().copied())
        .output()
        .expect("run a fuzz child");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    // (libtest prints the test's name on the same line, before the child's own output.)
    if out.status.success()
        && let Some(word) = stdout
            .lines()
            .find_map(|l| l.split_once(DONE).map(|(_, w)| w))
    {
        return Outcome::Done(word.trim().to_string());
    }
    let why = match out.status.code() {
        Some(137) | None => format!("killed ({:?}): a hang or a blown memory cap", out.status),
        Some(c) => format!("exit code {c}"),
    };
    let tail: Vec<&str> = stderr.lines().rev().take(12).collect();
    let tail: Vec<&str> = tail.into_iter().rev().collect();
    Outcome::Failed(format!("{why}\n{}", tail.join("\n")))
}

/// Runs inputs of `target` from the first seed up until the budget is spent; fails naming
/// every failing seed.
fn drive(test: &str, target: &str, envs: &[(&str, &str)]) {
    let t0 = Instant::now();
    let (budget, first) = (budget(), first_seed());
    let (mut tried, mut refused) = (0u64, 0u64);
    let mut failures = Vec::new();
    let mut seed = first;
    let mut slowest = (Duration::ZERO, first);
    while t0.elapsed() < budget && failures.len() < MAX_FAILURES {
        let started = Instant::now();
        let outcome = run_child(test, target, seed, envs);
        slowest = slowest.max((started.elapsed(), seed));
        match outcome {
            Outcome::Done(word) => {
                if word.starts_with("refused") {
                    refused += 1;
                }
            }
            Outcome::Failed(why) => failures.push(format!(
                "seed {seed}: {why}\n  replay: {CHILD}={target}:{seed} cargo test --release --test fuzz {test} -- --exact --nocapture"
            )),
        }
        tried += 1;
        seed += 1;
    }
    let summary = format!(
        "fuzz {target}: {tried} inputs (seeds {first}..{}) in {:.1} s: {refused} refused with an error, {} went through, {} failed; slowest seed {} took {:.2} s of the {INPUT_SECONDS} s watchdog",
        seed.saturating_sub(1),
        t0.elapsed().as_secs_f64(),
        tried - refused - failures.len() as u64,
        failures.len(),
        slowest.1,
        slowest.0.as_secs_f64()
    );
    println!("{summary}");
    eprintln!("{summary}");
    assert!(tried > 0, "no input ran in the budget");
    assert!(failures.is_empty(), "{summary}\n{}", failures.join("\n"));
}

// ---- the mutator --------------------------------------------------------------------------

/// Numbers worth trying: bounds of the validating types, overflow, NaN, tiny.
const NUMBERS: &[&str] = &[
    "0",
    "-0.0",
    "1",
    "-1",
    "0.5",
    "2",
    "3",
    "1e9",
    "-1e9",
    "1e10",
    "1e300",
    "-1e300",
    "1e-300",
    "5e-324",
    "NaN",
    "inf",
    "-inf",
    "3.4e38",
    "1e-7",
    "180.0",
    "-180.0",
    "181",
    "64",
    "65",
    "4294967295",
    "18446744073709551615",
    "-9223372036854775808",
    "1000000",
];

/// Tokens of the scene language, to insert or swap in.
const TOKENS: &[&str] = &[
    "(",
    ")",
    "[",
    "]",
    ",",
    ":",
    "\"",
    "//",
    "/*",
    "*/",
    "'",
    "r#\"",
    "children: [",
    "child: ",
    "Blend(children: [",
    "Union(children: [",
    "Intersection(children: [",
    "Difference(children: [",
    "SuperBlend(n: 3.0, children: [",
    "Controlled(groups: [[0, 1]], children: [",
    "Translate(offset: (1.0, 0.0, 0.0), child: ",
    "Scale(factors: (1.0, 2.0, 3.0), child: ",
    "Rotate(degrees: 30.0, axis: (0.0, 1.0, 0.0), child: ",
    "Twist(degrees_per_unit: 45.0, child: ",
    "Taper(x: 0.5, z: 1.0, child: ",
    "Bend(degrees: 30.0, distance: 4.0, child: ",
    "Primitive(skeleton: Point(center: (0.0, 0.0, 0.0)), radius: 1.0)",
    "Primitive(skeleton: Segment(a: (0.0, 0.0, 0.0), b: (0.0, 1.0, 0.0)), radius: 0.2)",
    "TextureF(texture: Stripes(count: 4.0, a: (1.0, 0.0, 0.0), b: (0.0, 0.0, 1.0)), child: ",
    "TextureF(texture: Image(path: \"missing.png\"), child: ",
    "Image(path: \"/dev/zero\")",
    "Noise(u: 2.0, v: 2.0, octaves: 9, seed: 1, a: (1.0, 1.0, 1.0), b: (0.0, 0.0, 0.0))",
    "falloff: Soft",
    "strength: 2.0",
    "part: 7",
    "color: (2.0, 0.0, 0.0)",
    "name: \"é\"",
    "#![enable(implicit_some)]",
    "é",
    "\u{0}",
];

/// Node kind names (an identifier swapped for another).
const KINDS: &[&str] = &[
    "Primitive",
    "Union",
    "Intersection",
    "Difference",
    "Blend",
    "SuperBlend",
    "Controlled",
    "Translate",
    "Scale",
    "Rotate",
    "Transform",
    "Twist",
    "Taper",
    "Bend",
    "TextureF",
    "TextureG",
    "Point",
    "Segment",
    "TaperedSegment",
    "Cone",
    "Circle",
    "Disc",
    "Scene",
];

/// The byte spans of the number tokens of `t`.
fn number_spans(t: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < t.len() {
        let starts =
            t[i].is_ascii_digit() || (t[i] == b'-' && t.get(i + 1).is_some_and(u8::is_ascii_digit));
        let in_word = i > 0 && (t[i - 1].is_ascii_alphanumeric() || t[i - 1] == b'_');
        if starts && !in_word {
            let a = i;
            i += 1;
            while i < t.len()
                && (t[i].is_ascii_alphanumeric() || matches!(t[i], b'.' | b'-' | b'+'))
            {
                i += 1;
            }
            spans.push((a, i));
        } else {
            i += 1;
        }
    }
    spans
}

/// The byte spans of the identifiers of `t` that name node kinds.
fn kind_spans(t: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < t.len() {
        if t[i].is_ascii_uppercase() && (i == 0 || !t[i - 1].is_ascii_alphanumeric()) {
            let a = i;
            while i < t.len() && t[i].is_ascii_alphanumeric() {
                i += 1;
            }
            spans.push((a, i));
        } else {
            i += 1;
        }
    }
    spans
}

/// One random edit of scene text.
fn mutate_text(t: &mut Vec<u8>, rng: &mut ChaCha8Rng) {
    let pick_span = |spans: &[(usize, usize)], rng: &mut ChaCha8Rng| {
        (!spans.is_empty()).then(|| spans[rng.random_range(0..spans.len())])
    };
    match rng.random_range(0..10) {
        // A number swapped for one worth trying (four times as likely as the others: most
        // other edits break the syntax, which the reader refuses at once).
        0..=3 => {
            if let Some((a, b)) = pick_span(&number_spans(t), rng) {
                let n = if rng.random_bool(0.8) {
                    NUMBERS[rng.random_range(0..NUMBERS.len())].to_string()
                } else {
                    format!("{:e}", rng.random_range(-1e12..1e12f64))
                };
                t.splice(a..b, n.into_bytes());
            }
        }
        // A span deleted.
        4 => {
            if !t.is_empty() {
                let a = rng.random_range(0..t.len());
                let b = (a + rng.random_range(1..=48)).min(t.len());
                t.drain(a..b);
            }
        }
        // A span copied elsewhere (repeats children, deepens nesting).
        5 => {
            if !t.is_empty() {
                let a = rng.random_range(0..t.len());
                let b = (a + rng.random_range(1..=200)).min(t.len());
                let piece = t[a..b].to_vec();
                let at = rng.random_range(0..=t.len());
                t.splice(at..at, piece);
            }
        }
        // A token of the language inserted.
        6 => {
            let tok = TOKENS[rng.random_range(0..TOKENS.len())];
            let at = rng.random_range(0..=t.len());
            t.splice(at..at, tok.bytes());
        }
        // A node kind swapped for another.
        7 => {
            if let Some((a, b)) = pick_span(&kind_spans(t), rng) {
                let k = KINDS[rng.random_range(0..KINDS.len())];
                t.splice(a..b, k.bytes());
            }
        }
        // A byte changed.
        8 => {
            if !t.is_empty() {
                let a = rng.random_range(0..t.len());
                t[a] = rng.random_range(0x20..0x7f);
            }
        }
        // A bracket of a list closed early (an operator left without children).
        _ => {
            let opens: Vec<usize> = (0..t.len()).filter(|&i| t[i] == b'[').collect();
            if !opens.is_empty() {
                let at = opens[rng.random_range(0..opens.len())] + 1;
                t.splice(at..at, *b"]), Union(children: [");
            }
        }
    }
}

/// The scenes the mutations start from: every node kind, textures of every kind, the
/// built-in shapes.
fn scene_corpus() -> Vec<String> {
    let p = |c: [f64; 3], r: f64| Node::point(c, r);
    let textures = shell_textures();
    let murex = whorl::models::murex::MurexParams::default();
    let support = whorl::models::murex::section_support(&murex, 0, 1).expect("default support");
    let every_kind = Scene::from_str(
        include_str!("../volumes/every-node.ron"),
        Path::new("volumes/every-node.ron"),
    )
    .expect("the shipped scene of every node kind");
    let trees = vec![
        every_kind.root,
        Node::blend(vec![
            p([-0.5, 0.0, 0.0], 0.6).texture_f(textures.varix_spines),
            p([0.5, 0.0, 0.0], 0.6).texture_f(Texture::Product(
                Box::new(textures.bumps.clone()),
                Box::new(textures.canal_spines.clone()),
            )),
            Node::segment([0.0, -1.0, 0.0], [0.0, 1.0, 0.0], 0.3).texture_g(textures.body, support),
        ]),
        whorl::models::builtin("blend-pair").unwrap(),
        whorl::models::builtin("torus").unwrap().twist(90.0),
        whorl::models::builtin("helix-12").unwrap(),
        Node::controlled(
            vec![vec![0, 1], vec![1, 2], vec![2, 3]],
            (0..4).map(|i| p([i as f64 * 0.7, 0.0, 0.0], 0.5)).collect(),
        ),
    ];
    trees
        .into_iter()
        .enumerate()
        .map(|(i, root)| {
            Scene {
                name: format!("corpus-{i}"),
                root,
            }
            .to_ron()
        })
        .collect()
}

// ---- target 1: scenes ---------------------------------------------------------------------

/// One scene input: the corpus scene and the edits seed `seed` picks; then load, and for what
/// loads, the RON round trip, compile and a small build.
fn scene_input(seed: u64) -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let corpus = scene_corpus();
    let mut t = corpus[rng.random_range(0..corpus.len())]
        .clone()
        .into_bytes();
    for _ in 0..rng.random_range(1..=3) {
        mutate_text(&mut t, &mut rng);
    }
    t.truncate(MAX_SCENE_BYTES);
    let text = String::from_utf8_lossy(&t).into_owned();
    eprintln!("fuzz scene input {seed}:\n{text}");
    let path = Path::new("fuzz.ron");
    let scene = match Scene::from_str(&text, path) {
        Err(e) => {
            assert!(!e.message.is_empty(), "an error says what is wrong");
            assert!(
                e.line <= text.lines().count() + 1 && (e.line > 0 || e.col == 0),
                "{e}: the position lies in the text"
            );
            return format!("refused: {e}");
        }
        Ok(s) => s,
    };
    // What loads writes back as RON that loads as the same scene.
    let again = scene.to_ron();
    let back = Scene::from_str(&again, path)
        .unwrap_or_else(|e| panic!("a loaded scene's own RON is refused: {e}\n{again}"));
    assert_eq!(back, scene, "the RON round trip changes the scene");
    let opts = BuildOptions {
        max_memory: Some(1 << 30),
        ..BuildOptions::at_resolution(20)
    };
    match whorl::build(&ModelSpec::node("fuzz", scene.root), &opts) {
        Err(e) => format!("refused at build: {e}"),
        Ok(b) => format!(
            "built: {} active voxels",
            b.level_set().surface().active_voxel_count()
        ),
    }
}

#[test]
fn fuzz_scenes() {
    if let Some(seed) = child_seed("scene") {
        let word = scene_input(seed);
        println!("{DONE} {word}");
        return;
    }
    drive("fuzz_scenes", "scene", &[]);
}

// ---- target 2: decoded grids through every stage ------------------------------------------

/// The base level sets: (file name, tree, resolution). One with colour and parts.
fn write_bases(dir: &Path) {
    let coloured = Node::blend(vec![
        Node::point([-0.4, 0.0, 0.0], 0.5)
            .with_color([1.0, 0.2, 0.1])
            .with_part(1),
        Node::segment([0.2, -0.5, 0.0], [0.2, 0.5, 0.0], 0.3)
            .with_color([0.1, 0.3, 1.0])
            .with_part(2),
    ]);
    let bases = [
        ("sphere", whorl::models::builtin("sphere").unwrap(), 20),
        ("torus", whorl::models::builtin("torus").unwrap(), 28),
        (
            "shell",
            Node::difference(vec![
                Node::point([0.0; 3], 1.0),
                Node::point([0.0; 3], 0.75),
            ]),
            24,
        ),
        ("coloured", coloured, 24),
    ];
    for (name, tree, res) in bases {
        let built = whorl::build(
            &ModelSpec::node(name, tree),
            &BuildOptions::at_resolution(res),
        )
        .expect("a base builds");
        built
            .write_vdb(&dir.join(format!("{name}.vdb")), &VdbOptions::default())
            .expect("a base writes");
    }
}

fn base_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("the bases folder")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "vdb"))
        .collect();
    v.sort();
    v
}

/// A value worth trying in a grid, or a small change of `v`.
fn odd_value(rng: &mut ChaCha8Rng, v: f32) -> f32 {
    match rng.random_range(0..12) {
        0 => f32::NAN,
        1 => f32::INFINITY,
        2 => f32::NEG_INFINITY,
        3 => 3e38,
        4 => -3e38,
        5 => 1e6,
        6 => -1e6,
        7 => -v,
        8 => 0.0,
        9 => f32::MIN_POSITIVE,
        10 => v * 1e3,
        _ => rng.random_range(-4.0..4.0f32),
    }
}

/// One random edit of a decoded file's grids.
fn mutate_grids(file: &mut vdb::VdbFile, rng: &mut ChaCha8Rng) {
    if file.grids.is_empty() {
        return;
    }
    let g = rng.random_range(0..file.grids.len());
    let grid = &mut file.grids[g];
    match rng.random_range(0..9) {
        // Values: a share of them replaced (the share and the kinds from the seed).
        0..=2 => {
            let every = rng.random_range(1..50u64);
            let salt: u64 = rng.random();
            let kind: u64 = rng.random_range(0..12);
            let pick = move |v: f32| -> Option<f32> {
                let h = ((v.to_bits() as u64) ^ salt).wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 33;
                if h % every != 0 {
                    return None;
                }
                let mut r = ChaCha8Rng::seed_from_u64(h ^ kind);
                Some(odd_value(&mut r, v))
            };
            grid.data = match &grid.data {
                GridData::Float(x) => GridData::Float(x.map_values(|v| pick(v).unwrap_or(v))),
                GridData::Vec3(x) => GridData::Vec3(x.map_values(|c: [f32; 3]| {
                    [pick(c[0]).unwrap_or(c[0]), c[1], pick(c[2]).unwrap_or(c[2])]
                })),
                GridData::Int(x) => GridData::Int(
                    x.map_values(|p: i32| pick(p as f32).map_or(p, |v| v as i32 ^ i32::MIN)),
                ),
            };
        }
        // The background.
        3 => {
            if let GridData::Float(x) = &mut grid.data {
                let bg = x.background();
                x.set_background(odd_value(rng, bg));
            }
        }
        // The transform: the voxel size or the origin.
        4 => {
            let mut t = match grid.transform {
                VdbTransform::Uniform(t) => t,
                _ => Transform::default(),
            };
            let sizes = [1e-30, 1e-9, 1e-3, 1.0, 1e3, 1e9, 1e30, f64::MIN_POSITIVE];
            if rng.random_bool(0.5) {
                t.voxel_size = sizes[rng.random_range(0..sizes.len())];
            } else {
                let far = [1e6, -1e9, 1e15, 3e38];
                t.origin.x = far[rng.random_range(0..far.len())];
            }
            grid.transform = VdbTransform::Uniform(t);
        }
        // Active voxels far from the rest, or next to them.
        5 => {
            let n = rng.random_range(1..20);
            for _ in 0..n {
                let far = rng.random_bool(0.5);
                let r = if far { 2_000_000 } else { 40 };
                let ijk = IVec3::new(
                    rng.random_range(-r..r),
                    rng.random_range(-r..r),
                    rng.random_range(-r..r),
                );
                let v = odd_value(rng, 0.5);
                match &mut grid.data {
                    GridData::Float(x) => x.set(ijk, v),
                    GridData::Vec3(x) => x.set(ijk, [v, v, v]),
                    GridData::Int(x) => x.set(ijk, v as i32),
                }
            }
        }
        // A filled box of active values (tiles where it covers whole nodes).
        6 => {
            let lo = IVec3::new(
                rng.random_range(-64..64),
                rng.random_range(-64..64),
                rng.random_range(-64..64),
            );
            let hi = lo + IVec3::splat(rng.random_range(1..160));
            let v = odd_value(rng, -0.5);
            match &mut grid.data {
                GridData::Float(x) => x.fill(lo, hi, v, true),
                GridData::Vec3(x) => x.fill(lo, hi, [v, 0.0, 1.0], true),
                GridData::Int(x) => x.fill(lo, hi, 3, true),
            }
        }
        // Voxels switched off.
        7 => {
            for _ in 0..rng.random_range(1..200) {
                let ijk = IVec3::new(
                    rng.random_range(-40..40),
                    rng.random_range(-40..40),
                    rng.random_range(-40..40),
                );
                match &mut grid.data {
                    GridData::Float(x) => x.set_active_state(ijk, false),
                    GridData::Vec3(x) => x.set_active_state(ijk, false),
                    GridData::Int(x) => x.set_active_state(ijk, false),
                }
            }
        }
        // Names and classes: a grid renamed, another kind of grid.
        _ => {
            let names = ["surface", "color", "part", "density", "", "surface"];
            grid.name = names[rng.random_range(0..names.len())].to_string();
            grid.class = vdb::GridClass::from_name(
                ["level set", "fog volume", "unknown"][rng.random_range(0..3)],
            );
        }
    }
}

/// Every stage on `ls` (and with `base`, a level set read from a base file): each may refuse
/// with an error; none may panic, hang or abort.
fn stages(ls: &LevelSet, base: &LevelSet) -> String {
    let mut refused = Vec::new();
    let mut t = Instant::now();
    // Each stage's time on stderr: a slow one shows in the failure's last lines.
    let mut note = |stage: &str, ok: bool| {
        eprintln!(
            "fuzz stage {stage}: {:.3} s, ok {ok}",
            t.elapsed().as_secs_f64()
        );
        t = Instant::now();
        if !ok {
            refused.push(stage.to_string());
        }
    };
    note("rebuild", whorl::ops::rebuild(ls, 3.0).is_ok());
    let mesh = extract_level_set(ls, &MeshOptions::default());
    drop(mesh);
    note("mesh", true);
    note(
        "render",
        render_grids(&RenderGrids::level_set(ls), &RenderOptions::new(40, 30)).is_ok(),
    );
    note(
        "thickness",
        whorl::thickness(ls, &Default::default()).is_ok(),
    );
    for op in [CsgOp::Union, CsgOp::Intersection, CsgOp::Difference] {
        note("csg", whorl::ops::csg(op, ls, base).is_ok());
        note("csg", whorl::ops::csg(op, base, ls).is_ok());
    }
    note(
        "contact",
        whorl::ops::contact(ls, base, &ContactOptions::default()).is_ok(),
    );
    // What Whorl writes, Whorl reads.
    let grids = vdb::level_set_grids(
        ls,
        &VdbOptions {
            fog: true,
            ..Default::default()
        },
    );
    let refs: Vec<_> = grids.iter().map(|g| g.as_ref()).collect();
    match vdb::write_bytes(&refs, &WriteOptions::default()) {
        Ok(bytes) => {
            let back = vdb::read_bytes(&bytes)
                .unwrap_or_else(|e| panic!("Whorl's own file of this level set is refused: {e}"));
            assert_eq!(back.grids.len(), grids.len());
        }
        Err(_) => note("write", false),
    }
    if refused.is_empty() {
        "built: every stage ran".to_string()
    } else {
        format!("built: refused by {}", refused.join(", "))
    }
}

/// One grid input: a base file, its bytes or its decoded grids edited as seed `seed` picks,
/// then read as a level set and put through every stage.
fn grid_input(seed: u64, bases: &Path) -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let files = base_files(bases);
    let path = &files[rng.random_range(0..files.len())];
    let mut bytes = std::fs::read(path).expect("a base file");
    let base = vdb::read_level_set(&files[0], &Select::default())
        .expect("a base reads")
        .level_set;
    eprintln!("fuzz grid input {seed}: {}", path.display());
    let file = if rng.random_bool(0.25) {
        // The encoded bytes: a few overwritten, or a span cut or repeated.
        for _ in 0..rng.random_range(1..=6) {
            let a = rng.random_range(0..bytes.len());
            match rng.random_range(0..4) {
                0 => bytes[a] = rng.random(),
                1 => bytes[a] ^= 1 << rng.random_range(0..8),
                2 => {
                    let b = (a + rng.random_range(1..64)).min(bytes.len());
                    bytes.drain(a..b);
                }
                _ => {
                    let b = (a + rng.random_range(1..64)).min(bytes.len());
                    let piece = bytes[a..b].to_vec();
                    bytes.splice(a..a, piece);
                }
            }
            if bytes.is_empty() {
                break;
            }
        }
        match vdb::read_bytes(&bytes) {
            Ok(f) => f,
            Err(e) => return format!("refused by the reader: {e}"),
        }
    } else {
        let mut f = vdb::read_bytes(&bytes).expect("a base file decodes");
        for _ in 0..rng.random_range(1..=3) {
            mutate_grids(&mut f, &mut rng);
        }
        for g in &f.grids {
            eprintln!(
                "fuzz grid {:?} ({}): {:?}, {} active voxels in {:?}",
                g.name,
                g.data.value_type(),
                g.transform,
                g.data.active_voxel_count(),
                g.data.active_bbox()
            );
        }
        f
    };
    let lsf = match vdb::level_set_from_file(file, Path::new("fuzz.vdb"), &Select::default()) {
        Ok(l) => l,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            return format!("refused as a level set: {e}");
        }
    };
    stages(&lsf.level_set, &base)
}

#[test]
fn fuzz_grids() {
    if let Some(seed) = child_seed("grid") {
        // A replay by hand (no driver) writes the base files itself.
        let own;
        let dir = match std::env::var(BASES) {
            Ok(d) => PathBuf::from(d),
            Err(_) => {
                own = tempfile::tempdir().unwrap();
                write_bases(own.path());
                own.path().to_path_buf()
            }
        };
        let word = grid_input(seed, &dir);
        println!("{DONE} {word}");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    write_bases(dir.path());
    let d = dir
        .path()
        .to_str()
        .expect("a UTF-8 temporary folder")
        .to_string();
    drive("fuzz_grids", "grid", &[(BASES, &d)]);
}
