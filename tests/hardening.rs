//! Hardening: bad input never costs a device, a panic, a hang or all the memory.
//! One test per class of problem. Anything that could blow up runs the `whorl` binary as a
//! child under a watchdog: `timeout` kills it after a bound, and `ulimit -v` caps its
//! address space, so a regression fails the test instead of the machine.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use whorl::io::vdb::{self, GridData, WriteOptions};

/// Address-space cap of a watched child, KiB (4 GiB: far above any of these runs' needs,
/// well below what the old multi-GB allocations asked for).
const AS_LIMIT_KB: u64 = 4 << 20;

/// How a watched child ended.
struct Run {
    out: Output,
    args: String,
}

impl Run {
    fn stderr(&self) -> String {
        String::from_utf8_lossy(&self.out.stderr).into_owned()
    }
    fn stdout(&self) -> String {
        String::from_utf8_lossy(&self.out.stdout).into_owned()
    }
    fn ok(&self) -> bool {
        self.out.status.success()
    }
    /// Ended by itself: not killed by the watchdog or a signal, no panic, no abort.
    fn assert_sane(&self) {
        let code = self.out.status.code();
        assert!(
            code.is_some() && code != Some(124) && code != Some(101),
            "whorl {} ended with {:?}: {}",
            self.args,
            self.out.status,
            self.stderr()
        );
        assert!(
            !self.stderr().contains("panicked") && !self.stderr().contains("memory allocation"),
            "whorl {}: {}",
            self.args,
            self.stderr()
        );
    }
    fn assert_ok(&self) {
        self.assert_sane();
        assert!(self.ok(), "whorl {} failed: {}", self.args, self.stderr());
    }
    fn assert_refused(&self, want: &str) {
        self.assert_sane();
        assert!(!self.ok(), "whorl {} should fail", self.args);
        assert!(
            self.stderr().contains(want),
            "whorl {}: wanted '{want}' in: {}",
            self.args,
            self.stderr()
        );
    }
}

/// Runs whorl with `args` under a `seconds` watchdog and the address-space cap.
fn watched(seconds: u32, args: &[&str]) -> Run {
    watched_program(seconds, Path::new(env!("CARGO_BIN_EXE_whorl")), args, &[])
}

/// Runs `program` with `args` and the environment variables `envs` under a `seconds`
/// watchdog and the address-space cap.
fn watched_program(seconds: u32, program: &Path, args: &[&str], envs: &[(&str, &str)]) -> Run {
    let out = Command::new("timeout")
        .arg("-s")
        .arg("KILL")
        .arg(seconds.to_string())
        .arg("sh")
        .arg("-c")
        .arg(format!("ulimit -v {AS_LIMIT_KB}; exec \"$0\" \"$@\""))
        .arg(program)
        .args(args)
        .envs(envs.iter().copied())
        .output()
        .expect("run a child under timeout");
    // `timeout -s KILL` exits 137 when it had to kill.
    let out = if out.status.code() == Some(137) {
        Output {
            status: std::os::unix::process::ExitStatusExt::from_raw(124 << 8),
            ..out
        }
    } else {
        out
    };
    Run {
        out,
        args: args.join(" "),
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// A small sphere level set written by `whorl build`.
fn sphere(dir: &Path) -> PathBuf {
    let p = dir.join("sphere.vdb");
    watched(60, &["build", "sphere", "--res", "24", "-o", s(&p)]).assert_ok();
    p
}

// ---- 1: devices and FIFOs ------------------------------------------------------------

#[test]
fn fifo_outputs_are_written_into_and_links_stay_links() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.vdb");
    let st = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(st.success());
    // A reader drains the FIFO while whorl writes into it.
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(&fifo).unwrap())
    };
    watched(60, &["build", "sphere", "--res", "16", "-o", s(&fifo)]).assert_ok();
    let bytes = reader.join().unwrap();
    use std::os::unix::fs::FileTypeExt;
    let t = std::fs::symlink_metadata(&fifo).unwrap().file_type();
    assert!(t.is_fifo(), "the FIFO is still a FIFO");
    // What came through the pipe is the file a regular build writes.
    let reg = dir.path().join("reg.vdb");
    watched(60, &["build", "sphere", "--res", "16", "-o", s(&reg)]).assert_ok();
    assert_eq!(bytes, std::fs::read(&reg).unwrap());
    // Nothing but the two outputs in the folder: no temporary beside the FIFO.
    assert_eq!(files_in(dir.path()), ["pipe.vdb", "reg.vdb"]);

    // A symbolic link to a regular file: the target is replaced, the link stays a link.
    let target = dir.path().join("target.vdb");
    std::fs::write(&target, b"old").unwrap();
    let link = dir.path().join("link.vdb");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    watched(60, &["build", "sphere", "--res", "16", "-o", s(&link)]).assert_ok();
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(
        std::fs::read(&target).unwrap(),
        std::fs::read(&reg).unwrap()
    );

    // A folder named as the output is refused, untouched.
    let sub = dir.path().join("sub.vdb");
    std::fs::create_dir(&sub).unwrap();
    watched(60, &["build", "sphere", "--res", "16", "-o", s(&sub)]).assert_refused("sub.vdb");
    assert!(sub.is_dir());
}

