//! `whorl csg` and `whorl contact` on the command line, on Whorl-made
//! inputs written with their own transforms (so this runs without pyopenvdb; the OpenVDB
//! inputs are in tests/grid_ops_openvdb.rs). Expected values are analytic: ball and lens volumes,
//! the winning side of each CSG from the exact distances.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glam::{DVec3, IVec3};
use whorl::blobtree::Node;
use whorl::grid::{Accessor, Grid, LevelSet, Transform};
use whorl::io::vdb::{
    self, GridClass, GridData, GridDataRef, VdbGridRef, VdbTransform, WriteOptions,
};
use whorl::ops::{grid_volume, shift_grid};
use whorl::{BuildOptions, ModelSpec};

const H: f64 = 1.0 / 40.0;
const CA: DVec3 = DVec3::new(-0.3, 0.0, 0.0);
const RA: f64 = 0.5;
const CB: DVec3 = DVec3::new(0.25, 0.05, 0.0);
const RB: f64 = 0.4;
const RED: [f64; 3] = [1.0, 0.0, 0.0];
const BLUE: [f64; 3] = [0.0, 0.0, 1.0];

fn ball(c: DVec3, r: f64, color: [f64; 3], part: i32, h: f64) -> LevelSet {
    let n = Node::point(c.to_array(), r)
        .with_color(color)
        .with_part(part);
    let opts = BuildOptions::at_voxel_size(h).band(3.0);
    whorl::build(&ModelSpec::node("ball", n), &opts)
        .unwrap()
        .into_level_set()
}

/// Writes a level set whose voxel `i` is at world `i·h`, stored on an index space shifted by
/// `d` (file voxel `i − d`, origin `d·h + extra`).
fn write_shifted(path: &Path, ls: &LevelSet, d: IVec3, extra: DVec3) {
    let s = shift_grid(ls.surface(), d);
    let c = shift_grid(ls.color(), d);
    let p = shift_grid(ls.part(), d);
    let t = VdbTransform::Uniform(Transform::new(
        ls.voxel_size(),
        d.as_dvec3() * ls.voxel_size() + extra,
    ));
    let mk = |name, class, data| VdbGridRef {
        name,
        class,
        transform: t,
        data,
        metadata: &[],
    };
    vdb::write_refs(
        path,
        &[
            mk("surface", GridClass::LevelSet, GridDataRef::Float(&s)),
            mk("color", GridClass::Unknown, GridDataRef::Vec3(&c)),
            mk("part", GridClass::Unknown, GridDataRef::Int(&p)),
        ],
        &WriteOptions::default(),
    )
    .unwrap();
}

fn whorl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_whorl"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(args: &[&str]) {
    let o = whorl(args);
    assert!(
        o.status.success(),
        "whorl {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Runs a command that must fail with one clear message containing `expect`.
fn fails(args: &[&str], expect: &str) {
    let o = whorl(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "whorl {args:?} succeeded");
    assert!(!err.contains("panicked"), "whorl {args:?} panicked: {err}");
    assert!(err.contains(expect), "whorl {args:?}: {err}");
    eprintln!("whorl {}: {}", args[0], err.trim());
}

struct Read {
    grids: vdb::VdbFile,
}

impl Read {
    fn new(p: &Path) -> Read {
        Read {
            grids: vdb::read(p).unwrap(),
        }
    }
    fn float(&self, name: &str) -> (&Grid<f32>, Transform) {
        let g = self.grids.grid(name).unwrap_or_else(|| panic!("no {name}"));
        let GridData::Float(x) = &g.data else {
            panic!("{name} is not float")
        };
        (x, g.transform.as_uniform().unwrap())
    }
    fn color(&self) -> &Grid<[f32; 3]> {
        let GridData::Vec3(x) = &self.grids.grid("color").unwrap().data else {
            panic!("color")
        };
        x
    }
    fn part(&self) -> &Grid<i32> {
        let GridData::Int(x) = &self.grids.grid("part").unwrap().data else {
            panic!("part")
        };
        x
    }
}

fn ball_volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

/// Volume of the intersection of two balls (the lens), for centre distance d.
fn lens_volume(r1: f64, r2: f64, d: f64) -> f64 {
    let s = r1 + r2 - d;
    std::f64::consts::PI * s * s * (d * d + 2.0 * d * (r1 + r2) - 3.0 * (r1 - r2).powi(2))
        / (12.0 * d)
}

fn paths(dir: &Path) -> impl Fn(&str) -> PathBuf + '_ {
    move |n| dir.join(n)
}

