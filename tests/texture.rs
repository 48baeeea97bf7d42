//! Acceptance tests of the texture nodes. Expected values come from the definitions
//! written out here (the blend weight bound, the bend and twist maps, the stripe and checker
//! rules, the sRGB decoding formula), not from the code under test.
//!
//! * a blend of two primitives textured red and blue changes colour continuously across the
//!   blend region: on the sampled level set, the colour step between neighbouring surface
//!   voxels is bounded by |Δc|·h·L/f_min (the weight w = f₂/(f₁ + f₂) has |∇w| ≤ L/(f₁ + f₂));
//!   a union of the same pair jumps by the whole colour difference (so the measure can fail);
//! * a union takes the dominant child's colour, exactly, on each side;
//! * colours follow bend and twist: a checker texture on a bent and on a twisted segment,
//!   looked up at surface points computed from the analytic bend / twist maps, has the cell
//!   given by the arc-length parameter and the angle around the line; the same on the sampled
//!   level set; field- and gradient-interpolated alike;
//! * texture nodes leave the field, the gradient, the interval bounds and the program
//!   unchanged bit for bit;
//! * a scene with PNG and EXR image textures by relative path loads and samples the texels; a
//!   missing or broken image is one clear error naming the scene file and the image.

use std::f64::consts::{PI, TAU};
use std::path::Path;

use glam::{DVec3, IVec3, Vec3A};
use whorl::blobtree::Scene;
use whorl::blobtree::{Aabb, Model, Node, Skeleton, Support, Texture, Vector, shell_textures};
use whorl::level_set::LevelSet;
use whorl::{BuildOptions, ModelSpec};

const RED: [f64; 3] = [1.0, 0.0, 0.0];
const BLUE: [f64; 3] = [0.0, 0.0, 1.0];
const A: [f64; 3] = [0.9, 0.8, 0.1];
const B: [f64; 3] = [0.1, 0.2, 0.7];

fn level_set(tree: &Node, res: u32) -> LevelSet {
    let spec = ModelSpec::node("test", tree.clone());
    whorl::build(&spec, &BuildOptions::at_resolution(res).band(3.0))
        .unwrap()
        .into_level_set()
}

fn v3(p: DVec3) -> Vec3A {
    Vec3A::new(p.x as f32, p.y as f32, p.z as f32)
}

fn max_diff(a: [f32; 3], b: [f32; 3]) -> f32 {
    (0..3).map(|i| (a[i] - b[i]).abs()).fold(0.0, f32::max)
}

/// The Wyvill fall-off g(u) = 1 − 4/9 u⁶ + 17/9 u⁴ − 22/9 u² (u = d/R): its value and the
/// largest |dg/du| on [0, 1], by dense sampling.
fn wyvill(u: f64) -> f64 {
    let u2 = u * u;
    1.0 - 4.0 / 9.0 * u2 * u2 * u2 + 17.0 / 9.0 * u2 * u2 - 22.0 / 9.0 * u2
}
fn wyvill_max_slope() -> f64 {
    (0..=100_000)
        .map(|i| {
            let u = i as f64 / 100_000.0;
            (-24.0 / 9.0 * u.powi(5) + 68.0 / 9.0 * u.powi(3) - 44.0 / 9.0 * u).abs()
        })
        .fold(0.0, f64::max)
        * 1.001
}
/// R for a visible radius r: g(r/R) = 1/2.
fn influence_radius(r: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..80 {
        let m = 0.5 * (lo + hi);
        if wyvill(m) > 0.5 { lo = m } else { hi = m }
    }
    r / (0.5 * (lo + hi))
}

fn pair(red: Node, blue: Node, union: bool) -> Node {
    let kids = vec![
        red.texture_f(Texture::solid(RED)),
        blue.texture_f(Texture::solid(BLUE)),
    ];
    if union {
        Node::union(kids)
    } else {
        Node::blend(kids)
    }
}