#[test]
fn every_writer_goes_through_write_atomic_into_a_fifo() {
    // The mesh, picture, report and scene writers all write into a FIFO rather than replace it.
    let dir = tempfile::tempdir().unwrap();
    let vdb = sphere(dir.path());
    let cases: Vec<(&str, Vec<String>)> = vec![
        ("m.ply", vec!["mesh".into(), s(&vdb).into(), "-o".into()]),
        (
            "r.png",
            vec![
                "render".into(),
                s(&vdb).into(),
                "--size".into(),
                "64x48".into(),
                "-o".into(),
            ],
        ),
        ("s.ron", vec!["scene".into(), "sphere".into(), "-o".into()]),
        (
            "r.json",
            vec![
                "mesh".into(),
                s(&vdb).into(),
                "-o".into(),
                s(&dir.path().join("x.ply")).into(),
                "--report".into(),
            ],
        ),
    ];
    for (name, mut args) in cases {
        let fifo = dir.path().join(name);
        assert!(
            Command::new("mkfifo")
                .arg(&fifo)
                .status()
                .unwrap()
                .success()
        );
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || std::fs::read(&fifo).unwrap())
        };
        args.push(s(&fifo).into());
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        watched(60, &a).assert_ok();
        let bytes = reader.join().unwrap();
        assert!(!bytes.is_empty(), "{name}: something came through");
        use std::os::unix::fs::FileTypeExt;
        assert!(
            std::fs::symlink_metadata(&fifo)
                .unwrap()
                .file_type()
                .is_fifo()
        );
    }
    assert!(
        !files_in(dir.path()).iter().any(|f| f.contains(".tmp")),
        "{:?}",
        files_in(dir.path())
    );
}

// ---- 3: NaN and extreme values through every stage ----------------------------------------

/// `src` with a deterministic share of its surface values replaced by `pick(i)` (i counts the
/// values visited); the other grids unchanged.
fn poisoned(src: &Path, dst: &Path, pick: impl Fn(u64) -> Option<f32> + Sync) {
    remapped(src, dst, |i, v| pick(i).unwrap_or(v));
}

