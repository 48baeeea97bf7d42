//! Shading: a key light with soft shadows, a fill light, a rim light, a sky/ground ambient
//! term darkened by ambient occlusion, and a quiet gradient background. All colours are
//! linear RGB; the lights are fixed to the camera (a turntable turns the model under them).

use glam::Vec3A;

use super::camera::Camera;
use crate::color::srgb_to_linear;

/// The light rig, in world space.
#[derive(Clone, Copy, Debug)]
pub struct Lights {
    /// Unit direction towards the key light.
    pub key: Vec3A,
    /// Key light colour × intensity.
    pub key_color: Vec3A,
    /// Unit direction towards the fill light.
    pub fill: Vec3A,
    /// Fill light colour × intensity.
    pub fill_color: Vec3A,
    /// Unit direction towards the rim light (behind the model).
    pub rim: Vec3A,
    /// Rim light colour × intensity.
    pub rim_color: Vec3A,
    /// Ambient light from above (the camera's up).
    pub sky: Vec3A,
    /// Ambient light from below.
    pub ground: Vec3A,
    /// The camera's up, for the ambient gradient.
    pub up: Vec3A,
}

impl Lights {
    /// The rig for a camera: key from the upper left, fill from the right, rim from behind.
    pub fn for_camera(cam: &Camera) -> Lights {
        let (r, u, b) = (
            Vec3A::from(cam.right.as_vec3()),
            Vec3A::from(cam.up.as_vec3()),
            Vec3A::from((-cam.forward).as_vec3()),
        );
        Lights {
            key: (-0.75 * r + 0.7 * u + 0.45 * b).normalize(),
            key_color: Vec3A::new(1.0, 0.94, 0.86) * 0.86,
            fill: (0.85 * r - 0.1 * u + 0.5 * b).normalize(),
            fill_color: Vec3A::new(0.78, 0.87, 1.0) * 0.2,
            rim: (0.35 * r + 0.55 * u - 0.75 * b).normalize(),
            rim_color: Vec3A::new(1.0, 1.0, 1.0) * 0.3,
            sky: Vec3A::new(0.62, 0.66, 0.74) * 0.35,
            ground: Vec3A::new(0.42, 0.38, 0.34) * 0.2,
            up: u,
        }
    }
}

/// What the shading of one surface point needs.
#[derive(Clone, Copy, Debug)]
pub struct Surface {
    /// Unit normal (outward).
    pub normal: Vec3A,
    /// Unit vector from the point towards the eye.
    pub view: Vec3A,
    /// Linear RGB albedo.
    pub albedo: Vec3A,
    /// How much of the key light reaches the point, in `[0, 1]`.
    pub key_visibility: f32,
    /// Ambient occlusion: the unoccluded fraction, in `[0, 1]`.
    pub ambient: f32,
}

/// Schlick's Fresnel factor for a dielectric of reflectance `f0` at normal incidence.
#[inline]
fn fresnel(f0: f32, cos: f32) -> f32 {
    let m = (1.0 - cos.clamp(0.0, 1.0)).powi(5);
    f0 + (1.0 - f0) * m
}

/// A soft Blinn–Phong lobe, normalised so that a broad highlight is not too hot.
#[inline]
fn specular(n: Vec3A, v: Vec3A, l: Vec3A, shininess: f32) -> f32 {
    let h = (v + l).normalize_or_zero();
    let nh = n.dot(h).max(0.0);
    nh.powf(shininess) * (shininess + 8.0) / (8.0 * std::f32::consts::PI)
}

/// Linear RGB radiance of a surface point under the rig.
pub fn shade(s: &Surface, lights: &Lights) -> Vec3A {
    let n = s.normal;
    let v = s.view;
    let nv = n.dot(v).max(0.0);
    let f = fresnel(0.04, nv);
    // Key: diffuse + soft specular, both shadowed.
    let key_d = n.dot(lights.key).max(0.0) * s.key_visibility;
    let key_s =
        specular(n, v, lights.key, 24.0) * 0.18 * s.key_visibility * n.dot(lights.key).max(0.0);
    // Fill: diffuse only, wrapped a little so it reaches round the form.
    let fill_d = ((n.dot(lights.fill) + 0.25) / 1.25).max(0.0);
    // Rim: a grazing highlight on the silhouette.
    let rim = (1.0 - nv).powi(3) * n.dot(lights.rim).max(0.0);
    // Ambient from a sky/ground hemisphere, occluded.
    let hemi = 0.5 + 0.5 * n.dot(lights.up);
    let ambient = lights.ground.lerp(lights.sky, hemi) * s.ambient;
    let diffuse = lights.key_color * key_d + lights.fill_color * fill_d + ambient;
    let spec =
        lights.key_color * key_s * (0.5 + f) + lights.rim_color * rim * s.ambient * s.ambient;
    s.albedo * diffuse * (1.0 - 0.5 * f) + spec
}

