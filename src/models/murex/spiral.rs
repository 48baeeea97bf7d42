//! The logarithmic helico-spiral of §10.2 (eq 10.1–10.4) and the placement P(B, θ) of
//! eq 10.6.
//!
//! **Frame.** Everything here is in the *chapter frame*: y is the shell axis, the apex is at
//! the origin, and H = R·cot β grows with θ exactly as printed in eq 10.2, so later (bigger)
//! whorls lie at larger y. In this frame the shell's spire points toward −y and the canal
//! toward +y; with the right-hand rotation of eq 10.6 the shell is *dextral* (seen from the
//! apex, below, it coils clockwise), as *Murex cabritii* is. [`super::upright`] turns the
//! finished model by 180° about x (a proper rotation, so the coiling stays dextral) so the
//! spire points up (+y) and later whorls are lower, then about y so the aperture faces +z.
//!
//! **Section frame.** P(B, θ) maps B's local frame so that local x points radially away from
//! the axis, local y along the axis (away from the apex) and local z along the horizontal
//! tangent of the spiral, pointing back toward the apex (growth is toward local −z). One local
//! unit is D(θ), the radius of a just-touching circular cross-section (docs/math.md §8).

use glam::DVec3;

use crate::blobtree::{Invalid, Node};

/// The helico-spiral R(θ) = R₀ρ^(θ/360°), H(θ) = R(θ)·cot β, D(θ) (eq 10.1–10.3). Angles
/// in degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HelicoSpiral {
    /// β: the angle between the shell axis and the line L through successive whorls (deg).
    pub beta: f64,
    /// ρ: the ratio of radii one full turn (360°) apart, > 1.
    pub rho: f64,
    /// R₀: the radius at θ = 0, > 0.
    pub r0: f64,
}

impl HelicoSpiral {
    /// The chapter's values, eq 10.4: β = 22.5°, ρ = 1.3, R₀ = 0.2.
    pub const MUREX: HelicoSpiral = HelicoSpiral {
        beta: 22.5,
        rho: 1.3,
        r0: 0.2,
    };

    /// R(θ) = R₀·ρ^(θ/360°), the distance from the axis (eq 10.1).
    pub fn radius(&self, theta: f64) -> f64 {
        self.r0 * self.rho.powf(theta / 360.0)
    }

    /// H(θ) = R(θ)·cot β, the height along the axis (eq 10.2), growing with θ (chapter
    /// frame: away from the apex).
    pub fn height(&self, theta: f64) -> f64 {
        self.radius(theta) / self.beta.to_radians().tan()
    }

    /// D(θ) = (R(θ)/sin β)·(ρ − 1)/(ρ + 1), the *radius* of a circular generating curve that
    /// just touches the next whorl (eq 10.3; docs/math.md §8).
    pub fn size(&self, theta: f64) -> f64 {
        self.radius(theta) / self.beta.to_radians().sin() * self.size_ratio_factor()
    }

    /// D/R = (ρ − 1)/((ρ + 1)·sin β): 0.341 for the chapter's values (eq 10.4).
    pub fn size_ratio(&self) -> f64 {
        self.size_ratio_factor() / self.beta.to_radians().sin()
    }

    fn size_ratio_factor(&self) -> f64 {
        (self.rho - 1.0) / (self.rho + 1.0)
    }

    /// The spiral point at θ in the chapter frame: rot_y(θ)·(R, H, 0) = (R cos θ, H, −R sin θ).
    pub fn point(&self, theta: f64) -> DVec3 {
        let t = theta.to_radians();
        DVec3::new(
            self.radius(theta) * t.cos(),
            self.height(theta),
            -self.radius(theta) * t.sin(),
        )
    }

    /// The direction of growth (increasing θ) of the curve traced by the section-frame point
    /// `local` (in units of D) as θ grows, expressed in the section frame, normalised. For
    /// `local` = 0 it is the spiral's own tangent, ≈ (0.042, 0.101, −1)/|·| for eq 10.4.
    pub fn local_growth_direction(&self, local: DVec3) -> DVec3 {
        // d/dθ of rot_y(θ)·(R + D·lx, H + D·ly, D·lz) per radian, rotated back by −θ: the
        // derivative of rot_y contributes (z, 0, −x) of the rotated-back point.
        let g = self.rho.ln() / std::f64::consts::TAU;
        let r = 1.0 / self.size_ratio(); // R/D
        let h = r / self.beta.to_radians().tan(); // H/D
        let x = r + local.x;
        let y = h + local.y;
        let z = local.z;
        DVec3::new(g * x + z, g * y, g * z - x).normalize()
    }

    /// The centre of the previous whorl's cross-section (θ − 360°) in the section frame at θ,
    /// in units of D(θ): ((1/ρ − 1)·R/D, (1/ρ − 1)·H/D, 0) — the same at every θ.
    pub fn previous_whorl_offset(&self) -> DVec3 {
        let k = 1.0 / self.rho - 1.0;
        let r = 1.0 / self.size_ratio();
        DVec3::new(k * r, k * r / self.beta.to_radians().tan(), 0.0)
    }

    /// P(B, θ) = f_rot(θ, a_y) · f_transl(R(θ), H(θ), 0) · f_scale(D(θ), D(θ), D(θ)) · B
    /// (eq 10.6): scale by D, move out to the spiral point, turn about the axis. An error
    /// when D, R or H leave what the node constructors accept (a spiral grown too far).
    pub fn place(&self, b: Node, theta: f64) -> Result<Node, Invalid> {
        let d = self.size(theta);
        b.try_scale([d, d, d])?
            .try_translate([self.radius(theta), self.height(theta), 0.0])?
            .try_rotate(theta, [0.0, 1.0, 0.0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chapter_numbers() {
        let s = HelicoSpiral::MUREX;
        // docs/math.md §8 table: θ = 720° → R 0.3380, H 0.8160, D 0.1152.
        assert!((s.radius(720.0) - 0.338).abs() < 1e-12);
        assert!((s.height(720.0) - 0.8160).abs() < 1e-4);
        assert!((s.size(720.0) - 0.1152).abs() < 1e-4);
        assert!((s.size_ratio() - 0.3408425).abs() < 1e-6);
    }

    #[test]
    fn previous_whorl_is_one_turn_back() {
        let s = HelicoSpiral::MUREX;
        let th = 1000.0;
        let off = s.previous_whorl_offset() * s.size(th);
        let here = DVec3::new(s.radius(th), s.height(th), 0.0);
        let prev = DVec3::new(s.radius(th - 360.0), s.height(th - 360.0), 0.0);
        assert!((here + off - prev).length() < 1e-12);
        // Just touching: centre distance = D(θ) + D(θ − 360°).
        assert!(((here - prev).length() - s.size(th) - s.size(th - 360.0)).abs() < 1e-12);
    }

    #[test]
    fn growth_direction_matches_finite_difference() {
        let s = HelicoSpiral::MUREX;
        let th = 900.0;
        let local = DVec3::new(0.7, -0.4, 0.2);
        let world = |t: f64| {
            let d = s.size(t);
            let p = DVec3::new(
                s.radius(t) + d * local.x,
                s.height(t) + d * local.y,
                d * local.z,
            );
            glam::DQuat::from_rotation_y(t.to_radians()) * p
        };
        let fd = (world(th + 1e-4) - world(th - 1e-4)).normalize();
        let back = glam::DQuat::from_rotation_y(-th.to_radians()) * fd;
        assert!(
            (back - s.local_growth_direction(local)).length() < 1e-6,
            "{back}"
        );
    }
}