/// `src` with every surface value `v` replaced by `f(i, v)`, i a hash of the value's bits.
fn remapped(src: &Path, dst: &Path, f: impl Fn(u64, f32) -> f32 + Sync) {
    let mut file = vdb::read(src).unwrap();
    for g in &mut file.grids {
        if g.name != "surface" {
            continue;
        }
        let GridData::Float(grid) = &g.data else {
            continue;
        };
        let new = grid.map_values(|v: f32| {
            // A hash of the value's bits (deterministic at any thread count).
            let i = (v.to_bits() as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 40;
            f(i, v)
        });
        g.data = GridData::Float(new);
    }
    vdb::write(dst, &file.grids, &WriteOptions::default()).unwrap();
}

/// Which values to replace, by their hash (see [`poisoned`]).
type Poison = fn(u64) -> Option<f32>;

#[test]
fn nan_and_extreme_values_never_panic_a_stage() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let src = sphere(d);
    let variants: [(&str, Poison); 5] = [
        ("nan", |i| (i % 5 == 0).then_some(f32::NAN)),
        // Finite but far deeper than the grid is wide: contact once sized its work by them.
        ("deep", |i| (i % 13 == 0).then_some(-1e6)),
        ("huge", |i| match i % 7 {
            0 => Some(3e38),
            1 => Some(-3e38),
            _ => None,
        }),
        ("inf", |i| match i % 11 {
            0 => Some(f32::INFINITY),
            1 => Some(f32::NEG_INFINITY),
            _ => None,
        }),
        ("all", |i| match i % 4 {
            0 => Some(f32::NAN),
            1 => Some(3e38),
            2 => Some(-3e38),
            _ => None,
        }),
    ];
    for (name, pick) in variants {
        let f = d.join(format!("{name}.vdb"));
        poisoned(&src, &f, pick);
        let o = |ext: &str| d.join(format!("{name}.out.{ext}"));
        let runs: Vec<Vec<String>> = vec![
            vec!["info".into(), s(&f).into()],
            vec![
                "render".into(),
                s(&f).into(),
                "--size".into(),
                "64x48".into(),
                "-o".into(),
                s(&o("png")).into(),
            ],
            vec![
                "mesh".into(),
                s(&f).into(),
                "-o".into(),
                s(&o("ply")).into(),
            ],
            vec![
                "thickness".into(),
                s(&f).into(),
                "--report".into(),
                s(&o("json")).into(),
            ],
            vec![
                "csg".into(),
                "union".into(),
                s(&f).into(),
                s(&src).into(),
                "-o".into(),
                s(&o("u.vdb")).into(),
            ],
            vec![
                "csg".into(),
                "difference".into(),
                s(&src).into(),
                s(&f).into(),
                "-o".into(),
                s(&o("d.vdb")).into(),
            ],
            vec![
                "contact".into(),
                s(&f).into(),
                s(&src).into(),
                "-o".into(),
                s(&o("c.vdb")).into(),
            ],
        ];
        for args in runs {
            let a: Vec<&str> = args.iter().map(String::as_str).collect();
            watched(120, &a).assert_sane();
        }
    }
}

// ---- 4: thickness bounded by its input's size, whatever the values -------------------------

/// How to replace one value, by its hash and the value (see [`remapped`]).
type Remap = fn(u64, f32) -> f32;

#[test]
fn thickness_of_mangled_values_ends_in_bounded_time() {
    // Finite values far beyond the band (distances of 10⁶ voxels), sign flips and the
    // extremes: the balls painted from such distances once made the paint stage walk a
    // box of 10¹⁸ units (or wrap its walk at i32::MAX and never end).
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let src = sphere(d);
    let variants: [(&str, Remap); 4] = [
        ("far", |i, v| match i % 20 {
            0 => -1e6,
            1 => 1e6,
            2 => -1e3,
            3 => -50.0,
            _ => v,
        }),
        ("flip", |i, v| if i % 10 == 0 { -v } else { v }),
        ("mix", |i, v| match i % 16 {
            0 => 3e38,
            1 => -3e38,
            2 => f32::NAN,
            3 => -v,
            4 => -1e6,
            5 => 1e9,
            6 => -1e9,
            7 => f32::NEG_INFINITY,
            _ => v,
        }),
        ("deep", |i, v| if i % 3 == 0 { -1e7 } else { v }),
    ];
    for (name, f) in variants {
        let m = d.join(format!("{name}.vdb"));
        remapped(&src, &m, f);
        let json = d.join(format!("{name}.json"));
        let out = d.join(format!("{name}.t.vdb"));
        watched(
            60,
            &[
                "thickness",
                s(&m),
                "--report",
                s(&json),
                "-o",
                s(&out),
                "--histogram",
                s(&d.join(format!("{name}.h.png"))),
                "--mesh",
                s(&d.join(format!("{name}.ply"))),
                "--preview",
                s(&d.join(format!("{name}.p.png"))),
                "--size",
                "64x48",
            ],
        )
        .assert_sane();
    }
}

