//! Grid operations: CSG of two level sets and precise contact modelling, against
//! closed-form expectations for balls.
//!
//! CSG: two overlapping balls of different radii, sampled separately on one lattice through
//! the real pipeline (BlobTree point primitives → sampler → narrow band). The exact signed
//! distance of a union, intersection or difference of two balls is written out here: the
//! boundary is made of two spherical caps cut by the crease plane, the distance to a cap is
//! the radial distance when the radial projection lands on the cap and the distance to the
//! rim circle otherwise. Volumes: the lens formula.
//!
//! Contact: two balls pressed together; the deformed objects must not overlap, must meet on
//! the surface the construction defines ({φa = φb} in the lens, B's sphere when rigid), bulge
//! by the profile h(r) near the contact and not at all beyond the width, and keep A's volume
//! with `preserve_volume`.

use std::f64::consts::PI;

mod ball_util;
use ball_util::{Ball, ball_volume, lens_volume};

use glam::{DVec3, IVec3};
use whorl::blobtree::Node;
use whorl::grid::{Accessor, LevelSet, TileLevel, Transform};
use whorl::ops::{
    Contact, ContactOptions, CsgOp, OpsError, bulge, contact, csg, lattice_offset, volume,
};
use whorl::{BuildOptions, ModelSpec};

const BAND: f64 = 3.0;

fn sphere(ball: Ball, h: f64) -> LevelSet {
    let tree = Node::point([0.0, 0.0, 0.0], ball.r).translate(ball.c.to_array());
    let opts = BuildOptions::at_voxel_size(h).band(BAND);
    whorl::build(&ModelSpec::node("ball", tree), &opts)
        .unwrap()
        .into_level_set()
}

/// The crease of two intersecting spheres: the plane's distance `x0` from `a.c` along the
/// axis `u`, and the rim radius `rho`.
fn crease(a: Ball, b: Ball) -> (DVec3, f64, f64) {
    let d = (b.c - a.c).length();
    let u = (b.c - a.c) / d;
    let x0 = (d * d + a.r * a.r - b.r * b.r) / (2.0 * d);
    (u, x0, (a.r * a.r - x0 * x0).sqrt())
}

/// Distance from `p` to the rim circle of the crease.
fn crease_distance(a: Ball, b: Ball, p: DVec3) -> f64 {
    let (u, x0, rho) = crease(a, b);
    let w = p - (a.c + x0 * u);
    let along = w.dot(u);
    let radial = (w - along * u).length();
    (along * along + (radial - rho) * (radial - rho)).sqrt()
}

/// Distance from `p` to the part of sphere `s`'s surface inside (`inside_other`) or outside
/// ball `o`.
fn cap_distance(s: Ball, o: Ball, p: DVec3, inside_other: bool) -> f64 {
    let v = p - s.c;
    let q = s.c + s.r * v / v.length();
    if (o.sd(q) <= 0.0) == inside_other {
        (v.length() - s.r).abs()
    } else {
        crease_distance(s, o, p)
    }
}

/// The exact signed distance to `op(a, b)`.
fn exact(op: CsgOp, a: Ball, b: Ball, p: DVec3) -> f64 {
    let (ina, inb) = (a.sd(p) < 0.0, b.sd(p) < 0.0);
    let (d, inside) = match op {
        CsgOp::Union => (
            cap_distance(a, b, p, false).min(cap_distance(b, a, p, false)),
            ina || inb,
        ),
        CsgOp::Intersection => (
            cap_distance(a, b, p, true).min(cap_distance(b, a, p, true)),
            ina && inb,
        ),
        CsgOp::Difference => (
            cap_distance(a, b, p, false).min(cap_distance(b, a, p, true)),
            ina && !inb,
        ),
    };
    if inside { -d } else { d }
}

fn world(ijk: IVec3, h: f64) -> DVec3 {
    ijk.as_dvec3() * h
}

