//! Warps: twist, taper and bend (MATH.md §2.7), stored as shape deformations D and evaluated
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
            Warp::Bend { kappa, d, sign } => {
                let y = sign * p.y;
                let inv = 1.0 / kappa;
                let w = inv - y;
                let phi = p.x.atan2(w).clamp(0.0, kappa * d);
                let (s, c) = phi.sin_cos();
                let rho = p.x * s + w * c;
                let e = p.x * c - w * s;
                Vec3A::new(phi * inv + e, sign * (inv - rho), p.z)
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
                let (dx, dz) = if pos { (ax * p.x, az * p.z) } else { (0.0, 0.0) };
                let j = Mat3A::from_cols(
                    Vec3A::new(mx, 0.0, 0.0),
                    Vec3A::new(dx, 1.0, dz),
                    Vec3A::new(0.0, 0.0, mz),
                );
                (q, j)
            }
            Warp::Bend { kappa, d, sign } => {
                let y = sign * p.y;
                let inv = 1.0 / kappa;
                let w = inv - y;
                let raw = p.x.atan2(w);
                let phi = raw.clamp(0.0, kappa * d);
                let (s, c) = phi.sin_cos();
                let rho = p.x * s + w * c;
                let e = p.x * c - w * s;
                let q = Vec3A::new(phi * inv + e, sign * (inv - rho), p.z);
                // Partial derivatives in mirrored coordinates (X, Y' = sign·Y).
                let (xx, xy, yx, yy) = if raw > 0.0 && raw < kappa * d {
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
    }

    /// An enclosure of D⁻¹(b), or `None` where no finite enclosure is known (a bend box that
    /// meets the bend axis or the cut of its inverse): the caller then uses the child's whole
    /// support.
    pub fn inverse_box(&self, b: &Aabb) -> Option<Aabb> {
        if b.is_empty() {
            return Some(*b);
        }
        let m = rounding_margin(b.min.abs().max(b.max.abs()).max_element());
        match *self {
            Warp::Twist { k } => {
                let rho = xz_radius_max(b);
                let l = 1.0 + k.abs() * rho;
                let ball = Aabb::from_center(self.inverse(b.center()), Vec3A::splat(l * b.half_diagonal() + m));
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
            Warp::Bend { kappa, sign, .. } => {
                let inv = 1.0 / kappa;
                let (ylo, yhi) = mirrored(b.min.y, b.max.y, sign);
                // The cut of the inverse: X = 0, Y' ≥ 1/κ.
                if b.min.x <= 0.0 && b.max.x >= 0.0 && yhi >= inv {
                    return None;
                }
                // Smallest distance from the axis (X = 0, Y' = 1/κ) to the box in the XY' plane.
                let dx = (b.min.x - 0.0).max(0.0 - b.max.x).max(0.0);
                let dy = (ylo - inv).max(inv - yhi).max(0.0);
                let rho_min = (dx * dx + dy * dy).sqrt();
                if rho_min <= 1e-6 * inv {
                    return None;
                }
                let l = (inv / rho_min).max(1.0);
                Some(Aabb::from_center(
                    self.inverse(b.center()),
                    Vec3A::splat(l * b.half_diagonal() * (1.0 + 1e-5) + m),
                ))
            }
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
                let x = mul_range(b.min.x, b.max.x, 1.0 / (1.0 + ax * thi), 1.0 / (1.0 + ax * tlo));
                let z = mul_range(b.min.z, b.max.z, 1.0 / (1.0 + az * thi), 1.0 / (1.0 + az * tlo));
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
                let ball = Aabb::from_center(self.forward(b.center()), Vec3A::splat(l * b.half_diagonal() + m));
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
        ]
    }

    fn lcg(s: &mut u64) -> f32 {
        *s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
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
                    let kink = (w.inverse(p + e) - 2.0 * w.inverse(p) + w.inverse(p - e)).length() > 1e-4;
                    if !kink {
                        assert!((fd - col).length() < 2e-2, "{w:?} at {p} axis {a}: {fd} vs {col}");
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
    fn taper_narrows_toward_plus_y() {
        let w = Warp::Taper { ax: 1.0, az: 3.0 };
        // A shape point (1, y, 1) is pulled toward the axis as y grows, never pushed away.
        let mut last = f32::INFINITY;
        for i in 0..10 {
            let p = w.forward(Vec3A::new(1.0, i as f32 * 0.5, 1.0));
            assert!(p.x <= last && p.x <= 1.0 && p.z <= p.x + 1e-6);
            last = p.x;
        }
        assert_eq!(w.forward(Vec3A::new(1.0, -2.0, 1.0)), Vec3A::new(1.0, -2.0, 1.0));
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
        assert!((past - Vec3A::new(r, r + 1.0, 0.0)).length() < 1e-5, "{past}");
        // Before the region nothing moves.
        let still = w.forward(Vec3A::new(-1.0, 0.2, 0.3));
        assert!((still - Vec3A::new(-1.0, 0.2, 0.3)).length() < 1e-6);
    }
}
