//! Balls with their exact signed distance and volumes, shared by the CSG and contact tests
//! and by their OpenVDB cross-checks.
#![allow(dead_code)]

use std::f64::consts::PI;

use glam::DVec3;

/// A ball: centre and radius.
#[derive(Clone, Copy, Debug)]
pub struct Ball {
    pub c: DVec3,
    pub r: f64,
}

impl Ball {
    /// Exact signed distance, negative inside.
    pub fn sd(&self, p: DVec3) -> f64 {
        (p - self.c).length() - self.r
    }
}

/// Volume of the lens of two intersecting balls.
pub fn lens_volume(a: Ball, b: Ball) -> f64 {
    let d = (b.c - a.c).length();
    let (r1, r2) = (a.r, b.r);
    PI * (r1 + r2 - d).powi(2)
        * (d * d + 2.0 * d * r2 - 3.0 * r2 * r2 + 2.0 * d * r1 + 6.0 * r1 * r2 - 3.0 * r1 * r1)
        / (12.0 * d)
}

/// Volume of a ball.
pub fn ball_volume(a: Ball) -> f64 {
    4.0 / 3.0 * PI * a.r.powi(3)
}
