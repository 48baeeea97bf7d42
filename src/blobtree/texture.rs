//! 2D textures on the BlobTree: the texture nodes f_textF (field-interpolated) and f_textG
//! (gradient-interpolated) of the chapter's §10.5, procedural and image textures, and the
//! four default shell textures of Fig 10.12.
//!
//! docs/math.md §3.1 defines what is implemented here (Whorl's reading: the texture paper
//! could not be read): the texture coordinates of each skeleton at its closest point, in the
//! primitive's local frame; [`Node::TextureF`](super::Node::TextureF), where every primitive
//! takes its colour at its own (u, v) and colours blend by the attribute rules of §3.2;
//! [`Node::TextureG`](super::Node::TextureG), where the point is traced uphill along the
//! subtree's normalised gradient (at most [`TRACE_STEPS`] steps) to the support surface
//! {f = [`SUPPORT_LEVEL`]} and parameterised there by the node's [`Support`]. The innermost
//! texture node decides; texture nodes change attributes only (a pruned `Const` carries
//! [`Texture::mean`]).
//!
//! Colours are linear RGB. Coordinates are scaled by `repeat`, shifted by `offset` and wrapped
//! to [0, 1)². Image textures are sampled bilinearly with wrap, texel (i, j) (j from the top
//! row) centred at ((i + ½)/w, (j + ½)/h); PNG values are sRGB and are decoded to linear, EXR
//! values are linear and are clamped to [0, 1].

use std::path::Path;
use std::sync::Arc;

use glam::{Vec2, Vec3A};
use serde::{Deserialize, Serialize};

use super::node::{Color, Finite, Invalid, Positive, Skeleton};
use super::skeleton::Shape;
use crate::color::srgb_to_linear;

/// Support level L of the gradient-interpolated trace (a field of 1 is the skeleton of a lone
/// primitive of strength 1; the surface is at 0.5).
pub const SUPPORT_LEVEL: f32 = 0.85;
/// The most Newton steps of the gradient-interpolated trace.
pub const TRACE_STEPS: usize = 12;
/// The largest image accepted, in pixels along either side.
pub const MAX_IMAGE_SIDE: u32 = 8192;

/// A pair of finite numbers (texture-coordinate scale or offset).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "[f64; 2]", into = "[f64; 2]")]
pub struct Uv(pub(crate) [f64; 2]);

impl TryFrom<[f64; 2]> for Uv {
    type Error = Invalid;
    fn try_from(v: [f64; 2]) -> Result<Self, Invalid> {
        for c in v {
            Finite::try_from(c)?;
        }
        Ok(Uv(v))
    }
}

impl From<Uv> for [f64; 2] {
    fn from(v: Uv) -> [f64; 2] {
        v.0
    }
}

impl Uv {
    /// (1, 1): the default `repeat`.
    pub const ONE: Uv = Uv([1.0, 1.0]);
    /// (0, 0): the default `offset`.
    pub const ZERO: Uv = Uv([0.0, 0.0]);
    /// The pair.
    pub fn get(self) -> [f64; 2] {
        self.0
    }
}

/// A decoded image: linear RGB texels, rows from the top.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageData {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// `width × height` linear RGB texels, row-major from the top row.
    pub texels: Vec<[f32; 3]>,
}

/// Why an image texture could not be loaded.
#[derive(Debug, thiserror::Error)]
#[error("image texture {path}: {message}")]
pub struct TextureError {
    /// The image file as resolved.
    pub path: String,
    /// What was wrong.
    pub message: String,
}

/// A 2D texture on the unit square, periodic in u and v.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Texture {
    /// One colour.
    Solid {
        /// The colour.
        color: Color,
    },
    /// `count` stripes across u: in each period the first `width` fraction is `b`, the rest
    /// `a`. Along a segment they are rings at equal steps of arc length.
    Stripes {
        /// Number of periods on [0, 1).
        count: Positive,
        /// Fraction of a period in colour `b` (default 0.5).
        #[serde(default = "half")]
        width: Finite,
        /// Background colour.
        a: Color,
        /// Stripe colour.
        b: Color,
    },
    /// Like [`Texture::Stripes`] but across v (along a segment: lines along its length).
    Bands {
        /// Number of periods on [0, 1).
        count: Positive,
        /// Fraction of a period in colour `b` (default 0.5).
        #[serde(default = "half")]
        width: Finite,
        /// Background colour.
        a: Color,
        /// Band colour.
        b: Color,
    },
    /// A checkerboard of `u` × `v` cells (`a` in the cell at the origin).
    Checker {
        /// Cells along u.
        u: Positive,
        /// Cells along v.
        v: Positive,
        /// First colour.
        a: Color,
        /// Second colour.
        b: Color,
    },
    /// Round spots of colour `b` on `a`: one per cell of a `u` × `v` grid, centre jittered by
    /// a hash of (seed, cell), radius `radius` cells.
    Spots {
        /// Cells along u (rounded to an integer ≥ 1 so the pattern stays periodic).
        u: Positive,
        /// Cells along v (likewise).
        v: Positive,
        /// Spot radius in cell units.
        radius: Positive,
        /// Seed of the jitter.
        seed: u64,
        /// Background colour.
        a: Color,
        /// Spot colour.
        b: Color,
    },
    /// Periodic value noise: random values on a `u` × `v` lattice (hash of the seed), smooth
    /// bilinear interpolation, `octaves` octaves of halving amplitude; mixes `a` (0) to `b` (1).
    Noise {
        /// Lattice cells along u (integer ≥ 1).
        u: Positive,
        /// Lattice cells along v (integer ≥ 1).
        v: Positive,
        /// Octaves, 1 to 8 (default 1).
        #[serde(default = "one_octave")]
        octaves: u32,
        /// Seed.
        seed: u64,
        /// Colour at 0.
        a: Color,
        /// Colour at 1.
        b: Color,
    },
    /// The channel-wise product of two textures (a pattern modulated by another).
    Product(Box<Texture>, Box<Texture>),
    /// A PNG or EXR image. In a scene file the path is relative to the scene file; the image
    /// is read when the scene is loaded ([`Texture::image`] from Rust).
    Image {
        /// The file, as written.
        path: String,
        /// The decoded texels (filled by loading; not part of the scene text).
        #[serde(skip)]
        data: Option<Arc<ImageData>>,
    },
}