// ---- 5: murex parameters at their extremes ------------------------------------------------

#[test]
fn every_murex_parameter_at_its_extremes_errs_or_builds() {
    let extremes = ["0", "-1", "1e10", "-1e10", "NaN", "inf", "-inf", "1e-300"];
    let mut panicked = Vec::new();
    for name in whorl::models::murex::PARAM_NAMES {
        let mut p = whorl::models::murex::MurexParams::default();
        let current = ron::to_string(&field_value(&p, name)).unwrap();
        for x in extremes {
            // Scalars take the number; arrays get it in every slot (same shape).
            let value = replace_numbers(&current, x);
            match p.set(name, &value) {
                Err(e) => assert!(!e.to_string().is_empty()),
                Ok(()) => {
                    // Accepted: building the tree must not panic either (compile checks it).
                    let r = std::panic::catch_unwind(|| {
                        whorl::models::murex::murex(&p, 1)
                            .map(|n| whorl::blobtree::Model::compile(&n).map(|_| ()))
                    });
                    if r.is_err() {
                        panicked.push(format!("{name}={value}"));
                    }
                    p = whorl::models::murex::MurexParams::default();
                }
            }
        }
    }
    assert!(panicked.is_empty(), "panicked: {panicked:?}");
    // The one from the issue, through the command line.
    let dir = tempfile::tempdir().unwrap();
    let r = watched(
        60,
        &[
            "build",
            "murex",
            "--res",
            "16",
            "--param",
            "spine_radius=1e10",
            "-o",
            s(&dir.path().join("m.vdb")),
        ],
    );
    r.assert_refused("spine_radius");
    assert!(files_in(dir.path()).is_empty());

    // Values each in range that together grow the spiral past the coordinates a node may
    // hold (ρ = 10 over 64 whorls: R = R₀·10⁶⁴): an error from the checked constructors.
    let lists = |v: &str| vec![format!("[{v}]"); 64].join(", ");
    let text = format!(
        "(rho: 10.0, w_count: 64, spine_angles: [{}], spine_sizes: [{}])",
        lists("0.0"),
        lists("1.0")
    );
    let p = whorl::models::murex::MurexParams::from_ron_str(&text).expect("each value in range");
    let e = whorl::models::murex::murex(&p, 1).expect_err("R₀·10⁶⁴ is no coordinate");
    assert!(matches!(e, whorl::models::ParamsError::Node(_)), "{e:?}");
    let file = dir.path().join("grown.ron");
    std::fs::write(&file, &text).unwrap();
    let out = dir.path().join("m.vdb");
    let r = watched(
        60,
        &[
            "build",
            "murex",
            "--res",
            "16",
            "--params",
            s(&file),
            "-o",
            s(&out),
        ],
    );
    r.assert_refused("out of range");
    assert!(!out.exists());
}

/// Set in a child of this test binary: the anemone parameter whose extremes it tries.
const ANEMONE_CHILD: &str = "WHORL_HARDENING_ANEMONE_PARAMETER";

