//! Property tests of the BlobTree over random trees and random boxes (docs/math.md §4).
//!
//! The trees mix every primitive and node kind (Σ, ∪, ∩, difference, ⊕n, controlled,
//! translate, scale, rotate, general affine, twist, taper, bend) up to depth 5, with sizes and
//! positions of a few units; the boxes (edges from about 1e-3 to a few units) are centred in
//! the support of a random node, so they meet the fields. Properties:
//! * every instruction's interval from `Model::bounds` contains that node's field at points of
//!   the box (each node is evaluated through its own compiled subtree, wrapped in the
//!   transforms and warps above it);
//! * the local Lipschitz constants of `bounds_detailed` hold for pairs in the box, the global
//!   one for pairs anywhere;
//! * a pruned program gives the same field values as the full one in its box;
//! * the analytic gradient matches central differences away from kinks;
//! * point and batch evaluation agree bit for bit.
//!
//! Cases are drawn from a fixed seed (set `WHORL_PROPTEST_SEED` to explore others, and
//! `WHORL_PROPTEST_SCALE` to multiply the case counts) and failures are not persisted to files.

use std::sync::atomic::{AtomicUsize, Ordering};

use glam::{DMat3, DVec3, Vec3A};
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::strategy::Union;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestRunner};
use whorl::blobtree::{Aabb, Batch, Evaluator, Falloff, Model, Node, Program, Want};

// ---------------------------------------------------------------------------------------------
// Strategies

fn config(cases: u32) -> Config {
    let seed = std::env::var("WHORL_PROPTEST_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x0b10_b7ee);
    // WHORL_PROPTEST_SCALE multiplies the case counts (for longer exploratory runs).
    let scale: u32 = std::env::var("WHORL_PROPTEST_SCALE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    Config {
        cases: cases * scale.max(1),
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(seed),
        max_shrink_iters: 2048,
        ..Config::default()
    }
}

fn coord() -> impl Strategy<Value = f64> {
    -1.0f64..1.0
}

fn point3() -> impl Strategy<Value = [f64; 3]> {
    [coord(), coord(), coord()]
}

fn direction() -> impl Strategy<Value = [f64; 3]> {
    point3().prop_filter("direction not near zero", |v| {
        DVec3::from_array(*v).length() > 0.2
    })
}

fn radius() -> impl Strategy<Value = f64> {
    0.1f64..0.6
}

fn primitive() -> BoxedStrategy<Node> {
    let skeleton = prop_oneof![
        (point3(), radius()).prop_map(|(c, r)| Node::point(c, r)),
        (point3(), point3(), radius()).prop_map(|(a, b, r)| Node::segment(a, b, r)),
        (point3(), point3(), radius(), radius())
            .prop_map(|(a, b, ra, rb)| Node::tapered_segment(a, b, ra, rb)),
        (point3(), point3(), 0.0f64..0.8, radius())
            .prop_map(|(a, b, br, r)| Node::cone(a, b, br, r)),
        (point3(), direction(), 0.2f64..1.0, 0.08f64..0.4)
            .prop_map(|(c, n, rho, r)| Node::circle(c, n, rho, r)),
        (point3(), direction(), 0.1f64..0.8, radius())
            .prop_map(|(c, n, rho, r)| Node::disc(c, n, rho, r)),
    ];
    let strength = prop_oneof![Just(1.0), 0.5f64..2.0];
    let colour = [0.0f64..=1.0, 0.0f64..=1.0, 0.0f64..=1.0];
    (skeleton, any::<bool>(), strength, colour, 0i32..5)
        .prop_map(|(n, soft, s, c, part)| {
            n.with_falloff(if soft { Falloff::Soft } else { Falloff::Wyvill })
                .with_strength(s)
                .with_color(c)
                .with_part(part)
        })
        .boxed()
}

fn exponent() -> impl Strategy<Value = f64> {
    prop_oneof![Just(1.0), Just(2.0), Just(3.0), 1.0f64..8.0, 8.0f64..=64.0]
}

/// An invertible matrix R·S·K (rotation, scale, unit shear), rows of 4 with a translation.
fn matrix() -> impl Strategy<Value = [[f64; 4]; 3]> {
    (
        direction(),
        -3.2f64..3.2,
        [0.5f64..2.0, 0.5f64..2.0, 0.5f64..2.0],
        [-0.6f64..0.6, -0.6f64..0.6, -0.6f64..0.6],
        [-0.5f64..0.5, -0.5f64..0.5, -0.5f64..0.5],
    )
        .prop_map(|(axis, angle, s, k, t)| {
            let r = DMat3::from_axis_angle(DVec3::from_array(axis).normalize(), angle);
            let shear = DMat3::from_cols(
                DVec3::X,
                DVec3::new(k[0], 1.0, 0.0),
                DVec3::new(k[1], k[2], 1.0),
            );
            let m = r * DMat3::from_diagonal(DVec3::from_array(s)) * shear;
            [0, 1, 2].map(|i| {
                let row = m.row(i);
                [row.x, row.y, row.z, t[i]]
            })
        })
}

fn signed(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo..hi, any::<bool>()).prop_map(|(v, neg)| if neg { -v } else { v })
}