fn fin(v: f64) -> Finite {
    Finite::try_from(v).expect("finite constant")
}
fn half() -> Finite {
    fin(0.5)
}
fn one_octave() -> u32 {
    1
}

fn c3(c: &Color) -> Vec3A {
    let [r, g, b] = c.get();
    Vec3A::new(r as f32, g as f32, b as f32)
}

/// splitmix64 of a 64-bit key.
fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A uniform number in [0, 1) from (seed, i, j, k).
fn hash01(seed: u64, i: i64, j: i64, k: u64) -> f32 {
    let h = mix64(seed ^ mix64(i as u64 ^ mix64(j as u64 ^ mix64(k))));
    (h >> 40) as f32 / (1u64 << 24) as f32
}

fn cells(v: Positive) -> i64 {
    (v.get().round() as i64).clamp(1, 1 << 20)
}

fn wrap(x: f32) -> f32 {
    let f = x - x.floor();
    if f >= 1.0 { 0.0 } else { f }
}

impl Texture {
    /// A solid colour.
    pub fn solid(rgb: [f64; 3]) -> Texture {
        Texture::Solid {
            color: Color::try_from(rgb).expect("colour"),
        }
    }

    /// `count` stripes across u, each half `b`.
    pub fn stripes(count: f64, a: [f64; 3], b: [f64; 3]) -> Texture {
        Texture::Stripes {
            count: Positive::try_from(count).expect("stripe count"),
            width: fin(0.5),
            a: Color::try_from(a).expect("colour"),
            b: Color::try_from(b).expect("colour"),
        }
    }

    /// `count` bands across v, each half `b`.
    pub fn bands(count: f64, a: [f64; 3], b: [f64; 3]) -> Texture {
        Texture::Bands {
            count: Positive::try_from(count).expect("band count"),
            width: fin(0.5),
            a: Color::try_from(a).expect("colour"),
            b: Color::try_from(b).expect("colour"),
        }
    }

    /// Reads a PNG or EXR file (by extension) into an image texture named `path`.
    pub fn image(path: &Path) -> Result<Texture, TextureError> {
        Ok(Texture::Image {
            path: path.display().to_string(),
            data: Some(Arc::new(load_image(path)?)),
        })
    }

    /// Reads every image of this texture (and its parts) whose data is missing, resolving its
    /// path against `base`.
    pub fn load_images(&mut self, base: &Path) -> Result<(), TextureError> {
        match self {
            Texture::Image { path, data } => {
                if data.is_none() {
                    *data = Some(Arc::new(load_image(&base.join(&*path))?));
                }
                Ok(())
            }
            Texture::Product(a, b) => {
                a.load_images(base)?;
                b.load_images(base)
            }
            _ => Ok(()),
        }
    }

