//! Charts drawn with the renderer: the thickness histogram and profile (`histogram`), the colour scale
//! of thickness pictures ([`ColorScale`]: thin red through yellow and green to thick blue,
//! saturated purple), the surface colours it gives a level set ([`surface_colors`]) and its
//! legend ([`legend`]).

mod histogram;

use glam::{IVec3, Vec3};
use rayon::prelude::*;

pub use histogram::{
    HistogramStyle, Image as Plot, draw_histogram, draw_profile, encode_png, write_histogram_png,
    write_profile_png,
};

use crate::grid::Grid;
use crate::level_set::LevelSet;
use crate::level_set::thickness::{Measure, Report, Thickness};

/// The colour scale of the pictures: thin red, through yellow and green, to thick blue;
/// saturated places purple.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColorScale {
    /// The thickness at the thin end (red).
    pub lo: f64,
    /// The thickness at the thick end (blue).
    pub hi: f64,
}

/// sRGB control points of the scale, thin to thick.
pub const STOPS: [[f32; 3]; 5] = [
    [0.80, 0.10, 0.10],
    [0.96, 0.55, 0.12],
    [0.96, 0.88, 0.30],
    [0.35, 0.75, 0.55],
    [0.15, 0.35, 0.80],
];
/// sRGB colour of saturated places.
pub const SATURATED: [f32; 3] = [0.55, 0.30, 0.65];
/// sRGB colour where no thickness was found.
pub const NONE: [f32; 3] = [0.6, 0.6, 0.6];

/// Linear RGB of an sRGB colour.
pub fn lin(c: [f32; 3]) -> [f32; 3] {
    c.map(crate::color::srgb_to_linear)
}

impl ColorScale {
    /// From the surface map's range (the interior's if the surface has none).
    pub fn of(r: &Report) -> ColorScale {
        let lo = r.surface.min.or(r.min).unwrap_or(0.0);
        let hi = r.surface.max.or(r.max).unwrap_or(1.0).max(1e-12);
        // At least half the maximum wide, so that a nearly uniform wall does not show its
        // round-off as colours.
        let lo = lo.min(hi * 0.5).max(0.0);
        ColorScale { lo, hi }
    }

    /// sRGB colour at fraction `f` in [0, 1] of the scale.
    pub fn srgb_at(f: f64) -> [f32; 3] {
        let x = f.clamp(0.0, 1.0) as f32 * (STOPS.len() - 1) as f32;
        let i = (x.floor() as usize).min(STOPS.len() - 2);
        let u = x - i as f32;
        let (a, b) = (STOPS[i], STOPS[i + 1]);
        [
            a[0] + (b[0] - a[0]) * u,
            a[1] + (b[1] - a[1]) * u,
            a[2] + (b[2] - a[2]) * u,
        ]
    }

    /// Linear RGB colour of a measure.
    pub fn color(&self, m: Option<Measure>) -> [f32; 3] {
        lin(match m {
            Some(Measure::Value(v)) => Self::srgb_at((v as f64 - self.lo) / (self.hi - self.lo)),
            Some(Measure::Saturated(_)) => SATURATED,
            None => NONE,
        })
    }
}

/// Colours at the surface's active voxels: the thickness half a voxel inside the surface,
/// along the normal.
pub fn surface_colors(ls: &LevelSet, th: &Thickness, scale: &ColorScale) -> Grid<[f32; 3]> {
    let mut colors = ls.surface().topology_copy([0.0f32; 3]);
    let inv_h = (1.0 / ls.voxel_size()) as f32;
    let surface = &ls.surface();
    colors.par_leaves_mut().enumerate().for_each_init(
        || surface.accessor(),
        |acc, (li, mut leaf)| {
            let src = surface.leaf(li);
            for o in src.value_mask().iter_ones() {
                let p = src.coord_of(o);
                let g = Vec3::new(
                    acc.get(p + IVec3::X) - acc.get(p - IVec3::X),
                    acc.get(p + IVec3::Y) - acc.get(p - IVec3::Y),
                    acc.get(p + IVec3::Z) - acc.get(p - IVec3::Z),
                )
                .normalize_or_zero();
                let q = p.as_vec3() - g * (src.get(o) * inv_h + 0.5);
                leaf.set_value(o, scale.color(th.at_index(q)));
            }
        },
    );
    colors
}

/// The colour-scale legend: a vertical bar, thick at the top, with 5 labelled ticks in world
/// units, and the saturated swatch when a limit was set.
pub fn legend(scale: &ColorScale, saturation: Option<f32>, image_height: u32) -> Plot {
    let s = if image_height >= 600 { 2 } else { 1 };
    let bar_h = (image_height as i32 / 2).max(80);
    let (w, h) = (
        70 * s + 40,
        bar_h + 40 * s + if saturation.is_some() { 20 * s } else { 0 },
    );
    let mut img = Plot::blank(w as u32, h as u32, [255, 255, 255]);
    let black = [20, 20, 20];
    img.draw_text(6, 4, "THICKNESS", s, black);
    let (bx, by, bw) = (8, 14 * s, 14 * s);
    for y in 0..bar_h {
        let f = 1.0 - y as f64 / (bar_h - 1) as f64;
        let c = ColorScale::srgb_at(f).map(|v| (v * 255.0).round() as u8);
        img.fill_rect(bx, by + y, bx + bw, by + y, c);
    }
    let step = crate::level_set::thickness::report::nice_step((scale.hi - scale.lo) / 50.0);
    for k in 0..5 {
        let f = k as f64 / 4.0;
        let v = scale.lo + f * (scale.hi - scale.lo);
        let y = by + ((1.0 - f) * (bar_h - 1) as f64).round() as i32;
        img.fill_rect(bx + bw, y, bx + bw + 4 * s, y + s - 1, black);
        let decimals = if step >= 1.0 {
            0
        } else {
            (-step.log10().floor()) as usize
        };
        img.draw_text(
            bx + bw + 6 * s,
            y - 3 * s,
            &format!("{v:.decimals$}"),
            s,
            black,
        );
    }
    if let Some(b) = saturation {
        let y = by + bar_h + 8 * s;
        let c = SATURATED.map(|v| (v * 255.0).round() as u8);
        img.fill_rect(bx, y, bx + bw, y + 8 * s, c);
        img.draw_text(bx + bw + 6 * s, y, &format!(">= {b:.4}"), s, black);
    }
    img
}