/// Checks the narrow-band invariants: active iff |φ| < band·h, inactive leaf voxels ±band·h,
/// tiles inactive −band·h, colour and part on the same leaves and masks.
fn assert_valid_band(ls: &LevelSet) {
    let bg = ls.background();
    assert_eq!(ls.surface().background(), bg);
    for leaf in ls.surface().leaves() {
        for o in 0..512 {
            let v = leaf.get(o);
            if leaf.is_active(o) {
                assert!(v.abs() < bg, "active voxel {} holds {v}", leaf.coord_of(o));
            } else {
                assert!(
                    v == bg || v == -bg,
                    "inactive voxel {} holds {v}",
                    leaf.coord_of(o)
                );
            }
        }
        assert!(leaf.active_count() > 0, "a leaf without active voxels");
    }
    for level in TileLevel::ALL {
        for t in ls.surface().tiles(level) {
            assert!(!t.tile.active && t.tile.value == -bg, "tile {t:?}");
        }
    }
    assert!(ls.surface().same_leaf_layout(ls.color()));
    assert!(ls.surface().same_leaf_layout(ls.part()));
}

/// Accuracy of a CSG result against the exact distance.
#[derive(Debug, Default)]
struct Accuracy {
    /// Max |φ − exact| in voxels over active voxels farther than `margin` from the crease.
    max_far: f64,
    /// RMS of the same.
    rms_far: f64,
    /// Max over all active voxels (crease included).
    max_all: f64,
    /// Voxels with |exact| < (band − 0.5)·h that are not active.
    missing: usize,
    /// Voxels whose sign disagrees with the exact one (|exact| > h) on a lattice over the box.
    wrong_sign: usize,
}

fn accuracy(
    ls: &LevelSet,
    f: impl Fn(DVec3) -> f64,
    near_crease: impl Fn(DVec3) -> bool,
) -> Accuracy {
    let h = ls.voxel_size();
    let mut acc = Accuracy::default();
    let (mut s2, mut n) = (0.0, 0usize);
    for (ijk, v) in ls.surface().active_voxels() {
        let p = world(ijk, h);
        let e = (v as f64 - f(p)).abs() / h;
        acc.max_all = acc.max_all.max(e);
        if !near_crease(p) {
            acc.max_far = acc.max_far.max(e);
            s2 += e * e;
            n += 1;
        }
    }
    acc.rms_far = (s2 / n.max(1) as f64).sqrt();
    // Completeness and signs over the whole box, tiles included.
    let (lo, hi) = (
        IVec3::splat((-1.5 / h) as i32),
        IVec3::splat((2.0 / h) as i32),
    );
    let mut a = Accessor::new(ls.surface());
    for x in lo.x..=hi.x {
        for y in lo.y..=hi.y {
            for z in lo.z..=hi.z {
                let ijk = IVec3::new(x, y, z);
                let e = f(world(ijk, h));
                if e.abs() < (BAND - 0.5) * h && !a.is_active(ijk) {
                    acc.missing += 1;
                }
                if (x + y + z) % 3 == 0 && e.abs() > h && (a.get(ijk) < 0.0) != (e < 0.0) {
                    acc.wrong_sign += 1;
                }
            }
        }
    }
    acc
}

const A: Ball = Ball {
    c: DVec3::new(0.0, 0.0, 0.0),
    r: 1.0,
};
const B: Ball = Ball {
    c: DVec3::new(0.8, 0.13, -0.07),
    r: 0.75,
};
const H: f64 = 1.0 / 24.0;

