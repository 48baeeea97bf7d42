//! Warps: twist, taper and bend (docs/math.md §2.7), stored as shape deformations D and evaluated
//! with their inverse: F(X) = f(D⁻¹(X)).
//!
//! Each warp gives its inverse map with the Jacobian (for exact gradients), box enclosures
//! in both directions (for support boxes and interval bounds) and a bound on ‖J_{D⁻¹}‖ (for
//! Lipschitz constants).

use glam::{Mat3A, Vec3A};

use super::interval::{Aabb, rounding_margin};

/// A compiled warp, parameters in f32.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Warp {
    /// Twist about y, `k` radians per unit of y.
    Twist {
        /// Rate in radians per unit.
        k: f32,
    },
    /// Taper along +y: x scaled by 1/(1 + ax·y⁺), z by 1/(1 + az·y⁺).
    Taper {
        /// taperX amount.
        ax: f32,
        /// taperZ amount.
        az: f32,
    },
    /// Bend about z over x ∈ [0, d], toward `sign`·y, at rate `kappa` = |angle|/d (> 0).
    Bend {
        /// |k| in radians per unit.
        kappa: f32,
        /// Length of the bent region.
        d: f32,
        /// +1 bends toward +y, −1 toward −y.
        sign: f32,
    },
}

impl Warp {
    /// A bend by `degrees` over `distance`; `None` for a zero angle (the identity).
    pub fn bend(degrees: f64, distance: f64) -> Option<Warp> {
        if degrees == 0.0 {
            return None;
        }
        let k = degrees.to_radians() / distance;
        Some(Warp::Bend {
            kappa: k.abs() as f32,
            d: distance as f32,
            sign: k.signum() as f32,
        })
    }

    /// The forward (shape) map D.
    pub fn forward(&self, p: Vec3A) -> Vec3A {
        match *self {
            Warp::Twist { k } => rot_y(p, k * p.y),
            Warp::Taper { ax, az } => {
                let t = p.y.max(0.0);
                Vec3A::new(p.x / (1.0 + ax * t), p.y, p.z / (1.0 + az * t))
            }
            Warp::Bend { kappa, d, sign } => {
                let y = sign * p.y;
                let inv = 1.0 / kappa;
                let xh = p.x.clamp(0.0, d);
                let (s, c) = (kappa * xh).sin_cos();
                let rho = inv - y;
                let e = p.x - xh;
                Vec3A::new(rho * s + e * c, sign * (inv - rho * c + e * s), p.z)
            }
        }
    }

    /// The inverse map D⁻¹, used for evaluation.
    #[inline]
    pub fn inverse(&self, p: Vec3A) -> Vec3A {
        match *self {
            Warp::Twist { k } => rot_y(p, -k * p.y),
            Warp::Taper { ax, az } => {
                let t = p.y.max(0.0);
                Vec3A::new(p.x * (1.0 + ax * t), p.y, p.z * (1.0 + az * t))
            }
            Warp::Bend { kappa, d, sign } => BendConsts::new(kappa, d, sign).inverse(p),
        }
    }

    /// [`Warp::inverse`] of `pre(p)` for every point of `src`, into `dst`: the same values bit
    /// for bit, with the warp's kind decided and its constants (a bend's half-angle sine and
    /// cosine) computed once per batch instead of once per point.
    pub(crate) fn inverse_many(&self, pre: &glam::Affine3A, src: &[Vec3A], dst: &mut [Vec3A]) {
        match *self {
            Warp::Twist { k } => {
                for (q, &p) in dst.iter_mut().zip(src) {
                    let p = pre.transform_point3a(p);
                    *q = rot_y(p, -k * p.y);
                }
            }
            Warp::Taper { ax, az } => {
                for (q, &p) in dst.iter_mut().zip(src) {
                    let p = pre.transform_point3a(p);
                    let t = p.y.max(0.0);
                    *q = Vec3A::new(p.x * (1.0 + ax * t), p.y, p.z * (1.0 + az * t));
                }
            }
            Warp::Bend { kappa, d, sign } => {
                let b = BendConsts::new(kappa, d, sign);
                for (q, &p) in dst.iter_mut().zip(src) {
                    *q = b.inverse(pre.transform_point3a(p));
                }
            }
        }
    }