    /// Checks the rules the field types cannot hold (widths in [0, 1], octaves 1..=8, images
    /// loaded).
    pub fn check(&self) -> Result<(), Invalid> {
        match self {
            Texture::Stripes { width, .. } | Texture::Bands { width, .. } => {
                if !(0.0..=1.0).contains(&width.get()) {
                    return Err(Invalid(format!(
                        "a stripe width is a fraction of the period in [0, 1], got {}",
                        width.get()
                    )));
                }
                Ok(())
            }
            Texture::Noise { octaves, .. } => {
                if !(1..=8).contains(octaves) {
                    return Err(Invalid(format!(
                        "noise octaves must be 1 to 8, got {octaves}"
                    )));
                }
                Ok(())
            }
            Texture::Product(a, b) => {
                a.check()?;
                b.check()
            }
            Texture::Image { path, data } => {
                if data.is_none() {
                    return Err(Invalid(format!(
                        "image texture {path} is not loaded (load the scene with Scene::load or build it with Texture::image)"
                    )));
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }

    /// The colour at (u, v), both wrapped to [0, 1).
    pub fn color(&self, uv: Vec2) -> Vec3A {
        let (u, v) = (wrap(uv.x), wrap(uv.y));
        match self {
            Texture::Solid { color } => c3(color),
            Texture::Stripes { count, width, a, b } => {
                let s = wrap(u * count.get() as f32);
                if s < width.get() as f32 { c3(b) } else { c3(a) }
            }
            Texture::Bands { count, width, a, b } => {
                let s = wrap(v * count.get() as f32);
                if s < width.get() as f32 { c3(b) } else { c3(a) }
            }
            Texture::Checker { u: nu, v: nv, a, b } => {
                let i = (u * nu.get() as f32).floor() as i64;
                let j = (v * nv.get() as f32).floor() as i64;
                if (i + j) % 2 == 0 { c3(a) } else { c3(b) }
            }
            Texture::Spots {
                u: nu,
                v: nv,
                radius,
                seed,
                a,
                b,
            } => {
                let r2 = (radius.get() as f32).powi(2);
                let centre = |i, j| [hash01(*seed, i, j, 0), hash01(*seed, i, j, 1)];
                spots_color(cells(*nu), cells(*nv), r2, centre, c3(a), c3(b), u, v)
            }
            Texture::Noise {
                u: nu,
                v: nv,
                octaves,
                seed,
                a,
                b,
            } => {
                let value = |o: u32, i, j| hash01(*seed, i, j, 2 + o as u64);
                let (nu, nv) = (cells(*nu), cells(*nv));
                noise_color(nu, nv, (*octaves).clamp(1, 8), value, c3(a), c3(b), u, v)
            }
            Texture::Product(a, b) => a.color(uv) * b.color(uv),
            Texture::Image { data, .. } => match data {
                Some(img) => img.bilinear(u, v),
                None => Vec3A::splat(0.8),
            },
        }
    }

    /// A representative colour: the average over a 64 × 64 grid of texel centres.
    pub fn mean(&self) -> Vec3A {
        let mut s = Vec3A::ZERO;
        for j in 0..64 {
            for i in 0..64 {
                s += self.color(Vec2::new((i as f32 + 0.5) / 64.0, (j as f32 + 0.5) / 64.0));
            }
        }
        s / 4096.0
    }
}

impl ImageData {
    /// Bilinear sample with wrap at (u, v) ∈ [0, 1)².
    pub fn bilinear(&self, u: f32, v: f32) -> Vec3A {
        let (w, h) = (self.width as i64, self.height as i64);
        let x = u * w as f32 - 0.5;
        let y = v * h as f32 - 0.5;
        let (i, j) = (x.floor() as i64, y.floor() as i64);
        let (fx, fy) = (x - i as f32, y - j as f32);
        let at = |i: i64, j: i64| {
            let t = self.texels[(j.rem_euclid(h) * w + i.rem_euclid(w)) as usize];
            Vec3A::new(t[0], t[1], t[2])
        };
        let top = at(i, j) * (1.0 - fx) + at(i + 1, j) * fx;
        let bot = at(i, j + 1) * (1.0 - fx) + at(i + 1, j + 1) * fx;
        top * (1.0 - fy) + bot * fy
    }
}

/// Reads a PNG (sRGB, decoded to linear) or an OpenEXR (linear RGB, clamped to [0, 1]) by the
/// file's extension.
pub fn load_image(path: &Path) -> Result<ImageData, TextureError> {
    let err = |message: String| TextureError {
        path: path.display().to_string(),
        message,
    };
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    let img = match ext.as_deref() {
        Some("png") => {
            let file = std::fs::File::open(path).map_err(|e| err(format!("cannot read: {e}")))?;
            let mut dec = png::Decoder::new(std::io::BufReader::new(file));
            dec.set_transformations(png::Transformations::normalize_to_color8());
            let mut reader = dec
                .read_info()
                .map_err(|e| err(format!("not a readable PNG: {e}")))?;
            let (w, h) = (reader.info().width, reader.info().height);
            if w == 0 || h == 0 || w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE {
                return Err(err(format!(
                    "the image is {w}x{h}; sides must be 1 to {MAX_IMAGE_SIDE}"
                )));
            }
            let mut buf = vec![0u8; reader.output_buffer_size()];
            let info = reader
                .next_frame(&mut buf)
                .map_err(|e| err(format!("not a readable PNG: {e}")))?;
            let ch = match info.color_type {
                png::ColorType::Grayscale => 1,
                png::ColorType::GrayscaleAlpha => 2,
                png::ColorType::Rgb => 3,
                png::ColorType::Rgba => 4,
                png::ColorType::Indexed => {
                    return Err(err("unsupported indexed PNG".into()));
                }
            };
            let lut: Vec<f32> = (0..256).map(|i| srgb_to_linear(i as f32 / 255.0)).collect();
            let texels = buf[..info.buffer_size()]
                .chunks_exact(ch)
                .map(|p| {
                    if ch < 3 {
                        [lut[p[0] as usize]; 3]
                    } else {
                        [lut[p[0] as usize], lut[p[1] as usize], lut[p[2] as usize]]
                    }
                })
                .collect::<Vec<_>>();
            ImageData {
                width: w,
                height: h,
                texels,
            }
        }
        Some("exr") => {
            use exr::prelude::*;
            let image = read_first_rgba_layer_from_file(
                path,
                |res: Vec2<usize>, _| (res.width(), vec![[0.0f32; 3]; res.width() * res.height()]),
                |px: &mut (usize, Vec<[f32; 3]>),
                 pos: Vec2<usize>,
                 (r, g, b, _a): (f32, f32, f32, f32)| {
                    let w = px.0;
                    let t = |c: f32| {
                        if c.is_finite() {
                            c.clamp(0.0, 1.0)
                        } else {
                            0.0
                        }
                    };
                    px.1[pos.y() * w + pos.x()] = [t(r), t(g), t(b)];
                },
            )
            .map_err(|e| err(format!("not a readable OpenEXR: {e}")))?;
            let size = image.layer_data.size;
            let (w, h) = (size.width() as u32, size.height() as u32);
            if w == 0 || h == 0 || w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE {
                return Err(err(format!(
                    "the image is {w}x{h}; sides must be 1 to {MAX_IMAGE_SIDE}"
                )));
            }
            ImageData {
                width: w,
                height: h,
                texels: image.layer_data.channel_data.pixels.1,
            }
        }
        _ => {
            return Err(err(
                "unknown image type (expected a .png or .exr file)".into()
            ));
        }
    };
    Ok(img)
}

/// The support surface of a gradient-interpolated texture and its parameterisation, in the
/// texture node's frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Support {
    /// A skeleton, parameterised by its closest point as for a primitive (module doc).
    Skeleton(Skeleton),
    /// The helico-spiral of the chapter's §10.2 in the chapter frame (axis y, apex at the
    /// origin): C(θ) = (R cos θ, R cot β, −R sin θ), R = R₀ρ^(θ/360°). The closest curve point
    /// C(θ*) with θ* ∈ [`from`, `to`] gives u = θ*/360° (turns) and v = the angle around the
    /// generating curve / 2π, measured in the plane of the axis from the outward radial
    /// direction toward +y.
    HelicoSpiral {
        /// β in degrees, in (0, 90).
        beta: Finite,
        /// ρ > 1, the growth of the radius per turn.
        rho: Positive,
        /// R₀ > 0.
        r0: Positive,
        /// The smallest θ considered, degrees (default 0).
        #[serde(default = "zero")]
        from: Finite,
        /// The largest θ considered, degrees (default 3600).
        #[serde(default = "ten_turns")]
        to: Finite,
    },
}

fn zero() -> Finite {
    fin(0.0)
}
fn ten_turns() -> Finite {
    fin(3600.0)
}

impl Support {
    /// The helico-spiral support with θ ∈ [0°, 3600°].
    pub fn helico_spiral(beta: f64, rho: f64, r0: f64) -> Support {
        Support::HelicoSpiral {
            beta: Finite::try_from(beta).expect("beta"),
            rho: Positive::try_from(rho).expect("rho"),
            r0: Positive::try_from(r0).expect("r0"),
            from: fin(0.0),
            to: fin(3600.0),
        }
    }

    /// Checks the rules the field types cannot hold.
    pub fn check(&self) -> Result<(), Invalid> {
        if let Support::HelicoSpiral {
            beta,
            rho,
            from,
            to,
            ..
        } = self
        {
            if !(beta.get() > 0.0 && beta.get() < 90.0) {
                return Err(Invalid(format!(
                    "a helico-spiral's beta must be in (0, 90) degrees, got {}",
                    beta.get()
                )));
            }
            if rho.get() <= 1.0 {
                return Err(Invalid(format!(
                    "a helico-spiral's rho must be > 1, got {}",
                    rho.get()
                )));
            }
            if from.get() >= to.get() || to.get() - from.get() > 36000.0 {
                return Err(Invalid(format!(
                    "a helico-spiral's range must have from < to within 100 turns, got [{}, {}]",
                    from.get(),
                    to.get()
                )));
            }
        }
        Ok(())
    }
}

/// A compiled support.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum SupportShape {
    Shape(Shape),
    Spiral(Spiral),
}

/// A compiled helico-spiral support (see [`Support::HelicoSpiral`]).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Spiral {
    ln_rho: f64,
    r0: f64,
    /// θ range, degrees.
    from: f64,
    to: f64,
    /// cot β.
    cot: f64,
    /// ρ = exp(ln ρ).
    rho: f64,
}

