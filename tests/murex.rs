//! Tests of the *Murex cabritii* model's geometry, with expected values from the
//! chapter's numbers or computed by hand here, never from the code under test:
//! * the helico-spiral: D/R = 0.341 (eq 10.4), H/R = cot 22.5° = 1 + √2, varices at
//!   multiples of 116°;
//! * the built tree holds 21 sections in one controlled blend, 21 varix ridges, and the
//!   expected primitive counts per part;
//! * controlled blending (eq 10.8): between two non-neighbouring whorls the field is the
//!   union of the neighbour-pair sums of a hand-built tree of the same point primitives,
//!   evaluated with the Wyvill formula written here, not the sum of all;
//! * the bump jitter (eq 10.16) is reproducible for a seed and differs for another, with the
//!   mean and spread the chapter gives;
//! * `MurexParams` RON loading and `key=value` overrides, and their errors;
//! * the assembled model samples (res 48) with the spire up and an open aperture;
//! * every equation 10.1–10.23 is named in a doc comment of the murex module;
//! * the part ids: every primitive has its documented id, and each part shows on the
//!   sampled surface;
//! * `whorl build murex --param/--params/--seed` (the seed is the only source of
//!   randomness: with jitter and bends off, two seeds give the same bytes) and its errors;
//! * `whorl figures` writes one PNG per figure of the chapter, one panel per stage (and
//!   10.12's four texture swatches).

use glam::{DQuat, DVec3, Vec3A};
use whorl::blobtree::{Model, Node, Skeleton};
use whorl::models::murex::{
    self, BumpStage, MurexParams, body_from_sections, bump_section, canal_frame,
    generating_surface, jittered_bump_scale, part, varix_angle, whorl_section,
};
use whorl::{BuildOptions, ModelSpec};

fn field(m: &Model, p: DVec3) -> f64 {
    m.field(Vec3A::from(p.as_vec3())) as f64
}

/// The Wyvill field of a point primitive of visible radius r at distance d, by hand:
/// R = r / √(1 − 2^(−1/3)), f = (1 − d²/R²)³ inside R.
fn wyvill_point(d: f64, r: f64) -> f64 {
    let big_r = r / (1.0 - 2f64.powf(-1.0 / 3.0)).sqrt();
    let q = (d / big_r).powi(2);
    if q >= 1.0 { 0.0 } else { (1.0 - q).powi(3) }
}

#[test]
fn spiral_matches_the_chapter_numbers() {
    let s = murex::HelicoSpiral::MUREX;
    for theta in [0.0, 116.0, 500.0, 1392.0, 2436.0] {
        let r = s.radius(theta);
        assert!((r - 0.2 * 1.3f64.powf(theta / 360.0)).abs() < 1e-12);
        assert!((s.size(theta) / r - 0.341).abs() < 0.001, "D/R at {theta}");
        assert!(
            (s.height(theta) / r - (1.0 + 2f64.sqrt())).abs() < 1e-9,
            "H/R at {theta}"
        );
    }
    // docs/math.md §8 table, n = 7 (θ = 2520°): R 1.2550, H 3.0298, D 0.4278.
    assert!((s.radius(2520.0) - 1.2550).abs() < 1e-4);
    assert!((s.height(2520.0) - 3.0298).abs() < 1e-4);
    assert!((s.size(2520.0) - 0.4278).abs() < 1e-4);
}

#[test]
fn placement_puts_a_unit_point_on_the_spiral_with_radius_d() {
    // P(point r = 1, θ) is a point of visible radius D(θ) at (R cos θ, H, −R sin θ).
    let p = MurexParams::default();
    let s = p.spiral();
    let theta = 1000.0;
    let m = Model::compile(&s.place(Node::point([0.0; 3], 1.0), theta).unwrap()).unwrap();
    let t = theta.to_radians();
    let c = DVec3::new(
        s.radius(theta) * t.cos(),
        s.height(theta),
        -s.radius(theta) * t.sin(),
    );
    let d = s.size(theta);
    for dir in [DVec3::X, DVec3::Y, DVec3::new(0.3, -0.5, 0.8).normalize()] {
        assert!((field(&m, c + dir * d) - 0.5).abs() < 1e-4);
    }
    assert!((field(&m, c) - 1.0).abs() < 1e-6);
}

