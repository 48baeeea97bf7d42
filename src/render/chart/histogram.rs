//! The histogram plot of a thickness [`Report`]: bars of the measured interior voxels per
//! thickness bin, axes with ticks and labels in world units, the `--min` threshold as a red
//! line and the saturated count as a note; and the thickness profile of a [`ProfileRow`]
//! table ([`draw_profile`]: the median against the angle, with the quartiles as a band). Drawn into an RGB buffer with a built-in 5×7
//! bitmap font and written as PNG (atomically).

use crate::color::{PngStyle, encode_rgb8_png};
use crate::render::text::glyph;
use std::io;
use std::path::Path;

use crate::level_set::thickness::report::{ProfileRow, Report, nice_step};

/// Look of the plot.
#[derive(Clone, Debug, PartialEq)]
pub struct HistogramStyle {
    /// Width in pixels (at least 320).
    pub width: u32,
    /// Height in pixels (at least 240).
    pub height: u32,
    /// The title line.
    pub title: String,
}

impl Default for HistogramStyle {
    fn default() -> Self {
        HistogramStyle {
            width: 960,
            height: 600,
            title: "LOCAL THICKNESS".to_string(),
        }
    }
}

/// An 8-bit RGB picture, rows top to bottom.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width × height × 3` bytes.
    pub rgb: Vec<u8>,
}

type Rgb = [u8; 3];
const WHITE: Rgb = [255, 255, 255];
const BLACK: Rgb = [20, 20, 20];
const GREY: Rgb = [225, 225, 225];
const BAR: Rgb = [70, 120, 190];
const BAR_EDGE: Rgb = [40, 75, 130];
const RED: Rgb = [210, 40, 30];

impl Image {
    fn new(width: u32, height: u32) -> Image {
        Image::blank(width, height, WHITE)
    }

    /// A picture of one colour.
    pub fn blank(width: u32, height: u32, color: [u8; 3]) -> Image {
        Image {
            width,
            height,
            rgb: color.repeat((width * height) as usize),
        }
    }

    /// Fills the inclusive pixel rectangle between two corners (clipped to the picture).
    pub fn fill_rect(&mut self, x0: i32, y0: i32, x1: i32, y1: i32, color: [u8; 3]) {
        self.rect(x0, y0, x1, y1, color);
    }

    /// Draws `s` with the built-in 5×7 font (upper case), top-left at (x, y), `scale`
    /// pixels per font pixel; returns its width in pixels.
    pub fn draw_text(&mut self, x: i32, y: i32, s: &str, scale: i32, color: [u8; 3]) -> i32 {
        self.text(x, y, s, scale.max(1), color, false)
    }

    fn put(&mut self, x: i32, y: i32, c: Rgb) {
        if x >= 0 && y >= 0 && (x as u32) < self.width && (y as u32) < self.height {
            let i = ((y as u32 * self.width + x as u32) * 3) as usize;
            self.rgb[i..i + 3].copy_from_slice(&c);
        }
    }

    fn rect(&mut self, x0: i32, y0: i32, x1: i32, y1: i32, c: Rgb) {
        for y in y0.min(y1)..=y0.max(y1) {
            for x in x0.min(x1)..=x0.max(x1) {
                self.put(x, y, c);
            }
        }
    }

    /// The pixel at (x, y).
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let i = ((y * self.width + x) * 3) as usize;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// Text at (x, y) (top-left), `scale` pixels per font pixel; `vertical` runs it bottom
    /// to top. Returns the advance in pixels.
    fn text(&mut self, x: i32, y: i32, s: &str, scale: i32, c: Rgb, vertical: bool) -> i32 {
        let mut pen = 0;
        for ch in s.chars() {
            let g = glyph(ch);
            for (row, bits) in g.iter().enumerate() {
                for col in 0..5 {
                    if bits >> (4 - col) & 1 == 1 {
                        for sy in 0..scale {
                            for sx in 0..scale {
                                let (gx, gy) = (pen + col * scale + sx, row as i32 * scale + sy);
                                if vertical {
                                    self.put(x + gy, y - gx, c);
                                } else {
                                    self.put(x + gx, y + gy, c);
                                }
                            }
                        }
                    }
                }
            }
            pen += 6 * scale;
        }
        pen
    }
}