impl SupportShape {
    /// The compiled helico-spiral (β in degrees).
    pub(crate) fn spiral(beta: f64, ln_rho: f64, r0: f64, from: f64, to: f64) -> SupportShape {
        SupportShape::Spiral(Spiral {
            ln_rho,
            r0,
            from,
            to,
            cot: 1.0 / beta.to_radians().tan(),
            rho: ln_rho.exp(),
        })
    }

    pub(crate) fn uv(&self, p: Vec3A) -> Vec2 {
        match self {
            SupportShape::Shape(s) => shape_uv(s, p),
            SupportShape::Spiral(sp) => spiral_uv::<false>(sp, p),
        }
    }
}

/// The texture coordinates of `p` on the helico-spiral (see [`Support::HelicoSpiral`]): the
/// nearest curve point by candidates and a bracketed Newton search. The sines, cosines and
/// exponentials of the search are the polynomial forms of [`super::fastmath`] (within 1e-15
/// of libm's, a few units in the last place), not libm calls: about a dozen of each per
/// point, which were the largest part of a textured murex build. `LIBM` selects libm's
/// functions instead (the reference the tests compare with).
fn spiral_uv<const LIBM: bool>(sp: &Spiral, p: Vec3A) -> Vec2 {
    let Spiral {
        ln_rho,
        r0,
        from,
        to,
        cot,
        rho,
    } = *sp;
    use std::f64::consts::PI;
    let sin_cos64 = |x: f64| {
        if LIBM {
            x.sin_cos()
        } else {
            super::fastmath::sin_cos64(x)
        }
    };
    let exp64 = |x: f64| {
        if LIBM {
            x.exp()
        } else {
            super::fastmath::exp64(x)
        }
    };
    let q = glam::DVec3::new(p.x as f64, p.y as f64, p.z as f64);
    // θ in degrees: C(θ) = r(θ)·A(θ), r = R₀·exp(b·θ), A = (cos κθ, cot β, −sin κθ), with
    // b = ln ρ/360 and κ = π/180; B = dA/(κ dθ) = (−sin κθ, 0, −cos κθ).
    let (b, kappa) = (ln_rho / 360.0, PI / 180.0);
    let frame = |th: f64| {
        let (s, c) = sin_cos64(th * kappa);
        (r0 * exp64(b * th), s, c)
    };
    let d2_at =
        |r: f64, s: f64, c: f64| (q - glam::DVec3::new(r * c, r * cot, -r * s)).length_squared();
    // Candidates at the point's azimuth, one per turn (same angle, so one sine and cosine; the
    // radius grows by ρ per turn), and the range ends; the nearest is refined below.
    let phi = (-q.z).atan2(q.x).to_degrees();
    let k0 = ((from - phi) / 360.0).ceil() as i64;
    let k1 = ((to - phi) / 360.0).floor() as i64;
    let mut best = (f64::INFINITY, from);
    let (r_phi, s_phi, c_phi) = frame(phi + 360.0 * k0 as f64);
    let mut r_k = r_phi;
    for k in k0..=k1.max(k0) {
        let th = phi + 360.0 * k as f64;
        let d = if (from..=to).contains(&th) {
            d2_at(r_k, s_phi, c_phi)
        } else {
            let (r, s, c) = frame(th.clamp(from, to));
            d2_at(r, s, c)
        };
        if d < best.0 {
            best = (d, th.clamp(from, to));
        }
        r_k *= rho;
    }
    for th in [from, to] {
        let (r, s, c) = frame(th);
        let d = d2_at(r, s, c);
        if d < best.0 {
            best = (d, th);
        }
    }
    // The nearest point within ±60° of the best candidate: a zero of g = d(d²)/dθ with
    // g' > 0, by Newton steps kept inside a bracket of the sign change (bisection when a step
    // leaves it), else the nearer bracket end. A handful of exp and sin/cos per point.
    let (mut lo, mut hi) = ((best.1 - 60.0).max(from), (best.1 + 60.0).min(to));
    // d², g and g' at θ.
    let eval = |th: f64| {
        let (r, s, c) = frame(th);
        let a = glam::DVec3::new(c, cot, -s);
        let bv = glam::DVec3::new(-s, 0.0, -c);
        let cc = a * r;
        let c1 = (a * b + bv * kappa) * r;
        let c2 = (a * (b * b) + bv * (2.0 * b * kappa)
            - glam::DVec3::new(c, 0.0, -s) * (kappa * kappa))
            * r;
        let w = q - cc;
        (
            w.length_squared(),
            -2.0 * w.dot(c1),
            2.0 * (c1.length_squared() - w.dot(c2)),
        )
    };
    let (dlo, glo, _) = eval(lo);
    let (dhi, ghi, _) = eval(hi);
    let mut th = if dlo <= dhi { lo } else { hi };
    let mut d_best = dlo.min(dhi);
    if !(glo < 0.0 && ghi > 0.0) {
        // No sign change of g across the bracket (a minimum at an end, or several inside):
        // golden-section search, which needs no bracket of g.
        th = golden_min(lo, hi, |x| eval(x).0);
    } else {
        let mut x = best.1.clamp(lo, hi);
        for _ in 0..64 {
            let (d, g, g1) = eval(x);
            if d < d_best {
                d_best = d;
                th = x;
            }
            if g == 0.0 {
                break;
            }
            if g < 0.0 {
                lo = x;
            } else {
                hi = x;
            }
            let newton = x - g / g1;
            let next = if g1 > 0.0 && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            let done =
                (next - x).abs() <= 1e-12 * (1.0 + x.abs()) || hi - lo <= 1e-12 * (1.0 + x.abs());
            x = next;
            if done {
                let (d, _, _) = eval(x);
                if d <= d_best {
                    th = x;
                }
                break;
            }
        }
    }
    let w = q - {
        let (r, s, c) = frame(th);
        glam::DVec3::new(r * c, r * cot, -r * s)
    };
    let (ts, tc) = sin_cos64(th.to_radians());
    let radial = glam::DVec3::new(tc, 0.0, -ts);
    let a = w.y.atan2(w.dot(radial)) / std::f64::consts::TAU;
    Vec2::new((th / 360.0) as f32, wrap(a as f32))
}