    /// D⁻¹(p) and its Jacobian J (columns are ∂/∂X, ∂/∂Y, ∂/∂Z of the child point).
    /// The world gradient of F = f∘D⁻¹ is Jᵀ·∇f.
    #[inline]
    pub fn inverse_with_jacobian(&self, p: Vec3A) -> (Vec3A, Mat3A) {
        match *self {
            Warp::Twist { k } => {
                let q = rot_y(p, -k * p.y);
                let (s, c) = (k * p.y).sin_cos();
                // x = X c − Z s, z = X s + Z c with θ = kY.
                let j = Mat3A::from_cols(
                    Vec3A::new(c, 0.0, s),
                    Vec3A::new(-k * q.z, 1.0, k * q.x),
                    Vec3A::new(-s, 0.0, c),
                );
                (q, j)
            }
            Warp::Taper { ax, az } => {
                let pos = p.y > 0.0;
                let t = p.y.max(0.0);
                let (mx, mz) = (1.0 + ax * t, 1.0 + az * t);
                let q = Vec3A::new(p.x * mx, p.y, p.z * mz);
                let (dx, dz) = if pos {
                    (ax * p.x, az * p.z)
                } else {
                    (0.0, 0.0)
                };
                let j = Mat3A::from_cols(
                    Vec3A::new(mx, 0.0, 0.0),
                    Vec3A::new(dx, 1.0, dz),
                    Vec3A::new(0.0, 0.0, mz),
                );
                (q, j)
            }
            Warp::Bend { kappa, d, sign } => {
                BendConsts::new(kappa, d, sign).inverse_with_jacobian(p)
            }
        }
    }

    /// [`Warp::inverse_with_jacobian`] of `pre(p)` for every point of `src`, into `dst`, and
    /// the chained Jacobians J·L·J_src into `jdst` (L the linear part of `pre`, `jsrc` the
    /// source points' Jacobians), as the evaluator chains them: the same values bit for bit,
    /// with a bend's constants computed once per batch.
    pub(crate) fn inverse_with_jacobian_many(
        &self,
        pre: &glam::Affine3A,
        src: &[Vec3A],
        jsrc: &[Mat3A],
        dst: &mut [Vec3A],
        jdst: &mut [Mat3A],
    ) {
        let lin = pre.matrix3;
        match *self {
            Warp::Bend { kappa, d, sign } => {
                let b = BendConsts::new(kappa, d, sign);
                for i in 0..dst.len() {
                    let (q, j) = b.inverse_with_jacobian(pre.transform_point3a(src[i]));
                    dst[i] = q;
                    jdst[i] = j * lin * jsrc[i];
                }
            }
            _ => {
                for i in 0..dst.len() {
                    let (q, j) = self.inverse_with_jacobian(pre.transform_point3a(src[i]));
                    dst[i] = q;
                    jdst[i] = j * lin * jsrc[i];
                }
            }
        }
    }
}

impl BendConsts {
    #[inline(always)]
    fn inverse_with_jacobian(&self, p: Vec3A) -> (Vec3A, Mat3A) {
        let (kappa, sign) = (self.kappa, self.sign);
        let d_total = self.total;
        let (q, raw, w, s, c) = self.inverse_raw(p);
        // Partial derivatives in mirrored coordinates (X, Y' = sign·Y).
        let (xx, xy, yx, yy) = if raw > 0.0 && raw < d_total {
            let r2 = p.x * p.x + w * w;
            let r = r2.sqrt();
            (w / (kappa * r2), p.x / (kappa * r2), -p.x / r, w / r)
        } else {
            (c, s, -s, c)
        };
        let j = Mat3A::from_cols(
            Vec3A::new(xx, sign * yx, 0.0),
            Vec3A::new(sign * xy, yy, 0.0),
            Vec3A::new(0.0, 0.0, 1.0),
        );
        (q, j)
    }
}