impl Image {
    /// The y axis and the x axis of the plot box `[left, right, top, bottom]`, `s` pixels
    /// thick.
    fn axes(&mut self, plot: [i32; 4], s: i32) {
        let [left, right, top, bottom] = plot;
        self.rect(left, top, left + s - 1, bottom, BLACK);
        self.rect(left, bottom, right, bottom + s - 1, BLACK);
    }

    /// One x tick at pixel column `x` below the axis at row `bottom`, with its label centred
    /// under it.
    fn x_tick(&mut self, x: i32, bottom: i32, s: i32, label: &str) {
        self.rect(x, bottom, x + s - 1, bottom + 4 * s, BLACK);
        self.text(
            x - text_width(label, s) / 2,
            bottom + 7 * s,
            label,
            s,
            BLACK,
            false,
        );
    }

    /// The y ticks (`ys`: pixel row and label) left of the plot box `[left, right, top,
    /// bottom]`, and the x and y axis titles `titles`.
    fn y_axis_and_labels(
        &mut self,
        plot: [i32; 4],
        s: i32,
        ys: &[(i32, String)],
        titles: [&str; 2],
    ) {
        let [left, right, top, bottom] = plot;
        for (y, l) in ys {
            self.rect(left - 4 * s, *y, left, y + s - 1, BLACK);
            self.text(
                left - 6 * s - text_width(l, s),
                y - 3 * s,
                l,
                s,
                BLACK,
                false,
            );
        }
        let [xl, yl] = titles;
        self.text(
            (left + right - text_width(xl, s)) / 2,
            bottom + 20 * s,
            xl,
            s,
            BLACK,
            false,
        );
        self.text(
            6 * s,
            (top + bottom + text_width(yl, s)) / 2,
            yl,
            s,
            BLACK,
            true,
        );
    }
}

/// Width in pixels of `s` at `scale`.
fn text_width(s: &str, scale: i32) -> i32 {
    s.chars().count() as i32 * 6 * scale - scale
}

/// `v` with as many decimals as a tick step of `step` needs.
fn label(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    let s = format!("{v:.decimals$}");
    if s.starts_with('-') && s.trim_start_matches(['-', '0', '.']).is_empty() {
        s[1..].to_string()
    } else {
        s
    }
}

/// `v` to `digits` significant digits (no exponent).
fn significant(v: f64, digits: i32) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    let decimals = (digits - 1 - mag).max(0) as usize;
    format!("{v:.decimals$}")
}

/// Tick positions 0, step, 2·step, … ≤ max with about `n` ticks.
fn ticks(max: f64, n: usize) -> (f64, Vec<f64>) {
    let step = nice_step(max / n as f64);
    let k = (max / step + 1e-9).floor() as usize;
    (step, (0..=k).map(|i| i as f64 * step).collect())
}

/// A chart's blank canvas for `style` (at least 320×240), its text scale (2 from 800 pixels
/// wide) and its plot area `[left, right, top, bottom]` in pixels.
fn canvas(style: &HistogramStyle) -> (Image, i32, [i32; 4]) {
    let (w, h) = (style.width.max(320), style.height.max(240));
    let s = if w >= 800 { 2 } else { 1 };
    let plot = [
        28 * s + 60 * s,
        w as i32 - 24 * s,
        44 * s,
        h as i32 - 40 * s,
    ];
    (Image::new(w, h), s, plot)
}