fn tree() -> BoxedStrategy<Node> {
    primitive()
        .prop_recursive(4, 96, 2, |inner| {
            let kids = prop::collection::vec(inner.clone(), 1..4);
            let controlled = prop::collection::vec(inner.clone(), 2..5)
                .prop_flat_map(|kids| {
                    let n = kids.len();
                    (
                        Just(kids),
                        prop::collection::vec(prop::collection::vec(0..n, 1..=n), 1..4),
                    )
                })
                .prop_map(|(kids, groups)| Node::controlled(groups, kids));
            let scale = [signed(0.5, 2.0), signed(0.5, 2.0), signed(0.5, 2.0)];
            // n-ary operators weigh more than transforms so that trees branch.
            Union::new_weighted(vec![
                (3, kids.clone().prop_map(Node::blend).boxed()),
                (3, kids.clone().prop_map(Node::union).boxed()),
                (3, kids.clone().prop_map(Node::intersection).boxed()),
                (3, kids.clone().prop_map(Node::difference).boxed()),
                (
                    3,
                    (exponent(), kids)
                        .prop_map(|(n, k)| Node::super_blend(n, k))
                        .boxed(),
                ),
                (3, controlled.boxed()),
                (
                    1,
                    (inner.clone(), [-0.7f64..0.7, -0.7f64..0.7, -0.7f64..0.7])
                        .prop_map(|(c, t)| c.translate(t))
                        .boxed(),
                ),
                (
                    1,
                    (inner.clone(), scale).prop_map(|(c, s)| c.scale(s)).boxed(),
                ),
                (
                    1,
                    (inner.clone(), -180.0f64..180.0, direction())
                        .prop_map(|(c, a, axis)| c.rotate(a, axis))
                        .boxed(),
                ),
                (
                    1,
                    (inner.clone(), matrix())
                        .prop_map(|(c, m)| c.transform(m))
                        .boxed(),
                ),
                (
                    1,
                    (inner.clone(), -120.0f64..120.0)
                        .prop_map(|(c, k)| c.twist(k))
                        .boxed(),
                ),
                (
                    1,
                    (inner.clone(), 0.0f64..1.5, 0.0f64..1.5)
                        .prop_map(|(c, x, z)| c.taper(x, z))
                        .boxed(),
                ),
                (
                    1,
                    (inner, signed(5.0, 180.0), 0.5f64..3.0)
                        .prop_map(|(c, a, d)| c.bend(a, d))
                        .boxed(),
                ),
            ])
        })
        .boxed()
}

/// A box: centred in the support of a chosen node (at a fraction of it, or at the candidate
/// of 16 where the model's field is nearest the iso-value or non-zero), edges 10^e times an
/// aspect.
#[derive(Clone, Debug)]
struct BoxSpec {
    node: Index,
    frac: [f64; 3],
    /// 0: at `frac`; 1: where the field is non-zero; 2: nearest the surface.
    aim: u8,
    log_edge: f64,
    aspect: [f64; 3],
}