impl Warp {
    /// An enclosure of D⁻¹(b) (finite for every warp today; `None` is kept for warps without
    /// one, for which the caller uses the child's whole support).
    pub fn inverse_box(&self, b: &Aabb) -> Option<Aabb> {
        if b.is_empty() {
            return Some(*b);
        }
        let m = rounding_margin(b.min.abs().max(b.max.abs()).max_element());
        match *self {
            Warp::Twist { k } => {
                let rho = xz_radius_max(b);
                let l = 1.0 + k.abs() * rho;
                let ball = Aabb::from_center(
                    self.inverse(b.center()),
                    Vec3A::splat(l * b.half_diagonal() + m),
                );
                let cyl = Aabb::new(
                    Vec3A::new(-rho - m, b.min.y, -rho - m),
                    Vec3A::new(rho + m, b.max.y, rho + m),
                );
                Some(ball.intersection(&cyl))
            }
            Warp::Taper { ax, az } => {
                let (tlo, thi) = (b.min.y.max(0.0), b.max.y.max(0.0));
                let x = mul_range(b.min.x, b.max.x, 1.0 + ax * tlo, 1.0 + ax * thi);
                let z = mul_range(b.min.z, b.max.z, 1.0 + az * tlo, 1.0 + az * thi);
                Some(Aabb::new(
                    Vec3A::new(x.0 - m, b.min.y, z.0 - m),
                    Vec3A::new(x.1 + m, b.max.y, z.1 + m),
                ))
            }
            Warp::Bend { kappa, d, sign } => Some(bend_inverse_box(b, kappa, d, sign, m)),
        }
    }

    /// An enclosure of D(b) (used for support boxes, at compile time). Thin boxes are cut
    /// into near-cubic pieces first so that the enclosure stays tight.
    pub fn forward_box(&self, b: &Aabb) -> Aabb {
        if b.is_empty() {
            return *b;
        }
        match *self {
            Warp::Taper { ax, az } => {
                let m = rounding_margin(b.min.abs().max(b.max.abs()).max_element());
                let (tlo, thi) = (b.min.y.max(0.0), b.max.y.max(0.0));
                // X = x / m with m in [1 + a·tlo, 1 + a·thi] (≥ 1).
                let x = mul_range(
                    b.min.x,
                    b.max.x,
                    1.0 / (1.0 + ax * thi),
                    1.0 / (1.0 + ax * tlo),
                );
                let z = mul_range(
                    b.min.z,
                    b.max.z,
                    1.0 / (1.0 + az * thi),
                    1.0 / (1.0 + az * tlo),
                );
                Aabb::new(
                    Vec3A::new(x.0 - m, b.min.y, z.0 - m),
                    Vec3A::new(x.1 + m, b.max.y, z.1 + m),
                )
            }
            _ => pieces(b, 64).into_iter().fold(Aabb::EMPTY, |acc, piece| {
                acc.union(&self.forward_box_piece(&piece))
            }),
        }
    }

    fn forward_box_piece(&self, b: &Aabb) -> Aabb {
        let m = rounding_margin(b.min.abs().max(b.max.abs()).max_element());
        match *self {
            Warp::Twist { k } => {
                let rho = xz_radius_max(b);
                let l = 1.0 + k.abs() * rho;
                let ball = Aabb::from_center(
                    self.forward(b.center()),
                    Vec3A::splat(l * b.half_diagonal() + m),
                );
                let cyl = Aabb::new(
                    Vec3A::new(-rho - m, b.min.y, -rho - m),
                    Vec3A::new(rho + m, b.max.y, rho + m),
                );
                ball.intersection(&cyl)
            }
            Warp::Bend { kappa, sign, .. } => {
                let (ylo, yhi) = mirrored(b.min.y, b.max.y, sign);
                let l = 1f32.max(1.0 - kappa * ylo).max(kappa * yhi - 1.0);
                Aabb::from_center(
                    self.forward(b.center()),
                    Vec3A::splat(l * b.half_diagonal() * (1.0 + 1e-5) + m),
                )
            }
            Warp::Taper { .. } => self.forward_box(b),
        }
    }