/// The largest colour step between axis neighbours that are both within one voxel of the
/// surface.
fn largest_surface_step(ls: &LevelSet) -> (f32, usize) {
    let h = ls.voxel_size() as f32;
    let mut surface = ls.surface().accessor();
    let mut color = ls.color().accessor();
    let (mut worst, mut pairs) = (0.0f32, 0);
    for (ijk, phi) in ls.surface().active_voxels() {
        if phi.abs() >= h {
            continue;
        }
        for d in [IVec3::X, IVec3::Y, IVec3::Z] {
            let n = ijk + d;
            if surface.is_active(n) && surface.get(n).abs() < h {
                worst = worst.max(max_diff(color.get(ijk), color.get(n)));
                pairs += 1;
            }
        }
    }
    (worst, pairs)
}

#[test]
fn a_textured_blend_changes_colour_continuously() {
    let r = 0.5;
    let tree = pair(
        Node::point([-0.45, 0.0, 0.0], r),
        Node::point([0.45, 0.0, 0.0], r),
        false,
    );
    let model = Model::compile(&tree).unwrap();
    let ls = level_set(&tree, 96);
    let h = ls.voxel_size();
    // |∇f_i| ≤ L = max|g'|/R; within 1.5 h of the surface f₁ + f₂ ≥ 0.5 − 2L·1.5h.
    let l = wyvill_max_slope() / influence_radius(r);
    let f_min = 0.5 - 2.0 * l * 1.5 * h;
    assert!(f_min > 0.3);
    // w = f₂/(f₁+f₂): |∇w| ≤ L/(f₁+f₂); one voxel apart, a channel moves ≤ 1·h·L/f_min. The
    // colour off the surface is extended along the distance, which can take the value of a
    // neighbour up to one more voxel away: allow twice that.
    let bound = 2.0 * h * l / f_min;
    let (step, pairs) = largest_surface_step(&ls);
    assert!(pairs > 1000, "{pairs} surface pairs");
    assert!(
        (step as f64) <= bound,
        "blend: colour step {step} between neighbouring surface voxels, bound {bound} (h {h})"
    );
    // Both colours are reached, and the middle is a mixture.
    let mut acc = ls.color().accessor();
    let mut reds = 0;
    let mut blues = 0;
    for (ijk, phi) in ls.surface().active_voxels() {
        if phi.abs() < h as f32 {
            let c = acc.get(ijk);
            reds += (c[0] > 0.95) as usize;
            blues += (c[2] > 0.95) as usize;
        }
    }
    assert!(reds > 100 && blues > 100, "{reds} red, {blues} blue");
    let mid = model.sample(Vec3A::new(0.0, 0.0, 0.0)).color;
    assert!(
        (mid.x - 0.5).abs() < 1e-5 && (mid.z - 0.5).abs() < 1e-5,
        "{mid}"
    );

    // The same pair as a union jumps across the seam by the whole difference: the step
    // measure does see a discontinuity.
    let union = pair(
        Node::point([-0.45, 0.0, 0.0], r),
        Node::point([0.45, 0.0, 0.0], r),
        true,
    );
    let (ustep, _) = largest_surface_step(&level_set(&union, 96));
    assert!(
        ustep as f64 > 0.9 && ustep as f64 > 3.0 * bound,
        "union step {ustep}"
    );
}