/// Draws the histogram of `report` (see the module doc).
pub fn draw_histogram(report: &Report, style: &HistogramStyle) -> Image {
    let (mut img, s, [left, right, top, bottom]) = canvas(style);
    // Title and summary.
    img.text(left, 8 * s, &style.title, s, BLACK, false);
    let summary = match (report.mean, report.std, report.min, report.max) {
        (Some(m), Some(sd), Some(lo), Some(hi)) => format!(
            "N = {}  MEAN {}  STD {}  MIN {}  MAX {}",
            report.measured_voxels,
            significant(m, 4),
            significant(sd, 2),
            significant(lo, 4),
            significant(hi, 4)
        ),
        _ => "NO MEASURED VOXELS".to_string(),
    };
    img.text(left, 8 * s + 10 * s, &summary, s, BLACK, false);
    if report.saturated.voxels > 0 {
        let note = match report.saturated.at_least {
            Some(b) => format!(
                "SATURATED: {} VOXELS (>= {})",
                report.saturated.voxels,
                significant(b, 4)
            ),
            None => format!("SATURATED: {} VOXELS", report.saturated.voxels),
        };
        let tw = text_width(&note, s);
        img.text(right - tw, 8 * s + 20 * s, &note, s, RED, false);
    }

    let xmax = report
        .histogram
        .last()
        .map_or(1.0, |b| b.hi)
        .max(report.min_thickness.unwrap_or(0.0) * 1.05)
        .max(1e-12);
    let ymax_count = report
        .histogram
        .iter()
        .map(|b| b.count)
        .max()
        .unwrap_or(0)
        .max(1) as f64;
    let (ystep, yt) = ticks(ymax_count, 5);
    let ymax = (ymax_count / ystep).ceil() * ystep;
    let (xstep, xt) = ticks(xmax, 8);
    let px = |v: f64| left + ((v / xmax) * (right - left) as f64).round() as i32;
    let py = |c: f64| bottom - ((c / ymax) * (bottom - top) as f64).round() as i32;

    // Grid lines, bars, axes.
    for &t in &yt {
        img.rect(left, py(t), right, py(t), GREY);
    }
    for b in &report.histogram {
        if b.count == 0 {
            continue;
        }
        let (x0, x1, y) = (px(b.lo), px(b.hi), py(b.count as f64));
        img.rect(x0, y, x1, bottom, BAR);
        img.rect(x0, y, x1, y, BAR_EDGE);
        img.rect(x0, y, x0, bottom, BAR_EDGE);
        img.rect(x1, y, x1, bottom, BAR_EDGE);
    }
    img.axes([left, right, top, bottom], s);
    for &t in &xt {
        img.x_tick(px(t), bottom, s, &label(t, xstep));
    }
    let ys: Vec<(i32, String)> = yt.iter().map(|&t| (py(t), label(t, ystep))).collect();
    img.y_axis_and_labels(
        [left, right, top, bottom],
        s,
        &ys,
        ["THICKNESS (WORLD UNITS)", "VOXELS"],
    );

    // The minimum thickness.
    if let Some(m) = report.min_thickness {
        let x = px(m);
        let mut y = top;
        while y < bottom {
            img.rect(x, y, x + s - 1, (y + 5 * s).min(bottom), RED);
            y += 9 * s;
        }
        let l = format!("MIN {}", significant(m, 4));
        let lw = text_width(&l, s);
        let lx = if x + 4 * s + lw <= right {
            x + 4 * s
        } else {
            x - 4 * s - lw
        };
        img.text(lx, top + 2 * s, &l, s, RED, false);
    }
    img
}

const BAND: Rgb = [190, 210, 235];