    /// An enclosing ball of D⁻¹(ball(c, r)) and the bound L on ‖J_{D⁻¹}‖₂ over the ball:
    /// `(D⁻¹(c), L·r, L)`, or `None` where no local bound is known (a bend ball that meets
    /// the bend axis or the cut of its inverse).
    pub fn inverse_ball(&self, c: Vec3A, r: f32) -> Option<(Vec3A, f32, f32)> {
        let l = match *self {
            Warp::Twist { k } => 1.0 + k.abs() * ((c.x * c.x + c.z * c.z).sqrt() + r),
            Warp::Taper { ax, az } => {
                // J = [[mx, ax·X, 0], [0, 1, 0], [0, az·Z, mz]] for Y > 0.
                let t = (c.y + r).max(0.0);
                let (mx, mz) = (1.0 + ax * t, 1.0 + az * t);
                let (dx, dz) = (ax * (c.x.abs() + r), az * (c.z.abs() + r));
                let frob = (mx * mx + mz * mz + 1.0 + dx * dx + dz * dz).sqrt();
                let n1 = mx.max(dx + 1.0 + dz).max(mz);
                let ninf = (mx + dx).max(1.0).max(mz + dz);
                frob.min((n1 * ninf).sqrt())
            }
            Warp::Bend { kappa, d, sign } => {
                let inv = 1.0 / kappa;
                let y = sign * c.y;
                // The cut of the inverse (see `bend_angle`).
                let m = rounding_margin(c.abs().max_element() + r);
                if bend_cut_distance(c.x, y, kappa, d) <= r * (1.0 + 1e-5) + m {
                    return None;
                }
                let rho = (c.x * c.x + (y - inv) * (y - inv)).sqrt() - r;
                if rho <= 1e-6 * inv {
                    return None;
                }
                (inv / rho).max(1.0)
            }
        };
        let l = l * (1.0 + 1e-5);
        let m = rounding_margin(c.abs().max_element() + r);
        Some((self.inverse(c), l * r + m, l))
    }

    /// A bound on ‖J_{D⁻¹}‖₂ at every point whose preimage lies in `child` (child-space box
    /// of the warped subtree's support); infinite where none exists.
    pub fn inverse_jacobian_bound(&self, child: &Aabb) -> f32 {
        if child.is_empty() {
            return 1.0;
        }
        match *self {
            Warp::Twist { k } => 1.0 + k.abs() * xz_radius_max(child),
            Warp::Taper { ax, az } => {
                let t = child.max.y.max(0.0);
                let (mx, mz) = (1.0 + ax * t, 1.0 + az * t);
                let xm = child.min.x.abs().max(child.max.x.abs());
                let zm = child.min.z.abs().max(child.max.z.abs());
                (mx * mx + mz * mz + 1.0 + (ax * xm).powi(2) + (az * zm).powi(2)).sqrt()
            }
            Warp::Bend { kappa, sign, .. } => {
                let (_, yhi) = mirrored(child.min.y, child.max.y, sign);
                if kappa * yhi >= 1.0 {
                    f32::INFINITY
                } else {
                    (1.0 / (1.0 - kappa * yhi)).max(1.0)
                }
            }
        }
    }
}

/// A bend's constants for its inverse map.
#[derive(Clone, Copy)]
struct BendConsts {
    kappa: f32,
    sign: f32,
    inv: f32,
    total: f32,
    /// Half the total angle, and its sine and cosine (see [`bend_angle`]).
    h: f32,
    hs: f32,
    hc: f32,
    /// The sine and cosine of the total angle.
    ts: f32,
    tc: f32,
}