#[test]
fn csg_of_two_balls_matches_the_exact_distance_and_volume() {
    let la = sphere(A, H);
    let lb = sphere(B, H);
    // The inputs themselves, against their spheres.
    let in_a = accuracy(&la, |p| A.sd(p), |_| false);
    let in_b = accuracy(&lb, |p| B.sd(p), |_| false);
    eprintln!("inputs: A {in_a:?}\n        B {in_b:?}");
    let lens = lens_volume(A, B);
    for op in [CsgOp::Union, CsgOp::Intersection, CsgOp::Difference] {
        let out = csg(op, &la, &lb).unwrap();
        assert_valid_band(&out);
        let margin = 2.0 * BAND * H;
        let acc = accuracy(
            &out,
            |p| exact(op, A, B, p),
            |p| crease_distance(A, B, p) < margin,
        );
        let expected = match op {
            CsgOp::Union => ball_volume(A) + ball_volume(B) - lens,
            CsgOp::Intersection => lens,
            CsgOp::Difference => ball_volume(A) - lens,
        };
        let v = volume(&out);
        let rel = (v - expected) / expected;
        eprintln!(
            "{op:?}: {acc:?}, volume {v:.5} vs {expected:.5} ({:+.3} %)",
            100.0 * rel
        );
        assert!(acc.max_far <= 0.1, "{op:?}: {acc:?}");
        // At the crease the marched distance around a sharp edge is first order.
        assert!(acc.max_all <= 0.75, "{op:?}: {acc:?}");
        assert_eq!(acc.missing, 0, "{op:?}: {acc:?}");
        assert_eq!(acc.wrong_sign, 0, "{op:?}: {acc:?}");
        assert!(rel.abs() < 0.01, "{op:?}: volume {v} vs {expected}");
    }
}

#[test]
fn csg_checks_the_lattice_and_follows_whole_voxel_translations() {
    let h = 1.0 / 16.0;
    let la = sphere(A, h);
    let lb = sphere(B, h);
    // B sampled at the origin and placed 5, -3, 2 voxels away equals B sampled there.
    let d = IVec3::new(5, -3, 2);
    let moved = Ball {
        c: B.c + d.as_dvec3() * h,
        r: B.r,
    };
    let lb_moved = sphere(moved, h);
    let origin = d.as_dvec3() * h;
    let tb = Transform::new(h, origin);
    let lb_placed = lb.clone().with_transform(tb).unwrap();
    let placed = csg(CsgOp::Union, &la, &lb_placed).unwrap();
    assert_eq!(placed.transform(), la.transform());
    let direct = csg(CsgOp::Union, &la, &lb_moved).unwrap();
    assert_valid_band(&placed);
    let mut acc = Accessor::new(direct.surface());
    let mut worst = 0.0f64;
    for (ijk, v) in placed.surface().active_voxels() {
        worst = worst.max(((v - acc.get(ijk)) as f64 / h).abs());
    }
    assert!(worst < 1e-3, "placed vs sampled in place: {worst} voxel");
    assert_eq!(
        placed.surface().active_voxel_count(),
        direct.surface().active_voxel_count()
    );
    // Off the lattice, or another voxel size: refused with a clear error.
    let half = Transform::new(h, DVec3::new(0.5 * h, 0.0, 0.0));
    let err = csg(CsgOp::Union, &la, &lb.clone().with_transform(half).unwrap()).unwrap_err();
    assert!(matches!(err, OpsError::Misaligned { .. }), "{err}");
    assert!(err.to_string().contains("not on the same lattice"), "{err}");
    let coarse = sphere(B, 1.5 * h);
    let err = csg(CsgOp::Union, &la, &coarse).unwrap_err();
    assert!(matches!(err, OpsError::VoxelSize { .. }), "{err}");
    assert_eq!(
        lattice_offset(&Transform::new(h, DVec3::ZERO), &tb).unwrap(),
        -d
    );
}

// ----- contact ------------------------------------------------------------------------------

const CA: Ball = Ball {
    c: DVec3::new(-0.8, 0.0, 0.0),
    r: 1.0,
};
const CB: Ball = Ball {
    c: DVec3::new(0.75, 0.04, 0.0),
    r: 0.8,
};
const W: f64 = 0.5;
const ALPHA: f64 = 0.5;

