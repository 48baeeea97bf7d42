//! Acceptance tests of the adaptive sampler, with expected values from brute-force
//! oracles written here, never from re-running the code under test:
//! * surface-bound work on `helix-1000` at res 256 and 512: field evaluations ≤ 2.5 × active
//!   voxels of the level set; primitive evaluations per field evaluation ≤ 3 × the mean number
//!   of primitives whose support holds the evaluated voxel, that mean counted by brute force
//!   over all 1000 primitives of the helix's definition (and checked against the counter
//!   `supporting_primitives`, voxel by voxel on a random sample without any pruning);
//! * no missed surface: random small scenes (every primitive kind, blends, unions,
//!   intersections, differences, ⊕n, controlled blends, affine transforms, twist, taper and
//!   bend), compared with a dense evaluation of the whole model at every voxel centre of its
//!   support box: every voxel with a sign change to an axis neighbour lies in a leaf of φ₀
//!   and of the level set, is evaluated with the same field value and has the right sign;
//!   every other voxel of φ₀ is either evaluated exactly or culled to ±∞ on its true side;
//! * bit-identical grids and counters for 1 and 2 threads;
//! * the same level set whatever the sub-leaf culling, and with field-only sampling: a voxel
//!   culled at one setting is evaluated at a coarser one with the sign the culling gave it.
//!
//! Random cases are drawn from a fixed seed (set `WHORL_PROPTEST_SEED` to explore others).

use std::cell::RefCell;
use std::time::Instant;

use glam::{DVec3, IVec3, Vec3A};
use proptest::prelude::*;
use proptest::strategy::Union;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestRunner};
use whorl::blobtree::{Evaluator, Falloff, ISO, Model, Node, Want};
use whorl::grid::{Accessor, Grid, GridValue, LEAF_DIM, TileLevel};
use whorl::level_set::{LevelSet, narrow_band};
use whorl::models::builtin;
use whorl::sample::{SampleError, SampleOptions, Sampled, SubLeaf, sample};

/// A small deterministic generator (splitmix64).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// The world position of a voxel centre, rounded to f32 as the sampler evaluates it.
fn voxel_point(ijk: IVec3, h: f64) -> Vec3A {
    Vec3A::from((ijk.as_dvec3() * h).as_vec3())
}

fn build(name: &str, res: u32) -> (Model, Sampled) {
    let model = Model::compile(&builtin(name).unwrap()).unwrap();
    let opts = SampleOptions::for_resolution(&model, res, 3.0).unwrap();
    let s = sample(&model, &opts).unwrap();
    (model, s)
}

// ---------------------------------------------------------------------------------------------
// Surface-bound work

/// Point i of the helix of N points, from its definition (models::helix): t = i/N, centre
/// (ρ cos 6πt, ρ sin 6πt, −0.8 + 1.2t), ρ = 0.15 + 0.6t; support radius R, R² = 0.0144(0.5 + t).
fn helix_balls(n: usize) -> Vec<(DVec3, f64)> {
    (0..n)
        .map(|i| {
            let t = i as f64 / n as f64;
            let rho = 0.15 + 0.6 * t;
            let a = 6.0 * std::f64::consts::PI * t;
            let c = DVec3::new(rho * a.cos(), rho * a.sin(), -0.8 + 1.2 * t);
            (c, (0.0144 * (0.5 + t)).sqrt())
        })
        .collect()
}

fn in_ball(p: DVec3, (c, r): (DVec3, f64)) -> bool {
    (p - c).length_squared() < r * r
}