#[test]
fn varices_sit_at_multiples_of_116_degrees() {
    let p = MurexParams::default();
    let mut k = 0;
    for w in 0..7 {
        for v in 1..=3 {
            k += 1;
            assert!((varix_angle(&p, w, v) - 116.0 * k as f64).abs() < 1e-9);
            // The section ends where its varix is: instance 5 at (3w + v − 1)·116 + 5·23.2.
            assert!((murex::section_angle(&p, w, v, 5) - varix_angle(&p, w, v)).abs() < 1e-9);
        }
    }
    assert_eq!(k, 21);
    assert!((murex::end_angle(&p) - 21.0 * 116.0).abs() < 1e-9);
}

/// Counts primitives of a tree by (skeleton kind, part).
fn count_prims(n: &Node, pred: &dyn Fn(&Skeleton, i32) -> bool) -> usize {
    match n {
        Node::Primitive { skeleton, part, .. } => pred(skeleton, *part) as usize,
        _ => n.children().iter().map(|c| count_prims(c, pred)).sum(),
    }
}

/// The first controlled-blend node of a tree.
fn find_controlled(n: &Node) -> Option<&whorl::blobtree::Controlled> {
    if let Node::Controlled(c) = n {
        return Some(c);
    }
    n.children().iter().find_map(find_controlled)
}

#[test]
fn the_tree_has_21_sections_and_21_varices() {
    let p = MurexParams::default();
    let tree = murex::murex(&p, 1).unwrap();
    let c = find_controlled(&tree).expect("a controlled blend");
    assert_eq!(c.children().len(), 21, "21 whorl sections");
    assert_eq!(c.groups().len(), 20);
    for (k, g) in c.groups().iter().enumerate() {
        assert_eq!(g, &vec![k, k + 1], "neighbour pairs only (eq 10.8)");
    }
    let rings = count_prims(&tree, &|s, part| {
        matches!(s, Skeleton::Circle { .. }) && part == part::VARIX
    });
    assert_eq!(rings, 21, "one ridge per varix");
    // Spines: Σ_w s_count(w) per varix, three varices per whorl.
    let spines: usize = (0..7).map(|w| 3 * p.spine_angles[w].len()).sum();
    let spine_prims = count_prims(&tree, &|s, part| {
        matches!(s, Skeleton::Segment { .. }) && part == part::VARIX
    });
    assert_eq!(spine_prims, spines);
    // Body points: 21 sections × 5 instances in the body, plus the sections the aperture
    // protects (3 × 5) in eq 10.19, plus the protoconch's ball.
    let body_points = count_prims(&tree, &|s, part| {
        matches!(s, Skeleton::Point { .. }) && part == part::BODY
    });
    assert_eq!(body_points, 105 + 15 + 1);
    // Bumps: ⌊s/2⌋ per set, 5 sets per section, 3 sections per whorl.
    let bumps: usize = (0..7).map(|w| 15 * (p.spine_angles[w].len() / 2)).sum();
    assert_eq!(count_prims(&tree, &|_, part| part == part::BUMP), bumps);
    let n = tree.primitive_count();
    assert!(n < 3000, "{n} primitives");
    let m = Model::compile(&tree).unwrap();
    assert_eq!(m.primitive_count(), n);
}