/// The minimum of a unimodal `f` on [lo, hi] by golden-section search (48 steps).
fn golden_min(mut lo: f64, mut hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..48 {
        if f1 < f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        }
    }
    0.5 * (lo + hi)
}

/// The unit angle in [0, 1) of `w` around unit direction `d` (frame of the module doc).
pub(crate) fn angle_around(d: Vec3A, w: Vec3A) -> f32 {
    let a = d.abs();
    let t = if a.x <= a.y && a.x <= a.z {
        Vec3A::X
    } else if a.y <= a.z {
        Vec3A::Y
    } else {
        Vec3A::Z
    };
    let e1 = (t - d * t.dot(d)).normalize();
    let e2 = d.cross(e1);
    wrap(w.dot(e2).atan2(w.dot(e1)) / std::f32::consts::TAU)
}

/// The texture coordinates of local point `p` on skeleton `shape` (module doc).
pub(crate) fn shape_uv(shape: &Shape, p: Vec3A) -> Vec2 {
    use std::f32::consts::{PI, TAU};
    match *shape {
        Shape::Point { c } => {
            let w = p - c;
            let l = w.length();
            let polar = if l > 0.0 {
                (w.y / l).clamp(-1.0, 1.0).acos() / PI
            } else {
                0.0
            };
            Vec2::new(wrap(w.z.atan2(w.x) / TAU), polar)
        }
        Shape::Segment { a, ab, inv_len2 } => {
            let t = ((p - a).dot(ab) * inv_len2).clamp(0.0, 1.0);
            let l2 = ab.length_squared();
            let v = if l2 > 0.0 {
                angle_around(ab / l2.sqrt(), p - a)
            } else {
                0.0
            };
            Vec2::new(t, v)
        }
        Shape::RoundCone { a, axis, h, .. } => {
            let t = if h > 0.0 {
                ((p - a).dot(axis) / h).clamp(0.0, 1.0)
            } else {
                0.0
            };
            Vec2::new(t, angle_around(axis, p - a))
        }
        Shape::Cone { base, axis, h, .. } => Vec2::new(
            ((p - base).dot(axis) / h).clamp(0.0, 1.0),
            angle_around(axis, p - base),
        ),
        Shape::Circle { c, n, rho } => {
            let w = p - c;
            let planar = w - n * w.dot(n);
            let l = planar.length();
            let er = if l > 0.0 {
                planar / l
            } else {
                let a = n.abs();
                let t = if a.x <= a.y && a.x <= a.z {
                    Vec3A::X
                } else if a.y <= a.z {
                    Vec3A::Y
                } else {
                    Vec3A::Z
                };
                (t - n * t.dot(n)).normalize()
            };
            let tube = w - er * rho;
            Vec2::new(
                angle_around(n, w),
                wrap(tube.dot(n).atan2(tube.dot(er)) / TAU),
            )
        }
        Shape::Disc { c, n, rho } => {
            let w = p - c;
            let planar = w - n * w.dot(n);
            Vec2::new((planar.length() / rho).clamp(0.0, 1.0), angle_around(n, w))
        }
    }
}

/// Which texture node colours a compiled primitive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TexRef {
    /// A field-interpolated node (its index among the model's texture nodes).
    Field(u32),
    /// A gradient-interpolated node (its index among the model's gradient-texture nodes).
    Gradient(u32),
}