/// Runs helix-1000 at `res` and checks the work bounds; returns a line of figures.
fn helix_work(res: u32) -> String {
    let t0 = Instant::now();
    let (model, s) = build("helix-1000", res);
    let h = s.options.voxel_size;
    let c = s.counters.clone();
    let balls = helix_balls(1000);
    assert_eq!(model.primitive_count(), 1000);

    // The evaluated voxels are exactly the active voxels of φ₀.
    let evaluated: Vec<IVec3> = s.phi.active_voxels().map(|(ijk, _)| ijk).collect();
    assert_eq!(
        evaluated.len() as u64,
        c.field_evaluations,
        "active φ₀ voxels vs field evaluations"
    );
    assert_eq!(s.phi.active_voxel_count(), c.field_evaluations);

    // Brute force over all 1000 balls, per leaf of φ₀: the balls meeting the leaf's box of
    // voxel centres (a conservative test on every ball), then every active voxel against those.
    let mut supporting = 0u64;
    for leaf in s.phi.leaves() {
        let lo = leaf.origin().as_dvec3() * h;
        let hi = (leaf.origin() + IVec3::splat(LEAF_DIM - 1)).as_dvec3() * h;
        let near: Vec<(DVec3, f64)> = balls
            .iter()
            .copied()
            .filter(|&(ctr, r)| (ctr.clamp(lo, hi) - ctr).length() < r + 1e-6)
            .collect();
        for (ijk, _) in leaf.active_voxels() {
            let p = voxel_point(ijk, h).as_dvec3();
            supporting += near.iter().filter(|&&b| in_ball(p, b)).count() as u64;
        }
    }
    // A random sample, each voxel against every ball with no pruning at all, and against the
    // compiled primitives (support: effective distance < R).
    let mut rng = Rng(0x5eed ^ res as u64);
    let mut sample_sum = 0u64;
    let mut prim_mismatch = 0usize;
    const SAMPLES: usize = 4000;
    for _ in 0..SAMPLES {
        let ijk = evaluated[rng.below(evaluated.len())];
        let p32 = voxel_point(ijk, h);
        let p = p32.as_dvec3();
        let all = balls.iter().filter(|&&b| in_ball(p, b)).count();
        let (lo, hi) = (
            leaf_origin(ijk).as_dvec3() * h,
            (leaf_origin(ijk) + IVec3::splat(7)).as_dvec3() * h,
        );
        let pruned = balls
            .iter()
            .filter(|&&(ctr, r)| {
                (ctr.clamp(lo, hi) - ctr).length() < r + 1e-6 && in_ball(p, (ctr, r))
            })
            .count();
        assert_eq!(all, pruned, "brute force at {ijk}");
        let by_prims = model
            .prims()
            .iter()
            .filter(|pr| {
                pr.space == 0 && pr.shape.distance(pr.to_local.transform_point3a(p32)) < pr.r
            })
            .count();
        prim_mismatch += (by_prims != all) as usize;
        sample_sum += all as u64;
    }
    assert!(
        prim_mismatch <= 2,
        "{prim_mismatch} sampled voxels where the compiled supports differ from the helix's"
    );

    let fe = c.field_evaluations as f64;
    let brute_mean = supporting as f64 / fe;
    let sample_mean = sample_sum as f64 / SAMPLES as f64;
    let counter_mean = c.supporting_per_evaluation();
    let per_eval = c.primitives_per_evaluation();
    // The counter is the same sum (up to f32/f64 rounding at the exact support boundary).
    let diff = c.supporting_primitives.abs_diff(supporting);
    assert!(
        diff as f64 <= 1e-5 * supporting as f64 + 10.0,
        "supporting_primitives {} vs brute force {supporting}",
        c.supporting_primitives
    );
    assert!(
        (sample_mean - brute_mean).abs() < 0.05 * brute_mean,
        "random sample mean {sample_mean} vs full brute force {brute_mean}"
    );

    let ls: LevelSet = narrow_band(s, &Default::default());
    let active = ls.surface().active_voxel_count();
    let fe_per_active = fe / active as f64;
    let line = format!(
        "helix-1000 res {res}: {active} active voxels, {} field evaluations ({fe_per_active:.3} per active voxel), \
         {per_eval:.2} primitive evaluations per field evaluation, supporting primitives per evaluated voxel: \
         brute force {brute_mean:.3}, counter {counter_mean:.3} (sums differ by {diff}), random sample \
         {sample_mean:.3} ({prim_mismatch} of {SAMPLES} differ by compiled supports); ratio {:.3}; {:.1} s",
        c.field_evaluations,
        per_eval / brute_mean,
        t0.elapsed().as_secs_f64()
    );
    println!("{line}");
    assert!(fe <= 2.5 * active as f64, "{line}");
    assert!(per_eval <= 3.0 * brute_mean, "{line}");
    line
}