#[test]
fn controlled_blending_unions_non_neighbouring_whorls() {
    // Point-only sections (figure 10.5): the model of eq 10.8 against a hand-built tree.
    let p = MurexParams::default();
    let s = p.spiral();
    let g = Node::point([0.0; 3], 1.0);
    let sections: Vec<Node> = (0..4)
        .flat_map(|w| (1..=3).map(move |v| (w, v)))
        .map(|(w, v)| whorl_section(&p, &g, w, v).unwrap())
        .collect();
    let controlled = Model::compile(&body_from_sections(sections.clone()).unwrap()).unwrap();
    let all = Model::compile(&Node::blend(sections)).unwrap();
    // By hand: section k's points at the spiral points θ = 116k + 23.2i (i = 1..5), radius D(θ).
    let centres: Vec<Vec<(DVec3, f64)>> = (0..12)
        .map(|k| {
            (1..=5)
                .map(|i| {
                    let th = 116.0 * k as f64 + 23.2 * i as f64;
                    let t = th.to_radians();
                    let c = DVec3::new(
                        s.radius(th) * t.cos(),
                        s.height(th),
                        -s.radius(th) * t.sin(),
                    );
                    (c, s.size(th))
                })
                .collect()
        })
        .collect();
    let sec = |k: usize, q: DVec3| {
        centres[k]
            .iter()
            .map(|&(c, r)| wyvill_point((q - c).length(), r))
            .sum::<f64>()
    };
    let union_of_pairs = |q: DVec3| {
        (0..11)
            .map(|k| sec(k, q) + sec(k + 1, q))
            .fold(0.0, f64::max)
    };
    let sum_all = |q: DVec3| (0..12).map(|k| sec(k, q)).sum::<f64>();
    // A point between whorls: where the tube of section 4 (instance 3) touches the next
    // whorl one turn later (θ + 360° lies in section 7, not a neighbour of section 4).
    let th = 116.0 * 4.0 + 23.2 * 3.0;
    let a = DVec3::new(s.radius(th), s.height(th), 0.0);
    let b = DVec3::new(s.radius(th + 360.0), s.height(th + 360.0), 0.0);
    let rot = DQuat::from_rotation_y(th.to_radians());
    let mut checked = 0;
    for f in [0.4, 0.45, 0.5] {
        let q = rot * (a + (b - a) * f);
        let fc = field(&controlled, q);
        let expect = union_of_pairs(q);
        assert!(
            (fc - expect).abs() < 1e-4,
            "controlled {fc} vs union of pair sums {expect}"
        );
        let fa = field(&all, q);
        assert!((fa - sum_all(q)).abs() < 1e-4);
        // Non-neighbours really overlap here: the sum of all is clearly larger.
        assert!(fa > fc + 0.1, "sum of all {fa} vs controlled {fc}");
        checked += 1;
    }
    assert_eq!(checked, 3);
    // Along the spiral, neighbours blend: at a section boundary the field is the pair sum.
    let th: f64 = 116.0 * 5.0;
    let t = th.to_radians();
    let q = DVec3::new(
        s.radius(th) * t.cos(),
        s.height(th),
        -s.radius(th) * t.sin(),
    );
    assert!((field(&controlled, q) - union_of_pairs(q)).abs() < 1e-4);
}

#[test]
fn bump_jitter_is_seeded() {
    let p = MurexParams::default();
    let a = bump_section(&p, 7, 5, 2).unwrap().unwrap();
    assert_eq!(
        a,
        bump_section(&p, 7, 5, 2).unwrap().unwrap(),
        "same seed, same tree"
    );
    assert_ne!(
        a,
        bump_section(&p, 8, 5, 2).unwrap().unwrap(),
        "another seed, other sizes"
    );
    let whole1 = murex::murex(&p, 3).unwrap();
    assert_eq!(whole1, murex::murex(&p, 3).unwrap());
    assert_ne!(whole1, murex::murex(&p, 4).unwrap());
    // Eq 10.16: normal(s, s/10) per axis (α = 0: no polar relief).
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(11);
    let n = 4000;
    let mut sum = [0.0; 3];
    let mut sq = [0.0; 3];
    for _ in 0..n {
        let s = jittered_bump_scale(&p, &mut rng, 0.0).unwrap();
        for a in 0..3 {
            sum[a] += s[a];
            sq[a] += s[a] * s[a];
        }
    }
    for (a, mu) in [1.4, 1.0, 1.5].into_iter().enumerate() {
        let mean = sum[a] / n as f64;
        let sd = (sq[a] / n as f64 - mean * mean).sqrt();
        assert!((mean / mu - 1.0).abs() < 0.01, "mean {mean} vs {mu}");
        assert!(
            (sd / (mu / 10.0) - 1.0).abs() < 0.08,
            "sd {sd} vs {}",
            mu / 10.0
        );
    }
    // The staged variants exist for figure 10.8.
    assert!(
        murex::bump_section_staged(&p, 1, 6, 3, BumpStage::Plain)
            .unwrap()
            .is_some()
    );
}

