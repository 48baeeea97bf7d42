//! BlobTree fields against analytic values (docs/math.md §1–4).
//!
//! Every expected value here is computed in the test, in f64, from the formulas of docs/math.md
//! (fall-offs, distances to skeletons, operator rules, Barr's warps) or from hand-computed
//! geometry; the code under test only supplies the value being checked.

use glam::{DMat3, DVec3, Vec3A};
use whorl::blobtree::{Aabb, Falloff, Model, Node, Sample};

// ---------------------------------------------------------------------------------------------
// Independent formulas

/// The Wyvill fall-off (1 − u²)³, 0 for u ≥ 1.
fn g_wyvill(u: f64) -> f64 {
    if u >= 1.0 {
        0.0
    } else {
        let t = 1.0 - u * u;
        t * t * t
    }
}

/// Soft objects: 1 − (4/9)u⁶ + (17/9)u⁴ − (22/9)u², 0 for u ≥ 1.
fn g_soft(u: f64) -> f64 {
    if u >= 1.0 {
        0.0
    } else {
        let q = u * u;
        1.0 - 4.0 / 9.0 * q * q * q + 17.0 / 9.0 * q * q - 22.0 / 9.0 * q
    }
}

/// u where the Wyvill fall-off is 0.5: √(1 − 2^(−1/3)).
fn u_iso_wyvill() -> f64 {
    (1.0 - 2f64.powf(-1.0 / 3.0)).sqrt()
}

/// Radius of influence R of a Wyvill primitive of visible radius r.
fn big_r(r: f64) -> f64 {
    r / u_iso_wyvill()
}

/// Field of a Wyvill primitive of visible radius r at distance d from its skeleton.
fn wy(d: f64, r: f64) -> f64 {
    g_wyvill(d / big_r(r))
}

fn v(p: DVec3) -> Vec3A {
    Vec3A::from(p.as_vec3())
}

fn dv(p: Vec3A) -> DVec3 {
    DVec3::new(p.x as f64, p.y as f64, p.z as f64)
}

fn compile(n: &Node) -> Model {
    Model::compile(n).expect("compiles")
}

fn field(m: &Model, p: DVec3) -> f64 {
    m.field(v(p)) as f64
}

fn sample(m: &Model, p: DVec3) -> Sample {
    m.sample(v(p))
}

#[track_caller]
fn assert_close(got: f64, want: f64, tol: f64, what: &str) {
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got}, want {want} (|diff| {} > {tol})",
        (got - want).abs()
    );
}

#[track_caller]
fn assert_color(got: Vec3A, want: DVec3, tol: f64, what: &str) {
    let d = (dv(got) - want).abs().max_element();
    assert!(d <= tol, "{what}: colour {got}, want {want}");
}

/// A unit vector perpendicular to `n` (unit) and the third axis of the frame.
fn frame(n: DVec3) -> (DVec3, DVec3) {
    let t = if n.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let e1 = (t - n * t.dot(n)).normalize();
    (e1, n.cross(e1))
}

/// Unit directions spread over the sphere.
fn directions() -> Vec<DVec3> {
    vec![
        DVec3::X,
        -DVec3::Y,
        DVec3::Z,
        DVec3::new(1.0, 2.0, -2.0) / 3.0,
        DVec3::new(-0.6, 0.0, 0.8),
        DVec3::new(1.0, 1.0, 1.0).normalize(),
    ]
}

const TOL: f64 = 2e-5;

// ---------------------------------------------------------------------------------------------
// Fall-offs and primitives

/// A fall-off, its formula g(u) and its iso crossing u_iso.
type FalloffCase = (Falloff, fn(f64) -> f64, f64);

#[test]
fn point_field_is_the_falloff_of_the_distance_for_both_falloffs() {
    let c = DVec3::new(0.3, -0.2, 0.5);
    let r = 0.7;
    let cases: [FalloffCase; 2] = [
        (Falloff::Wyvill, g_wyvill, u_iso_wyvill()),
        (Falloff::Soft, g_soft, 0.5),
    ];
    for (falloff, g, u_iso) in cases {
        let rr = r / u_iso;
        let m = compile(&Node::point(c.to_array(), r).with_falloff(falloff));
        for dir in directions() {
            for d in [0.0, 0.1, 0.35, 0.6, 0.9 * rr, 0.99 * rr] {
                let p = c + dir * d;
                assert_close(field(&m, p), g(d / rr), TOL, &format!("{falloff:?} d={d}"));
            }
            // The surface lies at the visible radius.
            assert_close(
                field(&m, c + dir * r),
                0.5,
                1e-5,
                &format!("{falloff:?} surface"),
            );
            // Zero at and beyond R (at R within f32 rounding of the distance).
            assert!(field(&m, c + dir * rr).abs() < 1e-9, "{falloff:?} at R");
            assert_eq!(field(&m, c + dir * rr * 1.001), 0.0, "{falloff:?} beyond R");
            assert_eq!(field(&m, c + dir * rr * 3.0), 0.0, "{falloff:?} far");
        }
        // On the skeleton the field is 1.
        assert_close(field(&m, c), 1.0, 1e-6, "centre");
    }
    // The soft-object fall-off crosses 0.5 at exactly u = 1/2, so R = 2r.
    assert_close(g_soft(0.5), 0.5, 1e-15, "soft iso");
    assert_close(g_wyvill(u_iso_wyvill()), 0.5, 1e-15, "wyvill iso");
    assert_close(u_iso_wyvill(), 0.454202, 1e-6, "u_iso");
}

#[test]
fn strength_multiplies_the_field() {
    let c = DVec3::new(-0.4, 0.1, 0.0);
    for falloff in [Falloff::Wyvill, Falloff::Soft] {
        let plain = compile(&Node::point(c.to_array(), 0.5).with_falloff(falloff));
        let strong = compile(
            &Node::point(c.to_array(), 0.5)
                .with_falloff(falloff)
                .with_strength(1.7),
        );
        let g: fn(f64) -> f64 = if falloff == Falloff::Soft {
            g_soft
        } else {
            g_wyvill
        };
        let rr = if falloff == Falloff::Soft {
            1.0
        } else {
            big_r(0.5)
        };
        for d in [0.0, 0.2, 0.5, 0.8] {
            let p = c + DVec3::new(0.6, 0.0, 0.8) * d;
            assert_close(field(&strong, p), 1.7 * g(d / rr), TOL, "strength × g");
            assert_close(
                field(&strong, p),
                1.7 * field(&plain, p),
                TOL,
                "strength × plain",
            );
        }
        // Strength does not move the support: beyond R it is still 0.
        assert_eq!(field(&strong, c + DVec3::X * rr * 1.01), 0.0);
    }
}