fn leaf_origin(ijk: IVec3) -> IVec3 {
    ijk & IVec3::splat(!(LEAF_DIM - 1))
}

#[test]
fn helix_work_is_surface_bound_at_256() {
    helix_work(256);
}

#[test]
fn helix_work_is_surface_bound_at_512() {
    helix_work(512);
}

// ---------------------------------------------------------------------------------------------
// Thread counts

trait Bits: GridValue {
    fn bits(self) -> [u32; 3];
}

impl Bits for f32 {
    fn bits(self) -> [u32; 3] {
        [self.to_bits(), 0, 0]
    }
}

impl Bits for [f32; 3] {
    fn bits(self) -> [u32; 3] {
        self.map(f32::to_bits)
    }
}

impl Bits for i32 {
    fn bits(self) -> [u32; 3] {
        [self as u32, 0, 0]
    }
}

/// Asserts two grids are identical: background, every leaf (index order and file order) with
/// origin, mask and value bits, and every tile of every level.
fn assert_same_grid<T: Bits>(a: &Grid<T>, b: &Grid<T>, what: &str) {
    assert_eq!(
        a.background().bits(),
        b.background().bits(),
        "{what}: background"
    );
    assert_eq!(a.leaf_count(), b.leaf_count(), "{what}: leaf count");
    assert_eq!(a.node_counts(), b.node_counts(), "{what}: node counts");
    let same_leaves = |la: &whorl::grid::Leaf<T>, lb: &whorl::grid::Leaf<T>| {
        assert_eq!(la.origin(), lb.origin(), "{what}: leaf origin");
        assert!(
            la.value_mask() == lb.value_mask(),
            "{what}: mask of leaf {}",
            la.origin()
        );
        for (k, (&x, &y)) in la.values().iter().zip(lb.values()).enumerate() {
            assert_eq!(
                x.bits(),
                y.bits(),
                "{what}: leaf {} offset {k}",
                la.origin()
            );
        }
    };
    for (la, lb) in a.leaves_by_index().zip(b.leaves_by_index()) {
        same_leaves(la, lb);
    }
    for (la, lb) in a.leaves().zip(b.leaves()) {
        same_leaves(la, lb);
    }
    for level in TileLevel::ALL {
        let ta: Vec<_> = a
            .tiles(level)
            .map(|t| (t.origin, t.tile.value.bits(), t.tile.active))
            .collect();
        let tb: Vec<_> = b
            .tiles(level)
            .map(|t| (t.origin, t.tile.value.bits(), t.tile.active))
            .collect();
        assert_eq!(ta, tb, "{what}: tiles {level:?}");
    }
}

fn in_pool<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn one_and_two_threads_give_identical_grids() {
    for (name, res) in [("helix-1000", 256), ("torus", 128)] {
        let run = || {
            let (_, s) = build(name, res);
            let ls = narrow_band(s_clone(&s), &Default::default());
            (s, ls, rayon::current_num_threads())
        };
        let (s1, ls1, n1) = in_pool(1, run);
        let (s2, ls2, n2) = in_pool(2, run);
        assert_eq!((n1, n2), (1, 2));
        assert_eq!(s1.counters, s2.counters, "{name}: counters");
        assert_eq!(s1.dense_evaluations, s2.dense_evaluations);
        assert_eq!(s1.options, s2.options);
        assert_same_grid(&s1.phi, &s2.phi, "φ₀");
        assert_same_grid(&s1.color, &s2.color, "colour");
        assert_same_grid(&s1.part, &s2.part, "part");
        assert_same_grid(ls1.surface(), ls2.surface(), "surface");
        assert_same_grid(ls1.color(), ls2.color(), "level-set colour");
        assert_same_grid(ls1.part(), ls2.part(), "level-set part");
        assert!(ls1.surface().active_voxel_count() > 10_000);
    }
}

