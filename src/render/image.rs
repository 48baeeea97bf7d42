//! Rendered images: the beauty and the per-pixel layers (AOVs), and their PNG and EXR
//! writers. Both writers go through [`crate::file::write_atomic`]; the layers and EXR
//! channels are described on [`Image`].

use std::io::{self, Write};
use std::path::Path;

use super::RenderError;
use super::camera::Camera;
use super::shade::shoulder;
use super::trace::TraceStats;
use crate::color::{PngStyle, encode_rgb8_png, linear_to_srgb};

/// The part id stored where a ray misses.
pub const MISS_PART: i32 = -1;

/// A rendered image with its layers.
///
/// # Layers
/// Row-major, `y` down, one value per pixel, taken from the ray through the pixel's centre
/// (the beauty of edge pixels averages supersamples):
/// - `beauty`: linear RGB, background included;
/// - `depth`: distance along the centre ray from the eye to the surface, world units;
///   `+∞` where the ray misses;
/// - `normal`: unit world-space normal; `(0, 0, 0)` on misses;
/// - `part`: part id of the nearest band voxel; [`MISS_PART`] on misses (0 on hits when the
///   level set has no part grid);
/// - `thickness` (when rendered with a thickness grid): the grid's value at the hit; 0 on
///   misses.
///
/// # EXR channels
/// One part, scanlines, ZIP, f32 samples, named by the `layer.channel` convention that
/// compositors (and Blender's multilayer reader) group into layers: `R`, `G`, `B` (beauty),
/// `depth.Z`, `normal.X`, `normal.Y`, `normal.Z`, `part.id` (float, −1 on misses) and
/// `thickness.T` when present.
#[derive(Clone, Debug)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear RGB, background included.
    pub beauty: Vec<[f32; 3]>,
    /// Distance along the centre ray to the surface (world units); `+∞` on misses.
    pub depth: Vec<f32>,
    /// Unit world-space normal; zero on misses.
    pub normal: Vec<[f32; 3]>,
    /// Part id; [`MISS_PART`] on misses.
    pub part: Vec<i32>,
    /// Thickness at the hit (when a thickness grid was given); 0 on misses.
    pub thickness: Option<Vec<f32>>,
    /// The camera that made the image (its [`Camera::pixel_ray`] is each pixel's centre ray).
    pub camera: Camera,
    /// Tracing work.
    pub stats: TraceStats,
}

/// Encodes `RGBRGB…` 8-bit sRGB rows (`width · height · 3` bytes, such as
/// [`Image::to_srgb8`] or panels of several images side by side) as a picture PNG
/// ([`PngStyle::PICTURE`]).
pub fn encode_srgb8_png<W: Write>(
    w: W,
    width: u32,
    height: u32,
    rgb: &[u8],
) -> Result<(), png::EncodingError> {
    encode_rgb8_png(w, width, height, rgb, PngStyle::PICTURE)
}