fn box_spec() -> impl Strategy<Value = BoxSpec> {
    (
        any::<Index>(),
        [0.0f64..=1.0, 0.0f64..=1.0, 0.0f64..=1.0],
        0u8..3,
        -3.0f64..0.6,
        [0.5f64..1.5, 0.5f64..1.5, 0.5f64..1.5],
    )
        .prop_map(|(node, frac, aim, log_edge, aspect)| BoxSpec {
            node,
            frac,
            aim,
            log_edge,
            aspect,
        })
}

#[derive(Clone, Debug)]
struct Case {
    tree: Node,
    boxes: Vec<BoxSpec>,
    seed: u64,
}

fn case() -> impl Strategy<Value = Case> {
    (
        tree(),
        prop::collection::vec(box_spec(), 1..4),
        any::<u64>(),
    )
        .prop_map(|(tree, boxes, seed)| Case { tree, boxes, seed })
}

// ---------------------------------------------------------------------------------------------
// Helpers

/// A small deterministic generator for sample points (splitmix64).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn sym(&mut self) -> f64 {
        2.0 * self.unit() - 1.0
    }
    fn dir(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(self.sym(), self.sym(), self.sym());
            let l = v.length();
            if l > 0.1 && l <= 1.0 {
                return v / l;
            }
        }
    }
}

fn dv(p: Vec3A) -> DVec3 {
    DVec3::new(p.x as f64, p.y as f64, p.z as f64)
}

fn finite_box(b: &Aabb) -> bool {
    !b.is_empty() && b.min.is_finite() && b.max.is_finite()
}

fn make_box(model: &Model, spec: &BoxSpec) -> Aabb {
    let instrs = model.program().instrs();
    let mut s = instrs[spec.node.index(instrs.len())].support;
    if !finite_box(&s) {
        s = model.support();
    }
    if !finite_box(&s) {
        s = Aabb::new(Vec3A::splat(-2.0), Vec3A::splat(2.0));
    }
    let lim = Vec3A::splat(4.0);
    let (lo, hi) = (s.min.max(-lim), s.max.min(lim));
    let (lo, hi) = (dv(lo), dv(hi.max(lo)));
    let mut c = lo + (hi - lo) * DVec3::from_array(spec.frac);
    if spec.aim > 0 {
        let mut rng = Rng(spec.node.index(usize::MAX) as u64);
        let mut best = (f64::INFINITY, c);
        for _ in 0..16 {
            let q = lo + (hi - lo) * DVec3::new(rng.unit(), rng.unit(), rng.unit());
            let f = model.field(Vec3A::from(q.as_vec3())) as f64;
            let score = match (spec.aim, f == 0.0) {
                (_, true) => 10.0,
                (1, false) => 0.0,
                _ => (f - 0.5).abs(),
            };
            if score < best.0 {
                best = (score, q);
            }
        }
        c = best.1;
    }
    let h = DVec3::from_array(spec.aspect) * 10f64.powf(spec.log_edge) * 0.5;
    Aabb::new(
        Vec3A::from((c - h).as_vec3()),
        Vec3A::from((c + h).as_vec3()),
    )
}

/// Points of the box: its corners, its centre and `n` random points (all inside, in f32).
fn points_in(b: &Aabb, n: usize, rng: &mut Rng) -> Vec<Vec3A> {
    let mut pts: Vec<Vec3A> = b.corners().to_vec();
    pts.push(b.center());
    let (lo, hi) = (dv(b.min), dv(b.max));
    for _ in 0..n {
        let t = DVec3::new(rng.unit(), rng.unit(), rng.unit());
        let p = Vec3A::from((lo + (hi - lo) * t).as_vec3()).clamp(b.min, b.max);
        pts.push(p);
    }
    debug_assert!(pts.iter().all(|&p| b.contains(p)));
    pts
}