impl BendConsts {
    #[inline(always)]
    fn new(kappa: f32, d: f32, sign: f32) -> BendConsts {
        let total = kappa * d;
        let h = 0.5 * total;
        let (hs, hc) = h.sin_cos();
        let (ts, tc) = total.sin_cos();
        BendConsts {
            ts,
            tc,
            kappa,
            sign,
            inv: 1.0 / kappa,
            total,
            h,
            hs,
            hc,
        }
    }

    /// [`bend_angle`] with the half-angle's sine and cosine known.
    #[inline(always)]
    fn angle(&self, x: f32, w: f32) -> f32 {
        let (h, s, c) = (self.h, self.hs, self.hc);
        h + (x * c - w * s).atan2(w * c + x * s)
    }

    /// The inverse bend and the unclamped angle.
    #[inline(always)]
    fn inverse_raw(&self, p: Vec3A) -> (Vec3A, f32, f32, f32, f32) {
        let y = self.sign * p.y;
        let inv = self.inv;
        let w = inv - y;
        let raw = self.angle(p.x, w);
        let phi = raw.clamp(0.0, self.total);
        // Outside the bent region φ is one of its ends: their sine and cosine are known (the
        // same values libm gives for 0 and the total angle).
        let (s, c) = if raw < 0.0 {
            (0.0, 1.0)
        } else if raw > self.total {
            (self.ts, self.tc)
        } else {
            phi.sin_cos()
        };
        let rho = p.x * s + w * c;
        let e = p.x * c - w * s;
        (
            Vec3A::new(phi * inv + e, self.sign * (inv - rho), p.z),
            raw,
            w,
            s,
            c,
        )
    }

    #[inline(always)]
    fn inverse(&self, p: Vec3A) -> Vec3A {
        self.inverse_raw(p).0
    }
}

/// The angle atan2(x, w) of a point about the bend axis (w = 1/κ − Y'), on the branch
/// (θ/2 − π, θ/2 + π] centred on the middle of the bent region of total angle θ. Its cut lies
/// opposite that middle, between the images of the straight parts before (angles down to −π/2)
/// and after (up to θ + π/2) the region, for every |θ| ≤ π; so clamping to [0, θ] sends each
/// point to the nearer end. (With atan2's own cut at ±π, a bend of more than 90° sent the part
/// of the continuation past X = 0 to the start region, where the field is 0.)
#[inline]
fn bend_angle(x: f32, w: f32, total: f32) -> f32 {
    let h = 0.5 * total;
    let (s, c) = h.sin_cos();
    // The angle of (x, w) rotated by −h, plus h.
    h + (x * c - w * s).atan2(w * c + x * s)
}

/// The distance in the (X, Y') plane from (x, y) to the cut of the inverse bend: the ray from
/// the axis (0, 1/κ) at angle θ/2 + π (direction (−sin θ/2, cos θ/2)).
fn bend_cut_distance(x: f32, y: f32, kappa: f32, d: f32) -> f32 {
    let (s, c) = (0.5 * kappa * d).sin_cos();
    let (u, v) = (-s, c);
    let (px, py) = (x, y - 1.0 / kappa);
    let t = (px * u + py * v).max(0.0);
    (px - t * u).hypot(py - t * v)
}

