//! The pinhole camera: perspective, y up, orbiting a target at an azimuth and elevation.
//!
//! The eye sits at `target + d · (cos e · sin a, sin e, cos e · cos a)` for azimuth `a` and
//! elevation `e` (degrees; azimuth 0 looks from +z towards −z, positive elevation looks down),
//! and looks at `target`. Pixel `(x, y)` (y down, as in the image) is the square
//! `[x, x + 1] × [y, y + 1]` of the image plane; its centre ray goes through `(x + ½, y + ½)`.

use glam::DVec3;

/// Where a camera looks from: the orbit angles, the field of view and the image size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Azimuth about the y axis, degrees (0: from +z).
    pub azimuth: f64,
    /// Elevation above the xz-plane, degrees (clamped to ±89°).
    pub elevation: f64,
    /// Vertical field of view, degrees.
    pub fov_y: f64,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

/// A perspective camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// The eye (centre of projection), world units.
    pub eye: DVec3,
    /// The point looked at.
    pub target: DVec3,
    /// Unit vector from the eye towards the target.
    pub forward: DVec3,
    /// Unit vector to the right of the image.
    pub right: DVec3,
    /// Unit vector up the image.
    pub up: DVec3,
    /// tan of half the vertical field of view.
    pub tan_half_fov_y: f64,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

/// The orbit basis `(forward, right, up)` for an azimuth and elevation in degrees.
fn basis(azimuth: f64, elevation: f64) -> (DVec3, DVec3, DVec3) {
    let (a, e) = (
        azimuth.to_radians(),
        elevation.clamp(-89.0, 89.0).to_radians(),
    );
    let back = DVec3::new(e.cos() * a.sin(), e.sin(), e.cos() * a.cos());
    let forward = -back;
    let right = forward.cross(DVec3::Y).normalize();
    let up = right.cross(forward);
    (forward, right, up)
}

impl Camera {
    /// A camera orbiting `target` at `distance` as `view` says.
    pub fn orbit(target: DVec3, distance: f64, view: &View) -> Camera {
        let (forward, right, up) = basis(view.azimuth, view.elevation);
        Camera {
            eye: target - forward * distance,
            target,
            forward,
            right,
            up,
            tan_half_fov_y: (view.fov_y.to_radians() * 0.5).tan(),
            width: view.width,
            height: view.height,
        }
    }

    /// The ray through image point `(x, y)` in pixel units (y down; pixel centres at
    /// half-integers): origin (the eye) and unit direction.
    pub fn ray(&self, x: f64, y: f64) -> (DVec3, DVec3) {
        let aspect = self.width as f64 / self.height as f64;
        let sx = (2.0 * x / self.width as f64 - 1.0) * self.tan_half_fov_y * aspect;
        let sy = (1.0 - 2.0 * y / self.height as f64) * self.tan_half_fov_y;
        let d = (self.forward + self.right * sx + self.up * sy).normalize();
        (self.eye, d)
    }

    /// The ray through the centre of pixel `(px, py)`.
    pub fn pixel_ray(&self, px: u32, py: u32) -> (DVec3, DVec3) {
        self.ray(px as f64 + 0.5, py as f64 + 0.5)
    }

    /// Where world point `p` projects, in pixel units (`None` behind the eye).
    pub fn project(&self, p: DVec3) -> Option<(f64, f64)> {
        let v = p - self.eye;
        let z = v.dot(self.forward);
        if z <= 0.0 {
            return None;
        }
        let aspect = self.width as f64 / self.height as f64;
        let sx = v.dot(self.right) / z / (self.tan_half_fov_y * aspect);
        let sy = v.dot(self.up) / z / self.tan_half_fov_y;
        Some((
            (sx + 1.0) * 0.5 * self.width as f64,
            (1.0 - sy) * 0.5 * self.height as f64,
        ))
    }
}

/// The smallest distance from the box centre at which every corner of the box `[min, max]`
/// projects inside the central `fill` fraction of the image (so `(1 − fill) / 2` of each
/// side is margin), seen as `view` says.
pub fn fit_distance(min: DVec3, max: DVec3, view: &View, fill: f64) -> f64 {
    let corners: Vec<DVec3> = (0..8)
        .map(|i| {
            DVec3::new(
                if i & 1 == 0 { min.x } else { max.x },
                if i & 2 == 0 { min.y } else { max.y },
                if i & 4 == 0 { min.z } else { max.z },
            )
        })
        .collect();
    fit_distance_points(&corners, (min + max) * 0.5, view, fill)
}

/// The smallest distance from `target` at which every point projects inside the central
/// `fill` fraction of the image, the camera looking at `target` as `view` says.
pub fn fit_distance_points(points: &[DVec3], target: DVec3, view: &View, fill: f64) -> f64 {
    let (forward, right, up) = basis(view.azimuth, view.elevation);
    let ty = (view.fov_y.to_radians() * 0.5).tan() * fill;
    let tx = ty * view.width as f64 / view.height as f64;
    let radius = points
        .iter()
        .map(|p| (*p - target).length())
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let mut d = radius * 1e-3;
    for p in points {
        let c = *p - target;
        // The point's depth is d + c·forward; it must see |x| ≤ tx·depth, |y| ≤ ty·depth.
        let need = (c.dot(right).abs() / tx).max(c.dot(up).abs() / ty) - c.dot(forward);
        d = d.max(need + radius * 1e-3);
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_ray_hits_the_target_and_corners_fit() {
        let (min, max) = (DVec3::new(-1.0, -2.0, -0.5), DVec3::new(1.0, 2.0, 0.5));
        for (az, el) in [(0.0, 0.0), (30.0, 20.0), (-120.0, 60.0), (90.0, -30.0)] {
            let view = View {
                azimuth: az,
                elevation: el,
                fov_y: 30.0,
                width: 200,
                height: 100,
            };
            let d = fit_distance(min, max, &view, 0.9);
            let cam = Camera::orbit((min + max) * 0.5, d, &view);
            let (o, dir) = cam.ray(100.0, 50.0);
            assert!((o + dir * d - cam.target).length() < 1e-9);
            let mut touches = false;
            for i in 0..8 {
                let c = DVec3::new(
                    if i & 1 == 0 { min.x } else { max.x },
                    if i & 2 == 0 { min.y } else { max.y },
                    if i & 4 == 0 { min.z } else { max.z },
                );
                let (x, y) = cam.project(c).unwrap();
                assert!(
                    (9.9..=190.1).contains(&x) && (4.9..=95.1).contains(&y),
                    "{x} {y}"
                );
                touches |= !(10.5..=189.5).contains(&x) || !(5.5..=94.5).contains(&y);
            }
            assert!(touches, "the fit is tight on some side");
            let (x, y) = cam.project(cam.eye + cam.pixel_ray(17, 33).1).unwrap();
            assert!((x - 17.5).abs() < 1e-9 && (y - 33.5).abs() < 1e-9);
        }
    }
}