/// Distance from `p` to the lens CA ∩ CB (a convex set): the nearest point of one ball if it
/// lies in the other, else the rim of the crease.
fn lens_distance(p: DVec3) -> f64 {
    let (da, db) = (CA.sd(p), CB.sd(p));
    if da <= 0.0 && db <= 0.0 {
        return 0.0;
    }
    let project = |s: Ball| s.c + s.r * (p - s.c) / (p - s.c).length();
    if db > 0.0 && CA.sd(project(CB)) <= 1e-12 {
        return db;
    }
    if da > 0.0 && CB.sd(project(CA)) <= 1e-12 {
        return da;
    }
    crease_distance(CA, CB, p)
}

/// Trilinear interpolation of a grid at world point `p`.
fn trilinear(acc: &mut Accessor<'_, f32>, p: DVec3, h: f64) -> f64 {
    let x = p / h;
    let i = x.floor();
    let f = x - i;
    let i = i.as_ivec3();
    let mut v = 0.0;
    for c in 0..8 {
        let o = IVec3::new(c >> 2 & 1, c >> 1 & 1, c & 1);
        let wgt = (if o.x == 1 { f.x } else { 1.0 - f.x })
            * (if o.y == 1 { f.y } else { 1.0 - f.y })
            * (if o.z == 1 { f.z } else { 1.0 - f.z });
        v += wgt * acc.get(i + o) as f64;
    }
    v
}

/// Radius (from `c` along `n`) where the grid's zero crossing is, searched outward from
/// `r0 − 4h` to `r0 + 8h`.
fn ray_crossing(acc: &mut Accessor<'_, f32>, c: DVec3, n: DVec3, r0: f64, h: f64) -> Option<f64> {
    let step = 0.05 * h;
    let mut t = r0 - 4.0 * h;
    let mut prev = trilinear(acc, c + t * n, h);
    while t < r0 + 8.0 * h {
        let v = trilinear(acc, c + (t + step) * n, h);
        if prev < 0.0 && v >= 0.0 {
            return Some(t + step * prev / (prev - v));
        }
        prev = v;
        t += step;
    }
    None
}

/// Zero crossing of the field along the x line through voxel row (j, k), from − to +,
/// between world x `x0` and `x1`.
fn row_crossing(
    acc: &mut Accessor<'_, f32>,
    j: i32,
    k: i32,
    x0: f64,
    x1: f64,
    h: f64,
) -> Option<f64> {
    let (i0, i1) = ((x0 / h).floor() as i32, (x1 / h).ceil() as i32);
    for i in i0..i1 {
        let (a, b) = (
            acc.get(IVec3::new(i, j, k)),
            acc.get(IVec3::new(i + 1, j, k)),
        );
        if a < 0.0 && b >= 0.0 {
            return Some((i as f64 + (a / (a - b)) as f64) * h);
        }
    }
    None
}

/// Bisection for the root of an increasing function on [lo, hi].
fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    for _ in 0..100 {
        let m = 0.5 * (lo + hi);
        if f(m) < 0.0 {
            lo = m;
        } else {
            hi = m;
        }
    }
    0.5 * (lo + hi)
}

fn pressed(opts: &ContactOptions, h: f64) -> (LevelSet, LevelSet, Contact) {
    let la = sphere(CA, h);
    let lb = sphere(CB, h);
    let c = contact(&la, &lb, opts).unwrap();
    (la, lb, c)
}

/// Deepest voxel inside both deformed objects, in voxels (≤ 0: none), over a box holding
/// the contact and the bulges.
fn double_inside_depth(c: &Contact, h: f64) -> f64 {
    let (lo, hi) = (
        (DVec3::new(-0.3, -1.0, -1.0) / h).floor().as_ivec3(),
        (DVec3::new(0.7, 1.0, 1.0) / h).ceil().as_ivec3(),
    );
    let (mut a, mut b) = (Accessor::new(c.a.surface()), Accessor::new(c.b.surface()));
    let mut depth = f64::NEG_INFINITY;
    for x in lo.x..=hi.x {
        for y in lo.y..=hi.y {
            for z in lo.z..=hi.z {
                let ijk = IVec3::new(x, y, z);
                let both = -(a.get(ijk).max(b.get(ijk)) as f64) / h;
                depth = depth.max(both);
            }
        }
    }
    depth
}