#[test]
fn params_overrides_and_errors() {
    let mut p = MurexParams::default();
    p.set("canal_length", "4.5").unwrap();
    assert_eq!(p.canal_length, 4.5);
    p.set_assignment("w_count=7").unwrap();
    p.set("bump_scale", "[1.2, 1.0, 1.6]").unwrap();
    assert_eq!(p.bump_scale, [1.2, 1.0, 1.6]);
    p.set("bump_scale", "(1.4, 1.0, 1.5)").unwrap();
    p.set("axial_counts", "[5, 6, 5]").unwrap();
    assert_eq!(p.axial_counts, vec![5, 6, 5]);
    let before = p.clone();
    let e = p.set("spine_lenght", "3").unwrap_err().to_string();
    assert!(
        e.contains("unknown murex parameter 'spine_lenght'") && e.contains("spine_sizes"),
        "{e}"
    );
    let e = p.set("rho", "abc").unwrap_err().to_string();
    assert!(e.contains("bad value") && e.contains("rho"), "{e}");
    let e = p.set("rho", "0.9").unwrap_err().to_string();
    assert!(e.contains("rho must be > 1"), "{e}");
    let e = p.set("w_count", "5").unwrap_err().to_string();
    assert!(e.contains("one list per whorl"), "{e}");
    let e = p.set("spine_sizes", "[[1.0]]").unwrap_err().to_string();
    assert!(e.contains("one list per whorl"), "{e}");
    let e = p.set_assignment("canal_length").unwrap_err().to_string();
    assert!(e.contains("key=value"), "{e}");
    assert_eq!(p, before, "a refused value changes nothing");

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.ron");
    std::fs::write(&path, "(canal_length: 3.5, axial_counts: [6, 6, 6])").unwrap();
    let q = MurexParams::from_ron_file(&path).unwrap();
    assert_eq!(q.canal_length, 3.5);
    assert_eq!(q.rho, 1.3);
    std::fs::write(&path, "(canal_length: 3.5, nonsense: 1)").unwrap();
    let e = MurexParams::from_ron_file(&path).unwrap_err().to_string();
    assert!(e.contains("m.ron") && e.contains("nonsense"), "{e}");
    std::fs::write(&path, MurexParams::default().to_ron_string()).unwrap();
    assert_eq!(
        MurexParams::from_ron_file(&path).unwrap(),
        MurexParams::default()
    );
    assert!(MurexParams::from_ron_file(dir.path().join("missing.ron")).is_err());
    for name in murex::PARAM_NAMES {
        let mut d = MurexParams::default();
        let text = d.to_ron_string();
        assert!(text.contains(&format!("{name}:")), "{name} is a field");
        // Setting a field to its own value works for every key.
        let v: ron::Value = ron::from_str(&text).unwrap();
        let ron::Value::Map(m) = v else {
            panic!("a struct")
        };
        let own = m
            .iter()
            .find(|(k, _)| matches!(k, ron::Value::String(s) if s == name))
            .map(|(_, v)| ron::to_string(v).unwrap())
            .unwrap();
        d.set(name, &own)
            .unwrap_or_else(|e| panic!("{name} = {own}: {e}"));
    }
}

#[test]
fn canal_frame_follows_the_compiled_canal() {
    let p = MurexParams::default();
    let m = Model::compile(&murex::canal_line(&p, 1.0, 1.0).unwrap()).unwrap();
    for k in 0..=10 {
        let s = p.canal_length * k as f64 / 10.0;
        let f = canal_frame(&p, s);
        // On the centreline: the field of a line is 1; at the visible radius it is 0.5.
        assert!(field(&m, f.center) > 0.99, "centre at s = {s}");
        let edge = field(&m, f.center + f.normal * f.radius);
        assert!((edge - 0.5).abs() < 0.05, "edge at s = {s}: {edge}");
        assert!(f.tangent.dot(f.normal).abs() < 1e-12);
    }
    // The tip ends near the shell axis (local x = −R/D), heading down along it.
    let tip = canal_frame(&p, p.canal_length);
    let axis_x = -1.0 / p.spiral().size_ratio();
    assert!((tip.center.x - axis_x).abs() < 0.4, "{:?}", tip.center);
    assert!(tip.tangent.y > 0.95);
}