#[test]
fn point_gradient_is_the_chain_rule_formula() {
    // docs/math.md §1.2: ∇f = −(6/R²)(1 − d²/R²)²(p − c) (Wyvill),
    // (2/R²)(−22/9 + (34/9)q − (12/9)q²)(p − c) (soft), times the strength.
    let c = DVec3::new(0.2, 0.3, -0.1);
    let (r, s) = (0.6, 1.3);
    for falloff in [Falloff::Wyvill, Falloff::Soft] {
        let m = compile(
            &Node::point(c.to_array(), r)
                .with_falloff(falloff)
                .with_strength(s),
        );
        let rr = if falloff == Falloff::Soft {
            2.0 * r
        } else {
            big_r(r)
        };
        for p in [
            DVec3::new(0.5, 0.1, 0.2),
            DVec3::new(0.0, 0.9, -0.3),
            DVec3::new(0.25, 0.3, -0.1),
        ] {
            let w = p - c;
            let q = w.length_squared() / (rr * rr);
            let want = if falloff == Falloff::Wyvill {
                w * (-6.0 / (rr * rr) * (1.0 - q) * (1.0 - q)) * s
            } else {
                w * (2.0 / (rr * rr) * (-22.0 / 9.0 + 34.0 / 9.0 * q - 12.0 / 9.0 * q * q)) * s
            };
            let got = dv(sample(&m, p).gradient);
            assert!(
                (got - want).length() < 1e-4 * (1.0 + want.length()),
                "{falloff:?} {p}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn segment_field_and_surface() {
    let a = DVec3::new(-1.0, 0.5, 0.0);
    let b = DVec3::new(2.0, 0.5, 0.0);
    let r = 0.4;
    let m = compile(&Node::segment(a.to_array(), b.to_array(), r));
    // Perpendicular to the middle: d is the offset.
    for (p, d) in [
        (DVec3::new(0.5, 0.8, 0.0), 0.3),
        (DVec3::new(1.9, 0.5, -0.5), 0.5),
        (DVec3::new(-0.9, 0.5 + 0.6, 0.8), 1.0),
        (DVec3::new(0.0, 0.5, 0.0), 0.0),
        // Beyond the ends: distance to the end point (the hemispherical caps).
        (DVec3::new(2.3, 0.9, 0.0), 0.5),
        (DVec3::new(-1.6, 0.5, 0.8), 1.0),
        (DVec3::new(-1.2, 0.5, 0.0), 0.2),
    ] {
        assert_close(field(&m, p), wy(d, r), TOL, &format!("segment at {p}"));
    }
    // The surface is the capsule of radius r.
    for p in [
        DVec3::new(0.7, 0.5 + r, 0.0),
        DVec3::new(-0.2, 0.5, -r),
        DVec3::new(0.4, 0.5 + r * 0.6, r * 0.8),
        b + DVec3::X * r,
        a + DVec3::new(-0.6, 0.0, 0.8) * r,
    ] {
        assert_close(field(&m, p), 0.5, 1e-5, &format!("capsule surface at {p}"));
    }
    assert_eq!(field(&m, b + DVec3::X * big_r(r) * 1.001), 0.0);
    assert_eq!(field(&m, DVec3::new(0.5, 0.5 + big_r(r) * 1.001, 0.0)), 0.0);
}

#[test]
fn segment_with_soft_falloff_has_its_surface_at_r() {
    let r = 0.3;
    let m =
        compile(&Node::segment([0.0, 0.0, 0.0], [0.0, 2.0, 0.0], r).with_falloff(Falloff::Soft));
    assert_close(
        field(&m, DVec3::new(r, 1.0, 0.0)),
        0.5,
        1e-6,
        "soft segment surface",
    );
    assert_close(
        field(&m, DVec3::new(0.0, 2.0 + r, 0.0)),
        0.5,
        1e-6,
        "soft cap",
    );
    assert_close(
        field(&m, DVec3::new(0.2, 1.0, 0.1)),
        g_soft(0.05f64.sqrt() / (2.0 * r)),
        TOL,
        "soft inside",
    );
    assert_eq!(field(&m, DVec3::new(2.0 * r * 1.001, 1.0, 0.0)), 0.0);
}

/// The round cone of radii r1 at a and r2 at b (docs/math.md §1.3 reading 1), checked through a
/// frame built in the test: caps, lateral surface, interior and exterior offsets.
fn check_round_cone(a: DVec3, b: DVec3, r1: f64, r2: f64) {
    let m = compile(&Node::tapered_segment(a.to_array(), b.to_array(), r1, r2));
    let h = (b - a).length();
    let e = (b - a) / h;
    let sb = (r1 - r2) / h;
    let sa = (1.0 - sb * sb).sqrt();
    let rmax = r1.max(r2);
    let rr = big_r(rmax);
    // The fall-off sees max(0, sd + r_max) with R = r_max / u_iso.
    let expect = |sd: f64| g_wyvill((sd + rmax).max(0.0) / rr);
    let (e1, e2) = frame(e);
    for k in 0..4 {
        let ang = k as f64 * 1.3;
        let radial = e1 * ang.cos() + e2 * ang.sin();
        let normal = radial * sa + e * sb;
        // Tangent points of the hull on both spheres; the lateral segment between them.
        let t1 = a + normal * r1;
        let t2 = b + normal * r2;
        for t in [0.0, 0.3, 0.5, 0.9, 1.0] {
            let s = t1 + (t2 - t1) * t;
            assert_close(field(&m, s), 0.5, 2e-5, &format!("lateral surface t={t}"));
            for sd in [-0.1, 0.1, 0.25] {
                assert_close(
                    field(&m, s + normal * sd),
                    expect(sd),
                    TOL,
                    &format!("lateral sd={sd}"),
                );
            }
        }
        // Caps: beyond each end along the axis, and obliquely over the cap.
        let cap1 = (-e * 0.8 + radial * 0.6).normalize();
        let cap2 = (e * 0.8 + radial * 0.6).normalize();
        assert_close(field(&m, a - e * r1), 0.5, 1e-5, "start cap");
        assert_close(field(&m, b + e * r2), 0.5, 1e-5, "end cap");
        // Which sphere is nearest: the start sphere where k = −sb·radial + sa·axial < 0 …
        if -sb * 0.6 + sa * -0.8 < 0.0 {
            assert_close(
                field(&m, a + cap1 * (r1 + 0.15)),
                expect(0.15),
                TOL,
                "oblique start cap",
            );
        }
        // … the end sphere where k > sa·h, i.e. −sb·radial + sa·axial > 0 from b.
        if -sb * 0.6 + sa * 0.8 > 0.0 {
            assert_close(
                field(&m, b + cap2 * (r2 + 0.2)),
                expect(0.2),
                TOL,
                "oblique end cap",
            );
        }
    }
    // Interior on the axis: sd = sb·y − r1 (distance to the lateral line, negative).
    for y in [0.25 * h, 0.5 * h, 0.75 * h] {
        let sd = sb * y - r1;
        assert_close(
            field(&m, a + e * y),
            expect(sd),
            TOL,
            &format!("axis y={y}"),
        );
    }
    // The visible radius is the larger one: nothing beyond R_max of the hull.
    assert_eq!(field(&m, a - e * (rr - rmax + r1) * 1.001), 0.0);
}

#[test]
fn tapered_segment_is_a_round_cone() {
    check_round_cone(DVec3::ZERO, DVec3::new(0.0, 4.0, 0.0), 1.0, 0.5);
    check_round_cone(DVec3::ZERO, DVec3::new(0.0, 4.0, 0.0), 0.5, 1.0);
    check_round_cone(
        DVec3::new(1.0, 2.0, 3.0),
        DVec3::new(1.0, 2.0, 3.0) + DVec3::new(2.0, -1.0, 2.0),
        0.3,
        0.1,
    );
    // Hand value: radii 1 and 0.5 over 4 on the y axis; on the axis at y = 2 the hull's lateral
    // line is 1 − 2·(1/8) = 0.75 away, so the fall-off sees 1 − 0.75 = 0.25.
    let m = compile(&Node::tapered_segment([0.0; 3], [0.0, 4.0, 0.0], 1.0, 0.5));
    assert_close(
        field(&m, DVec3::new(0.0, 2.0, 0.0)),
        g_wyvill(0.25 / big_r(1.0)),
        TOL,
        "hand value",
    );
    // Equal radii: a capsule.
    let cap = compile(&Node::tapered_segment([0.0; 3], [0.0, 2.0, 0.0], 0.4, 0.4));
    assert_close(
        field(&cap, DVec3::new(0.4, 1.0, 0.0)),
        0.5,
        1e-5,
        "equal radii",
    );
    assert_close(
        field(&cap, DVec3::new(0.1, 1.3, 0.0)),
        wy(0.1, 0.4),
        TOL,
        "equal radii inside",
    );
}

#[test]
fn cone_is_the_solid_cone_dilated_by_r() {
    // Base disc of radius 1 at the origin ⟂ y, apex (0, 2, 0); meridian triangle (0,0),(1,0),(0,2).
    let r = 0.3;
    let m = compile(&Node::cone([0.0; 3], [0.0, 2.0, 0.0], 1.0, r));
    let slant_n = DVec3::new(2.0, 1.0, 0.0) / 5f64.sqrt(); // (radial, axial)
    for k in 0..5 {
        let a = k as f64 * 1.1;
        let rad = DVec3::new(a.cos(), 0.0, a.sin());
        let at = |radial: f64, y: f64| rad * radial + DVec3::Y * y;
        let cases = [
            // Inside the solid cone: distance 0, field 1.
            (at(0.2, 0.5), 0.0),
            (at(0.0, 1.9), 0.0),
            // Below the base disc.
            (at(0.5, -0.2), 0.2),
            (at(0.0, -0.3), 0.3),
            // Off the rim, in the rim's normal cone.
            (at(1.2, 0.0), 0.2),
            (at(1.0 + 0.25 * 0.6, -0.25 * 0.8), 0.25),
            // Above the apex.
            (at(0.0, 2.3), 0.3),
            (at(0.1, 2.5), (0.01f64 + 0.25).sqrt()),
        ];
        for (p, d) in cases {
            assert_close(field(&m, p), wy(d, r), TOL, &format!("cone at {p}"));
        }
        // Off the middle of the slant along its normal.
        for d in [0.1, r, 0.5] {
            let p = at(0.5 + slant_n.x * d, 1.0 + slant_n.y * d);
            assert_close(field(&m, p), wy(d, r), TOL, &format!("slant d={d}"));
        }
        assert_close(field(&m, at(0.5, -r)), 0.5, 1e-5, "base surface");
        assert_close(field(&m, at(1.0 + r, 0.0)), 0.5, 1e-5, "rim surface");
        assert_close(field(&m, at(0.0, 2.0 + r)), 0.5, 1e-5, "apex surface");
    }
    // A tilted cone, built through a frame in the test.
    let base = DVec3::new(1.0, -0.5, 0.5);
    let axis = DVec3::new(1.0, 2.0, -0.5).normalize();
    let (e1, _) = frame(axis);
    let tilted = compile(&Node::cone(
        base.to_array(),
        (base + axis * 1.5).to_array(),
        0.6,
        0.2,
    ));
    // Slant from (0.6, 0) to (0, 1.5): outward normal ∝ (1.5, 0.6).
    let n = DVec3::new(1.5, 0.6, 0.0).normalize();
    let mid = (0.3, 0.75);
    for d in [0.0, 0.1, 0.2] {
        let p = base + e1 * (mid.0 + n.x * d) + axis * (mid.1 + n.y * d);
        assert_close(field(&tilted, p), wy(d, 0.2), TOL, "tilted slant");
    }
    assert_close(
        field(&tilted, base - axis * 0.2 + e1 * 0.3),
        0.5,
        1e-5,
        "tilted base",
    );
    // Base radius 0: the cone is the segment base–apex.
    let seg = compile(&Node::cone([0.0; 3], [0.0, 1.0, 0.0], 0.0, 0.25));
    assert_close(
        field(&seg, DVec3::new(0.25, 0.5, 0.0)),
        0.5,
        1e-5,
        "degenerate cone",
    );
    assert_close(
        field(&seg, DVec3::new(0.1, -0.1, 0.0)),
        wy(0.02f64.sqrt(), 0.25),
        TOL,
        "degenerate cone cap",
    );
}

#[test]
fn circle_is_a_torus() {
    let c = DVec3::new(0.5, 0.0, -0.5);
    let n = DVec3::new(1.0, 1.0, 0.0).normalize();
    let (rho, r) = (1.0, 0.6);
    let m = compile(&Node::circle(c.to_array(), n.to_array(), rho, r));
    let (e1, e2) = frame(n);
    for k in 0..6 {
        let a = k as f64 * 1.05;
        let radial = e1 * a.cos() + e2 * a.sin();
        let ring = c + radial * rho;
        for j in 0..4 {
            let b = j as f64 * 1.6;
            let dir = radial * b.cos() + n * b.sin();
            for d in [0.0, 0.2, 0.9] {
                assert_close(field(&m, ring + dir * d), wy(d, r), TOL, "meridian offset");
            }
            assert_close(field(&m, ring + dir * r), 0.5, 1e-5, "torus surface");
        }
    }
    // The centre is ρ from every ring point; on the axis the distance is √(ρ² + h²).
    assert_close(field(&m, c), wy(rho, r), TOL, "centre");
    assert_close(
        field(&m, c + n * 0.5),
        wy((rho * rho + 0.25f64).sqrt(), r),
        TOL,
        "axis",
    );
    // The built-in torus (R = 1, r = 0.25) matches its exact surface.
    let t = compile(&Node::circle([0.0; 3], [0.0, 1.0, 0.0], 1.0, 0.25));
    assert_close(
        field(&t, DVec3::new(1.25, 0.0, 0.0)),
        0.5,
        1e-5,
        "torus outer",
    );
    assert_close(
        field(&t, DVec3::new(0.0, 0.0, -0.75)),
        0.5,
        1e-5,
        "torus inner",
    );
    assert_close(
        field(&t, DVec3::new(0.6, 0.25, 0.8)),
        0.5,
        1e-5,
        "torus top",
    );
    assert_eq!(field(&t, DVec3::ZERO), 0.0, "torus hole is empty");
}

#[test]
fn disc_field_and_surface() {
    let c = DVec3::new(0.0, 1.0, 0.0);
    let n = DVec3::new(0.0, 0.6, 0.8);
    let (rho, r) = (0.8, 0.3);
    let m = compile(&Node::disc(c.to_array(), n.to_array(), rho, r));
    let (e1, e2) = frame(n);
    for k in 0..5 {
        let a = k as f64 * 1.2;
        let radial = e1 * a.cos() + e2 * a.sin();
        // Over the disc: distance is the height.
        for (q, h) in [(0.0, 0.1), (0.5, 0.2), (0.79, -0.25), (0.3, 0.0)] {
            assert_close(
                field(&m, c + radial * q + n * h),
                wy(f64::abs(h), r),
                TOL,
                "over the disc",
            );
        }
        // Beyond the rim: distance to the rim circle.
        for (q, h) in [(1.0, 0.15), (0.9, -0.3), (1.2, 0.0)] {
            let d = ((q - rho) * (q - rho) + h * h).sqrt();
            assert_close(
                field(&m, c + radial * q + n * h),
                wy(d, r),
                TOL,
                "beyond the rim",
            );
        }
        assert_close(field(&m, c + radial * 0.4 + n * r), 0.5, 1e-5, "disc face");
        assert_close(field(&m, c + radial * (rho + r)), 0.5, 1e-5, "disc rim");
    }
}

#[test]
fn soft_falloff_is_never_negative_and_stays_in_its_interval() {
    // g_soft = (1 − q)²(1 − 4q/9) ≥ 0; just inside R the f32 polynomial must not dip below 0,
    // else the interval [0, …] the bounds give would not contain it.
    let r = 0.5;
    let m = compile(&Node::point([0.0; 3], r).with_falloff(Falloff::Soft));
    let rr = 2.0 * r;
    let mut min = f64::INFINITY;
    let b = Aabb::new(Vec3A::new(0.99, -0.01, -0.01), Vec3A::new(1.0, 0.01, 0.01));
    let iv = m.interval(&b);
    for i in 0..20_000 {
        let d = rr * (1.0 - 1e-2 * i as f64 / 20_000.0);
        let p = Vec3A::new(d as f32, 0.0, 0.0);
        let f = m.field(p);
        min = min.min(f as f64);
        if b.contains(p) {
            assert!(
                iv.contains(f),
                "soft field {f} at d={d} outside interval {iv:?}"
            );
        }
    }
    assert!(min >= 0.0, "soft fall-off went negative: {min:e}");
}

// ---------------------------------------------------------------------------------------------
// Operators

struct Three {
    nodes: [Node; 3],
    centres: [DVec3; 3],
    radii: [f64; 3],
}

fn three() -> Three {
    let centres = [
        DVec3::ZERO,
        DVec3::new(0.8, 0.0, 0.0),
        DVec3::new(0.4, 0.5, 0.0),
    ];
    let radii = [0.6, 0.5, 0.4];
    Three {
        nodes: [0, 1, 2].map(|i| Node::point(centres[i].to_array(), radii[i])),
        centres,
        radii,
    }
}

impl Three {
    fn f(&self, p: DVec3) -> [f64; 3] {
        [0, 1, 2].map(|i| wy((p - self.centres[i]).length(), self.radii[i]))
    }
    fn probes() -> [DVec3; 5] {
        [
            DVec3::new(0.4, 0.0, 0.0),
            DVec3::new(0.2, 0.1, 0.0),
            DVec3::new(0.6, 0.2, 0.1),
            DVec3::new(0.8, 0.05, 0.0),
            DVec3::new(0.35, 0.45, -0.1),
        ]
    }
}

#[test]
fn blend_union_intersection_difference_by_hand() {
    let t = three();
    let kids = || t.nodes.to_vec();
    let blend = compile(&Node::blend(kids()));
    let union = compile(&Node::union(kids()));
    let inter = compile(&Node::intersection(kids()));
    let diff = compile(&Node::difference(kids()));
    for p in Three::probes() {
        let [a, b, c] = t.f(p);
        assert!(
            a > 0.0 && b > 0.0 && c > 0.0,
            "probe {p} must meet all three supports"
        );
        assert_close(field(&blend, p), a + b + c, TOL, "Σ");
        assert_close(field(&union, p), a.max(b).max(c), TOL, "∪");
        assert_close(field(&inter, p), a.min(b).min(c), TOL, "∩");
        assert_close(field(&diff, p), a.min(1.0 - b.max(c)), TOL, "difference");
    }
    // The sum is not clamped: two coincident points give 2 at their centre.
    let two = compile(&Node::blend(vec![
        Node::point([0.0; 3], 0.5),
        Node::point([0.0; 3], 0.5),
    ]));
    assert_close(field(&two, DVec3::ZERO), 2.0, 1e-6, "unclamped sum");
    // Nor is the difference: a subtrahend above 1 makes it negative, min(f0, 1 − 2) = −1.
    let neg = compile(&Node::difference(vec![
        Node::point([0.0; 3], 1.0),
        Node::blend(vec![Node::point([0.0; 3], 0.5), Node::point([0.0; 3], 0.5)]),
    ]));
    assert_close(field(&neg, DVec3::ZERO), -1.0, 1e-6, "negative difference");
    // A difference with one child is that child.
    let solo = compile(&Node::difference(vec![t.nodes[0].clone()]));
    assert_close(
        field(&solo, DVec3::new(0.3, 0.0, 0.0)),
        t.f(DVec3::new(0.3, 0.0, 0.0))[0],
        TOL,
        "lone base",
    );
}

#[test]
fn super_elliptic_blend_by_hand() {
    let t = three();
    for n in [1.0, 2.0, 3.0, 2.5, 7.3, 64.0] {
        let m = compile(&Node::super_blend(n, t.nodes.to_vec()));
        for p in Three::probes() {
            let fs = t.f(p);
            let want = fs.iter().map(|f| f.powf(n)).sum::<f64>().powf(1.0 / n);
            assert_close(
                field(&m, p),
                want,
                1e-5 * (1.0 + want),
                &format!("⊕{n} at {p}"),
            );
            let max = fs.iter().copied().fold(0.0, f64::max);
            let sum: f64 = fs.iter().sum();
            if n == 1.0 {
                assert_close(field(&m, p), sum, TOL, "⊕1 is Σ");
            }
            if n == 64.0 {
                // max ≤ ‖f‖₆₄ ≤ 3^(1/64)·max: within 1.8 % of the union.
                let got = field(&m, p);
                assert!(
                    got >= max - 1e-6 && got <= max * 3f64.powf(1.0 / 64.0) + 1e-6,
                    "⊕64 {got} vs max {max}"
                );
            }
        }
    }
    // With one dominant child, large n approaches it closely.
    let pair = compile(&Node::super_blend(
        64.0,
        vec![
            Node::point([0.0; 3], 0.6),
            Node::point([0.9, 0.0, 0.0], 0.6),
        ],
    ));
    let p = DVec3::new(0.2, 0.0, 0.0);
    let (a, b) = (wy(0.2, 0.6), wy(0.7, 0.6));
    assert!(b < 0.5 * a);
    assert_close(
        field(&pair, p),
        a,
        1e-6 + a * 1e-6,
        "⊕64 ≈ max with a dominant child",
    );
}

#[test]
fn controlled_blend_is_the_union_of_group_sums() {
    let r = 0.6;
    let pts = [
        DVec3::new(-1.0, 0.0, 0.0),
        DVec3::new(0.0, 0.6, 0.0),
        DVec3::new(1.0, 0.0, 0.0),
    ];
    let kids = |pts: &[DVec3; 3]| {
        pts.iter()
            .map(|c| Node::point(c.to_array(), r))
            .collect::<Vec<_>>()
    };
    let f = |pts: &[DVec3; 3], p: DVec3| pts.map(|c| wy((p - c).length(), r));
    // 0–1 and 1–2 blend; 0 and 2 do not.
    let m = compile(&Node::controlled(vec![vec![0, 1], vec![1, 2]], kids(&pts)));
    for p in [
        DVec3::ZERO,
        DVec3::new(-0.3, 0.1, 0.0),
        DVec3::new(0.5, 0.3, 0.2),
        DVec3::new(0.9, -0.1, 0.0),
    ] {
        let [a, b, c] = f(&pts, p);
        assert_close(
            field(&m, p),
            (a + b).max(b + c),
            TOL,
            &format!("controlled at {p}"),
        );
    }
    // Between 0 and 2, with 1 out of reach: the field is their union, not their sum.
    let far = [pts[0], DVec3::new(0.0, 1.5, 0.0), pts[2]];
    let m = compile(&Node::controlled(vec![vec![0, 1], vec![1, 2]], kids(&far)));
    let [a, b, c] = f(&far, DVec3::ZERO);
    assert_eq!(b, 0.0);
    assert!(a > 0.05 && c > 0.05);
    let got = field(&m, DVec3::ZERO);
    assert_close(got, a.max(c), TOL, "0 and 2 only union");
    assert!(
        (got - (a + c)).abs() > 0.05,
        "0 and 2 must not blend: {got} vs {}",
        a + c
    );
    // A child in no group is its own group.
    let m = compile(&Node::controlled(vec![vec![0, 1]], kids(&pts)));
    for p in [
        DVec3::ZERO,
        DVec3::new(0.7, 0.0, 0.0),
        DVec3::new(1.1, 0.1, 0.0),
    ] {
        let [a, b, c] = f(&pts, p);
        assert_close(field(&m, p), (a + b).max(c), TOL, "ungrouped child");
    }
    // Unsorted and repeated members mean the same groups.
    let m2 = compile(&Node::controlled(
        vec![vec![1, 0, 1], vec![2, 1]],
        kids(&pts),
    ));
    let p = DVec3::new(-0.2, 0.2, 0.1);
    let [a, b, c] = f(&pts, p);
    assert_close(field(&m2, p), (a + b).max(b + c), TOL, "normalised groups");
    // A group may hold all children: then it is the sum.
    let all = compile(&Node::controlled(vec![vec![0, 1, 2]], kids(&pts)));
    assert_close(field(&all, p), a + b + c, TOL, "one group is Σ");
}

// ---------------------------------------------------------------------------------------------
// Attributes

const RED: [f64; 3] = [1.0, 0.0, 0.0];
const BLUE: [f64; 3] = [0.0, 0.0, 1.0];
const GREEN: [f64; 3] = [0.0, 1.0, 0.0];

fn dc(c: [f64; 3]) -> DVec3 {
    DVec3::from_array(c)
}

fn coloured_pair() -> (Node, Node) {
    (
        Node::point([0.0; 3], 0.6).with_color(RED).with_part(1),
        Node::point([0.8, 0.0, 0.0], 0.5)
            .with_color(BLUE)
            .with_part(2),
    )
}

fn pair_fields(p: DVec3) -> (f64, f64) {
    (
        wy(p.length(), 0.6),
        wy((p - DVec3::new(0.8, 0.0, 0.0)).length(), 0.5),
    )
}

#[test]
fn blend_colour_is_the_field_weighted_mean() {
    let (a, b) = coloured_pair();
    let m = compile(&Node::blend(vec![a, b]));
    for p in [
        DVec3::new(0.4, 0.1, 0.0),
        DVec3::new(0.2, 0.0, 0.1),
        DVec3::new(0.7, -0.1, 0.0),
    ] {
        let (fa, fb) = pair_fields(p);
        assert!(fa > 0.0 && fb > 0.0);
        let want = (dc(RED) * fa + dc(BLUE) * fb) / (fa + fb);
        let s = sample(&m, p);
        assert_color(s.color, want, 1e-5, "Σ colour");
        // The part is the largest child's.
        assert_eq!(s.part, if fa >= fb { 1 } else { 2 }, "Σ part at {p}");
    }
    // Where only one child is positive, its colour; where none is, the first child's.
    let s = sample(&m, DVec3::new(-0.9, 0.0, 0.0));
    assert_color(s.color, dc(RED), 0.0, "only red");
    let s = sample(&m, DVec3::new(1.6, 0.0, 0.0));
    assert_eq!(pair_fields(DVec3::new(1.6, 0.0, 0.0)).0, 0.0);
    assert_color(s.color, dc(BLUE), 0.0, "only blue");
    assert_eq!(s.part, 2);
    let s = sample(&m, DVec3::new(5.0, 5.0, 5.0));
    assert_color(s.color, dc(RED), 0.0, "nothing: first child");
    // ⊕n weights by fⁿ (3JSBT's rule, docs/math.md §3.2).
    let (a, b) = coloured_pair();
    let m3 = compile(&Node::super_blend(3.0, vec![a, b]));
    let p = DVec3::new(0.45, 0.05, 0.0);
    let (fa, fb) = pair_fields(p);
    let want = (dc(RED) * fa.powi(3) + dc(BLUE) * fb.powi(3)) / (fa.powi(3) + fb.powi(3));
    assert_color(sample(&m3, p).color, want, 1e-5, "⊕3 colour");
}

#[test]
fn union_and_intersection_take_the_winning_childs_attributes() {
    let (a, b) = coloured_pair();
    let u = compile(&Node::union(vec![a.clone(), b.clone()]));
    let i = compile(&Node::intersection(vec![a, b]));
    for p in [
        DVec3::new(0.1, 0.0, 0.0),
        DVec3::new(0.6, 0.1, 0.0),
        DVec3::new(0.45, 0.0, 0.2),
    ] {
        let (fa, fb) = pair_fields(p);
        assert!((fa - fb).abs() > 1e-3, "probe {p} is a tie");
        let su = sample(&u, p);
        let si = sample(&i, p);
        let (wu, pu, wi, pi) = if fa > fb {
            (RED, 1, BLUE, 2)
        } else {
            (BLUE, 2, RED, 1)
        };
        assert_color(su.color, dc(wu), 0.0, "∪ colour");
        assert_eq!(su.part, pu, "∪ part");
        assert_color(si.color, dc(wi), 0.0, "∩ colour");
        assert_eq!(si.part, pi, "∩ part");
    }
}

#[test]
fn difference_keeps_the_base_colour_and_part() {
    let (a, b) = coloured_pair();
    let m = compile(&Node::difference(vec![a, b]));
    // At (0.7, 0, 0) the subtrahend term 1 − f_b is the smaller one, yet the colour is the base's.
    for p in [
        DVec3::new(0.7, 0.0, 0.0),
        DVec3::new(0.1, 0.0, 0.0),
        DVec3::new(0.5, 0.2, 0.0),
    ] {
        let (fa, fb) = pair_fields(p);
        let s = sample(&m, p);
        assert_close(s.field as f64, fa.min(1.0 - fb), TOL, "difference value");
        assert_color(s.color, dc(RED), 0.0, "difference colour");
        assert_eq!(s.part, 1, "difference part");
    }
    let (fa, fb) = pair_fields(DVec3::new(0.7, 0.0, 0.0));
    assert!(1.0 - fb < fa, "the probe must be where the subtrahend wins");
}

#[test]
fn controlled_blend_colour_follows_the_winning_group() {
    let r = 0.6;
    let kids = vec![
        Node::point([-1.0, 0.0, 0.0], r)
            .with_color(RED)
            .with_part(1),
        Node::point([0.0, 0.6, 0.0], r)
            .with_color(GREEN)
            .with_part(2),
        Node::point([1.0, 0.0, 0.0], r)
            .with_color(BLUE)
            .with_part(3),
    ];
    let m = compile(&Node::controlled(vec![vec![0, 1], vec![1, 2]], kids));
    let p = DVec3::new(0.5, 0.2, 0.0);
    let f = [
        DVec3::new(-1.0, 0.0, 0.0),
        DVec3::new(0.0, 0.6, 0.0),
        DVec3::new(1.0, 0.0, 0.0),
    ]
    .map(|c| wy((p - c).length(), r));
    assert!(f[1] + f[2] > f[0] + f[1] && f[1] > 0.0 && f[2] > 0.0);
    let want = (dc(GREEN) * f[1] + dc(BLUE) * f[2]) / (f[1] + f[2]);
    let s = sample(&m, p);
    assert_color(s.color, want, 1e-5, "winning group's Σ colour");
    assert_eq!(s.part, if f[1] > f[2] { 2 } else { 3 });
}

#[test]
fn transforms_and_warps_carry_colour_with_the_point() {
    // Red and blue points blended; the colour at the mapped point is the colour at the point.
    let pair = || {
        Node::blend(vec![
            Node::point([1.0, 0.0, 0.0], 0.5).with_color(RED),
            Node::point([1.7, 0.0, 0.0], 0.5).with_color(BLUE),
        ])
    };
    let colour_at = |x: DVec3| {
        let fa = wy((x - DVec3::new(1.0, 0.0, 0.0)).length(), 0.5);
        let fb = wy((x - DVec3::new(1.7, 0.0, 0.0)).length(), 0.5);
        (dc(RED) * fa + dc(BLUE) * fb) / (fa + fb)
    };
    let x = DVec3::new(1.3, 0.1, 0.05);
    // Translate.
    let m = compile(&pair().translate([0.5, -1.0, 2.0]));
    assert_color(
        sample(&m, x + DVec3::new(0.5, -1.0, 2.0)).color,
        colour_at(x),
        1e-5,
        "translate",
    );
    // Rotate +90° about z: (x, y, z) → (−y, x, z).
    let m = compile(&pair().rotate(90.0, [0.0, 0.0, 1.0]));
    assert_color(
        sample(&m, DVec3::new(-x.y, x.x, x.z)).color,
        colour_at(x),
        1e-5,
        "rotate",
    );
    // Bend 60° over 2 (Barr, in the bent region).
    let m = compile(&pair().bend(60.0, 2.0));
    assert_color(
        sample(&m, bend_forward(x, 60f64.to_radians() / 2.0, 2.0)).color,
        colour_at(x),
        1e-4,
        "bend",
    );
    // Twist 40°/unit about y.
    let xt = DVec3::new(1.3, 0.5, 0.05);
    let m = compile(&pair().twist(40.0));
    let th = 40f64.to_radians() * xt.y;
    let w = DVec3::new(
        xt.x * th.cos() + xt.z * th.sin(),
        xt.y,
        -xt.x * th.sin() + xt.z * th.cos(),
    );
    assert_color(sample(&m, w).color, colour_at(xt), 1e-4, "twist");
    // Taper 0.5 along x.
    let m = compile(&pair().taper(0.5, 0.0));
    let w = DVec3::new(xt.x / (1.0 + 0.5 * xt.y), xt.y, xt.z);
    assert_color(sample(&m, w).color, colour_at(xt), 1e-4, "taper");
}

// ---------------------------------------------------------------------------------------------
// Transforms

#[test]
fn translate_scale_rotate() {
    let r = 0.5;
    // Translate moves the shape by the offset.
    let m = compile(&Node::point([0.1, 0.2, 0.3], r).translate([1.0, 2.0, 3.0]));
    let c = DVec3::new(1.1, 2.2, 3.3);
    for d in [0.0, 0.3, r, 0.8] {
        assert_close(
            field(&m, c + DVec3::new(0.0, 0.6, 0.8) * d),
            wy(d, r),
            TOL,
            "translate",
        );
    }
    // Non-uniform scale about the origin: the field at X is the child's at S⁻¹X.
    let s = DVec3::new(2.0, 1.0, 0.5);
    let m = compile(&Node::point([0.0; 3], r).scale(s.to_array()));
    for p in [
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(0.0, 0.5, 0.0),
        DVec3::new(0.0, 0.0, 0.25),
    ] {
        assert_close(field(&m, p), 0.5, 1e-5, "scaled surface");
        assert_close(field(&m, -p), 0.5, 1e-5, "scaled surface, other side");
    }
    for p in [DVec3::new(0.4, 0.2, 0.1), DVec3::new(-1.5, 0.3, 0.0)] {
        assert_close(field(&m, p), wy((p / s).length(), r), TOL, "scaled field");
    }
    // A negative factor mirrors.
    let m = compile(&Node::point([1.0, 0.0, 0.0], r).scale([-1.0, 1.0, 1.0]));
    assert_close(field(&m, DVec3::new(-1.0, 0.0, 0.0)), 1.0, 1e-6, "mirror");
    assert_eq!(field(&m, DVec3::new(1.0, 0.0, 0.0)), 0.0);
    // Rotation, right-hand rule: +90° about z takes (1,0,0) to (0,1,0).
    let m = compile(&Node::point([1.0, 0.0, 0.0], r).rotate(90.0, [0.0, 0.0, 1.0]));
    assert_close(
        field(&m, DVec3::new(0.0, 1.0, 0.0)),
        1.0,
        1e-6,
        "rotated centre",
    );
    assert_close(
        field(&m, DVec3::new(0.0, 1.0 + r, 0.0)),
        0.5,
        1e-5,
        "rotated surface",
    );
    assert_close(
        field(&m, DVec3::new(-r, 1.0, 0.0)),
        0.5,
        1e-5,
        "rotated surface",
    );
    assert_close(
        field(&m, DVec3::new(1.0, 0.0, 0.0)),
        wy(2f64.sqrt(), r),
        TOL,
        "old place",
    );
    // +90° about x takes y to z; about y takes z to x.
    let mx = compile(&Node::point([0.0, 1.0, 0.0], r).rotate(90.0, [1.0, 0.0, 0.0]));
    assert_close(field(&mx, DVec3::new(0.0, 0.0, 1.0)), 1.0, 1e-6, "about x");
    let my = compile(&Node::point([0.0, 0.0, 1.0], r).rotate(90.0, [0.0, 1.0, 0.0]));
    assert_close(field(&my, DVec3::new(1.0, 0.0, 0.0)), 1.0, 1e-6, "about y");
    // A segment rotated 30° about (1,1,1): check against Rodrigues' formula.
    let axis = DVec3::ONE.normalize();
    let th = 30f64.to_radians();
    let rot =
        |p: DVec3| p * th.cos() + axis.cross(p) * th.sin() + axis * axis.dot(p) * (1.0 - th.cos());
    let (a, b) = (DVec3::new(0.0, 0.0, 0.0), DVec3::new(1.0, 0.0, 0.0));
    let m = compile(&Node::segment(a.to_array(), b.to_array(), 0.3).rotate(30.0, [1.0, 1.0, 1.0]));
    let mid = rot(DVec3::new(0.5, 0.0, 0.0));
    let off = rot(DVec3::new(0.0, 0.3, 0.0));
    assert_close(field(&m, mid + off), 0.5, 1e-5, "rotated segment surface");
    assert_close(
        field(&m, rot(b) + rot(DVec3::X) * 0.3),
        0.5,
        1e-5,
        "rotated segment cap",
    );
}

/// The segment distance (docs/math.md §1.3), for expected values.
fn seg_dist(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
    (p - (a + ab * t)).length()
}

#[test]
fn transform_by_matrix_equals_the_composed_transforms() {
    // M = T · R · S, all built in the test.
    let s = DVec3::new(1.5, 0.7, 1.2);
    let axis = DVec3::new(0.3, -1.0, 0.5).normalize();
    let th = 50f64.to_radians();
    let t = DVec3::new(0.4, -0.2, 1.0);
    let rot = DMat3::from_axis_angle(axis, th);
    let lin = rot * DMat3::from_diagonal(s);
    let rows = [0, 1, 2].map(|i| {
        let row = lin.row(i);
        [row.x, row.y, row.z, t[i]]
    });
    let (a, b) = (DVec3::new(-0.5, 0.0, 0.2), DVec3::new(0.6, 0.3, -0.1));
    let r = 0.35;
    let prim = || Node::segment(a.to_array(), b.to_array(), r);
    let by_matrix = compile(&prim().transform(rows));
    let composed = compile(
        &prim()
            .scale(s.to_array())
            .rotate(50.0, axis.to_array())
            .translate(t.to_array()),
    );
    let inv = lin.inverse();
    for k in 0..40 {
        let u = k as f64;
        let p = t + DVec3::new((u * 0.7).sin(), (u * 1.3).cos(), (u * 0.4).sin() * 0.8);
        let want = wy(seg_dist(inv * (p - t), a, b), r);
        let fm = field(&by_matrix, p);
        let fc = field(&composed, p);
        assert_close(fm, want, TOL, "matrix");
        assert_close(fc, want, TOL, "composed");
        assert_close(fm, fc, 1e-5, "matrix vs composed");
    }
}

// ---------------------------------------------------------------------------------------------
// Warps

/// Barr's bend as documented for Node::Bend (docs/math.md §2.7 relabelled): about z over x ∈ [0, d]
/// with rate k = angle/d > 0, the axis at y = 1/k.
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

#[test]
fn bent_segment_lies_on_the_circular_arc() {
    let r = 0.3;
    let m = compile(&Node::segment([0.0; 3], [4.0, 0.0, 0.0], r).bend(30.0, 4.0));
    let rho = 4.0 / (std::f64::consts::PI / 6.0);
    let centre = DVec3::new(0.0, rho, 0.0);
    for i in 0..=10 {
        let phi = std::f64::consts::PI / 6.0 * i as f64 / 10.0;
        let arc = centre + DVec3::new(phi.sin(), -phi.cos(), 0.0) * rho;
        let normal = (arc - centre) / rho;
        assert_close(field(&m, arc), 1.0, 1e-4, "on the bent skeleton");
        for off in [
            normal * r,
            -normal * r,
            DVec3::Z * r,
            (normal * 0.6 + DVec3::Z * 0.8) * r,
        ] {
            assert_close(
                field(&m, arc + off),
                0.5,
                1e-3,
                &format!("bent surface at φ={phi}"),
            );
        }
        // Off the arc by less than r is inside, by more outside.
        assert!(field(&m, arc + normal * 0.8 * r) > 0.5);
        assert!(field(&m, arc - normal * 1.2 * r) < 0.5);
    }
    // The end cap at the arc's end, along the tangent.
    let phi = std::f64::consts::PI / 6.0;
    let end = centre + DVec3::new(phi.sin(), -phi.cos(), 0.0) * rho;
    assert_close(
        field(&m, end + DVec3::new(phi.cos(), phi.sin(), 0.0) * r),
        0.5,
        1e-3,
        "end cap",
    );
    // The straight (unbent) segment's far end is now outside.
    assert!(field(&m, DVec3::new(4.0, 0.0, 0.0)) < 0.5);
}

#[test]
fn bend_continues_rigidly_and_leaves_negative_x_alone() {
    let r = 0.25;
    let (deg, d) = (45.0, 2.0);
    let k = f64::to_radians(deg) / d;
    let m = compile(&Node::segment([-1.0, 0.0, 0.0], [3.5, 0.0, 0.0], r).bend(deg, d));
    for x in [-0.8, -0.2, 0.3, 1.0, 1.9, 2.4, 3.0] {
        let xh = f64::clamp(x, 0.0, d);
        let th = k * xh;
        let n = DVec3::new(-th.sin(), th.cos(), 0.0);
        let on = bend_forward(DVec3::new(x, 0.0, 0.0), k, d);
        assert_close(field(&m, on), 1.0, 1e-4, &format!("skeleton x={x}"));
        assert_close(
            field(&m, on + n * r),
            0.5,
            1e-3,
            &format!("surface +n x={x}"),
        );
        assert_close(
            field(&m, on - n * r),
            0.5,
            1e-3,
            &format!("surface -n x={x}"),
        );
        // Our forward formula agrees with the hand geometry of the arc.
        if (0.0..=d).contains(&x) {
            let want = DVec3::new(th.sin(), 1.0 - th.cos(), 0.0) / k;
            assert!((on - want).length() < 1e-12);
        }
    }
    // A negative angle curls toward −y.
    let m = compile(&Node::segment([0.0; 3], [2.0, 0.0, 0.0], r).bend(-90.0, 2.0));
    let rad = 2.0 / std::f64::consts::FRAC_PI_2;
    assert_close(
        field(&m, DVec3::new(rad, -rad, 0.0)),
        1.0,
        1e-4,
        "end of −90° bend",
    );
    assert_close(
        field(&m, DVec3::new(rad + r, -rad, 0.0)),
        0.5,
        1e-3,
        "−90° surface",
    );
}

#[test]
fn taper_narrows_toward_plus_y() {
    let r = 0.4;
    let (ax, az) = (0.5, 0.25);
    let m = compile(&Node::segment([0.0; 3], [0.0, 3.0, 0.0], r).taper(ax, az));
    let mut last = f64::INFINITY;
    for y in [0.0, 0.5, 1.0, 2.0, 2.9] {
        let rx = r / (1.0 + ax * y);
        let rz = r / (1.0 + az * y);
        assert_close(
            field(&m, DVec3::new(rx, y, 0.0)),
            0.5,
            1e-5,
            &format!("x radius at y={y}"),
        );
        assert_close(field(&m, DVec3::new(-rx, y, 0.0)), 0.5, 1e-5, "−x radius");
        assert_close(
            field(&m, DVec3::new(0.0, y, rz)),
            0.5,
            1e-5,
            &format!("z radius at y={y}"),
        );
        assert!(rx <= last);
        last = rx;
        // A point at the untapered radius is outside once y > 0.
        if y > 0.0 {
            assert!(field(&m, DVec3::new(r, y, 0.0)) < 0.5);
        }
        // In between: the child distance is x·(1 + a·y).
        let x = 0.1;
        assert_close(
            field(&m, DVec3::new(x, y, 0.0)),
            wy(x * (1.0 + ax * y), r),
            TOL,
            "tapered field",
        );
    }
    // Below y = 0 nothing changes: the bottom cap is a hemisphere of radius r.
    assert_close(field(&m, DVec3::new(0.0, -r, 0.0)), 0.5, 1e-5, "cap");
    assert_close(
        field(&m, DVec3::new(r * 0.6, -r * 0.8, 0.0)),
        0.5,
        1e-5,
        "cap side",
    );
}

#[test]
fn twist_rotates_cross_sections_by_rate_times_y() {
    // A vertical line at x = 1 becomes a helix: at height y the cross-section is turned by k·y
    // about +y (right-hand rule, x toward −z).
    let r = 0.2;
    let rate = 45.0;
    let m = compile(&Node::segment([1.0, 0.0, 0.0], [1.0, 2.0, 0.0], r).twist(rate));
    for y in [0.0, 0.4, 1.0, 1.5, 2.0] {
        let th = f64::to_radians(rate) * y;
        let x_axis = DVec3::new(th.cos(), 0.0, -th.sin());
        let z_axis = DVec3::new(th.sin(), 0.0, th.cos());
        let on = x_axis + DVec3::Y * y;
        assert_close(field(&m, on), 1.0, 1e-4, &format!("helix y={y}"));
        if y > 0.0 && y < 2.0 {
            for off in [x_axis * r, -x_axis * r, z_axis * r, -z_axis * r] {
                assert_close(
                    field(&m, on + off),
                    0.5,
                    1e-4,
                    &format!("twisted surface y={y}"),
                );
            }
        }
        if th > 0.5 {
            // The untwisted place, and the opposite sense, are far from the skeleton.
            assert!(field(&m, DVec3::new(1.0, y, 0.0)) < 0.5);
            assert!(field(&m, DVec3::new(th.cos(), y, th.sin())) < 0.5);
        }
    }
    // A horizontal segment at height 1, twisted 30°/unit, is turned by 30° as a whole.
    let m = compile(&Node::segment([-1.0, 1.0, 0.0], [1.0, 1.0, 0.0], r).twist(30.0));
    let th = 30f64.to_radians();
    let dir = DVec3::new(th.cos(), 0.0, -th.sin());
    let side = DVec3::new(th.sin(), 0.0, th.cos());
    for s in [-0.9, -0.3, 0.0, 0.5, 0.9] {
        let on = dir * s + DVec3::Y;
        assert_close(field(&m, on), 1.0, 1e-4, "turned segment");
        assert_close(
            field(&m, on + side * r),
            0.5,
            1e-4,
            "turned segment surface",
        );
    }
    assert_close(
        field(&m, dir * (1.0 + r) + DVec3::Y),
        0.5,
        1e-4,
        "turned segment cap",
    );
}

// ---------------------------------------------------------------------------------------------
// Lipschitz constants of simple models (docs/math.md §4.1–4.2)

#[test]
fn global_lipschitz_constants_follow_the_composition_rules() {
    let wy_slope = 96.0 / (25.0 * 5f64.sqrt());
    let lam = |r: f64| wy_slope / big_r(r);
    let rel = |got: f32, want: f64| {
        let g = got as f64;
        assert!(
            g >= want * (1.0 - 1e-6) && g <= want * (1.0 + 1e-4),
            "λ {g} vs {want}"
        );
    };
    rel(compile(&Node::point([0.0; 3], 0.5)).lipschitz(), lam(0.5));
    rel(
        compile(&Node::point([0.0; 3], 0.5).with_strength(2.0)).lipschitz(),
        2.0 * lam(0.5),
    );
    let soft_slope = 1.58343;
    let soft = compile(&Node::point([0.0; 3], 0.5).with_falloff(Falloff::Soft)).lipschitz() as f64;
    assert!((soft - soft_slope / 1.0).abs() < 1e-4, "soft λ {soft}");
    // Uniform scale s divides by s; Σ adds; ∪ takes the max; ⊕n is the ℓⁿ norm.
    rel(
        compile(&Node::point([0.0; 3], 0.5).scale([2.0, 2.0, 2.0])).lipschitz(),
        lam(0.5) / 2.0,
    );
    let kids = || {
        vec![
            Node::point([0.0; 3], 0.5),
            Node::point([1.0, 0.0, 0.0], 0.25),
        ]
    };
    rel(
        compile(&Node::blend(kids())).lipschitz(),
        lam(0.5) + lam(0.25),
    );
    rel(compile(&Node::union(kids())).lipschitz(), lam(0.25));
    rel(compile(&Node::difference(kids())).lipschitz(), lam(0.25));
    rel(
        compile(&Node::super_blend(3.0, kids())).lipschitz(),
        (lam(0.5).powi(3) + lam(0.25).powi(3)).powf(1.0 / 3.0),
    );
}

// ---------------------------------------------------------------------------------------------
// Regressions: cases that failed before fixes in src/blobtree (f32 robustness, wide bends,
// controlled-blend pruning)

#[test]
fn points_on_tilted_axes_get_the_exact_distance() {
    // On (or within rounding of) a skeleton's axis the radial part is all f32 rounding noise;
    // the distance must still be the analytic one.
    let axis = DVec3::new(0.3, 0.8, -0.52).normalize();
    let c = DVec3::new(0.7, -0.3, 1.1);
    let (rho, r) = (1.0, 0.6);
    let ring = compile(&Node::circle(c.to_array(), axis.to_array(), rho, r));
    let (r1, r2, h) = (0.5, 0.2, 2.0);
    let cone = compile(&Node::tapered_segment(
        c.to_array(),
        (c + axis * h).to_array(),
        r1,
        r2,
    ));
    let sb = (r1 - r2) / h;
    for i in 0..200 {
        let y = -0.6 + 1.2 * i as f64 / 200.0;
        let p = c + axis * y;
        assert_close(
            field(&ring, p),
            wy((rho * rho + y * y).sqrt(), r),
            2e-5,
            &format!("circle axis y={y}"),
        );
        let yc = 0.1 + 1.8 * i as f64 / 200.0;
        let sd = sb * yc - r1;
        let want = g_wyvill((sd + r1).max(0.0) / big_r(r1));
        assert_close(
            field(&cone, c + axis * yc),
            want,
            2e-5,
            &format!("round cone axis y={yc}"),
        );
    }
}

#[test]
fn bends_beyond_90_degrees_continue_past_the_axis_plane() {
    // Bend 150° over 2: the straight continuation past x = 2 heads back across the plane
    // X = 0 (at x ≈ 2.44); it must stay where Barr's map puts it, with a continuous field.
    let r = 0.3;
    let (deg, d) = (150.0, 2.0);
    let k = f64::to_radians(deg) / d;
    let m = compile(&Node::segment([0.0; 3], [6.0, 0.0, 0.0], r).bend(deg, d));
    for x in [0.5, 1.5, 2.0, 2.3, 2.5, 3.0, 4.0, 5.5] {
        let on = bend_forward(DVec3::new(x, 0.0, 0.0), k, d);
        let th = k * x.min(d);
        let n = DVec3::new(-th.sin(), th.cos(), 0.0);
        assert_close(field(&m, on), 1.0, 1e-4, &format!("skeleton x={x} at {on}"));
        assert_close(field(&m, on + n * r), 0.5, 1e-3, &format!("surface x={x}"));
        assert_close(
            field(&m, on + DVec3::Z * r),
            0.5,
            1e-3,
            &format!("surface z, x={x}"),
        );
    }
    // No jump across X = 0 next to the continuation.
    let (a, b) = (
        field(&m, DVec3::new(-1e-3, 1.9, 0.0)),
        field(&m, DVec3::new(1e-3, 1.9, 0.0)),
    );
    assert!((a - b).abs() < 0.05, "field jumps across X = 0: {a} vs {b}");
    // Same for a bend toward −y.
    let m = compile(&Node::segment([0.0; 3], [6.0, 0.0, 0.0], r).bend(-deg, d));
    for x in [1.0, 2.5, 4.0] {
        let on = bend_forward(DVec3::new(x, 0.0, 0.0), k, d) * DVec3::new(1.0, -1.0, 1.0);
        assert_close(field(&m, on), 1.0, 1e-4, &format!("−150°: skeleton x={x}"));
    }
}

#[test]
fn super_blend_of_small_fields_does_not_underflow() {
    // (fⁿ)^(1/n) = f for one child, however small f and large n (f32: 0.2⁶⁴ underflows).
    for n in [64.0, 23.6, 9.0] {
        let m = compile(&Node::super_blend(n, vec![Node::point([0.0; 3], 0.5)]));
        for d in [0.3, 0.6, 0.9, 1.05] {
            let want = wy(d, 0.5);
            let p = DVec3::new(d, 0.0, 0.0);
            assert_close(
                field(&m, p),
                want,
                1e-5 * (1.0 + want),
                &format!("⊕{n} single child at d={d}"),
            );
            // The gradient is the child's.
            let g = dv(sample(&m, p).gradient);
            let rr = big_r(0.5);
            let gx = -6.0 / (rr * rr) * (1.0 - d * d / (rr * rr)).powi(2) * d;
            assert!(
                (g.x - gx).abs() < 1e-4 * (1.0 + gx.abs()),
                "⊕{n} gradient {g} vs {gx}"
            );
        }
    }
    // Two small children: the ℓ⁶⁴ norm, and colour weights (f_i/f_max)⁶⁴.
    let m = compile(&Node::super_blend(
        64.0,
        vec![
            Node::point([0.0; 3], 0.5).with_color(RED),
            Node::point([0.1, 0.0, 0.0], 0.5).with_color(BLUE),
        ],
    ));
    let p = DVec3::new(0.95, 0.1, 0.0);
    let fa = wy(p.length(), 0.5);
    let fb = wy((p - DVec3::new(0.1, 0.0, 0.0)).length(), 0.5);
    assert!(fa < 0.05 && fb < 0.1 && fa > 0.0);
    let want = fb * (1.0 + (fa / fb).powi(64)).powf(1.0 / 64.0);
    assert_close(field(&m, p), want, 1e-6, "⊕64 of two small fields");
    let (wa, wb) = ((fa / fb).powi(64), 1.0);
    assert_color(
        sample(&m, p).color,
        (dc(RED) * wa + dc(BLUE) * wb) / (wa + wb),
        1e-5,
        "⊕64 colour",
    );
    // The Lipschitz constant of ⊕n of gentle children is not lost to underflow either.
    let wide = compile(&Node::super_blend(
        64.0,
        vec![
            Node::point([0.0; 3], 5.0),
            Node::point([1.0, 0.0, 0.0], 5.0),
        ],
    ));
    let lam = 96.0 / (25.0 * 5f64.sqrt()) / big_r(5.0);
    let got = wide.lipschitz() as f64;
    assert!(
        got >= lam * 2f64.powf(1.0 / 64.0) * (1.0 - 1e-6) && got <= lam * 1.02,
        "⊕64 λ {got} vs {lam}"
    );
}

#[test]
fn controlled_blend_keeps_a_zero_group_when_the_others_are_negative() {
    // Group {0}: a difference that is −1 near the origin (subtrahend 2); child 1 forms its own
    // group and is 0 there. The field is max(−1-ish, 0) = 0, in the full and the pruned program.
    let neg = Node::difference(vec![
        Node::point([0.0; 3], 1.0),
        Node::blend(vec![Node::point([0.0; 3], 0.5), Node::point([0.0; 3], 0.5)]),
    ]);
    let far = Node::point([5.0, 0.0, 0.0], 0.5);
    let m = compile(&Node::controlled(vec![vec![0]], vec![neg, far]));
    let b = Aabb::new(Vec3A::splat(-0.05), Vec3A::splat(0.05));
    let pruned = m.program().prune(&m, &b);
    let mut ev = whorl::blobtree::Evaluator::new();
    for p in [
        Vec3A::ZERO,
        Vec3A::splat(0.04),
        Vec3A::new(-0.05, 0.02, 0.0),
    ] {
        // f0 = min(g, 1 − 2g') < 0 here, f1 = 0.
        let d = dv(p).length();
        let f0 = wy(d, 1.0).min(1.0 - 2.0 * wy(d, 0.5));
        assert!(f0 < -0.5);
        assert_eq!(field(&m, dv(p)), 0.0, "full program at {p}");
        let s = ev.eval_point(&m, &pruned, p, whorl::blobtree::Want::FIELD);
        assert_eq!(s.field, 0.0, "pruned program at {p}");
    }
}