#[test]
fn every_anemone_parameter_at_its_extremes_errs_or_builds() {
    let me = "every_anemone_parameter_at_its_extremes_errs_or_builds";
    if let Ok(name) = std::env::var(ANEMONE_CHILD) {
        anemone_extremes(&name);
        return;
    }
    // One child per parameter, each under the watchdog: a hang, an abort or a panic fails
    // the test and names the parameter (the child's last line names the value).
    let names: Vec<String> = anemone_fields(&whorl::models::anemone::AnemoneParams::default())
        .into_iter()
        .map(|(k, _)| k)
        .collect();
    assert!(names.len() > 20, "{names:?}");
    let exe = std::env::current_exe().unwrap();
    for name in &names {
        let r = watched_program(
            60,
            &exe,
            &[me, "--exact", "--nocapture", "--test-threads", "1"],
            &[(ANEMONE_CHILD, name)],
        );
        assert!(
            r.ok()
                && r.stdout()
                    .contains(&format!("anemone {name}: 8 values tried")),
            "anemone parameter {name}: {:?}\n{}\n{}",
            r.out.status,
            r.stdout(),
            r.stderr()
        );
    }
}

/// The fields of anemone parameters as RON values, in order.
fn anemone_fields(p: &whorl::models::anemone::AnemoneParams) -> Vec<(String, ron::Value)> {
    let v: ron::Value = ron::from_str(&ron::to_string(p).unwrap()).unwrap();
    let ron::Value::Map(m) = v else {
        panic!("params are a struct")
    };
    m.iter()
        .map(|(k, v)| match k {
            ron::Value::String(s) => (s.clone(), v.clone()),
            _ => panic!("a field name"),
        })
        .collect()
}

/// The child's work: parameter `name` at each extreme, from RON text; refused (by the
/// reader or by the scene builder, with a message) or built and compiled, never a panic.
fn anemone_extremes(name: &str) {
    use whorl::models::anemone::{AnemoneParams, scene};
    let extremes = ["0", "-1", "1e10", "-1e10", "NaN", "inf", "-inf", "1e-300"];
    let fields = anemone_fields(&AnemoneParams::default());
    let current = fields
        .iter()
        .find(|(k, _)| k == name)
        .map(|(_, v)| ron::to_string(v).unwrap())
        .unwrap_or_else(|| panic!("no field {name}"));
    for x in extremes {
        let value = replace_numbers(&current, x);
        eprintln!("anemone {name} = {value}");
        let Ok(p) = ron::from_str::<AnemoneParams>(&format!("({name}: {value})")) else {
            continue; // e.g. a negative count: refused by the reader
        };
        match scene(&p, 1) {
            Err(e) => assert!(!e.to_string().is_empty()),
            Ok(sc) => {
                for n in [&sc.pair.a, &sc.pair.b] {
                    whorl::blobtree::Model::compile(n).expect("a built scene compiles");
                }
            }
        }
    }
    println!("anemone {name}: {} values tried", extremes.len());
}

/// The RON value of parameter `name` of `p`.
fn field_value(p: &whorl::models::murex::MurexParams, name: &str) -> ron::Value {
    let text = p.to_ron_string();
    let v: ron::Value = ron::from_str(&text).unwrap();
    let ron::Value::Map(m) = v else {
        panic!("params are a struct")
    };
    m.iter()
        .find(|(k, _)| matches!(k, ron::Value::String(s) if s == name))
        .map(|(_, v)| v.clone())
        .unwrap_or_else(|| panic!("no field {name}"))
}

/// `text` with every number replaced by `x` (booleans kept; unsigned fields get `x` too,
/// which the parser refuses for negatives and fractions: also an error, not a panic).
fn replace_numbers(text: &str, x: &str) -> String {
    let mut out = String::new();
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        if c.is_ascii_digit() || (c == '-' && chars.peek().is_some_and(|d| d.is_ascii_digit())) {
            while chars
                .peek()
                .is_some_and(|d| d.is_ascii_alphanumeric() || *d == '.' || *d == '-' || *d == '+')
            {
                chars.next();
            }
            out.push_str(x);
        } else {
            out.push(c);
        }
    }
    out
}

// ---- 9: positions in scene errors ---------------------------------------------------------

