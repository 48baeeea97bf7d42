//! Compiled skeletons (f32): distance to the skeleton at a point and bounds of it over a box.
//!
//! Every shape answers with an *offset vector* v whose length is the effective distance that
//! the fall-off sees and whose direction is the gradient of that distance, so that every
//! primitive shares one field and gradient formula: f = s·g(|v|²/R²), ∇f = s·g'(q)·2v/R².
//! Formulas: docs/math.md §1.3.

use glam::Vec3A;

use super::interval::Aabb;

/// A skeleton in its primitive's local frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// A point.
    Point {
        /// The point.
        c: Vec3A,
    },
    /// Segment a → a + ab.
    Segment {
        /// Start.
        a: Vec3A,
        /// b − a.
        ab: Vec3A,
        /// 1/|ab|² (0 for a degenerate segment).
        inv_len2: f32,
    },
    /// Round cone (reading 1 of docs/math.md §1.3): convex hull of a sphere of radius r1 at a and
    /// r2 at a + h·axis; the effective distance is max(0, sd + r_max).
    RoundCone {
        /// Start.
        a: Vec3A,
        /// Unit axis.
        axis: Vec3A,
        /// Length.
        h: f32,
        /// Radius at a.
        r1: f32,
        /// Radius at the end.
        r2: f32,
        /// (r1 − r2)/h.
        sb: f32,
        /// √(1 − sb²).
        sa: f32,
        /// max(r1, r2).
        rmax: f32,
    },
    /// Solid cone: base disc (centre `base`, radius `b`, perpendicular to `axis`) and apex at
    /// base + h·axis.
    Cone {
        /// Base centre.
        base: Vec3A,
        /// Unit axis toward the apex.
        axis: Vec3A,
        /// Height.
        h: f32,
        /// Base radius.
        b: f32,
        /// Slant edge length √(b² + h²).
        slant: f32,
    },
    /// Circle of radius `rho` in the plane through `c` with unit normal `n`.
    Circle {
        /// Centre.
        c: Vec3A,
        /// Unit normal.
        n: Vec3A,
        /// Ring radius.
        rho: f32,
    },
    /// Disc of radius `rho`.
    Disc {
        /// Centre.
        c: Vec3A,
        /// Unit normal.
        n: Vec3A,
        /// Disc radius.
        rho: f32,
    },
}

impl Shape {
    /// A round cone; one containing the other sphere degenerates to the larger sphere.
    pub fn round_cone(a: Vec3A, b: Vec3A, r1: f32, r2: f32) -> Shape {
        let h = (b - a).length();
        if h <= (r1 - r2).abs() || h == 0.0 {
            // One end sphere holds the other: the hull is the larger sphere, a point primitive
            // with the larger radius at its centre (the caller keeps R from r_max).
            let (c, r) = if r1 >= r2 { (a, r1) } else { (b, r2) };
            return Shape::RoundCone {
                a: c,
                axis: Vec3A::Y,
                h: 0.0,
                r1: r,
                r2: r,
                sb: 0.0,
                sa: 1.0,
                rmax: r,
            };
        }
        let sb = (r1 - r2) / h;
        Shape::RoundCone {
            a,
            axis: (b - a) / h,
            h,
            r1,
            r2,
            sb,
            sa: (1.0 - sb * sb).sqrt(),
            rmax: r1.max(r2),
        }
    }