/// A copy of a unary node (transform or warp) over a new child.
fn rewrap(unary: &Node, child: Node) -> Node {
    let child = Box::new(child);
    match unary.clone() {
        Node::Translate { offset, .. } => Node::Translate { offset, child },
        Node::Scale { factors, .. } => Node::Scale { factors, child },
        Node::Rotate { degrees, axis, .. } => Node::Rotate {
            degrees,
            axis,
            child,
        },
        Node::Transform { matrix, .. } => Node::Transform { matrix, child },
        Node::Twist {
            degrees_per_unit, ..
        } => Node::Twist {
            degrees_per_unit,
            child,
        },
        Node::Taper { x, z, .. } => Node::Taper { x, z, child },
        Node::Bend {
            degrees, distance, ..
        } => Node::Bend {
            degrees,
            distance,
            child,
        },
        other => panic!("not a unary node: {}", other.kind_name()),
    }
}

fn is_unary(n: &Node) -> bool {
    matches!(
        n,
        Node::Translate { .. }
            | Node::Scale { .. }
            | Node::Rotate { .. }
            | Node::Transform { .. }
            | Node::Twist { .. }
            | Node::Taper { .. }
            | Node::Bend { .. }
    )
}

/// One tree per instruction of the compiled program, in program (post-)order: the subtree of
/// that instruction's node wrapped in every transform and warp above it, so that compiling it
/// gives a model whose field is that node's field in world space.
fn instruction_subtrees(root: &Node) -> Vec<Node> {
    fn walk(n: &Node, above: &mut Vec<Node>, out: &mut Vec<Node>) {
        if is_unary(n) {
            above.push(n.clone());
            walk(&n.children()[0], above, out);
            above.pop();
            return;
        }
        for c in n.children() {
            walk(c, above, out);
        }
        let mut t = n.clone();
        for u in above.iter().rev() {
            t = rewrap(u, t);
        }
        out.push(t);
    }
    let mut out = Vec::new();
    walk(root, &mut Vec::new(), &mut out);
    out
}

fn fields(ev: &mut Evaluator, model: &Model, program: &Program, pts: &[Vec3A]) -> Vec<f32> {
    let mut out = Batch::default();
    ev.eval_batch(model, program, pts, Want::FIELD, &mut out);
    out.field
}

fn check(cond: bool, msg: impl FnOnce() -> String) -> Result<(), TestCaseError> {
    if cond {
        Ok(())
    } else {
        Err(TestCaseError::fail(msg()))
    }
}

fn run(name: &str, cases: u32, test: impl Fn(&Case) -> Result<(), TestCaseError>) {
    let mut runner = TestRunner::new(config(cases));
    if let Err(e) = runner.run(&case(), |c| test(&c)) {
        panic!("{name}: {e}");
    }
}

// ---------------------------------------------------------------------------------------------
// Properties

#[test]
fn every_instruction_interval_contains_its_field_in_the_box() {
    run("intervals", 384, |case| {
        let model = Model::compile(&case.tree).unwrap();
        let program = model.program();
        let subtrees = instruction_subtrees(&case.tree);
        check(subtrees.len() == program.len(), || {
            format!(
                "{} subtrees for {} instructions",
                subtrees.len(),
                program.len()
            )
        })?;
        let sub_models: Vec<Model> = subtrees
            .iter()
            .map(|t| Model::compile(t).unwrap())
            .collect();
        let mut ev = Evaluator::new();
        let mut rng = Rng(case.seed);
        for spec in &case.boxes {
            let b = make_box(&model, spec);
            let bounds = model.bounds(program, &b);
            check(bounds.len() == program.len(), || {
                "one interval per instruction".into()
            })?;
            let pts = points_in(&b, 40, &mut rng);
            for (idx, sub) in sub_models.iter().enumerate() {
                let iv = bounds[idx];
                let f = fields(&mut ev, sub, sub.program(), &pts);
                for (p, v) in pts.iter().zip(&f) {
                    check(iv.contains(*v), || {
                        format!(
                            "instruction {idx} ({:?}) field {v} at {p} not in {iv:?} over {b:?}",
                            program.instrs()[idx].op
                        )
                    })?;
                }
            }
            // The root's interval is the model's, and the sub-model of the root is the model.
            check(model.interval(&b) == bounds[program.len() - 1], || {
                "interval() is the root's".into()
            })?;
        }
        Ok(())
    });
}