#[test]
fn csg_cli_matches_the_analytic_volumes_and_takes_attributes_from_the_winner() {
    let dir = tempfile::tempdir().unwrap();
    let p = paths(dir.path());
    let a = ball(CA, RA, RED, 7, H);
    let b = ball(CB, RB, BLUE, 9, H);
    // B on its own index space with another extent and origin (whole voxels away).
    write_shifted(&p("a.vdb"), &a, IVec3::ZERO, DVec3::ZERO);
    write_shifted(&p("b.vdb"), &b, IVec3::new(-5, 3, 2), DVec3::ZERO);
    let lens = lens_volume(RA, RB, (CA - CB).length());
    let sd_a = |q: DVec3| (q - CA).length() - RA;
    let sd_b = |q: DVec3| (q - CB).length() - RB;
    for (op, expected) in [
        ("union", ball_volume(RA) + ball_volume(RB) - lens),
        ("intersection", lens),
        ("difference", ball_volume(RA) - lens),
    ] {
        let out = p(&format!("{op}.vdb"));
        ok(&[
            "csg",
            op,
            p("a.vdb").to_str().unwrap(),
            p("b.vdb").to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        let r = Read::new(&out);
        let (s, t) = r.float("surface");
        assert_eq!(t, Transform::new(H, DVec3::ZERO), "A's transform");
        let v = grid_volume(s, H);
        let rel = (v - expected) / expected;
        eprintln!(
            "csg {op}: volume {v:.5} vs {expected:.5} ({:+.3} %)",
            100.0 * rel
        );
        assert!(rel.abs() < 0.01, "{op}: {rel}");
        // Attributes of the side whose distance decides, at surface voxels away from the
        // crease (exact winner from the analytic distances).
        let (mut ac, mut ap) = (Accessor::new(r.color()), Accessor::new(r.part()));
        let (mut checked, mut wrong) = (0, 0);
        for (ijk, phi) in s.active_voxels() {
            if (phi as f64).abs() > H {
                continue;
            }
            let q = ijk.as_dvec3() * H;
            let (da, db) = (sd_a(q), sd_b(q));
            let (a_wins, margin) = match op {
                "union" => (da <= db, (da - db).abs()),
                "intersection" => (da >= db, (da - db).abs()),
                _ => (da >= -db, (da + db).abs()),
            };
            if margin < 3.0 * H {
                continue;
            }
            checked += 1;
            let (want_c, want_p) = if a_wins { (RED, 7) } else { (BLUE, 9) };
            let c = ac.get(ijk);
            let same = c
                .iter()
                .zip(want_c)
                .all(|(x, y)| (*x as f64 - y).abs() < 1e-6);
            if !same || ap.get(ijk) != want_p {
                wrong += 1;
            }
        }
        eprintln!("csg {op}: attributes of {checked} surface voxels checked, {wrong} wrong");
        assert!(checked > 500 && wrong == 0, "{op}: {checked} {wrong}");
    }
}

#[test]
fn contact_cli_writes_the_objects_their_union_and_the_part_ids() {
    let dir = tempfile::tempdir().unwrap();
    let p = paths(dir.path());
    let a = ball(CA, RA, RED, 7, H);
    let b = ball(CB, RB, BLUE, 9, H);
    write_shifted(&p("a.vdb"), &a, IVec3::ZERO, DVec3::ZERO);
    write_shifted(&p("b.vdb"), &b, IVec3::new(4, -2, 1), DVec3::ZERO);
    let (fa, fb) = (p("a.vdb"), p("b.vdb"));
    let (fa, fb) = (fa.to_str().unwrap(), fb.to_str().unwrap());
    for (name, extra) in [
        (
            "rigid",
            &["--rigid", "--width", "0.3", "--alpha", "0.5"][..],
        ),
        ("preserve", &["--preserve-volume", "--width", "0.4"][..]),
    ] {
        let out = p(&format!("{name}.vdb"));
        let report = p(&format!("{name}.json"));
        let mut args = vec![
            "contact",
            fa,
            fb,
            "-o",
            out.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        ok(&args);
        let r = Read::new(&out);
        let (s, t) = r.float("surface");
        assert_eq!(t, Transform::new(H, DVec3::ZERO));
        let (sa, _) = r.float("surface_a");
        let (sb, _) = r.float("surface_b");
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        let w = json["width"].as_f64().unwrap();
        assert!(
            (w - if name == "rigid" { 0.3 } else { 0.4 }).abs() < 1e-12,
            "{w}"
        );
        let (mut xa, mut xb, mut xp) = (
            Accessor::new(sa),
            Accessor::new(sb),
            Accessor::new(r.part()),
        );
        let (mut deepest, mut ones, mut twos) = (f64::NEG_INFINITY, 0, 0);
        for (ijk, u) in s.active_voxels() {
            let (va, vb) = (xa.get(ijk) as f64, xb.get(ijk) as f64);
            deepest = deepest.max(-va.max(vb) / H);
            let id = xp.get(ijk);
            match id {
                1 => ones += 1,
                2 => twos += 1,
                _ => panic!("{name}: part {id} at {ijk}"),
            }
            if va < -H && vb > H {
                assert_eq!(id, 1, "{name}: inside A only at {ijk}");
            }
            if vb < -H && va > H {
                assert_eq!(id, 2, "{name}: inside B only at {ijk}");
            }
            // The union's sign is the union of the signs.
            if (u as f64).abs() > H {
                assert_eq!(u < 0.0, va.min(vb) < 0.0, "{name}: union sign at {ijk}");
            }
        }
        eprintln!(
            "contact {name}: part 1 at {ones}, 2 at {twos} voxels; deepest inside both \
             {deepest:.3} voxel"
        );
        assert!(ones > 0 && twos > 0);
        assert!(deepest <= 0.5, "{name}: {deepest}");
        let va0 = grid_volume(a.surface(), H);
        let va1 = grid_volume(sa, H);
        if name == "rigid" {
            // B is kept as it is (on A's index space): its volume is unchanged, A lost the
            // lens and gained a bulge.
            let vb0 = grid_volume(b.surface(), H);
            let vb1 = grid_volume(sb, H);
            assert!((vb1 - vb0).abs() < 1e-9 * vb0, "{vb0} {vb1}");
        } else {
            let rel = (va1 - va0) / va0;
            eprintln!(
                "contact {name}: A's volume {va0:.5} -> {va1:.5} ({:+.3} %)",
                100.0 * rel
            );
            assert!(rel.abs() < 0.01, "{rel}");
        }
    }
}

#[test]
fn csg_and_contact_cli_refuse_other_lattices_with_one_message() {
    let dir = tempfile::tempdir().unwrap();
    let p = paths(dir.path());
    let a = ball(CA, RA, RED, 7, H);
    let coarse = ball(CB, RB, BLUE, 9, 1.5 * H);
    let b = ball(CB, RB, BLUE, 9, H);
    write_shifted(&p("a.vdb"), &a, IVec3::ZERO, DVec3::ZERO);
    write_shifted(&p("coarse.vdb"), &coarse, IVec3::ZERO, DVec3::ZERO);
    write_shifted(
        &p("half.vdb"),
        &b,
        IVec3::ZERO,
        DVec3::new(0.5 * H, 0.0, 0.0),
    );
    let s = |n: &str| p(n).display().to_string();
    let (a, c, half) = (s("a.vdb"), s("coarse.vdb"), s("half.vdb"));
    let out = s("out.vdb");
    fails(
        &["csg", "union", &a, &c, "-o", &out],
        "different voxel sizes",
    );
    fails(
        &["csg", "difference", &a, &half, "-o", &out],
        "not on the same lattice",
    );
    fails(&["contact", &a, &c, "-o", &out], "different voxel sizes");
    fails(
        &["contact", &a, &half, "-o", &out],
        "not on the same lattice",
    );
    fails(
        &["contact", &a, &a, "-o", &out, "--width", "-1"],
        "propagation width",
    );
    fails(&["contact", &a, &a, "-o", &out, "--alpha", "-0.5"], "alpha");
    fails(
        &["csg", "union", &a, &s("missing.vdb"), "-o", &out],
        "cannot read",
    );
    assert!(!p("out.vdb").exists(), "no output after an error");
}