/// The background at image point `(x, y)` (pixel units, y down) of a `width × height` image:
/// a quiet vertical gradient, lighter at the top, with a faint vignette. Linear RGB.
pub fn background(x: f64, y: f64, width: u32, height: u32) -> [f32; 3] {
    let v = (y / height as f64).clamp(0.0, 1.0) as f32;
    let top = Vec3A::new(0.46, 0.49, 0.54);
    let bottom = Vec3A::new(0.20, 0.21, 0.235);
    let c = top.lerp(bottom, v * v * (3.0 - 2.0 * v));
    let dx = (x / width as f64 - 0.5) as f32 * 2.0;
    let dy = (y / height as f64 - 0.5) as f32 * 2.0;
    let vignette = 1.0 - 0.18 * (dx * dx + dy * dy) * 0.5;
    let srgb = c * vignette;
    let lin = |c: f32| srgb_to_linear(c);
    [lin(srgb.x), lin(srgb.y), lin(srgb.z)]
}

/// The display transform's soft shoulder: the identity up to 0.8, then an exponential
/// roll-off towards 1, so highlights keep their shape instead of clipping.
#[inline]
pub fn shoulder(c: f32) -> f32 {
    const K: f32 = 0.8;
    if c <= K {
        c.max(0.0)
    } else {
        K + (1.0 - K) * (1.0 - (-(c - K) / (1.0 - K)).exp())
    }
}

/// A cosine-weighted direction on the hemisphere around unit `n` from a point `(u1, u2)` of
/// the unit square.
#[inline]
pub fn cosine_direction(n: Vec3A, u1: f32, u2: f32) -> Vec3A {
    let r = u1.sqrt();
    let a = std::f32::consts::TAU * u2;
    let (t, b) = orthonormal(n);
    (t * (r * a.cos()) + b * (r * a.sin()) + n * (1.0 - u1).max(0.0).sqrt()).normalize()
}

/// Two unit vectors completing unit `n` to an orthonormal basis (Duff et al. 2017).
#[inline]
fn orthonormal(n: Vec3A) -> (Vec3A, Vec3A) {
    let s = 1.0f32.copysign(n.z);
    let a = -1.0 / (s + n.z);
    let b = n.x * n.y * a;
    (
        Vec3A::new(1.0 + s * n.x * n.x * a, s * b, -s * n.x),
        Vec3A::new(b, s + n.y * n.y * a, -n.y),
    )
}

/// A deterministic per-pixel offset in `[0, 1)` (a hash of the pixel and `k`: white noise,
/// which grain hides better than the patterns of structured noise), which rotates the
/// occlusion sample pattern from pixel to pixel.
#[inline]
pub fn pixel_noise(x: u32, y: u32, k: u32) -> f32 {
    // PCG-style mixing of the three inputs (a fixed function: no state, no seed).
    let mut v =
        x.wrapping_mul(0x9E37_79B1) ^ y.wrapping_mul(0x85EB_CA77) ^ k.wrapping_mul(0xC2B2_AE3D);
    v ^= v >> 16;
    v = v.wrapping_mul(0x7FEB_352D);
    v ^= v >> 15;
    v = v.wrapping_mul(0x846C_A68B);
    v ^= v >> 16;
    (v >> 8) as f32 / (1u32 << 24) as f32
}

/// Point `i` of an `n`-point Hammersley set on the unit square.
#[inline]
pub fn hammersley(i: u32, n: u32) -> (f32, f32) {
    (
        (i as f32 + 0.5) / n as f32,
        (i.reverse_bits() as f64 / 4_294_967_296.0) as f32,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cosine_directions_are_in_the_hemisphere() {
        for n in [Vec3A::X, -Vec3A::Z, Vec3A::new(0.3, -0.4, 0.5).normalize()] {
            for i in 0..64 {
                let (u1, u2) = hammersley(i, 64);
                let d = cosine_direction(n, u1, u2);
                assert!((d.length() - 1.0).abs() < 1e-5 && d.dot(n) >= 0.0);
            }
        }
    }
}