/// The 1-based line and column (in characters) where `marker` first occurs in `text`.
fn position_of(text: &str, marker: &str) -> (usize, usize) {
    let i = text
        .find(marker)
        .unwrap_or_else(|| panic!("{marker} in the scene"));
    let line = text[..i].matches('\n').count() + 1;
    let col = text[..i].rsplit('\n').next().unwrap().chars().count() + 1;
    (line, col)
}

#[test]
fn scene_errors_name_the_node_and_its_line_and_column() {
    const POINT: &str = "Primitive(skeleton: Point(center: (0.0, 0.0, 0.0)), radius: 1.0)";
    // (scene, the text where the error is, what the message must say). A rule checked on the
    // finished tree points at the node's variant name; a value refused while reading (a
    // number of a checked constructor) where RON's reader stopped: the character after a
    // number, the closing parenthesis of a struct. `marker|` marks the place just after the
    // marker.
    let cases = [
        // A radius refused by its checked type, in a nested primitive.
        (
            format!(
                "Scene(root: Union(children: [\n  {POINT},\n  Blend(children: [\n    Primitive(skeleton: Point(center: (0.0, 0.0, 0.0)), radius: -2.0)])]))\n"
            ),
            "radius: -2.0|",
            "Primitive at Union[1]/Blend[0]: a radius must be > 0",
        ),
        // Blend groups refused by the controlled blend's checked constructor.
        (
            format!(
                "Scene(root: Translate(offset: (0.0, 1.0, 0.0), child:\n  Controlled(groups: [[0, 5]], children: [{POINT}])))\n"
            ),
            "radius: 1.0)]|",
            "Controlled at Translate[0]: blend group 0 names child 5",
        ),
        // An operator with no children, nested.
        (
            format!(
                "Scene(\n  root: Blend(children: [\n    {POINT},\n    Union(children: []),\n  ]),\n)\n"
            ),
            "Union(children: [])",
            "Union at Blend[1]: an operator needs at least one child",
        ),
        // A texture out of its range, below a transform; a comment and a string with brackets
        // before it that a naive scan would count.
        (
            format!(
                "// Blend(children: [\nScene(name: \"a ( [ b\", root: Union(children: [\n  {POINT},\n  Translate(offset: (1.0, 0.0, 0.0), child:\n    /* ( */ TextureF(texture: Stripes(count: 4.0, width: 2.0, a: (1.0, 0.0, 0.0), b: (0.0, 0.0, 1.0)),\n      child: {POINT})),\n]))\n"
            ),
            "TextureF(texture: Stripes",
            "TextureF at Union[1]/Translate[0]: a stripe width",
        ),
        // An image that cannot be read.
        (
            format!(
                "Scene(root: Blend(children: [\n\tTextureF(texture: Image(path: \"no-such-image.png\"), child: {POINT}),\n]))\n"
            ),
            "TextureF(texture: Image",
            "TextureF at Blend[0]: ",
        ),
        // The root itself.
        (
            "Scene(\n  name: \"empty\",\n  root:\n    Difference(children: []),\n)\n".to_string(),
            "Difference(children",
            "Difference at the root: an operator needs at least one child",
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (k, (text, marker, needle)) in cases.iter().enumerate() {
        let file = dir.path().join(format!("s{k}.ron"));
        std::fs::write(&file, text).unwrap();
        let out = dir.path().join("o.vdb");
        let r = watched(60, &["build", s(&file), "--res", "16", "-o", s(&out)]);
        let (line, col) = match marker.strip_suffix('|') {
            Some(m) => {
                let (l, c) = position_of(text, m);
                (l, c + m.chars().count())
            }
            None => position_of(text, marker),
        };
        r.assert_refused(&format!("{}:{line}:{col}: ", file.display()));
        r.assert_refused(needle);
        assert!(!out.exists());
    }
}

// ---- 7 and 8: overlapping outputs, checks before the work ---------------------------------

#[test]
fn outputs_overwriting_inputs_or_each_other_are_refused_up_front() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let vdb = sphere(d);
    let before = std::fs::read(&vdb).unwrap();
    watched(60, &["render", s(&vdb), "-o", s(&vdb)]).assert_refused("would overwrite");
    let alias = d.join("alias.vdb");
    std::fs::hard_link(&vdb, &alias).unwrap();
    watched(
        60,
        &[
            "mesh",
            s(&vdb),
            "-o",
            s(&d.join("m.ply")),
            "--report",
            s(&alias),
        ],
    )
    .assert_refused("would overwrite");
    watched(
        60,
        &[
            "csg",
            "union",
            s(&vdb),
            s(&vdb),
            "-o",
            s(&d.join("./sphere.vdb")),
        ],
    )
    .assert_refused("would overwrite");
    assert_eq!(std::fs::read(&vdb).unwrap(), before);

    let h = d.join("h.ron");
    watched(60, &["scene", "sphere", "-o", s(&h)]).assert_ok();
    let scene = std::fs::read(&h).unwrap();
    watched(60, &["build", s(&h), "--res", "16", "-o", s(&h)]).assert_refused("would overwrite");
    watched(
        60,
        &[
            "build",
            "sphere",
            "--res",
            "16",
            "-o",
            s(&d.join("o.vdb")),
            "--mesh",
            s(&d.join("o.vdb")),
        ],
    )
    .assert_refused("unknown format");
    assert_eq!(std::fs::read(&h).unwrap(), scene);

    // A batch: two jobs with one output, and a job writing over its own batch file.
    let b = d.join("jobs.toml");
    std::fs::write(
        &b,
        "[[job]]\nname = \"a\"\nmodel = \"sphere\"\nres = 16\noutput = \"same.vdb\"\n\n[[job]]\nname = \"b\"\nmodel = \"sphere\"\nres = 16\noutput = \"same.vdb\"\n",
    )
    .unwrap();
    watched(60, &["batch", s(&b), "--quiet"]).assert_refused("is the same file as");
    std::fs::write(
        &b,
        "[[job]]\nname = \"a\"\nmodel = \"sphere\"\nres = 16\nreport = \"jobs.toml\"\noutput = \"x.vdb\"\n",
    )
    .unwrap();
    watched(60, &["batch", s(&b), "--quiet"]).assert_refused("would overwrite");
    assert!(!d.join("same.vdb").exists() && !d.join("x.vdb").exists());
}

#[test]
fn bad_output_paths_fail_before_the_work_and_leave_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = d.join("o.vdb");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["--report".into(), "/proc/whorl-no/r.json".into()],
            "--report",
        ),
        (
            vec!["--mesh".into(), s(&d.join("m.vdb")).into()],
            "unknown format",
        ),
        (
            vec!["--mesh".into(), s(&d.join("m")).into()],
            "unknown format",
        ),
        (
            vec!["--preview".into(), s(&d.join("o.vdb/p.png")).into()],
            "not a folder",
        ),
    ];
    // o.vdb/p.png needs o.vdb to be a file.
    for (extra, want) in cases {
        std::fs::write(d.join("o.vdb"), b"").unwrap();
        std::fs::remove_file(d.join("o.vdb")).unwrap();
        let mut args: Vec<String> = vec![
            "build".into(),
            "sphere".into(),
            "--res".into(),
            "16".into(),
            "-o".into(),
            s(&o).into(),
        ];
        if want == "not a folder" {
            std::fs::write(&o, b"keep").unwrap();
        }
        args.extend(extra);
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let r = watched(60, &a);
        r.assert_refused(want);
        if want == "not a folder" {
            assert_eq!(std::fs::read(&o).unwrap(), b"keep");
            std::fs::remove_file(&o).unwrap();
        }
        assert!(files_in(d).is_empty(), "{:?} left {:?}", a, files_in(d));
    }
}