#[test]
fn sub_leaf_culling_and_field_only_sampling_leave_the_level_set_unchanged() {
    for (name, res) in [("helix-1000", 128), ("murex", 64)] {
        let model = Model::compile(&builtin(name).unwrap()).unwrap();
        let base = SampleOptions::for_resolution(&model, res, 3.0).unwrap();
        let run = |o: SampleOptions| sample(&model, &o).unwrap();
        let settings = [SubLeaf::Whole, SubLeaf::Cells4, SubLeaf::Cells2];
        let sampled: Vec<Sampled> = settings
            .iter()
            .map(|&sub_leaf| run(SampleOptions { sub_leaf, ..base }))
            .collect();
        let whole = &sampled[0];
        for (k, s) in sampled.iter().enumerate().skip(1) {
            let what = format!("{name}: {:?} against whole leaves", settings[k]);
            // More culling evaluates fewer voxels, in the same leaves; each voxel it culls is
            // evaluated in a whole leaf on the side the culling put it.
            assert!(
                s.counters.field_evaluations < sampled[k - 1].counters.field_evaluations,
                "{what}: {} field evaluations, not fewer than {}",
                s.counters.field_evaluations,
                sampled[k - 1].counters.field_evaluations
            );
            assert_eq!(s.phi.leaf_count(), whole.phi.leaf_count(), "{what}: leaves");
            for (lc, lw) in s.phi.leaves_by_index().zip(whole.phi.leaves_by_index()) {
                assert_eq!(lc.origin(), lw.origin(), "{what}: leaf order");
                for (o, (&c, &w)) in lc.values().iter().zip(lw.values()).enumerate() {
                    if lc.value_mask().is_on(o) {
                        assert_eq!(
                            c.to_bits(),
                            w.to_bits(),
                            "{what}: {} offset {o}",
                            lc.origin()
                        );
                    } else {
                        assert!(
                            c.is_infinite() && (c > 0.0) == (w > 0.0),
                            "{what}: culled {c} but the field gives {w} at {} offset {o}",
                            lc.origin()
                        );
                    }
                }
            }
        }
        let levels: Vec<LevelSet> = sampled
            .iter()
            .map(|s| narrow_band(s_clone(s), &Default::default()))
            .collect();
        for (k, ls) in levels.iter().enumerate().skip(1) {
            let what = format!("{name}: level set of {:?}", settings[k]);
            assert_same_grid(ls.surface(), levels[0].surface(), &what);
            assert_same_grid(ls.color(), levels[0].color(), &what);
            assert_same_grid(ls.part(), levels[0].part(), &what);
        }
        assert!(levels[0].surface().active_voxel_count() > 10_000);
        // Field only: the same φ₀, no colour or part anywhere.
        let plain = run(SampleOptions {
            attributes: false,
            ..base
        });
        let default = &sampled[1];
        assert_same_grid(&plain.phi, &default.phi, "field-only φ₀");
        assert!(
            plain
                .color
                .leaves()
                .all(|l| l.values().iter().all(|&c| c == [0.0; 3]))
        );
        assert!(
            plain
                .part
                .leaves()
                .all(|l| l.values().iter().all(|&p| p == 0))
        );
        assert!(
            default
                .color
                .leaves()
                .any(|l| l.values().iter().any(|&c| c != [0.0; 3])),
            "{name}: the default sampling colours its interface voxels"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// No missed surface: random small scenes against a dense oracle

fn config(cases: u32) -> Config {
    let seed = std::env::var("WHORL_PROPTEST_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x5a3b_1e55);
    Config {
        cases,
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(seed),
        max_shrink_iters: 512,
        ..Config::default()
    }
}

fn point3() -> impl Strategy<Value = [f64; 3]> {
    [-0.8f64..0.8, -0.8f64..0.8, -0.8f64..0.8]
}

fn direction() -> impl Strategy<Value = [f64; 3]> {
    point3().prop_filter("direction not near zero", |v| {
        DVec3::from_array(*v).length() > 0.2
    })
}

fn radius() -> impl Strategy<Value = f64> {
    0.12f64..0.5
}

fn primitive() -> BoxedStrategy<Node> {
    let skeleton = prop_oneof![
        (point3(), radius()).prop_map(|(c, r)| Node::point(c, r)),
        (point3(), point3(), radius()).prop_map(|(a, b, r)| Node::segment(a, b, r)),
        (point3(), point3(), radius(), radius())
            .prop_map(|(a, b, ra, rb)| Node::tapered_segment(a, b, ra, rb)),
        (point3(), point3(), 0.0f64..0.6, radius())
            .prop_map(|(a, b, br, r)| Node::cone(a, b, br, r)),
        (point3(), direction(), 0.2f64..0.8, 0.08f64..0.3)
            .prop_map(|(c, n, rho, r)| Node::circle(c, n, rho, r)),
        (point3(), direction(), 0.1f64..0.6, radius())
            .prop_map(|(c, n, rho, r)| Node::disc(c, n, rho, r)),
    ];
    let strength = prop_oneof![Just(1.0), 0.6f64..1.8];
    (skeleton, any::<bool>(), strength, 0i32..4)
        .prop_map(|(n, soft, s, part)| {
            n.with_falloff(if soft { Falloff::Soft } else { Falloff::Wyvill })
                .with_strength(s)
                .with_part(part)
        })
        .boxed()
}

/// A few primitives (up to about 8) under operators, transforms and warps.
fn scene() -> BoxedStrategy<Node> {
    primitive()
        .prop_recursive(3, 8, 3, |inner| {
            let kids = prop::collection::vec(inner.clone(), 1..4);
            let controlled = prop::collection::vec(inner.clone(), 2..4)
                .prop_flat_map(|kids| {
                    let n = kids.len();
                    (
                        Just(kids),
                        prop::collection::vec(prop::collection::vec(0..n, 1..=n), 1..3),
                    )
                })
                .prop_map(|(kids, groups)| Node::controlled(groups, kids));
            Union::new_weighted(vec![
                (4, kids.clone().prop_map(Node::blend).boxed()),
                (3, kids.clone().prop_map(Node::union).boxed()),
                (3, kids.clone().prop_map(Node::difference).boxed()),
                (1, kids.clone().prop_map(Node::intersection).boxed()),
                (
                    1,
                    (1.0f64..6.0, kids)
                        .prop_map(|(n, k)| Node::super_blend(n, k))
                        .boxed(),
                ),
                (1, controlled.boxed()),
                (
                    1,
                    (inner.clone(), [-0.4f64..0.4, -0.4f64..0.4, -0.4f64..0.4])
                        .prop_map(|(c, t)| c.translate(t))
                        .boxed(),
                ),
                (
                    1,
                    (inner.clone(), [0.6f64..1.5, 0.6f64..1.5, 0.6f64..1.5])
                        .prop_map(|(c, s)| c.scale(s))
                        .boxed(),
                ),
                (
                    1,
                    (inner.clone(), -180.0f64..180.0, direction())
                        .prop_map(|(c, a, axis)| c.rotate(a, axis))
                        .boxed(),
                ),
                (
                    1,
                    (
                        inner.clone(),
                        [
                            [0.7f64..1.3, -0.3f64..0.3, -0.3f64..0.3, -0.3f64..0.3],
                            [-0.3f64..0.3, 0.7f64..1.3, -0.3f64..0.3, -0.3f64..0.3],
                            [-0.3f64..0.3, -0.3f64..0.3, 0.7f64..1.3, -0.3f64..0.3],
                        ],
                    )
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
                    (inner.clone(), 0.0f64..1.0, 0.0f64..1.0)
                        .prop_map(|(c, x, z)| c.taper(x, z))
                        .boxed(),
                ),
                (
                    1,
                    (inner, (5.0f64..90.0, any::<bool>()), 0.8f64..3.0)
                        .prop_map(|(c, (a, neg), d)| c.bend(if neg { -a } else { a }, d))
                        .boxed(),
                ),
            ])
        })
        .boxed()
}

/// Statistics of the dense comparison of one scene.
#[derive(Default, Debug)]
struct DenseStats {
    cases: u64,
    empty: u64,
    voxels: u64,
    inside: u64,
    crossings: u64,
    evaluated: u64,
}

/// The dense oracle: φ₀ = iso − f of the whole model at every voxel centre of its support
/// box grown by band + 2 voxels (f = 0 outside the support), compared with the sampler and the
/// level set.
fn dense_check(
    tree: &Node,
    h: f64,
    band: f64,
    stats: &mut DenseStats,
) -> Result<(), TestCaseError> {
    let model = Model::compile(tree).unwrap();
    let sup = model.support();
    prop_assume!(sup.min.is_finite() && sup.max.is_finite() && sup.min.cmple(sup.max).all());
    // The sampler evaluates voxels within band·h of the surface, which may lie outside the
    // support: grow the support box by the band and 2 voxels.
    let margin = IVec3::splat(band.ceil() as i32 + 2);
    let imin = (sup.min.as_dvec3() / h).floor().as_ivec3() - margin;
    let imax = (sup.max.as_dvec3() / h).ceil().as_ivec3() + margin;
    let ext = imax - imin + IVec3::ONE;
    let count = ext.x as i64 * ext.y as i64 * ext.z as i64;
    prop_assume!(count <= 1_500_000, "support box too large");
    let idx = |ijk: IVec3| {
        let l = ijk - imin;
        ((l.x as i64 * ext.y as i64 + l.y as i64) * ext.z as i64 + l.z as i64) as usize
    };
    let mut ev = Evaluator::new();
    let mut phi0 = vec![0.0f32; count as usize];
    for x in imin.x..=imax.x {
        for y in imin.y..=imax.y {
            for z in imin.z..=imax.z {
                let ijk = IVec3::new(x, y, z);
                let f = ev
                    .eval_point(&model, model.program(), voxel_point(ijk, h), Want::FIELD)
                    .field;
                phi0[idx(ijk)] = ISO - f;
            }
        }
    }
    let inside = phi0.iter().filter(|&&v| v < 0.0).count() as u64;
    stats.cases += 1;
    stats.voxels += count as u64;
    stats.inside += inside;
    let opts = SampleOptions::new(h, band).unwrap();
    let s = match sample(&model, &opts) {
        Err(SampleError::EmptySurface) => {
            prop_assert_eq!(
                inside,
                0,
                "the sampler found no surface, the dense oracle {} inside voxels",
                inside
            );
            stats.empty += 1;
            return Ok(());
        }
        Err(e) => return Err(TestCaseError::fail(format!("sample failed: {e}"))),
        Ok(s) => s,
    };
    // Outside the dense box nothing may be evaluated or inside (the field is 0 there).
    if let Some((lo, hi)) = s.phi.active_bbox() {
        prop_assert!(
            lo.cmpge(imin).all() && hi.cmple(imax).all(),
            "evaluated voxels {lo}..{hi} outside the support box {imin}..{imax}"
        );
    }
    // φ₀: every voxel evaluated with the full model's value, or culled to ±∞ on its side.
    {
        let mut acc = Accessor::new(&s.phi);
        for x in imin.x..=imax.x {
            for y in imin.y..=imax.y {
                for z in imin.z..=imax.z {
                    let ijk = IVec3::new(x, y, z);
                    let want = phi0[idx(ijk)];
                    let p = acc.probe(ijk);
                    let v = p.value();
                    if p.is_active() {
                        stats.evaluated += 1;
                        prop_assert_eq!(
                            v.to_bits(),
                            want.to_bits(),
                            "φ₀ at {} is {}, the model's field gives {}",
                            ijk,
                            v,
                            want
                        );
                    } else if v == f32::INFINITY {
                        prop_assert!(want >= 0.0, "{} culled as outside, φ₀ = {}", ijk, want);
                    } else {
                        prop_assert!(
                            v == f32::NEG_INFINITY && want < 0.0,
                            "{} inactive {} , φ₀ = {}",
                            ijk,
                            v,
                            want
                        );
                    }
                }
            }
        }
    }
    let ls: LevelSet = narrow_band(s_clone(&s), &Default::default());
    let bg = ls.background();
    let mut acc = Accessor::new(ls.surface());
    let mut acc0 = Accessor::new(&s.phi);
    for x in imin.x..=imax.x {
        for y in imin.y..=imax.y {
            for z in imin.z..=imax.z {
                let ijk = IVec3::new(x, y, z);
                let a = phi0[idx(ijk)];
                // Level set: sign of φ₀ everywhere; ±background off the band.
                let p = acc.probe(ijk);
                let v = p.value();
                prop_assert_eq!(
                    v < 0.0,
                    a < 0.0,
                    "level set {} at {} but φ₀ = {}",
                    v,
                    ijk,
                    a
                );
                if p.is_active() {
                    prop_assert!(v.abs() < bg, "active {} holds {}", ijk, v);
                } else {
                    prop_assert!(v.abs() == bg, "inactive {} holds {}", ijk, v);
                }
                for axis in 0..3 {
                    let mut nb = ijk;
                    nb[axis] += 1;
                    if nb[axis] > imax[axis] {
                        continue;
                    }
                    let b = phi0[idx(nb)];
                    if (a < 0.0) == (b < 0.0) {
                        continue;
                    }
                    stats.crossings += 1;
                    for (u, want) in [(ijk, a), (nb, b)] {
                        prop_assert!(
                            s.phi.probe_leaf(u).is_some(),
                            "no φ₀ leaf at {} (sign change {}–{})",
                            u,
                            ijk,
                            nb
                        );
                        prop_assert!(
                            ls.surface().probe_leaf(u).is_some(),
                            "no level-set leaf at {} (sign change {}–{})",
                            u,
                            ijk,
                            nb
                        );
                        prop_assert!(
                            acc0.is_active(u),
                            "{} next to a sign change not evaluated",
                            u
                        );
                        prop_assert_eq!(acc0.get(u).to_bits(), want.to_bits());
                        prop_assert!(
                            acc.is_active(u),
                            "{} next to a sign change inactive in the level set",
                            u
                        );
                        let d = acc.get(u);
                        prop_assert!(
                            d.abs() as f64 <= h * 1.0001,
                            "{} next to a sign change at distance {} > h = {}",
                            u,
                            d,
                            h
                        );
                    }
                }
            }
        }
    }
    Ok(())
}

fn s_clone(s: &Sampled) -> Sampled {
    Sampled {
        phi: s.phi.clone(),
        color: s.color.clone(),
        part: s.part.clone(),
        options: s.options,
        counters: s.counters.clone(),
        dense_evaluations: s.dense_evaluations,
    }
}

#[test]
fn random_scenes_miss_no_surface() {
    let t0 = Instant::now();
    let cases = std::env::var("WHORL_PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(128);
    let mut runner = TestRunner::new(config(cases));
    let stats = RefCell::new(DenseStats::default());
    let strategy = (
        scene(),
        0.03f64..0.09,
        prop_oneof![Just(1.0), Just(3.0), 1.0f64..5.0],
    );
    let result = runner.run(&strategy, |(tree, h, band)| {
        dense_check(&tree, h, band, &mut stats.borrow_mut())
    });
    let stats = stats.into_inner();
    println!(
        "random scenes: {stats:?}, {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    result.unwrap();
    // The cases must exercise something: surfaces, crossings and culling.
    assert!(
        stats.empty < stats.cases / 4
            && stats.crossings > 10_000
            && stats.evaluated < stats.voxels / 4,
        "{stats:?}"
    );
}