#[test]
fn a_union_takes_the_dominant_childs_colour() {
    let r = 0.5;
    let tree = pair(
        Node::point([-0.45, 0.0, 0.0], r),
        Node::point([0.45, 0.0, 0.0], r).scale([1.0, 1.3, 1.3]),
        true,
    );
    let model = Model::compile(&tree).unwrap();
    // Point evaluation, clearly on each side of the seam.
    for x in [-0.9, -0.6, -0.3, -0.1] {
        for y in [0.0, 0.2, -0.35] {
            let p = Vec3A::new(x, y, 0.1);
            let s = model.sample(p);
            assert_eq!(s.color, Vec3A::new(1.0, 0.0, 0.0), "at {p}");
            let p = Vec3A::new(-x + 0.05, y, 0.1);
            assert_eq!(model.sample(p).color, Vec3A::new(0.0, 0.0, 1.0), "at {p}");
        }
    }
    // On the level set: surface voxels farther than 4 voxels from the seam plane region.
    let ls = level_set(&tree, 96);
    let h = ls.voxel_size();
    let mut acc = ls.color().accessor();
    let (mut nr, mut nb) = (0, 0);
    for (ijk, phi) in ls.surface().active_voxels() {
        if phi.abs() >= h as f32 {
            continue;
        }
        let p = ijk.as_dvec3() * h;
        // Which child dominates, from the analytic fields: the red point's distance, and the
        // blue one's scaled distance (the scale 1.3 in y and z).
        let red =
            wyvill(((p - DVec3::new(-0.45, 0.0, 0.0)).length() / influence_radius(r)).min(1.0));
        let q = DVec3::new(p.x - 0.45, p.y / 1.3, p.z / 1.3);
        let blue = wyvill((q.length() / influence_radius(r)).min(1.0));
        // Clearly dominant: the field gap is more than 4 voxels of the fields' slope.
        let gap = 4.0 * h * 2.0 * wyvill_max_slope() / influence_radius(r);
        let c = acc.get(ijk);
        if red > blue + gap {
            assert_eq!(c, [1.0, 0.0, 0.0], "voxel {ijk}");
            nr += 1;
        } else if blue > red + gap {
            assert_eq!(c, [0.0, 0.0, 1.0], "voxel {ijk}");
            nb += 1;
        }
    }
    assert!(nr > 500 && nb > 500, "{nr} red, {nb} blue voxels checked");
}

fn checker(nu: f64, nv: f64) -> Texture {
    Texture::Checker {
        u: nu.try_into().unwrap(),
        v: nv.try_into().unwrap(),
        a: A.try_into().unwrap(),
        b: B.try_into().unwrap(),
    }
}

/// The checker colour for (t, angle/2π), or None within `margin` (in cells) of a cell edge.
fn expected_cell(t: f64, a: f64, nu: f64, nv: f64, margin_u: f64, margin_v: f64) -> Option<Vec3A> {
    let (x, y) = (t * nu, a * nv);
    let near = |x: f64, m: f64| (x - x.round()).abs() < m;
    if near(x, margin_u) || near(y, margin_v) {
        return None;
    }
    let parity = (x.floor() as i64 + y.floor() as i64).rem_euclid(2);
    Some(v3(DVec3::from_array(if parity == 0 { A } else { B })))
}

/// Barr's bend about z over x ∈ [0, d] toward +y at rate k (the map Node::Bend documents).
fn bend_forward(p: DVec3, k: f64, d: f64) -> DVec3 {
    let xh = p.x.clamp(0.0, d);
    let th = k * xh;
    let rho = 1.0 / k - p.y;
    let e = p.x - xh;
    DVec3::new(
        rho * th.sin() + e * th.cos(),
        1.0 / k - rho * th.cos() + e * th.sin(),
        p.z,
    )
}

/// Twist about +y by k·y (right-hand rule).
fn twist_forward(p: DVec3, k: f64) -> DVec3 {
    let th = k * p.y;
    DVec3::new(
        p.x * th.cos() + p.z * th.sin(),
        p.y,
        -p.x * th.sin() + p.z * th.cos(),
    )
}

/// Checks the checker cells at surface points of a warped segment, by point evaluation and on
/// the sampled level set. `local(t, φ)` is the surface point of the straight segment (before
/// the warp) with parameter t and angle φ; `warp` the forward map; `length` the segment's.
#[allow(clippy::too_many_arguments)]
fn check_cells(
    name: &str,
    tree: &Node,
    local: impl Fn(f64, f64) -> DVec3,
    warp: impl Fn(DVec3) -> DVec3,
    length: f64,
    radius: f64,
    nu: f64,
    nv: f64,
) {
    let model = Model::compile(tree).unwrap();
    let ls = level_set(tree, 128);
    let h = ls.voxel_size();
    let mut acc = ls.color().accessor();
    let (mut points, mut voxels) = (0, 0);
    for i in 0..=200 {
        let t = i as f64 / 200.0;
        for j in 0..48 {
            let a = (j as f64 + 0.5) / 48.0;
            let p = warp(local(t, a * TAU));
            // Point evaluation: margins for f32 rounding only.
            if let Some(want) = expected_cell(t, a, nu, nv, 1e-3, 1e-3) {
                let got = model.sample(v3(p)).color;
                assert!(
                    (got - want).abs().max_element() < 1e-6,
                    "{name}: t {t} angle {a}: colour {got}, expected {want}"
                );
                points += 1;
            }
            // The nearest voxel is within h·√3/2 of p: keep 2 voxels from cell edges (in arc
            // length along, and around at the radius; the bend stretches the outside by at
            // most (ρ + r)/ρ, covered by the factor 2).
            let mu = 2.0 * h * nu / length;
            let mv = 2.0 * h * nv / (TAU * radius);
            if let Some(want) = expected_cell(t, a, nu, nv, mu, mv) {
                let ijk = (p / h).round().as_ivec3();
                // The colour between voxels is extended from the interface, interpolated
                // from evaluated voxels: allow a 5% mixture with the neighbouring cell.
                let c = acc.get(ijk);
                assert!(
                    max_diff(c, [want.x, want.y, want.z]) < 1e-5,
                    "{name}: voxel {ijk} at t {t} angle {a}: colour {c:?}, expected {want}"
                );
                voxels += 1;
            }
        }
    }
    assert!(
        points > 5000 && voxels > 500,
        "{name}: {points} points, {voxels} voxels"
    );
}