/// A texture with its coordinate scale and offset, as compiled.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Mapped {
    pub texture: Texture,
    pub repeat: Vec2,
    pub offset: Vec2,
    /// [`Texture::mean`].
    pub mean: Vec3A,
    /// The texture with its hashes tabulated (the same colours as `texture`).
    compiled: Compiled,
}

impl Mapped {
    pub(crate) fn new(texture: &Texture, repeat: Uv, offset: Uv) -> Mapped {
        let v = |u: Uv| Vec2::new(u.0[0] as f32, u.0[1] as f32);
        Mapped {
            texture: texture.clone(),
            repeat: v(repeat),
            offset: v(offset),
            mean: texture.mean(),
            compiled: Compiled::new(texture),
        }
    }

    /// The colour at texture coordinates `uv` (before `repeat` and `offset`); the same as
    /// [`Mapped::colors`] of one point.
    #[cfg(test)]
    pub(crate) fn color(&self, uv: Vec2) -> Vec3A {
        self.compiled.color(uv * self.repeat + self.offset)
    }

    /// [`Mapped::color`] at every point of `uv`, into `out` (same length): one loop per
    /// texture node over the batch, values identical to the point-by-point calls.
    pub(crate) fn colors(&self, uv: &mut [Vec2], out: &mut [Vec3A]) {
        for t in uv.iter_mut() {
            *t = *t * self.repeat + self.offset;
        }
        self.compiled.colors(uv, out);
    }
}

/// The most entries of a tabulated spot or noise lattice; larger lattices are hashed per
/// lookup as [`Texture::color`] does.
const MAX_TABLE: usize = 1 << 18;

/// A texture prepared for evaluation: spot centres and noise lattice values, which
/// [`Texture::color`] hashes at every lookup (4 splitmix rounds per value, 48 values per
/// three-octave noise colour), are read from tables of the same `hash01` values, so every
/// colour is the same bit for bit.
#[derive(Clone, Debug, PartialEq)]
enum Compiled {
    /// Evaluated as [`Texture::color`].
    Plain(Texture),
    Spots {
        nu: i64,
        nv: i64,
        r2: f32,
        /// Jitter (x, y) of cell (i, j) at `j·nu + i`.
        centres: Vec<[f32; 2]>,
        a: Vec3A,
        b: Vec3A,
    },
    Noise {
        nu: i64,
        nv: i64,
        /// Per octave o, the lattice values of the (nu·2ᵒ) × (nv·2ᵒ) lattice, row-major in j.
        lattice: Vec<Vec<f32>>,
        a: Vec3A,
        b: Vec3A,
    },
    Product(Box<Compiled>, Box<Compiled>),
}

impl Compiled {
    fn new(t: &Texture) -> Compiled {
        match t {
            Texture::Spots {
                u,
                v,
                radius,
                seed,
                a,
                b,
            } => {
                let (nu, nv) = (cells(*u), cells(*v));
                if (nu * nv) as usize > MAX_TABLE {
                    return Compiled::Plain(t.clone());
                }
                let mut centres = Vec::with_capacity((nu * nv) as usize);
                for j in 0..nv {
                    for i in 0..nu {
                        centres.push([hash01(*seed, i, j, 0), hash01(*seed, i, j, 1)]);
                    }
                }
                Compiled::Spots {
                    nu,
                    nv,
                    r2: (radius.get() as f32).powi(2),
                    centres,
                    a: c3(a),
                    b: c3(b),
                }
            }
            Texture::Noise {
                u,
                v,
                octaves,
                seed,
                a,
                b,
            } => {
                let (nu, nv) = (cells(*u), cells(*v));
                let octaves = (*octaves).clamp(1, 8);
                let total: usize = (0..octaves)
                    .map(|o| ((nu << o) as usize).saturating_mul((nv << o) as usize))
                    .fold(0usize, usize::saturating_add);
                if total > MAX_TABLE {
                    return Compiled::Plain(t.clone());
                }
                let lattice = (0..octaves)
                    .map(|o| {
                        let (mu, mv) = (nu << o, nv << o);
                        let mut l = Vec::with_capacity((mu * mv) as usize);
                        for j in 0..mv {
                            for i in 0..mu {
                                l.push(hash01(*seed, i, j, 2 + o as u64));
                            }
                        }
                        l
                    })
                    .collect();
                Compiled::Noise {
                    nu,
                    nv,
                    lattice,
                    a: c3(a),
                    b: c3(b),
                }
            }
            Texture::Product(a, b) => {
                Compiled::Product(Box::new(Compiled::new(a)), Box::new(Compiled::new(b)))
            }
            _ => Compiled::Plain(t.clone()),
        }
    }

    /// [`Texture::color`], the same operations with the hashes looked up.
    #[cfg(test)]
    fn color(&self, uv: Vec2) -> Vec3A {
        match self {
            Compiled::Plain(t) => t.color(uv),
            Compiled::Spots {
                nu,
                nv,
                r2,
                centres,
                a,
                b,
            } => table_spots(*nu, *nv, *r2, centres, *a, *b, uv),
            Compiled::Noise {
                nu,
                nv,
                lattice,
                a,
                b,
            } => table_noise(*nu, *nv, lattice, *a, *b, uv),
            Compiled::Product(a, b) => a.color(uv) * b.color(uv),
        }
    }