// ---- 10: info escapes and fails on a file not read whole ----------------------------------

#[test]
fn info_escapes_control_bytes_and_fails_on_unknown_grid_types() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let src = sphere(d);
    let mut file = vdb::read(&src).unwrap();
    file.grids[0].metadata.push((
        "note".into(),
        vdb::MetaValue::String("a\0b\x1b[31m\nc".into()),
    ));
    let p = d.join("meta.vdb");
    vdb::write(&p, &file.grids, &WriteOptions::default()).unwrap();
    let r = watched(30, &["info", s(&p)]);
    r.assert_ok();
    let out = r.stdout();
    assert!(!out.contains('\0') && !out.contains('\x1b'), "{out:?}");
    assert!(out.contains("a\\u{0}b\\u{1b}[31m\\nc"), "{out}");

    // A grid type name mangled in place (same length, so the file still parses): OpenVDB
    // rejects the type; whorl info prints what it read, escaped, and exits non-zero.
    let mut bytes = std::fs::read(&src).unwrap();
    let at = find(&bytes, b"Tree_float_5_4_3").expect("a float tree type name");
    bytes[at + 5] = 0x01;
    let q = d.join("mangled.vdb");
    std::fs::write(&q, &bytes).unwrap();
    let r = watched(30, &["info", s(&q)]);
    r.assert_refused("not loaded");
    assert!(
        r.stderr().contains("Tree_\\u{1}loat_5_4_3"),
        "{}",
        r.stderr()
    );
    assert!(!r.stdout().contains('\x01') && !r.stderr().contains('\x01'));
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