    /// The offset vector at `p` (see the module doc).
    #[inline(always)]
    pub fn offset(&self, p: Vec3A) -> Vec3A {
        match *self {
            Shape::Point { c } => p - c,
            Shape::Segment { a, ab, inv_len2 } => {
                let t = ((p - a).dot(ab) * inv_len2).clamp(0.0, 1.0);
                p - (a + ab * t)
            }
            Shape::RoundCone {
                a,
                axis,
                h,
                r1,
                r2,
                sb,
                sa,
                rmax,
            } => {
                let w = p - a;
                let y = w.dot(axis);
                let radial = w - axis * y;
                // Near the axis `radial` is rounding noise with a part along the axis: project
                // again, else `dir` below is not a unit vector.
                let radial = radial - axis * radial.dot(axis);
                let r = radial.length();
                let k = -sb * r + sa * y;
                let (sd, dir) = if h == 0.0 || k < 0.0 {
                    let l = w.length();
                    (l - r1, safe_dir(w, l))
                } else if k > sa * h {
                    let wb = w - axis * h;
                    let l = wb.length();
                    (l - r2, safe_dir(wb, l))
                } else {
                    let rd = if r > 0.0 {
                        radial / r
                    } else {
                        any_perpendicular(axis)
                    };
                    (sa * r + sb * y - r1, rd * sa + axis * sb)
                };
                dir * (sd + rmax).max(0.0)
            }
            Shape::Cone {
                base,
                axis,
                h,
                b,
                slant,
            } => {
                let w = p - base;
                let y = w.dot(axis);
                let radial = w - axis * y;
                let r = radial.length();
                if y >= 0.0 && y <= h && r * h <= b * (h - y) {
                    return Vec3A::ZERO;
                }
                // Closest point of the meridian triangle (0,0), (b,0), (0,h): base or slant edge.
                let base_pt = (r.clamp(0.0, b), 0.0);
                // Slant from (b, 0) to (0, h).
                let (ex, ey) = (-b / slant, h / slant);
                let t = ((r - b) * ex + y * ey).clamp(0.0, slant);
                let slant_pt = (b + ex * t, ey * t);
                let d_base = (r - base_pt.0).powi(2) + (y - base_pt.1).powi(2);
                let d_slant = (r - slant_pt.0).powi(2) + (y - slant_pt.1).powi(2);
                let (cr, cy) = if d_base <= d_slant { base_pt } else { slant_pt };
                let rd = if r > 0.0 { radial / r } else { Vec3A::ZERO };
                rd * (r - cr) + axis * (y - cy)
            }
            Shape::Circle { c, n, rho } => {
                let v = p - c;
                let hgt = v.dot(n);
                let q = v - n * hgt;
                // Near the axis `q` is rounding noise with a part along n: project again, else
                // the offset v − q̂ρ has the wrong length.
                let q = q - n * q.dot(n);
                let l = q.length();
                if l > 1e-20 {
                    v - q * (rho / l)
                } else {
                    // On the axis every circle point is equally near: the offset points along
                    // the axis with the full distance √(ρ² + h²).
                    let d = (rho * rho + hgt * hgt).sqrt();
                    if hgt != 0.0 {
                        n * (d * hgt.signum())
                    } else {
                        any_perpendicular(n) * d
                    }
                }
            }
            Shape::Disc { c, n, rho } => {
                let v = p - c;
                let hgt = v.dot(n);
                let q = v - n * hgt;
                let l = q.length();
                if l <= rho { n * hgt } else { v - q * (rho / l) }
            }
        }
    }

    /// The effective distance at `p`.
    pub fn distance(&self, p: Vec3A) -> f32 {
        self.offset(p).length()
    }

    fn is_convex(&self) -> bool {
        !matches!(self, Shape::Circle { .. })
    }

    /// A box that holds every point whose effective distance is below `reach`.
    pub fn reach_box(&self, reach: f32) -> Aabb {
        self.skeleton_box().dilate(reach)
    }

    /// A box containing the skeleton (for round cones: the axis segment, which every point
    /// is at least as near to as its effective distance).
    fn skeleton_box(&self) -> Aabb {
        match *self {
            Shape::Point { c } => Aabb::new(c, c),
            Shape::Segment { a, ab, .. } => Aabb::new(a.min(a + ab), a.max(a + ab)),
            Shape::RoundCone { a, axis, h, .. } => {
                let b = a + axis * h;
                Aabb::new(a.min(b), a.max(b))
            }
            Shape::Cone {
                base, axis, h, b, ..
            } => {
                let apex = base + axis * h;
                disc_box(base, axis, b).union(&Aabb::new(apex, apex))
            }
            Shape::Circle { c, n, rho } | Shape::Disc { c, n, rho } => disc_box(c, n, rho),
        }
    }

    /// Bounds `[d_min, d_max]` of the effective distance over the box.
    pub fn distance_range(&self, b: &Aabb) -> (f32, f32) {
        if let Shape::Point { c } = *self {
            return (b.distance_squared_to(c).sqrt(), b.max_distance_to(c));
        }
        let hd = b.half_diagonal();
        let dc = self.distance(b.center());
        let to_box = b.distance_to_box(&self.skeleton_box());
        let lo = (dc - hd).max(to_box).max(0.0);
        let hi = if self.is_convex() {
            b.corners()
                .iter()
                .map(|&p| self.distance(p))
                .fold(0.0f32, f32::max)
                .min(dc + hd)
        } else {
            dc + hd
        };
        (lo, hi.max(lo))
    }
}

fn safe_dir(v: Vec3A, l: f32) -> Vec3A {
    if l > 0.0 { v / l } else { Vec3A::X }
}

/// A unit vector perpendicular to unit `n`.
pub(crate) fn any_perpendicular(n: Vec3A) -> Vec3A {
    let t = if n.x.abs() < 0.9 { Vec3A::X } else { Vec3A::Y };
    (t - n * t.dot(n)).normalize()
}