#[test]
fn lipschitz_bounds_hold_locally_and_globally() {
    run("lipschitz", 320, |case| {
        let model = Model::compile(&case.tree).unwrap();
        let program = model.program();
        let sub_models: Vec<Model> = instruction_subtrees(&case.tree)
            .iter()
            .map(|t| Model::compile(t).unwrap())
            .collect();
        let mut ev = Evaluator::new();
        let mut rng = Rng(case.seed);
        let tol = 1e-5;
        for spec in &case.boxes {
            let b = make_box(&model, spec);
            let detailed = model.bounds_detailed(program, &b);
            let pts = points_in(&b, 30, &mut rng);
            for (idx, sub) in sub_models.iter().enumerate() {
                let lam = detailed[idx].lipschitz as f64;
                if !lam.is_finite() {
                    continue;
                }
                let f = fields(&mut ev, sub, sub.program(), &pts);
                for i in 0..pts.len() {
                    let j = (i * 7 + 3) % pts.len();
                    let d = (dv(pts[i]) - dv(pts[j])).length();
                    let df = (f[i] as f64 - f[j] as f64).abs();
                    check(df <= lam * d + tol, || {
                        format!(
                            "local λ of instruction {idx} ({:?}): |f(p) − f(q)| = {df} > {lam}·{d} for p = {}, q = {} in {b:?}",
                            program.instrs()[idx].op,
                            pts[i],
                            pts[j]
                        )
                    })?;
                }
            }
            // Global: pairs from the box to anywhere within a few units.
            let lam = model.lipschitz() as f64;
            if lam.is_finite() {
                let mut ps = Vec::new();
                let mut qs = Vec::new();
                for p in &pts {
                    let len = 10f64.powf(-3.0 + 3.5 * rng.unit());
                    ps.push(*p);
                    qs.push(Vec3A::from((dv(*p) + rng.dir() * len).as_vec3()));
                }
                let fp = fields(&mut ev, &model, program, &ps);
                let fq = fields(&mut ev, &model, program, &qs);
                for k in 0..ps.len() {
                    let d = (dv(ps[k]) - dv(qs[k])).length();
                    let df = (fp[k] as f64 - fq[k] as f64).abs();
                    check(df <= lam * d + tol, || {
                        format!(
                            "global λ: |f(p) − f(q)| = {df} > {lam}·{d}, p = {}, q = {}",
                            ps[k], qs[k]
                        )
                    })?;
                }
            }
        }
        Ok(())
    });
}

#[test]
fn pruned_programs_give_the_same_field_in_their_box() {
    run("prune", 512, |case| {
        let model = Model::compile(&case.tree).unwrap();
        let program = model.program();
        let mut ev = Evaluator::new();
        let mut rng = Rng(case.seed);
        for spec in &case.boxes {
            let b = make_box(&model, spec);
            let pruned = program.prune(&model, &b);
            // (Infinite for models without a Lipschitz bound: then gradients are not compared.)
            let lam = model.lipschitz();
            check(!pruned.is_empty() && pruned.len() <= program.len(), || {
                "pruned size".into()
            })?;
            let pts = points_in(&b, 60, &mut rng);
            let mut full = Batch::default();
            let mut cut = Batch::default();
            ev.eval_batch(&model, program, &pts, Want::ALL, &mut full);
            ev.eval_batch(&model, &pruned, &pts, Want::ALL, &mut cut);
            for (k, p) in pts.iter().enumerate() {
                let (a, c) = (full.field[k], cut.field[k]);
                // Bit for bit (except that +0 and −0 count as equal; NaN never does).
                check(a.to_bits() == c.to_bits() || (a == 0.0 && c == 0.0), || {
                    format!(
                        "pruned field {c} != full {a} at {p} in {b:?} ({} of {} instructions kept)",
                        pruned.len(),
                        program.len()
                    )
                })?;
                // The gradient too, except where pruning made a subtree a constant because
                // its f32 field is constant on the box: there the pruned gradient is 0 and the
                // full one is the true slope of a field that rounds to a constant, e.g. s·g(q)
                // with q < 2⁻²³ near a skeleton, |∇f| ≤ 6s√q/R < 1.2e-3·λ.
                let (ga, gc) = (full.gradient[k], cut.gradient[k]);
                let gtol = 1e-6 * (1.0 + ga.length()) + 2e-3 * lam;
                check((ga - gc).abs().max_element() <= gtol, || {
                    format!("pruned gradient {gc} != full {ga} at {p}")
                })?;
            }
            // The pruned program's own bounds still contain the field.
            let iv = *model.bounds(&pruned, &b).last().unwrap();
            for (k, p) in pts.iter().enumerate() {
                check(iv.contains(cut.field[k]), || {
                    format!("pruned interval {iv:?} misses {} at {p}", cut.field[k])
                })?;
            }
        }
        Ok(())
    });
}