/// Draws the thickness profile `rows` (angles in degrees): per row the interquartile range
/// as a light band, the median as a dark line, the area-weighted mean as dots; axes in
/// degrees and world units. `style.title` is the title line.
pub fn draw_profile(rows: &[ProfileRow], style: &HistogramStyle) -> Image {
    let (mut img, s, [left, right, top, bottom]) = canvas(style);
    img.text(left, 8 * s, &style.title, s, BLACK, false);
    let pts: usize = rows.iter().map(|r| r.points).sum();
    let summary = format!(
        "{} POINTS, {} ROWS: MEDIAN LINE, QUARTILE BAND, MEAN DOTS",
        pts,
        rows.len()
    );
    img.text(left, 8 * s + 10 * s, &summary, s, BLACK, false);
    let (x0v, x1v) = match (rows.first(), rows.last()) {
        (Some(a), Some(b)) => (a.lo, b.hi),
        _ => (0.0, 360.0),
    };
    let ymax_v = rows
        .iter()
        .map(|r| r.p75.max(r.mean))
        .fold(0.0f64, f64::max)
        .max(1e-12)
        * 1.1;
    let (ystep, yt) = ticks(ymax_v, 5);
    let ymax = (ymax_v / ystep).ceil() * ystep;
    let span = (x1v - x0v).max(1e-9);
    let (xstep, _) = ticks(span, 8);
    let px = |v: f64| left + (((v - x0v) / span) * (right - left) as f64).round() as i32;
    let py = |c: f64| bottom - ((c / ymax) * (bottom - top) as f64).round() as i32;
    for &t in &yt {
        img.rect(left, py(t), right, py(t), GREY);
    }
    for r in rows {
        img.rect(px(r.lo), py(r.p75), px(r.hi), py(r.p25), BAND);
    }
    // The median: a line through the rows' centres (a gap where a row is missing).
    let mut prev: Option<(f64, i32, i32)> = None;
    for r in rows {
        let (x, y) = (px(0.5 * (r.lo + r.hi)), py(r.median));
        if let Some((hi, xp, yp)) = prev
            && (hi - r.lo).abs() < 1e-9
        {
            let n = (x - xp).abs().max((y - yp).abs()).max(1);
            for k in 0..=n {
                let xi = xp + (x - xp) * k / n;
                let yi = yp + (y - yp) * k / n;
                img.rect(xi, yi, xi + s - 1, yi + s - 1, BAR_EDGE);
            }
        }
        prev = Some((r.hi, x, y));
    }
    for r in rows {
        let (x, y) = (px(0.5 * (r.lo + r.hi)), py(r.mean));
        img.rect(x - s, y - s, x + s, y + s, RED);
    }
    img.axes([left, right, top, bottom], s);
    let mut t = (x0v / xstep).ceil() * xstep;
    while t <= x1v + 1e-9 {
        img.x_tick(px(t), bottom, s, &label(t, xstep));
        t += xstep;
    }
    let ys: Vec<(i32, String)> = yt.iter().map(|&t| (py(t), label(t, ystep))).collect();
    img.y_axis_and_labels(
        [left, right, top, bottom],
        s,
        &ys,
        ["GROWTH ANGLE THETA (DEGREES)", "THICKNESS (WORLD UNITS)"],
    );
    img
}

/// Draws the profile `rows` and writes it to `path` as PNG, atomically.
pub fn write_profile_png(
    path: &Path,
    rows: &[ProfileRow],
    style: &HistogramStyle,
) -> io::Result<()> {
    let img = draw_profile(rows, style);
    crate::file::write_atomic(path, |w| encode_png(&img, w))
}

/// Encodes `img` as a chart PNG ([`PngStyle::CHART`]) into `w`.
pub fn encode_png<W: io::Write>(img: &Image, w: W) -> io::Result<()> {
    encode_rgb8_png(w, img.width, img.height, &img.rgb, PngStyle::CHART).map_err(io::Error::other)
}

/// Draws the histogram of `report` and writes it to `path` as PNG, atomically.
pub fn write_histogram_png(path: &Path, report: &Report, style: &HistogramStyle) -> io::Result<()> {
    let img = draw_histogram(report, style);
    crate::file::write_atomic(path, |w| encode_png(&img, w))
}