#[test]
fn colours_follow_the_bend() {
    let (len, r, deg) = (4.0, 0.35, 90.0);
    let k = f64::to_radians(deg) / len;
    let (nu, nv) = (8.0, 4.0);
    let seg = || Node::segment([0.0; 3], [len, 0.0, 0.0], r);
    // Angles around x are measured from +y toward +z (the texture module's frame).
    let local = |t: f64, phi: f64| DVec3::new(t * len, r * phi.cos(), r * phi.sin());
    let support = Support::Skeleton(Skeleton::Segment {
        a: Vector::try_from([0.0; 3]).unwrap(),
        b: Vector::try_from([len, 0.0, 0.0]).unwrap(),
    });
    let cases = [
        (
            "field-interpolated inside the bend",
            seg().texture_f(checker(nu, nv)).bend(deg, len),
        ),
        (
            "field-interpolated over the bend",
            seg().bend(deg, len).texture_f(checker(nu, nv)),
        ),
        (
            "gradient-interpolated inside the bend",
            seg().texture_g(checker(nu, nv), support).bend(deg, len),
        ),
    ];
    for (name, tree) in cases {
        check_cells(
            name,
            &tree,
            local,
            |p| bend_forward(p, k, len),
            len,
            r,
            nu,
            nv,
        );
    }
}

#[test]
fn colours_follow_the_twist() {
    let (r, rate) = (0.2, 60.0);
    let k = f64::to_radians(rate);
    let (a, b) = ([0.5, -1.0, 0.0], [0.5, 1.0, 0.0]);
    let (nu, nv) = (6.0, 4.0);
    // Along y the angle is measured from +x toward −z.
    let local = |t: f64, phi: f64| DVec3::new(0.5 + r * phi.cos(), -1.0 + 2.0 * t, -r * phi.sin());
    let seg = || Node::segment(a, b, r);
    let support = Support::Skeleton(Skeleton::Segment {
        a: Vector::try_from(a).unwrap(),
        b: Vector::try_from(b).unwrap(),
    });
    for (name, tree) in [
        (
            "field-interpolated",
            seg().twist(rate).texture_f(checker(nu, nv)),
        ),
        (
            "gradient-interpolated",
            seg().texture_g(checker(nu, nv), support).twist(rate),
        ),
    ] {
        check_cells(name, &tree, local, |p| twist_forward(p, k), 2.0, r, nu, nv);
    }
}

/// Random points in a box, from a fixed linear congruential sequence.
fn points(lo: DVec3, hi: DVec3, n: usize) -> Vec<Vec3A> {
    let mut s = 0x2545_f491_4f6c_dd1du64;
    let mut unit = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| v3(lo + (hi - lo) * DVec3::new(unit(), unit(), unit())))
        .collect()
}