/// The box of a disc of radius r centred at c with unit normal n.
fn disc_box(c: Vec3A, n: Vec3A, r: f32) -> Aabb {
    let e = (Vec3A::ONE - n * n).max(Vec3A::ZERO);
    let h = Vec3A::new(e.x.sqrt(), e.y.sqrt(), e.z.sqrt()) * r;
    Aabb::from_center(c, h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn analytic_distances() {
        let seg = Shape::Segment {
            a: Vec3A::new(0.0, -1.0, 0.0),
            ab: Vec3A::new(0.0, 2.0, 0.0),
            inv_len2: 0.25,
        };
        assert!((seg.distance(Vec3A::new(3.0, 0.5, 4.0)) - 5.0).abs() < 1e-6);
        assert!((seg.distance(Vec3A::new(0.0, 3.0, 0.0)) - 2.0).abs() < 1e-6);

        let circle = Shape::Circle {
            c: Vec3A::ZERO,
            n: Vec3A::Y,
            rho: 1.0,
        };
        assert!((circle.distance(Vec3A::new(2.0, 0.0, 0.0)) - 1.0).abs() < 1e-6);
        assert!((circle.distance(Vec3A::new(0.0, 1.0, 0.0)) - 2f32.sqrt()).abs() < 1e-6);
        assert!((circle.distance(Vec3A::new(0.0, 0.0, 0.0)) - 1.0).abs() < 1e-6);

        let disc = Shape::Disc {
            c: Vec3A::ZERO,
            n: Vec3A::Y,
            rho: 1.0,
        };
        assert!((disc.distance(Vec3A::new(0.5, 0.3, 0.0)) - 0.3).abs() < 1e-6);
        assert!((disc.distance(Vec3A::new(4.0, 3.0, 0.0)) - (9.0f32 + 9.0).sqrt()).abs() < 1e-5);

        // Solid cone base radius 1 at the origin, apex at y = 1: the slant plane x + y = 1.
        let cone = Shape::Cone {
            base: Vec3A::ZERO,
            axis: Vec3A::Y,
            h: 1.0,
            b: 1.0,
            slant: 2f32.sqrt(),
        };
        assert_eq!(cone.distance(Vec3A::new(0.2, 0.2, 0.0)), 0.0);
        assert!((cone.distance(Vec3A::new(1.0, 1.0, 0.0)) - 0.5f32.sqrt()).abs() < 1e-6);
        assert!((cone.distance(Vec3A::new(0.0, -0.5, 0.3)) - 0.5).abs() < 1e-6);
        assert!((cone.distance(Vec3A::new(0.0, 2.0, 0.0)) - 1.0).abs() < 1e-6);

        // Round cone of radii 1 and 0.5 over length 4: the lateral surface is at sd = 0, so the
        // effective distance there is r_max = 1.
        let rc = Shape::round_cone(Vec3A::ZERO, Vec3A::new(0.0, 4.0, 0.0), 1.0, 0.5);
        let sb: f32 = 0.5 / 4.0;
        let sa = (1.0 - sb * sb).sqrt();
        // The tangent point of the hull on the lateral side at the start sphere: (sa, sb)·r1.
        let p = Vec3A::new(sa, sb, 0.0) + Vec3A::new(sa, sb, 0.0) * 0.0;
        assert!((rc.distance(p) - 1.0).abs() < 1e-5);
        assert!((rc.distance(Vec3A::new(0.0, -1.0, 0.0)) - 1.0).abs() < 1e-6);
        assert!((rc.distance(Vec3A::new(0.0, 4.5, 0.0)) - 1.0).abs() < 1e-6);
        assert!((rc.distance(Vec3A::new(0.0, 6.0, 0.0)) - 2.5).abs() < 1e-6);
    }

    #[test]
    fn ranges_contain_sampled_distances() {
        let shapes = [
            Shape::Point {
                c: Vec3A::new(0.3, 0.1, -0.2),
            },
            Shape::Segment {
                a: Vec3A::new(-0.5, 0.0, 0.2),
                ab: Vec3A::new(1.0, 0.4, 0.0),
                inv_len2: 1.0 / 1.16,
            },
            Shape::round_cone(Vec3A::ZERO, Vec3A::new(0.4, 1.0, 0.0), 0.3, 0.1),
            Shape::Cone {
                base: Vec3A::ZERO,
                axis: Vec3A::new(0.0, 0.6, 0.8),
                h: 0.7,
                b: 0.4,
                slant: (0.49f32 + 0.16).sqrt(),
            },
            Shape::Circle {
                c: Vec3A::ZERO,
                n: Vec3A::new(0.0, 0.6, 0.8),
                rho: 0.6,
            },
            Shape::Disc {
                c: Vec3A::ZERO,
                n: Vec3A::X,
                rho: 0.5,
            },
        ];
        let mut s = 5u64;
        let mut r = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        };
        for sh in shapes {
            for _ in 0..300 {
                let c = Vec3A::new(r(), r(), r()) * 1.5;
                let h = Vec3A::new(r().abs(), r().abs(), r().abs()) * 0.5;
                let b = Aabb::from_center(c, h);
                let (lo, hi) = sh.distance_range(&b);
                for _ in 0..40 {
                    let p = c + h * Vec3A::new(r(), r(), r());
                    let d = sh.distance(p);
                    assert!(
                        d >= lo - 1e-5 && d <= hi + 1e-5,
                        "{sh:?} {b:?}: {d} not in [{lo}, {hi}]"
                    );
                }
            }
        }
    }
}