    /// [`Compiled::color`] at every point of `uv` (the match once per batch, not per point).
    fn colors(&self, uv: &[Vec2], out: &mut [Vec3A]) {
        match self {
            Compiled::Plain(t) => {
                for (o, &p) in out.iter_mut().zip(uv) {
                    *o = t.color(p);
                }
            }
            Compiled::Spots {
                nu,
                nv,
                r2,
                centres,
                a,
                b,
            } => {
                for (o, &p) in out.iter_mut().zip(uv) {
                    *o = table_spots(*nu, *nv, *r2, centres, *a, *b, p);
                }
            }
            Compiled::Noise {
                nu,
                nv,
                lattice,
                a,
                b,
            } => {
                for (o, &p) in out.iter_mut().zip(uv) {
                    *o = table_noise(*nu, *nv, lattice, *a, *b, p);
                }
            }
            Compiled::Product(a, b) => {
                a.colors(uv, out);
                let mut second = vec![Vec3A::ZERO; uv.len()];
                b.colors(uv, &mut second);
                for (o, s) in out.iter_mut().zip(second) {
                    *o *= s;
                }
            }
        }
    }
}

/// [`Texture::Spots`]' colour at wrapped (u, v) on an `nu` × `nv` grid of cells, `centre`
/// giving the jitter of cell (i, j).
#[allow(clippy::too_many_arguments)]
#[inline]
fn spots_color(
    nu: i64,
    nv: i64,
    r2: f32,
    centre: impl Fn(i64, i64) -> [f32; 2],
    a: Vec3A,
    b: Vec3A,
    u: f32,
    v: f32,
) -> Vec3A {
    let (x, y) = (u * nu as f32, v * nv as f32);
    let (ci, cj) = (x.floor() as i64, y.floor() as i64);
    for dj in -1..=1 {
        for di in -1..=1 {
            let (i, j) = (ci + di, cj + dj);
            let c = centre(i.rem_euclid(nu), j.rem_euclid(nv));
            let cx = i as f32 + c[0];
            let cy = j as f32 + c[1];
            if (x - cx).powi(2) + (y - cy).powi(2) < r2 {
                return b;
            }
        }
    }
    a
}

/// [`Texture::Noise`]' colour at wrapped (u, v): `octaves` octaves of the `nu` × `nv`
/// lattice, `value(o, i, j)` the value of octave o at lattice point (i, j).
#[allow(clippy::too_many_arguments)]
#[inline]
fn noise_color(
    nu: i64,
    nv: i64,
    octaves: u32,
    value: impl Fn(u32, i64, i64) -> f32,
    a: Vec3A,
    b: Vec3A,
    u: f32,
    v: f32,
) -> Vec3A {
    let (mut amp, mut total, mut sum) = (1.0f32, 0.0f32, 0.0f32);
    for o in 0..octaves {
        let (mu, mv) = (nu << o, nv << o);
        let (x, y) = (u * mu as f32, v * mv as f32);
        let (i, j) = (x.floor() as i64, y.floor() as i64);
        let s = |t: f32| t * t * (3.0 - 2.0 * t);
        let (fx, fy) = (s(x - i as f32), s(y - j as f32));
        let at = |i: i64, j: i64| value(o, i.rem_euclid(mu), j.rem_euclid(mv));
        let top = at(i, j) * (1.0 - fx) + at(i + 1, j) * fx;
        let bot = at(i, j + 1) * (1.0 - fx) + at(i + 1, j + 1) * fx;
        sum += amp * (top * (1.0 - fy) + bot * fy);
        total += amp;
        amp *= 0.5;
    }
    let t = sum / total;
    a * (1.0 - t) + b * t
}

/// The tabulated forms' lookups.
#[inline]
fn table_spots(
    nu: i64,
    nv: i64,
    r2: f32,
    centres: &[[f32; 2]],
    a: Vec3A,
    b: Vec3A,
    uv: Vec2,
) -> Vec3A {
    let centre = |i: i64, j: i64| centres[(j * nu + i) as usize];
    spots_color(nu, nv, r2, centre, a, b, wrap(uv.x), wrap(uv.y))
}

#[inline]
fn table_noise(nu: i64, nv: i64, lattice: &[Vec<f32>], a: Vec3A, b: Vec3A, uv: Vec2) -> Vec3A {
    let value = |o: u32, i: i64, j: i64| lattice[o as usize][(j * (nu << o) + i) as usize];
    noise_color(
        nu,
        nv,
        lattice.len() as u32,
        value,
        a,
        b,
        wrap(uv.x),
        wrap(uv.y),
    )
}

/// The four default shell textures, in the roles of the chapter's Fig 10.12.
#[derive(Clone, Debug, PartialEq)]
pub struct ShellTextures {
    /// The main body whorl (gradient-interpolated on the whorl sections, with a
    /// [`Support::HelicoSpiral`]): pale cream with five subtle light-tan spiral bands along
    /// the growth direction (bands in the angle around the generating curve), mottled by
    /// noise.
    pub body: Texture,
    /// The spines of the varices (field-interpolated on their segments or cones): cream at
    /// the base darkening to dark brown rings toward the tip (stripes along the spine).
    pub varix_spines: Texture,
    /// The axial canal spines (field-interpolated): tan, with dark brown rings.
    pub canal_spines: Texture,
    /// The bumps (field-interpolated on their points): cream with faint tan spots.
    pub bumps: Texture,
}

// The defaults aim at the real shell: a pale cream body with a few subtle,
// light-tan spiral bands, darker brown spines, faint spots on the bumps.
const PALE_BODY: [f64; 3] = [0.84, 0.76, 0.64];
const TAN: [f64; 3] = [0.58, 0.44, 0.30];
const SPINE_BASE: [f64; 3] = [0.60, 0.45, 0.31];
const BROWN: [f64; 3] = [0.30, 0.15, 0.07];
const BUMP_CREAM: [f64; 3] = [0.82, 0.73, 0.60];