#[test]
fn texture_nodes_leave_field_gradient_and_bounds_unchanged() {
    let t = shell_textures();
    let spiral = Support::helico_spiral(22.5, 1.3, 0.2);
    let build = |textured: bool| {
        let tex = |n: Node, tx: &Texture, g: bool| {
            if !textured {
                n
            } else if g {
                n.texture_g(tx.clone(), spiral.clone())
            } else {
                n.texture_f(tx.clone())
            }
        };
        Node::union(vec![
            tex(
                Node::blend(vec![
                    tex(Node::point([0.3, 0.1, 0.0], 0.4), &t.bumps, false),
                    Node::segment([0.0, 0.0, 0.0], [1.0, 0.5, 0.0], 0.2),
                    tex(
                        Node::cone([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 0.3, 0.1).twist(30.0),
                        &t.varix_spines,
                        false,
                    ),
                ]),
                &t.body,
                true,
            )
            .bend(40.0, 1.5),
            tex(
                Node::super_blend(
                    3.0,
                    vec![
                        Node::circle([0.0, -0.5, 0.0], [0.0, 1.0, 0.0], 0.6, 0.15),
                        Node::disc([0.5, -0.5, 0.0], [1.0, 0.0, 0.0], 0.3, 0.1).taper(0.5, 0.2),
                    ],
                ),
                &t.canal_spines,
                false,
            ),
        ])
    };
    let plain = Model::compile(&build(false)).unwrap();
    let textured = Model::compile(&build(true)).unwrap();
    assert_eq!(plain.program().instrs(), textured.program().instrs());
    let pts = points(DVec3::splat(-1.2), DVec3::splat(1.8), 4000);
    let mut any_colour_changed = false;
    for &p in &pts {
        let (a, b) = (plain.sample(p), textured.sample(p));
        assert_eq!(a.field.to_bits(), b.field.to_bits(), "field at {p}");
        for i in 0..3 {
            assert_eq!(
                a.gradient[i].to_bits(),
                b.gradient[i].to_bits(),
                "gradient at {p}"
            );
        }
        assert_eq!(a.part, b.part);
        any_colour_changed |= a.field > 0.0 && a.color != b.color;
    }
    assert!(any_colour_changed);
    for (i, &p) in pts.iter().enumerate().take(300) {
        let q = pts[(i + 1) % pts.len()];
        let bx = Aabb::new(p.min(q), p.max(q));
        let (ia, ib) = (plain.interval(&bx), textured.interval(&bx));
        assert_eq!(
            (ia.lo.to_bits(), ia.hi.to_bits()),
            (ib.lo.to_bits(), ib.hi.to_bits())
        );
    }
}

#[test]
fn gradient_and_field_interpolation_agree_on_a_lone_segment() {
    // The segment's gradient is radial: following it keeps t and the angle.
    let (len, r) = (2.0, 0.3);
    let seg = Node::segment([0.0; 3], [len, 0.0, 0.0], r);
    let support = Support::Skeleton(Skeleton::Segment {
        a: Vector::try_from([0.0; 3]).unwrap(),
        b: Vector::try_from([len, 0.0, 0.0]).unwrap(),
    });
    let f = Model::compile(&seg.clone().texture_f(checker(5.0, 3.0))).unwrap();
    let g = Model::compile(&seg.texture_g(checker(5.0, 3.0), support)).unwrap();
    let mut n = 0;
    for i in 1..100 {
        let t = i as f64 / 100.0;
        for j in 0..24 {
            let a = (j as f64 + 0.5) / 24.0;
            for d in [0.5 * r, r, 1.3 * r] {
                let p = DVec3::new(t * len, d * (a * TAU).cos(), d * (a * TAU).sin());
                if expected_cell(t, a, 5.0, 3.0, 1e-3, 1e-3).is_some() {
                    let (cf, cg) = (f.sample(v3(p)).color, g.sample(v3(p)).color);
                    assert_eq!(cf, cg, "at t {t} angle {a} distance {d}");
                    n += 1;
                }
            }
        }
    }
    assert!(n > 5000);
}

#[test]
fn gradient_interpolation_on_the_helico_spiral() {
    // Points on the spiral C(θ) = (R cos θ, R cot β, −R sin θ), R = R₀ρ^(θ/360): stripes of
    // u = θ/360 (one per quarter turn), bands of the angle around the generating curve.
    let (beta, rho, r0) = (22.5f64, 1.3f64, 0.2f64);
    let c = |th: f64| {
        let rr = r0 * rho.powf(th / 360.0);
        let t = th.to_radians();
        DVec3::new(rr * t.cos(), rr / beta.to_radians().tan(), -rr * t.sin())
    };
    let mut kids = Vec::new();
    let mut th = 360.0;
    while th <= 720.0 {
        kids.push(Node::point(c(th).to_array(), 0.07 * rho.powf(th / 360.0)));
        th += 10.0;
    }
    let tree = Node::blend(kids).texture_g(
        Texture::Checker {
            u: 4.0.try_into().unwrap(),
            v: 4.0.try_into().unwrap(),
            a: A.try_into().unwrap(),
            b: B.try_into().unwrap(),
        },
        Support::helico_spiral(beta, rho, r0),
    );
    let model = Model::compile(&tree).unwrap();
    let mut n = 0;
    for i in 0..40 {
        let th = 400.0 + 280.0 * i as f64 / 40.0;
        let t = th.to_radians();
        let radial = DVec3::new(t.cos(), 0.0, -t.sin());
        for j in 0..16 {
            let a = (j as f64 + 0.5) / 16.0;
            // Near the curve, in the plane of the axis: the trace and the closest point agree
            // with θ and the angle up to the spiral's pitch; keep clear of the cell edges.
            let d = 0.02;
            let p = c(th) + (radial * (a * TAU).cos() + DVec3::Y * (a * TAU).sin()) * d;
            if let Some(want) = expected_cell(th / 360.0, a, 4.0, 4.0, 0.08, 0.08) {
                let got = model.sample(v3(p)).color;
                assert!(
                    (got - want).abs().max_element() < 1e-6,
                    "θ {th} angle {a}: {got} expected {want}"
                );
                n += 1;
            }
        }
    }
    assert!(n > 200, "{n}");
    let _ = PI;
}

fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn write_png(path: &Path, w: u32, h: u32, px: &[[u8; 3]]) {
    let f = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(f, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut wr = enc.write_header().unwrap();
    let data: Vec<u8> = px.iter().flatten().copied().collect();
    wr.write_image_data(&data).unwrap();
}

#[test]
fn scenes_reference_images_by_relative_path() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("tex")).unwrap();
    let (w, h) = (4u32, 2u32);
    let px: Vec<[u8; 3]> = (0..w * h)
        .map(|i| [(i * 30) as u8, (255 - i * 20) as u8, (i * 7 + 40) as u8])
        .collect();
    write_png(&dir.path().join("tex/img.png"), w, h, &px);
    let lin: Vec<[f32; 3]> = (0..w * h)
        .map(|i| [i as f32 * 0.1, 1.0 - i as f32 * 0.05, 0.25])
        .collect();
    exr::prelude::write_rgb_file(
        dir.path().join("tex/img.exr"),
        w as usize,
        h as usize,
        |x, y| {
            let c = lin[y * w as usize + x];
            (c[0], c[1], c[2])
        },
    )
    .unwrap();
    let scene_text = |image: &str| {
        format!(
            "Scene(root: TextureF(texture: Image(path: \"{image}\"), child: Primitive(skeleton: Segment(a: (0.0, 0.0, 0.0), b: (2.0, 0.0, 0.0)), radius: 0.3)))"
        )
    };
    for (image, expect) in [
        (
            "tex/img.png",
            px.iter()
                .map(|p| p.map(|c| srgb_to_linear(c as f64 / 255.0) as f32))
                .collect::<Vec<_>>(),
        ),
        ("tex/img.exr", lin.clone()),
    ] {
        let path = dir.path().join(format!("scene-{}.ron", &image[8..]));
        std::fs::write(&path, scene_text(image)).unwrap();
        let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let model = Model::compile(&scene.root).unwrap();
        // Texel (i, j) (j from the top row) is centred at u = (i+½)/w, v = (j+½)/h; v is the
        // angle around x from +y toward +z.
        for j in 0..h {
            for i in 0..w {
                let t = (i as f64 + 0.5) / w as f64;
                let a = (j as f64 + 0.5) / h as f64 * TAU;
                let p = DVec3::new(2.0 * t, 0.3 * a.cos(), 0.3 * a.sin());
                let got = model.sample(v3(p)).color;
                let want = expect[(j * w + i) as usize];
                assert!(
                    max_diff([got.x, got.y, got.z], want) < 2e-4,
                    "{image} texel ({i}, {j}): {got} expected {want:?}"
                );
            }
        }
        // The loaded scene renders through the sampler with those colours.
        let ls = level_set(&scene.root, 48);
        assert!(ls.color().active_voxels().count() > 0);
    }
    // A missing image, and a file that is not an image.
    let missing = dir.path().join("missing.ron");
    std::fs::write(&missing, scene_text("tex/nothing.png")).unwrap();
    let e = Scene::load(&missing).unwrap_err().to_string();
    assert!(
        e.contains("missing.ron") && e.contains("nothing.png") && e.contains("cannot read"),
        "{e}"
    );
    std::fs::write(dir.path().join("tex/bad.png"), b"not a png").unwrap();
    let bad = dir.path().join("bad.ron");
    std::fs::write(&bad, scene_text("tex/bad.png")).unwrap();
    let e = Scene::load(&bad).unwrap_err().to_string();
    assert!(
        e.contains("bad.ron") && e.contains("bad.png") && e.contains("PNG"),
        "{e}"
    );
    // A texture node built in Rust with an unloaded image is refused at compile.
    let unloaded = Node::point([0.0; 3], 1.0).texture_f(Texture::Image {
        path: "x.png".into(),
        data: None,
    });
    let e = Model::compile(&unloaded).unwrap_err().to_string();
    assert!(e.contains("x.png") && e.contains("not loaded"), "{e}");
}