#[test]
fn the_shell_samples_upright_with_an_open_aperture() {
    let p = MurexParams::default();
    let tree = murex::builtin_murex();
    assert_eq!(tree, whorl::models::builtin("murex").unwrap());
    assert!(whorl::models::BUILTINS.iter().any(|b| b.name == "murex"));
    let m = Model::compile(&tree).unwrap();
    let b = whorl::sample::surface_box(&m, 0.02).unwrap();
    // The apex is at the origin, at the top; the canal hangs down; taller than wide.
    assert!(b.max.y.abs() < 0.6 && b.min.y < -4.0, "{b:?}");
    let e = b.max - b.min;
    assert!(e.y > 1.1 * e.x && e.y > 1.1 * e.z, "{e:?}");
    // The aperture: the last body instance's centre (θ = 2436°) is hollow, the body wall
    // below it a quarter turn earlier is solid.
    let s = p.spiral();
    let up = |th: f64, local: DVec3| {
        let t = th.to_radians();
        let c = DQuat::from_rotation_y(t)
            * (DVec3::new(s.radius(th), s.height(th), 0.0) + local * s.size(th));
        // upright: 180° about x, then about y by θ_end mod 360.
        let flip = DQuat::from_rotation_x(std::f64::consts::PI);
        DQuat::from_rotation_y(murex::end_angle(&p).rem_euclid(360.0).to_radians()) * (flip * c)
    };
    assert!(
        field(&m, up(2436.0, DVec3::ZERO)) < 0.5,
        "the aperture is open"
    );
    assert!(
        field(&m, up(2436.0 - 116.0 * 1.5, DVec3::ZERO)) > 0.5,
        "deeper in, solid"
    );
    assert!(
        field(
            &m,
            up(2436.0 - 116.0 * 1.5, DVec3::new(1.0, 0.0, 0.0) * 0.9)
        ) > 0.5
    );
    // The aperture faces +z (toward a default camera): the opening's outward direction.
    let mouth = up(2436.0, DVec3::ZERO);
    let ahead = up(2436.0, DVec3::new(0.0, 0.0, -1.0));
    assert!(
        (ahead - mouth).normalize().z > 0.9,
        "{:?}",
        (ahead - mouth).normalize()
    );
    // Sampling at a low resolution finds the surface; pruning keeps a small share of the
    // primitives per evaluation, and the work follows the surface. (Res 96: the slender canal
    // is then a few voxels wide; at res 48 it is about one, and a feature thinner than the
    // band costs more evaluations per active voxel.)
    let built = whorl::build(
        &ModelSpec::node("murex", tree),
        &BuildOptions::at_resolution(96).band(3.0),
    )
    .unwrap();
    let c = built.stats.counters.clone();
    let ppe = c.primitives_per_evaluation();
    assert!(
        ppe < 0.25 * m.primitive_count() as f64,
        "{ppe} primitives per evaluation"
    );
    let ls = built.into_level_set();
    let active = ls.surface().active_voxel_count();
    assert!(active > 5000, "{active}");
    assert!(
        c.field_evaluations < 10 * active,
        "{} evaluations",
        c.field_evaluations
    );
}

#[test]
fn figure_set_ups_compile() {
    let figs = murex::figure_models();
    let names: Vec<&str> = figs.iter().map(|(n, _)| n.as_str()).collect();
    for want in [
        "fig-10.4-radius-1.0",
        "fig-10.5-uncontrolled",
        "fig-10.5-controlled",
        "fig-10.6-generating-surface",
        "fig-10.6-whorl",
        "fig-10.7-spines",
        "fig-10.7-ridge",
        "fig-10.7-final",
        "fig-10.8-plain",
        "fig-10.8-shaped",
        "fig-10.8-final",
        "fig-10.9-straight",
        "fig-10.9-bent",
        "fig-10.10-generating-surface",
        "fig-10.10-apwhorl",
        "fig-10.10-aperture",
        "fig-10.11-opening",
        "fig-10.11-inside-wall",
        "murex",
    ] {
        assert!(names.contains(&want), "{want} missing from {names:?}");
    }
    let mut sorted = names.clone();
    sorted.sort();
    sorted.dedup();
    assert_eq!(sorted.len(), names.len(), "unique names");
    for (name, tree) in &figs {
        let m = Model::compile(tree).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(m.primitive_count() > 0, "{name}");
    }
    // Figure 10.5: twelve sections, alternately dark and light.
    let (_, f) = figs
        .iter()
        .find(|(n, _)| n == "fig-10.5-controlled")
        .unwrap();
    assert_eq!(find_controlled(f).unwrap().children().len(), 12);
}