// ---- 2: far from the origin, tiny voxels ----------------------------------------------

/// One point primitive of radius 0.4 centred at (0, `y`, 0).
fn point_scene(dir: &Path, name: &str, y: f64) -> PathBuf {
    let p = dir.join(name);
    let text = format!(
        "Scene(name: \"dot\", root: Primitive(skeleton: Point(center: (0.0, {y:?}, 0.0)), radius: 0.4))"
    );
    std::fs::write(&p, text).unwrap();
    p
}

fn active_voxels(report: &Path) -> u64 {
    let text = std::fs::read_to_string(report).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    fn find(v: &serde_json::Value) -> Option<u64> {
        match v {
            serde_json::Value::Object(m) => m
                .get("active_voxels")
                .and_then(|x| x.as_u64())
                .or_else(|| m.values().find_map(find)),
            _ => None,
        }
    }
    find(&v).expect("active_voxels in the report")
}

#[test]
fn far_models_build_as_at_the_origin_and_tiny_voxels_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 1e5 and the voxel size 1/32 are both exact in f32, and 1e5 is a whole number of voxels:
    // the two lattices hold the same sphere at the same offsets, so the same active voxels.
    let mut counts = Vec::new();
    for (name, y) in [("near", 0.0), ("far", 1e5)] {
        let scene = point_scene(d, &format!("{name}.ron"), y);
        let out = d.join(format!("{name}.vdb"));
        let rep = d.join(format!("{name}.json"));
        watched(
            60,
            &[
                "build",
                s(&scene),
                "--voxel-size",
                "0.03125",
                "-o",
                s(&out),
                "--report",
                s(&rep),
            ],
        )
        .assert_ok();
        counts.push(active_voxels(&rep));
        // The resolution path (which looks for the surface's box) used to abort here.
        let out = d.join(format!("{name}-res.vdb"));
        watched(60, &["build", s(&scene), "--res", "32", "-o", s(&out)]).assert_ok();
    }
    assert_eq!(counts[0], counts[1], "active voxels at y = 0 and y = 1e5");
    assert!(counts[0] > 0);
    let before = files_in(d);
    let out = d.join("tiny.vdb");
    let run = watched(
        60,
        &["build", "sphere", "--voxel-size", "1e-7", "-o", s(&out)],
    );
    run.assert_refused("voxels along the model's longest side");
    assert!(run.stderr().contains("active voxels"), "{}", run.stderr());
    assert_eq!(files_in(d), before, "a refused build leaves nothing");
}
