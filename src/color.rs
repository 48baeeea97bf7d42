//! Colours to and from bytes, written once for every stage: the sRGB transfer functions
//! (texture decoding, the renderer's pictures, the mesh writers' vertex colours) and the PNG
//! encoding of 8-bit sRGB pixels (the renderer's pictures and figures, the thickness charts).
//! Whorl's colours are linear RGB everywhere else. Depends on no other module of Whorl, so
//! every stage can use it.

use std::io::Write;

/// How [`encode_rgb8_png`] writes a PNG.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PngStyle {
    /// Write the sRGB chunk (perceptual intent).
    pub srgb_chunk: bool,
    /// Compress as hard as the encoder can (else its default level).
    pub best_compression: bool,
}

impl PngStyle {
    /// Rendered pictures: the sRGB chunk and the best compression.
    pub const PICTURE: PngStyle = PngStyle {
        srgb_chunk: true,
        best_compression: true,
    };
    /// Charts (histograms, legends): plain, at the default compression.
    pub const CHART: PngStyle = PngStyle {
        srgb_chunk: false,
        best_compression: false,
    };
}

/// Encodes `RGBRGB…` 8-bit sRGB rows (`width · height · 3` bytes) as a PNG into `w`.
pub fn encode_rgb8_png<W: Write>(
    w: W,
    width: u32,
    height: u32,
    rgb: &[u8],
    style: PngStyle,
) -> Result<(), png::EncodingError> {
    let mut enc = png::Encoder::new(w, width, height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    if style.srgb_chunk {
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    }
    if style.best_compression {
        enc.set_compression(png::Compression::Best);
    }
    let mut writer = enc.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()
}

/// sRGB decoding: an encoded value in `[0, 1]` to linear.
#[inline]
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// sRGB encoding: linear to an encoded value in `[0, 1]` (the input clamped to `[0, 1]`).
#[inline]
pub fn linear_to_srgb(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.0031308 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// Linear `[0, 1]` to an sRGB-encoded byte, rounded to nearest; non-finite values give 0.
#[inline]
pub fn linear_to_srgb8(c: f32) -> u8 {
    let c = if c.is_finite() { c } else { 0.0 };
    (linear_to_srgb(c) * 255.0 + 0.5) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trips() {
        for i in 0..=100 {
            let c = i as f32 / 100.0;
            assert!((linear_to_srgb(srgb_to_linear(c)) - c).abs() < 1e-5);
        }
    }

    #[test]
    fn bytes_match_the_standard_curve() {
        // IEC 61966-2-1: linear 0.5 encodes to 0.735357 (byte 188); the ends are 0 and 255.
        assert!((linear_to_srgb(0.5) - 0.735_357).abs() < 1e-5);
        assert_eq!(linear_to_srgb8(0.5), 188);
        assert_eq!((linear_to_srgb8(0.0), linear_to_srgb8(1.0)), (0, 255));
        assert_eq!((linear_to_srgb8(-1.0), linear_to_srgb8(2.0)), (0, 255));
        assert_eq!(
            (linear_to_srgb8(f32::NAN), linear_to_srgb8(f32::INFINITY)),
            (0, 0)
        );
    }
}