/// The default shell textures (procedural; see [`ShellTextures`]).
pub fn shell_textures() -> ShellTextures {
    let col = |c: [f64; 3]| Color::try_from(c).expect("colour");
    let p = |v: f64| Positive::try_from(v).expect("positive");
    ShellTextures {
        body: Texture::Product(
            Box::new(Texture::Bands {
                count: p(5.0),
                width: fin(0.3),
                a: col(PALE_BODY),
                b: col(TAN),
            }),
            Box::new(Texture::Noise {
                u: p(8.0),
                v: p(4.0),
                octaves: 3,
                seed: 1012,
                a: col([0.88, 0.88, 0.88]),
                b: col([1.0, 1.0, 1.0]),
            }),
        ),
        varix_spines: Texture::Stripes {
            count: p(3.0),
            width: fin(0.4),
            a: col(SPINE_BASE),
            b: col(BROWN),
        },
        canal_spines: Texture::Stripes {
            count: p(4.0),
            width: fin(0.3),
            a: col(SPINE_BASE),
            b: col(BROWN),
        },
        bumps: Texture::Spots {
            u: p(6.0),
            v: p(3.0),
            radius: p(0.25),
            seed: 10_124,
            a: col(BUMP_CREAM),
            b: col(TAN),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::murex::{MurexParams, section_support};

    /// The tabulated spots and noise give `Texture::color`'s colours bit for bit, point by
    /// point and in batches, over the default shell textures and lattices of other sizes.
    #[test]
    fn tabulated_textures_match_the_hashed_ones() {
        let col = |c: [f64; 3]| Color::try_from(c).unwrap();
        let pos = |v: f64| Positive::try_from(v).unwrap();
        let t = shell_textures();
        let mut textures = vec![t.body, t.varix_spines, t.canal_spines, t.bumps];
        for (u, v, o) in [(1.0, 1.0, 1), (3.0, 7.0, 8), (13.0, 2.0, 4)] {
            textures.push(Texture::Noise {
                u: pos(u),
                v: pos(v),
                octaves: o,
                seed: 77,
                a: col([0.1, 0.2, 0.3]),
                b: col([0.9, 0.5, 0.0]),
            });
            textures.push(Texture::Spots {
                u: pos(u),
                v: pos(v),
                radius: pos(0.4),
                seed: 5,
                a: col([0.1, 0.2, 0.3]),
                b: col([0.9, 0.5, 0.0]),
            });
        }
        let mut s = 12345u64;
        let mut r = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            ((s >> 40) as f32 / (1u64 << 24) as f32) * 6.0 - 3.0
        };
        let uv: Vec<Vec2> = (0..20_000).map(|_| Vec2::new(r(), r())).collect();
        for t in &textures {
            let m = Mapped::new(t, Uv([2.0, 0.5]), Uv([0.25, -0.125]));
            let mut batch = uv.clone();
            let mut out = vec![Vec3A::ZERO; uv.len()];
            m.colors(&mut batch, &mut out);
            for (k, &p) in uv.iter().enumerate() {
                let want = t.color(p * m.repeat + m.offset);
                let bits = |c: Vec3A| c.to_array().map(f32::to_bits);
                assert_eq!(bits(m.color(p)), bits(want), "{t:?} at {p}");
                assert_eq!(bits(out[k]), bits(want), "{t:?} batch at {p}");
            }
        }
    }

    /// The murex body texture on every whorl section's helico-spiral support, at points
    /// spread around the shell: the parameterisation with the polynomial sin, cos and exp
    /// against the one with libm's gives the same colours within 1/255 (and texture
    /// coordinates within 1e-6).
    #[test]
    fn spiral_parameterisation_matches_libm() {
        let p = MurexParams::default();
        let body = Mapped::new(&shell_textures().body, Uv::ONE, Uv::ZERO);
        let (mut worst_uv, mut worst_colour, mut points, mut same) = (0.0f32, 0.0f32, 0, 0);
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        let mut r = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for w in 0..p.w_count {
            for v in 1..=p.v_count {
                let Support::HelicoSpiral {
                    beta,
                    rho,
                    r0,
                    from,
                    to,
                } = section_support(&p, w, v).unwrap()
                else {
                    unreachable!("the body's support is a helico-spiral")
                };
                let SupportShape::Spiral(sp) = SupportShape::spiral(
                    beta.get(),
                    rho.get().ln(),
                    r0.get(),
                    from.get(),
                    to.get(),
                ) else {
                    unreachable!()
                };
                let (ln_rho, r0, from, to, cot) = (sp.ln_rho, sp.r0, sp.from, sp.to, sp.cot);
                for _ in 0..4000 {
                    // A curve point in (and a little beyond) the range, moved off the curve by
                    // up to its radius.
                    let th = from - 30.0 + (to - from + 60.0) * r();
                    let rad = r0 * (ln_rho / 360.0 * th).exp();
                    let t = th.to_radians();
                    let c = glam::DVec3::new(rad * t.cos(), rad * cot, -rad * t.sin());
                    let d = glam::DVec3::new(r() - 0.5, r() - 0.5, r() - 0.5) * (2.0 * rad);
                    let q = (c + d).as_vec3();
                    let q = Vec3A::new(q.x, q.y, q.z);
                    let a = spiral_uv::<false>(&sp, q);
                    let b = spiral_uv::<true>(&sp, q);
                    worst_uv = worst_uv.max((a - b).abs().max_element());
                    let (ca, cb) = (body.color(a), body.color(b));
                    worst_colour = worst_colour.max((ca - cb).abs().max_element());
                    points += 1;
                    same += (ca == cb) as usize;
                }
            }
        }
        eprintln!(
            "spiral: {points} points, uv within {worst_uv:e}, colours within {:e} / 255, {same} identical",
            worst_colour * 255.0
        );
        assert!(
            worst_uv <= 1e-6,
            "texture coordinates differ by {worst_uv:e}"
        );
        assert!(
            worst_colour <= 1.0 / 255.0,
            "colours differ by {} / 255",
            worst_colour * 255.0
        );
        // Nearly every colour is the same bit for bit.
        assert!(
            same * 1000 >= points * 999,
            "{same} of {points} colours identical"
        );
    }
}