/// Writes [`encode_srgb8_png`]'s PNG atomically.
pub fn write_srgb8_png(
    path: &Path,
    width: u32,
    height: u32,
    rgb: &[u8],
) -> Result<(), RenderError> {
    crate::file::write_atomic(path, |w| {
        encode_srgb8_png(w, width, height, rgb).map_err(io::Error::other)
    })
    .map_err(|source| RenderError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// A 4×4 ordered-dither threshold in `(−½, ½)` steps of one 8-bit level.
#[inline]
fn dither(x: u32, y: u32) -> f32 {
    const BAYER: [u8; 16] = [0, 8, 2, 10, 12, 4, 14, 6, 3, 11, 1, 9, 15, 7, 13, 5];
    (BAYER[((y & 3) * 4 + (x & 3)) as usize] as f32 + 0.5) / 16.0 - 0.5
}

impl Image {
    /// Index of pixel `(x, y)` in the layer vectors.
    #[inline]
    pub fn index(&self, x: u32, y: u32) -> usize {
        y as usize * self.width as usize + x as usize
    }

    /// Whether the centre ray of pixel `(x, y)` hit the surface.
    #[inline]
    pub fn is_hit(&self, x: u32, y: u32) -> bool {
        self.depth[self.index(x, y)].is_finite()
    }

    /// Pixels whose centre ray hit the surface.
    pub fn hit_count(&self) -> usize {
        self.depth.iter().filter(|d| d.is_finite()).count()
    }

    /// The beauty as 8-bit sRGB, `RGBRGB…` row by row: linear values through
    /// [`shoulder`] (identity below 0.8, so the background is exact) and
    /// the sRGB curve, with a 4×4 ordered dither of one level (so gradients do not band).
    pub fn to_srgb8(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.beauty.len() * 3);
        for y in 0..self.height {
            for x in 0..self.width {
                let c = self.beauty[self.index(x, y)];
                let d = dither(x, y);
                for v in c {
                    out.push(
                        (linear_to_srgb(shoulder(v)) * 255.0 + 0.5 + d).clamp(0.0, 255.0) as u8,
                    );
                }
            }
        }
        out
    }

    /// Encodes the beauty as an 8-bit sRGB PNG.
    pub fn encode_png<W: Write>(&self, w: W) -> Result<(), png::EncodingError> {
        encode_srgb8_png(w, self.width, self.height, &self.to_srgb8())
    }

    /// Writes the beauty as an 8-bit sRGB PNG, atomically.
    pub fn write_png(&self, path: &Path) -> Result<(), RenderError> {
        write_srgb8_png(path, self.width, self.height, &self.to_srgb8())
    }

    /// The EXR channels `(name, samples)` in the order listed on [`Image`].
    pub fn exr_channels(&self) -> Vec<(&'static str, Vec<f32>)> {
        let comp = |v: &[[f32; 3]], c: usize| v.iter().map(|p| p[c]).collect::<Vec<f32>>();
        let mut ch = vec![
            ("R", comp(&self.beauty, 0)),
            ("G", comp(&self.beauty, 1)),
            ("B", comp(&self.beauty, 2)),
            ("depth.Z", self.depth.clone()),
            ("normal.X", comp(&self.normal, 0)),
            ("normal.Y", comp(&self.normal, 1)),
            ("normal.Z", comp(&self.normal, 2)),
            ("part.id", self.part.iter().map(|&p| p as f32).collect()),
        ];
        if let Some(t) = &self.thickness {
            ch.push(("thickness.T", t.clone()));
        }
        ch
    }

    /// Encodes the beauty and layers as a single-part OpenEXR file (channels as listed on
    /// [`Image`]) into any seekable writer.
    pub fn encode_exr<W: Write + std::io::Seek>(&self, w: W) -> Result<(), exr::error::Error> {
        use exr::prelude::*;
        let size = (self.width as usize, self.height as usize);
        let channels: SmallVec<[AnyChannel<FlatSamples>; 4]> = self
            .exr_channels()
            .into_iter()
            .map(|(name, v)| AnyChannel::new(name, FlatSamples::F32(v)))
            .collect();
        let attrs = LayerAttributes {
            software_name: Some(Text::from(crate::file::CREATOR)),
            ..LayerAttributes::default()
        };
        let layer = Layer::new(
            size,
            attrs,
            Encoding::SMALL_LOSSLESS,
            AnyChannels::sort(channels),
        );
        exr::image::Image::from_layer(layer).write().to_buffered(w)
    }

    /// Writes [`Image::encode_exr`]'s file atomically.
    pub fn write_exr(&self, path: &Path) -> Result<(), RenderError> {
        crate::file::write_atomic(path, |w| self.encode_exr(w).map_err(io::Error::other)).map_err(
            |source| RenderError::Write {
                path: path.to_path_buf(),
                source,
            },
        )
    }
}