#[test]
fn contact_shares_the_equidistant_surface_and_bulges_within_the_width() {
    let h = H;
    let opts = ContactOptions {
        width: Some(W),
        alpha: ALPHA,
        ..Default::default()
    };
    let (la, lb, c) = pressed(&opts, h);
    let rep = c.report;
    eprintln!("{rep:?}");
    for ls in [&c.a, &c.b, &c.union] {
        assert_valid_band(ls);
    }
    let overlap = CA.r + CB.r - (CB.c - CA.c).length();
    assert!(
        (rep.depth_a - overlap).abs() < 0.5 * h,
        "depth {} vs {overlap}",
        rep.depth_a
    );
    assert!(
        (rep.depth_b - overlap).abs() < 0.5 * h,
        "depth {} vs {overlap}",
        rep.depth_b
    );
    assert!((rep.amplitude_a - ALPHA * rep.depth_a).abs() < 1e-9);

    // No voxel inside both.
    let depth = double_inside_depth(&c, h);
    eprintln!("deepest voxel inside both: {depth:.3} voxel");
    assert!(depth < 0.5, "{depth}");

    // The contact surface: {|p − a| − |p − b| = Ra − Rb} in the lens, for A and for B.
    let (u, x0, rho) = crease(CA, CB);
    let (mut aa, mut ab) = (Accessor::new(c.a.surface()), Accessor::new(c.b.surface()));
    let mut worst = 0.0f64;
    let mut rows = 0;
    let reach = ((rho - 3.0 * h) / h) as i32;
    for j in -reach..=reach {
        for k in -reach..=reach {
            let (y, z) = (j as f64 * h, k as f64 * h);
            let axis_point = CA.c + x0 * u;
            if (DVec3::new(axis_point.x, y, z) - axis_point).length() > rho - 3.0 * h {
                continue;
            }
            let g = |x: f64| {
                let p = DVec3::new(x, y, z);
                (p - CA.c).length() - (p - CB.c).length() - (CA.r - CB.r)
            };
            let expect = bisect(g, CA.c.x, CB.c.x);
            let got_a = row_crossing(&mut aa, j, k, -0.4, 0.6, h).expect("A crosses");
            // B's field crosses from + (A's side) to −.
            worst = worst.max((got_a - expect).abs() / h);
            let (bi0, bi1) = ((-0.4 / h) as i32, (0.6 / h) as i32);
            let mut got_b = None;
            for i in bi0..bi1 {
                let (p, q) = (ab.get(IVec3::new(i, j, k)), ab.get(IVec3::new(i + 1, j, k)));
                if p >= 0.0 && q < 0.0 {
                    got_b = Some((i as f64 + (p / (p - q)) as f64) * h);
                    break;
                }
            }
            worst = worst.max((got_b.expect("B crosses") - expect).abs() / h);
            rows += 1;
        }
    }
    eprintln!("contact surface: {rows} rows, worst offset {worst:.3} voxel");
    assert!(rows > 100);
    assert!(worst < 0.5, "{worst}");

    // The bulge: A's surface along rays from its centre, against h(r) at the displaced point.
    let (mut a0, mut a1) = (Accessor::new(la.surface()), Accessor::new(c.a.surface()));
    let v = u.cross(DVec3::Z).normalize();
    let wv = u.cross(v);
    let theta_c = (x0 / CA.r).acos();
    let (mut worst_bulge, mut max_disp, mut max_pred, mut beyond_worst, mut checked, mut beyond) =
        (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0, 0);
    for ai in 0..12 {
        let az = ai as f64 * PI / 6.0;
        for ti in 0..40 {
            let theta = theta_c + (2.0 + 1.5 * ti as f64).to_radians();
            let n = u * theta.cos() + (v * az.cos() + wv * az.sin()) * theta.sin();
            let r_surface = lens_distance(CA.c + CA.r * n);
            let k = (6.0 * rep.amplitude_a / W).min(1.0);
            let pred = bisect(
                |t| t - bulge(lens_distance(CA.c + (CA.r + t) * n), W, k, rep.amplitude_a),
                0.0,
                2.0 * rep.amplitude_a + h,
            );
            let p = CA.c + (CA.r + pred) * n;
            let got = ray_crossing(&mut a1, CA.c, n, CA.r, h).expect("A' crosses") - CA.r;
            let orig = ray_crossing(&mut a0, CA.c, n, CA.r, h).expect("A crosses") - CA.r;
            if r_surface > W + (BAND + 2.0) * h {
                beyond_worst = beyond_worst.max((got - orig).abs() / h);
                beyond += 1;
            } else if CB.sd(p) > rep.amplitude_b + 2.0 * h {
                // Where B's own bulge (at most M_b beyond B) cannot reach the displaced point.
                worst_bulge = worst_bulge.max((got - orig - pred).abs() / h);
                max_disp = max_disp.max(got - orig);
                max_pred = max_pred.max(pred);
                checked += 1;
            }
        }
    }
    eprintln!(
        "bulge: {checked} rays, worst {worst_bulge:.3} voxel, max displacement {max_disp:.4} \
         (predicted {max_pred:.4}, M = {:.4}); beyond w: {beyond} rays, worst {beyond_worst:.2e} voxel",
        rep.amplitude_a
    );
    assert!(checked > 100 && beyond > 100);
    assert!(worst_bulge < 0.5, "{worst_bulge}");
    assert!(beyond_worst < 1e-3, "{beyond_worst}");
    assert!(max_disp > 0.8 * rep.amplitude_a, "{max_disp}");
    assert!(
        (max_disp - max_pred).abs() < 0.5 * h,
        "{max_disp} vs {max_pred}"
    );
    // Beyond w (and the band around it), A' is A bit for bit.
    let mut orig = Accessor::new(la.surface());
    for (ijk, v) in c.a.surface().active_voxels() {
        if lens_distance(world(ijk, h)) > W + (BAND + 2.0) * h {
            assert_eq!(v, orig.get(ijk), "{ijk}");
        }
    }
    // The union holds both, part 1 for A and 2 for B.
    let mut parts = [0usize; 3];
    for (ijk, p) in c.union.part().active_voxels() {
        parts[p as usize] += 1;
        let pa = CA.sd(world(ijk, h));
        let pb = CB.sd(world(ijk, h));
        if lens_distance(world(ijk, h)) > W + (BAND + 2.0) * h {
            assert_eq!(p, if pa < pb { 1 } else { 2 }, "{ijk}");
        }
    }
    assert!(parts[0] == 0 && parts[1] > 0 && parts[2] > 0, "{parts:?}");
    let _ = lb;
}