/// An enclosure of the inverse bend of box `b`, in polar coordinates about the bend axis.
///
/// Every point of the box is mapped by one of three rules, by its angle a about the axis
/// (X = 0, Y' = 1/κ; on the branch of [`bend_angle`]): a < 0 → identity, a ∈ [0, κd] → the
/// bent region (x = a/κ, y' = 1/κ − ρ), a > κd → a rigid rotation. The enclosure is the
/// union of the enclosures of the rules the box's angle range reaches (all three when the box
/// holds the axis or meets the cut), so it is finite for every box.
fn bend_inverse_box(b: &Aabb, kappa: f32, d: f32, sign: f32, m: f32) -> Aabb {
    let inv = 1.0 / kappa;
    let end = kappa * d;
    let (ylo, yhi) = mirrored(b.min.y, b.max.y, sign);
    let (xlo, xhi) = (b.min.x, b.max.x);
    let corners = [(xlo, ylo), (xlo, yhi), (xhi, ylo), (xhi, yhi)];
    // ρ range: distance from the axis point (0, 1/κ) to the rectangle.
    let dx = xlo.max(-xhi).max(0.0);
    let dy = (ylo - inv).max(inv - yhi).max(0.0);
    let rho_min = (dx * dx + dy * dy).sqrt();
    let rho_max = corners
        .iter()
        .map(|&(x, y)| x.hypot(inv - y))
        .fold(0.0f32, f32::max);
    // Does the cut ray from the axis, direction (−sin(end/2), cos(end/2)), meet the box?
    let (su, cu) = (0.5 * end).sin_cos();
    let ray_hits = {
        let (ox, oy, ux, uy) = (0.0f32, inv, -su, cu);
        let (mut t0, mut t1) = (0.0f32, f32::INFINITY);
        let mut hit = true;
        for (o, u, lo, hi) in [(ox, ux, xlo, xhi), (oy, uy, ylo, yhi)] {
            if u.abs() < 1e-12 {
                if o < lo || o > hi {
                    hit = false;
                }
            } else {
                let (a, b2) = ((lo - o) / u, (hi - o) / u);
                t0 = t0.max(a.min(b2));
                t1 = t1.min(a.max(b2));
            }
        }
        hit && t0 <= t1
    };
    let margin_angle = 1e-5;
    let (alo, ahi) = if rho_min <= 1e-6 * inv || ray_hits {
        (f32::NEG_INFINITY, f32::INFINITY)
    } else {
        let (lo, hi) =
            corners
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &(x, y)| {
                    let a = bend_angle(x, inv - y, end);
                    (lo.min(a), hi.max(a))
                });
        (lo - margin_angle, hi + margin_angle)
    };
    let mirror = |lo: Vec3A, hi: Vec3A| {
        if sign >= 0.0 {
            Aabb::new(lo, hi)
        } else {
            Aabb::new(Vec3A::new(lo.x, -hi.y, lo.z), Vec3A::new(hi.x, -lo.y, hi.z))
        }
    };
    let mut out = Aabb::EMPTY;
    if alo < 0.0 {
        out = out.union(&mirror(
            Vec3A::new(xlo, ylo, b.min.z),
            Vec3A::new(xhi, yhi, b.max.z),
        ));
    }
    if ahi > end {
        // x = end/κ + X c − w s, y' = 1/κ − (X s + w c), w = 1/κ − Y'.
        let (s, c) = end.sin_cos();
        let mut lo = Vec3A::splat(f32::INFINITY);
        let mut hi = Vec3A::splat(f32::NEG_INFINITY);
        for &(x, y) in &corners {
            let w = inv - y;
            let p = Vec3A::new(end * inv + x * c - w * s, inv - (x * s + w * c), 0.0);
            lo = lo.min(p);
            hi = hi.max(p);
        }
        lo.z = b.min.z;
        hi.z = b.max.z;
        out = out.union(&mirror(lo, hi));
    }
    if ahi >= 0.0 && alo <= end {
        let (a0, a1) = (alo.max(0.0), ahi.min(end));
        out = out.union(&mirror(
            Vec3A::new(a0 * inv, inv - rho_max, b.min.z),
            Vec3A::new(a1 * inv, inv - rho_min, b.max.z),
        ));
    }
    out.dilate(m + 1e-5 * (inv + rho_max))
}

/// Rotation about y by `a` radians (right-hand rule).
#[inline(always)]
fn rot_y(p: Vec3A, a: f32) -> Vec3A {
    let (s, c) = a.sin_cos();
    Vec3A::new(p.x * c + p.z * s, p.y, -p.x * s + p.z * c)
}