static GRADIENTS_CHECKED: AtomicUsize = AtomicUsize::new(0);
static GRADIENTS_SEEN: AtomicUsize = AtomicUsize::new(0);

#[test]
fn analytic_gradient_matches_central_differences() {
    run("gradient", 384, |case| {
        let model = Model::compile(&case.tree).unwrap();
        let program = model.program();
        let mut ev = Evaluator::new();
        let mut rng = Rng(case.seed);
        let f_at = |ev: &mut Evaluator, p: DVec3| {
            ev.eval_point(&model, program, Vec3A::from(p.as_vec3()), Want::FIELD)
                .field as f64
        };
        let g_at = |ev: &mut Evaluator, p: DVec3| {
            dv(ev
                .eval_point(&model, program, Vec3A::from(p.as_vec3()), Want::ALL)
                .gradient)
        };
        for spec in &case.boxes {
            let b = make_box(&model, spec);
            // Boxes below ~1e-2 would put every difference step outside them; use a box of
            // at least that size around the same centre.
            let h = dv(b.half_extent()).max(DVec3::splat(0.05));
            let c = dv(b.center());
            for _ in 0..12 {
                let p = dv(Vec3A::from(
                    (c + h * DVec3::new(rng.sym(), rng.sym(), rng.sym())).as_vec3(),
                ));
                let g = g_at(&mut ev, p);
                let fp = f_at(&mut ev, p);
                if fp == 0.0 && g == DVec3::ZERO {
                    continue;
                }
                GRADIENTS_SEEN.fetch_add(1, Ordering::Relaxed);
                let scale = 1.0 + g.length();
                let tol = 2e-3 * scale;
                let (h1, h2) = (2e-3, 1e-3);
                let mut smooth = true;
                let mut fd = DVec3::ZERO;
                for a in 0..3 {
                    let mut e = DVec3::ZERO;
                    e[a] = 1.0;
                    // Kink detector: the analytic gradient on both sides must average to the
                    // centre's (a kink within h1 along this axis breaks that by its jump).
                    let gp = g_at(&mut ev, p + e * h1);
                    let gm = g_at(&mut ev, p - e * h1);
                    if (gp + gm - g * 2.0).abs().max_element() > tol {
                        smooth = false;
                        break;
                    }
                    // Central differences at two steps (the true steps, after f32 rounding).
                    let cd = |ev: &mut Evaluator, h: f64| {
                        let (pp, pm) = (p + e * h, p - e * h);
                        let (pp, pm) =
                            (dv(Vec3A::from(pp.as_vec3())), dv(Vec3A::from(pm.as_vec3())));
                        (f_at(ev, pp) - f_at(ev, pm)) / (pp[a] - pm[a])
                    };
                    let (d1, d2) = (cd(&mut ev, h1), cd(&mut ev, h2));
                    if (d1 - d2).abs() > tol {
                        smooth = false;
                        break;
                    }
                    // Richardson: (4·d(h/2) − d(h))/3 cancels the h² term.
                    fd[a] = (4.0 * d2 - d1) / 3.0;
                }
                if !smooth {
                    continue;
                }
                GRADIENTS_CHECKED.fetch_add(1, Ordering::Relaxed);
                check((g - fd).abs().max_element() <= tol, || {
                    format!("gradient {g} vs central differences {fd} at {p} (field {fp})")
                })?;
            }
        }
        Ok(())
    });
    let (seen, checked) = (
        GRADIENTS_SEEN.load(Ordering::Relaxed),
        GRADIENTS_CHECKED.load(Ordering::Relaxed),
    );
    assert!(
        checked >= 500 && checked * 2 >= seen,
        "too few gradients compared: {checked} of {seen} non-zero points"
    );
}