#[test]
fn rigid_contact_conforms_to_the_other_surface() {
    let h = H;
    let opts = ContactOptions {
        width: Some(W),
        alpha: ALPHA,
        rigid: true,
        ..Default::default()
    };
    let (_, lb, c) = pressed(&opts, h);
    eprintln!("{:?}", c.report);
    assert_valid_band(&c.a);
    // B untouched.
    assert_eq!(
        c.b.surface().active_voxel_count(),
        lb.surface().active_voxel_count()
    );
    let mut b0 = Accessor::new(lb.surface());
    for (ijk, v) in c.b.surface().active_voxels() {
        assert_eq!(v, b0.get(ijk));
    }
    let depth = double_inside_depth(&c, h);
    eprintln!("rigid: deepest voxel inside both: {depth:.3} voxel");
    assert!(depth < 0.5, "{depth}");
    // A ends on B's sphere.
    let (_, _, rho) = crease(CA, CB);
    let mut aa = Accessor::new(c.a.surface());
    let (mut worst, mut rows) = (0.0f64, 0);
    let reach = ((rho - 3.0 * h) / h) as i32;
    for j in -reach..=reach {
        for k in -reach..=reach {
            let (y, z) = (j as f64 * h, k as f64 * h);
            let s = CB.r * CB.r - (y - CB.c.y).powi(2) - z * z;
            if (y * y + z * z).sqrt() > rho - 3.0 * h || s <= 0.0 {
                continue;
            }
            let expect = CB.c.x - s.sqrt();
            let got = row_crossing(&mut aa, j, k, -0.4, 0.6, h).expect("A crosses");
            worst = worst.max((got - expect).abs() / h);
            rows += 1;
        }
    }
    eprintln!("rigid contact surface: {rows} rows, worst offset {worst:.3} voxel");
    assert!(rows > 100 && worst < 0.5, "{worst}");
}