#[test]
fn texture_scenes_round_trip() {
    let t = shell_textures();
    let root = Node::blend(vec![
        Node::point([0.0; 3], 0.5)
            .texture_f(t.bumps.clone())
            .with_uv([2.0, 1.0], [0.25, 0.0]),
        Node::segment([0.0; 3], [1.0, 0.0, 0.0], 0.2)
            .texture_g(t.body.clone(), Support::helico_spiral(22.5, 1.3, 0.2)),
        Node::segment([0.0; 3], [0.0, 1.0, 0.0], 0.2).texture_f(t.varix_spines.clone()),
        Node::segment([0.0; 3], [0.0, 0.0, 1.0], 0.2).texture_f(t.canal_spines.clone()),
    ]);
    let scene = Scene {
        name: "textures".into(),
        root,
    };
    let text = scene.to_ron();
    let back = Scene::from_str(&text, Path::new("t.ron")).unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(back, scene);
    // Bad texture parameters are refused with the rule.
    let e = Scene::from_str(
        "Scene(root: TextureF(texture: Stripes(count: 4.0, width: 1.5, a: (1.0, 1.0, 1.0), b: (0.0, 0.0, 0.0)), child: Primitive(skeleton: Point(center: (0.0, 0.0, 0.0)), radius: 1.0)))",
        Path::new("t.ron"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("width"), "{e}");
}

#[test]
fn the_shipped_texture_scenes_load() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("volumes");
    for name in ["textured-blend", "textured-whorl", "textured-image"] {
        let path = dir.join(format!("{name}.ron"));
        let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let model = Model::compile(&scene.root).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(model.primitive_count() > 0);
    }
    // The shipped image is small.
    let png = dir.join("textures/shell-bands.png");
    assert!(std::fs::metadata(&png).unwrap().len() <= 50_000);
}

#[test]
fn textured_colours_are_the_same_at_one_and_two_threads() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("volumes/textured-whorl.ron");
    let scene = Scene::load(&path).unwrap();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| level_set(&scene.root, 96))
    };
    let (a, b) = (run(1), run(2));
    let ca: Vec<_> = a.color().active_voxels().collect();
    let cb: Vec<_> = b.color().active_voxels().collect();
    assert!(ca.len() > 10_000);
    assert_eq!(ca.len(), cb.len());
    for ((ia, va), (ib, vb)) in ca.iter().zip(&cb) {
        assert_eq!(ia, ib);
        assert_eq!(va.map(f32::to_bits), vb.map(f32::to_bits), "colour at {ia}");
    }
}