#[test]
fn point_and_batch_evaluation_agree_bit_for_bit() {
    run("batch", 256, |case| {
        let model = Model::compile(&case.tree).unwrap();
        let mut rng = Rng(case.seed);
        let b = make_box(&model, &case.boxes[0]);
        let pts = points_in(&b, 60, &mut rng);
        let mut ev = Evaluator::new();
        let mut out = Batch::default();
        for program in [model.program().clone(), model.program().prune(&model, &b)] {
            ev.eval_batch(&model, &program, &pts, Want::ALL, &mut out);
            // A fresh evaluator for the single points, and the reused one, both agree.
            let mut single = Evaluator::new();
            for (k, &p) in pts.iter().enumerate() {
                for s in [
                    single.eval_point(&model, &program, p, Want::ALL),
                    ev.eval_point(&model, &program, p, Want::ALL),
                ] {
                    check(s.field.to_bits() == out.field[k].to_bits(), || {
                        format!("field at {p}: {} vs {}", s.field, out.field[k])
                    })?;
                    let gb = |v: Vec3A| v.to_array().map(f32::to_bits);
                    check(gb(s.gradient) == gb(out.gradient[k]), || {
                        format!("gradient at {p}")
                    })?;
                    check(gb(s.color) == gb(out.color[k]), || format!("colour at {p}"))?;
                    check(s.part == out.part[k], || format!("part at {p}"))?;
                }
            }
            // Field-only batches give the same fields as full ones.
            let mut fo = Batch::default();
            ev.eval_batch(&model, &program, &pts, Want::FIELD, &mut fo);
            for (k, p) in pts.iter().enumerate() {
                check(fo.field[k].to_bits() == out.field[k].to_bits(), || {
                    format!("field-only batch at {p}")
                })?;
            }
        }
        Ok(())
    });
}

#[test]
fn random_trees_use_every_node_kind() {
    // Guard for the strategy itself: over the cases, every kind of node appears.
    let mut runner = TestRunner::new(config(64));
    let mut seen = std::collections::BTreeSet::new();
    let mut depth_max = 0;
    fn walk(n: &Node, d: usize, seen: &mut std::collections::BTreeSet<String>, dm: &mut usize) {
        *dm = (*dm).max(d);
        let name = match n {
            Node::Primitive { skeleton, .. } => format!("{skeleton:?}")
                .split([' ', '{'])
                .next()
                .unwrap()
                .to_string(),
            other => other.kind_name().to_string(),
        };
        seen.insert(name);
        for c in n.children() {
            walk(c, d + 1, seen, dm);
        }
    }
    let strat = tree();
    for _ in 0..400 {
        let t = strat.new_tree(&mut runner).unwrap().current();
        walk(&t, 1, &mut seen, &mut depth_max);
    }
    for kind in [
        "Point",
        "Segment",
        "TaperedSegment",
        "Cone",
        "Circle",
        "Disc",
        "Blend",
        "Union",
        "Intersection",
        "Difference",
        "SuperBlend",
        "Controlled",
        "Translate",
        "Scale",
        "Rotate",
        "Transform",
        "Twist",
        "Taper",
        "Bend",
    ] {
        assert!(
            seen.contains(kind),
            "no {kind} in 400 random trees: {seen:?}"
        );
    }
    assert!(depth_max <= 5, "depth {depth_max}");
}