#[test]
fn preserve_volume_keeps_the_volume_within_one_percent() {
    let h = H;
    for rigid in [false, true] {
        let opts = ContactOptions {
            width: Some(W),
            rigid,
            preserve_volume: true,
            ..Default::default()
        };
        let (la, lb, c) = pressed(&opts, h);
        let rep = c.report;
        let (va, va1) = (volume(&la), volume(&c.a));
        let rel = (va1 - va) / va;
        eprintln!(
            "rigid {rigid}: {rep:?}\n  A volume {va:.5} -> {va1:.5} ({:+.3} %)",
            100.0 * rel
        );
        assert!(rel.abs() < 0.01, "{rel}");
        assert!((rep.volume_a_before - va).abs() < 1e-12);
        if !rigid {
            let (vb, vb1) = (volume(&lb), volume(&c.b));
            let relb = (vb1 - vb) / vb;
            eprintln!("  B volume {vb:.5} -> {vb1:.5} ({:+.3} %)", 100.0 * relb);
            assert!(relb.abs() < 0.01, "{relb}");
        }
        assert!(double_inside_depth(&c, h) < 0.5);
        // Without the bulge the volume drops by about the part of the lens A gives up.
        let flat = contact(
            &la,
            &lb,
            &ContactOptions {
                width: Some(W),
                alpha: 0.0,
                rigid,
                ..Default::default()
            },
        )
        .unwrap();
        let lost = va - volume(&flat.a);
        let lens = lens_volume(CA, CB);
        eprintln!("  without bulge A loses {lost:.5} (lens {lens:.5})");
        // Symmetric: about A's share of the lens; rigid: all of it.
        let share = if rigid { lens } else { 0.5 * lens };
        assert!((lost - share).abs() < 0.25 * share, "{lost} vs {share}");
    }
}

#[test]
fn bulge_profile_meets_its_conditions() {
    let (w, k, m) = (0.8, 1.0, 0.15);
    let d = 1e-6;
    assert_eq!(bulge(0.0, w, k, m), 0.0);
    assert!(((bulge(d, w, k, m) - bulge(0.0, w, k, m)) / d - k).abs() < 1e-4);
    assert!((bulge(0.5 * w, w, k, m) - m).abs() < 1e-12);
    let slope = |r: f64| (bulge(r + d, w, k, m) - bulge(r - d, w, k, m)) / (2.0 * d);
    assert!(slope(0.5 * w).abs() < 1e-4);
    assert!(bulge(w - d, w, k, m).abs() < 1e-9 && bulge(w, w, k, m) == 0.0);
    assert_eq!(bulge(2.0 * w, w, k, m), 0.0);
    // The printed FCG-22 cube would break h(w/2) = M; the profile is continuous there.
    assert!((bulge(0.5 * w - d, w, k, m) - bulge(0.5 * w + d, w, k, m)).abs() < 1e-5);
}

/// Whether two grids have the same leaves (file order), masks, values and tiles, bit for bit.
fn same_grid(a: &whorl::grid::Grid<f32>, b: &whorl::grid::Grid<f32>) -> bool {
    a.leaf_count() == b.leaf_count()
        && a.leaves().zip(b.leaves()).all(|(x, y)| {
            x.origin() == y.origin()
                && x.value_mask() == y.value_mask()
                && x.values()
                    .iter()
                    .zip(y.values())
                    .all(|(p, q)| p.to_bits() == q.to_bits())
        })
        && TileLevel::ALL
            .into_iter()
            .all(|l| a.tiles(l).collect::<Vec<_>>() == b.tiles(l).collect::<Vec<_>>())
}