fn xz_radius_max(b: &Aabb) -> f32 {
    let x = b.min.x.abs().max(b.max.x.abs());
    let z = b.min.z.abs().max(b.max.z.abs());
    (x * x + z * z).sqrt()
}

fn mirrored(lo: f32, hi: f32, sign: f32) -> (f32, f32) {
    if sign >= 0.0 { (lo, hi) } else { (-hi, -lo) }
}

/// The range of x·m for x in [xlo, xhi], m in [mlo, mhi] (m > 0).
fn mul_range(xlo: f32, xhi: f32, mlo: f32, mhi: f32) -> (f32, f32) {
    let c = [xlo * mlo, xlo * mhi, xhi * mlo, xhi * mhi];
    (
        c.iter().copied().fold(f32::INFINITY, f32::min),
        c.iter().copied().fold(f32::NEG_INFINITY, f32::max),
    )
}

/// Cuts `b` into at most `max` near-cubic pieces.
pub(crate) fn pieces(b: &Aabb, max: usize) -> Vec<Aabb> {
    let e = b.max - b.min;
    let side = e.min_element().max(e.max_element() / 8.0).max(1e-12);
    let mut n = [0usize; 3];
    for a in 0..3 {
        n[a] = ((e[a] / side).ceil() as usize).clamp(1, 8);
    }
    while n[0] * n[1] * n[2] > max {
        let a = (0..3).max_by_key(|&a| n[a]).unwrap_or(0);
        n[a] = n[a].div_ceil(2);
    }
    let mut out = Vec::with_capacity(n[0] * n[1] * n[2]);
    for i in 0..n[0] {
        for j in 0..n[1] {
            for k in 0..n[2] {
                let lo = Vec3A::new(i as f32, j as f32, k as f32);
                let step = e / Vec3A::new(n[0] as f32, n[1] as f32, n[2] as f32);
                let min = b.min + lo * step;
                let max = if i + 1 == n[0] && j + 1 == n[1] && k + 1 == n[2] {
                    b.max
                } else {
                    (b.min + (lo + Vec3A::ONE) * step).min(b.max)
                };
                out.push(Aabb::new(min, max));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn warps() -> Vec<Warp> {
        vec![
            Warp::Twist { k: 1.3 },
            Warp::Taper { ax: 0.7, az: 2.0 },
            Warp::bend(30.0, 4.0).unwrap(),
            Warp::bend(-75.0, 1.5).unwrap(),
            Warp::bend(150.0, 2.0).unwrap(),
        ]
    }

    fn lcg(s: &mut u64) -> f32 {
        *s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    }

    #[test]
    fn inverse_undoes_forward() {
        let mut s = 7u64;
        for w in warps() {
            for _ in 0..2000 {
                let p = Vec3A::new(lcg(&mut s) * 3.0, lcg(&mut s) * 0.5, lcg(&mut s));
                let q = w.inverse(w.forward(p));
                assert!((q - p).length() < 2e-5, "{w:?}: {p} -> {q}");
            }
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let mut s = 11u64;
        for w in warps() {
            for _ in 0..300 {
                let p = Vec3A::new(lcg(&mut s) * 2.0, lcg(&mut s) * 0.4, lcg(&mut s));
                let (_, j) = w.inverse_with_jacobian(p);
                let h = 1e-3;
                for a in 0..3 {
                    let mut e = Vec3A::ZERO;
                    e[a] = h;
                    let fd = (w.inverse(p + e) - w.inverse(p - e)) / (2.0 * h);
                    let col = j.col(a);
                    // Skip points at a kink of the map (taper at y = 0, bend region ends).
                    let kink =
                        (w.inverse(p + e) - 2.0 * w.inverse(p) + w.inverse(p - e)).length() > 1e-4;
                    if !kink {
                        assert!(
                            (fd - col).length() < 2e-2,
                            "{w:?} at {p} axis {a}: {fd} vs {col}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn boxes_enclose_mapped_points() {
        let mut s = 3u64;
        for w in warps() {
            for _ in 0..200 {
                let c = Vec3A::new(lcg(&mut s) * 3.0, lcg(&mut s) * 2.0, lcg(&mut s) * 2.0);
                let h = Vec3A::new(lcg(&mut s).abs(), lcg(&mut s).abs(), lcg(&mut s).abs()) * 0.7;
                let b = Aabb::from_center(c, h);
                let fwd = w.forward_box(&b);
                let inv = w.inverse_box(&b);
                for _ in 0..50 {
                    let t = Vec3A::new(lcg(&mut s), lcg(&mut s), lcg(&mut s));
                    let p = c + h * t;
                    assert!(fwd.contains(w.forward(p)), "{w:?} forward box");
                    if let Some(ib) = inv {
                        assert!(ib.contains(w.inverse(p)), "{w:?} inverse box {b:?} {p}");
                    }
                }
            }
        }
    }

    #[test]
    fn balls_enclose_mapped_points() {
        let mut s = 9u64;
        for w in warps() {
            for _ in 0..300 {
                let c = Vec3A::new(lcg(&mut s) * 3.0, lcg(&mut s) * 2.0, lcg(&mut s) * 2.0);
                let r = lcg(&mut s).abs() * 0.8;
                let Some((ic, ir, l)) = w.inverse_ball(c, r) else {
                    continue;
                };
                for _ in 0..50 {
                    let d = Vec3A::new(lcg(&mut s), lcg(&mut s), lcg(&mut s));
                    let p = c + d.normalize_or_zero() * r * lcg(&mut s).abs();
                    let q = w.inverse(p);
                    assert!(
                        (q - ic).length() <= ir * (1.0 + 1e-5) + 1e-6,
                        "{w:?}: {p} -> {q} outside ball {ic} r {ir}"
                    );
                    let (_, j) = w.inverse_with_jacobian(p);
                    let fro = (j.x_axis.length_squared()
                        + j.y_axis.length_squared()
                        + j.z_axis.length_squared())
                    .sqrt();
                    // ‖J‖₂ ≥ ‖J‖_F / √3: a coarse check that L bounds the Jacobian.
                    assert!(
                        fro / 3f32.sqrt() <= l * (1.0 + 1e-4),
                        "{w:?}: |J|_F {fro} vs L {l}"
                    );
                }
            }
        }
    }

    #[test]
    fn taper_narrows_toward_plus_y() {
        let w = Warp::Taper { ax: 1.0, az: 3.0 };
        // A shape point (1, y, 1) is pulled toward the axis as y grows, never pushed away.
        let mut last = f32::INFINITY;
        for i in 0..10 {
            let p = w.forward(Vec3A::new(1.0, i as f32 * 0.5, 1.0));
            assert!(p.x <= last && p.x <= 1.0 && p.z <= p.x + 1e-6);
            last = p.x;
        }
        assert_eq!(
            w.forward(Vec3A::new(1.0, -2.0, 1.0)),
            Vec3A::new(1.0, -2.0, 1.0)
        );
    }

    #[test]
    fn bend_puts_the_axis_on_a_circle() {
        // Bending the x axis by 90 degrees over d = 2 puts its end at radius 2/(π/2).
        let w = Warp::bend(90.0, 2.0).unwrap();
        let r = 2.0 / std::f32::consts::FRAC_PI_2;
        let end = w.forward(Vec3A::new(2.0, 0.0, 0.0));
        assert!((end - Vec3A::new(r, r, 0.0)).length() < 1e-5, "{end}");
        // Beyond the region the continuation is straight along +y.
        let past = w.forward(Vec3A::new(3.0, 0.0, 0.0));
        assert!(
            (past - Vec3A::new(r, r + 1.0, 0.0)).length() < 1e-5,
            "{past}"
        );
        // Before the region nothing moves.
        let still = w.forward(Vec3A::new(-1.0, 0.2, 0.3));
        assert!((still - Vec3A::new(-1.0, 0.2, 0.3)).length() < 1e-6);
    }
}