#[test]
fn generating_surface_is_a_point_plus_the_canal() {
    let p = MurexParams::default();
    let g = generating_surface(&p).unwrap();
    let Node::Blend { children } = &g else {
        panic!("eq 10.9 is a blend")
    };
    assert_eq!(children.len(), 2);
    let m = Model::compile(&g).unwrap();
    // The point has visible radius 1 on its outer side, away from the canal (which starts at
    // x < 0 in the section plane z = 0 and runs toward the axis, −x).
    assert!((field(&m, DVec3::new(1.0, 0.0, 0.0)) - 0.5).abs() < 0.02);
    assert!((field(&m, DVec3::new(0.6, 0.0, 0.8)) - 0.5).abs() < 0.02);
}

#[test]
fn every_equation_is_named_in_a_doc_comment() {
    let src = [
        include_str!("../src/models/murex/mod.rs"),
        include_str!("../src/models/murex/spiral.rs"),
        include_str!("../src/models/murex/body.rs"),
        include_str!("../src/models/murex/varix.rs"),
        include_str!("../src/models/murex/bumps.rs"),
        include_str!("../src/models/murex/canal.rs"),
        include_str!("../src/models/murex/aperture.rs"),
    ];
    let docs: String = src
        .iter()
        .flat_map(|s| s.lines())
        .filter(|l| l.trim_start().starts_with("///") || l.trim_start().starts_with("//!"))
        .collect::<Vec<_>>()
        .join("\n");
    for n in 1..=23 {
        let tag = format!("eq 10.{n}");
        let found = docs
            .match_indices(&tag)
            .any(|(i, _)| !docs[i + tag.len()..].starts_with(|c: char| c.is_ascii_digit()))
            || (n <= 4 && docs.contains("eq 10.1–10.4"));
        assert!(found, "{tag} is not named in a doc comment");
    }
}

#[test]
fn part_ids_tell_the_parts_apart() {
    // Every primitive carries the documented id of its part: the axial spines (one segment
    // per spine of each row) are canal spines, the canal lines of B_g are canal.
    let p = MurexParams::default();
    let tree = murex::murex(&p, 1).unwrap();
    let axial: usize = p.axial_counts.iter().sum();
    assert_eq!(
        count_prims(&tree, &|s, id| matches!(s, Skeleton::Segment { .. })
            && id == part::CANAL_SPINE),
        axial
    );
    let ids = [
        part::BODY,
        part::VARIX,
        part::BUMP,
        part::CANAL_SPINE,
        part::INSIDE_WALL,
        part::CANAL,
    ];
    let mut sorted = ids.to_vec();
    sorted.sort();
    sorted.dedup();
    assert_eq!(sorted.len(), 6, "distinct ids");
    assert_eq!(part::NAMES.len(), 6);
    assert!(
        count_prims(&tree, &|_, id| !ids.contains(&id)) == 0,
        "no other id"
    );
    // And each part shows on the sampled surface: the part grid holds every id at voxels
    // within half a voxel of the zero level.
    let opts = BuildOptions::at_resolution(96).band(3.0);
    let ls = whorl::build(&ModelSpec::node("murex", tree), &opts)
        .unwrap()
        .into_level_set();
    let h = ls.voxel_size() as f32;
    let mut acc = ls.part().accessor();
    let mut seen = std::collections::BTreeMap::<i32, usize>::new();
    for (ijk, phi) in ls.surface().active_voxels() {
        if phi.abs() < 0.5 * h {
            *seen.entry(acc.get(ijk)).or_default() += 1;
        }
    }
    for id in ids {
        assert!(
            seen.get(&id).copied().unwrap_or(0) > 0,
            "part {id} on the surface: {seen:?}"
        );
    }
}

fn whorl_cmd() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_whorl"))
}