#[test]
fn contact_is_the_same_for_any_thread_count_and_a_no_op_apart() {
    let h = 1.0 / 16.0;
    let la = sphere(CA, h);
    let lb = sphere(CB, h);
    let opts = ContactOptions {
        width: Some(W),
        preserve_volume: true,
        ..Default::default()
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| contact(&la, &lb, &opts).unwrap())
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one.report, two.report);
    for (x, y) in [(&one.a, &two.a), (&one.b, &two.b), (&one.union, &two.union)] {
        assert!(same_grid(x.surface(), y.surface()));
    }
    // Apart: nothing changes.
    let far = Ball {
        c: DVec3::new(1.5, 0.0, 0.0),
        r: 0.4,
    };
    let lf = sphere(far, h);
    let c = contact(&la, &lf, &ContactOptions::default()).unwrap();
    assert_eq!(c.report.interpenetration_voxels, 0);
    assert!(same_grid(c.a.surface(), la.surface()));
    assert!(same_grid(c.b.surface(), lf.surface()));
    let u = csg(CsgOp::Union, &la, &lf).unwrap();
    assert!(same_grid(c.union.surface(), u.surface()));
    assert!(
        c.union
            .part()
            .active_voxels()
            .all(|(_, p)| p == 1 || p == 2)
    );
}

#[test]
fn rebuild_marches_the_band_to_a_new_width_against_the_exact_distance() {
    let h = 1.0 / 16.0;
    let ball = Ball {
        c: DVec3::new(0.1, -0.05, 0.02),
        r: 0.7,
    };
    let ls = sphere(ball, h);
    for band in [1.5, 2.0, 5.0, 9.5] {
        let r = whorl::ops::rebuild(&ls, band).unwrap();
        assert_eq!(r.band(), band);
        assert_eq!(r.transform(), ls.transform());
        assert_valid_band(&r);
        r.check().unwrap();
        // Every voxel within the new band (short of a tenth of a voxel) is active, and the
        // values are the ball's distance.
        let mut acc = Accessor::new(r.surface());
        let n = ((ball.r + band * h) / h).ceil() as i32 + 2;
        let c = (ball.c / h).round().as_ivec3();
        let (mut worst, mut sq, mut count) = (0.0f64, 0.0f64, 0usize);
        for x in -n..=n {
            for y in -n..=n {
                for z in -n..=n {
                    let ijk = c + IVec3::new(x, y, z);
                    let exact = (ijk.as_dvec3() * h - ball.c).length() - ball.r;
                    let (v, active) = (acc.get(ijk) as f64, acc.is_active(ijk));
                    if exact.abs() < (band - 0.1) * h {
                        assert!(active, "band {band}: voxel {ijk} at {exact} not active");
                    }
                    if active {
                        let e = ((v - exact) / h).abs();
                        worst = worst.max(e);
                        sq += e * e;
                        count += 1;
                    } else {
                        assert_eq!(v.signum(), exact.signum(), "band {band}: sign at {ijk}");
                    }
                }
            }
        }
        let rms = (sq / count as f64).sqrt();
        assert!(
            worst < 0.2 && rms < 0.05,
            "band {band}: max {worst}, rms {rms} voxel"
        );
        // The attributes are extended from the interface: the ball's one part everywhere.
        let part = ls.part().active_voxels().next().unwrap().1;
        assert!(r.part().active_voxels().all(|(_, p)| p == part));
    }
    let too_wide = whorl::ops::rebuild(&ls, whorl::ops::MAX_REBUILD_BAND + 1.0).unwrap_err();
    assert!(matches!(too_wide, OpsError::BadOption(_)), "{too_wide}");
    assert!(whorl::ops::rebuild(&ls, f64::NAN).is_err());
    assert!(whorl::ops::rebuild(&ls, 0.0).is_err());
}