/// Runs `whorl ARGS`; (success, stderr).
fn run(args: &[&str]) -> (bool, String) {
    let out = whorl_cmd().args(args).output().expect("whorl runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn build_takes_murex_parameters_and_the_seed() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).display().to_string();
    let build = |extra: &[&str], out: &str| {
        let mut args = vec!["build", "murex", "--res", "40", "-o"];
        let o = d(out);
        args.push(&o);
        args.extend_from_slice(extra);
        let (ok, err) = run(&args);
        assert!(ok, "{err}");
        std::fs::read(d(out)).unwrap()
    };
    // The seed drives the random choices: two seeds differ, one seed repeats exactly.
    let s1 = build(&["--seed", "1"], "s1.vdb");
    let s2 = build(&["--seed", "2"], "s2.vdb");
    assert!(s1 != s2, "another seed, other bumps and bends");
    assert!(s1 == build(&[], "default.vdb"), "seed 1 is the default");
    // Without bump jitter and axial spines (whose bends and roll are drawn) nothing is
    // random: the seed no longer matters. The same values from a parameter file give the
    // same bytes.
    let fixed = ["--param", "bump_jitter=0", "--param", "axial_counts=[0]"];
    let f1 = build(&[&fixed[..], &["--seed", "1"]].concat(), "f1.vdb");
    let f2 = build(&[&fixed[..], &["--seed", "2"]].concat(), "f2.vdb");
    assert!(f1 == f2, "no random choice left");
    assert!(f1 != s1);
    let ron = d("p.ron");
    std::fs::write(&ron, "(bump_jitter: 0.0, axial_counts: [0])").unwrap();
    assert!(f1 == build(&["--params", &ron, "--seed", "7"], "f3.vdb"));
    // --param after --params overrides it.
    let g = build(&["--params", &ron, "--param", "bump_jitter=0.1"], "g.vdb");
    assert!(g != f1);

    // Errors: one line, no panic.
    for (args, want) in [
        (
            vec!["build", "murex", "--param", "spine_lenght=3"],
            "unknown murex parameter 'spine_lenght'",
        ),
        (
            vec!["build", "murex", "--param", "rho=0.5"],
            "rho must be > 1",
        ),
        (vec!["build", "murex", "--param", "rho"], "key=value"),
        (
            vec!["build", "sphere", "--param", "rho=1.2"],
            "the model 'sphere' has no parameters",
        ),
        (
            vec!["build", "helix-10", "--params", &ron],
            "the model 'helix-10' has no parameters",
        ),
        (
            vec!["build", "murex", "--params", "/nonexistent/p.ron"],
            "cannot read murex parameters",
        ),
    ] {
        let (ok, err) = run(&args);
        assert!(!ok, "{args:?} should fail");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn figures_writes_one_png_per_figure() {
    // The chapter's figures that `whorl figures` renders and their panel counts (the chapter's captions).
    let want = [
        ("10.1", 1),
        ("10.2", 1),
        ("10.4", 3),
        ("10.5", 2),
        ("10.6", 2),
        ("10.7", 3),
        ("10.8", 3),
        ("10.9", 2),
        ("10.10", 3),
        ("10.11", 2),
        ("10.12", 4),
        ("10.13b", 1),
    ];
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("figs");
    let o = out.display().to_string();
    let (ok, err) = run(&[
        "figures",
        "--out",
        &o,
        "--panel-width",
        "40",
        "--res",
        "24",
        "--ao",
        "0",
    ]);
    assert!(ok, "{err}");
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut expect: Vec<String> = want.iter().map(|(id, _)| format!("fig-{id}.png")).collect();
    expect.sort();
    assert_eq!(names, expect);
    for (id, panels) in want {
        let file = std::fs::File::open(out.join(format!("fig-{id}.png"))).unwrap();
        let reader = png::Decoder::new(std::io::BufReader::new(file))
            .read_info()
            .unwrap();
        let info = reader.info();
        // 10.13b's single panel is twice the panel width.
        let scale = if id == "10.13b" { 2 } else { 1 };
        assert_eq!(info.width, 40 * panels * scale, "figure {id}");
        assert!(info.height >= 30, "figure {id}: aspect 0.75 or more");
    }
    let (ok, err) = run(&["figures", "--out", &o, "--only", "10.99"]);
    assert!(!ok && err.contains("unknown figure '10.99'"), "{err}");
}
