//! The preview renderer: sphere tracing on the sparse narrow-band level set, to a PNG and an
//! EXR with layers (beauty, depth, normal, part id, thickness).
//!
//! # Assumes
//! A valid narrow band ([`LevelSet`]'s guarantees, or a level set read from a `.vdb` with the
//! same shape): signed distance in world units, negative inside, background = band ≥ 1
//! voxel, every voxel within the band of the surface in a leaf, inside tiles ≤ 0. Attribute
//! grids, when given, have values at the band's active voxels.
//!
//! # What it does
//! - **Camera** ([`Frame`], [`Camera`]): perspective, y up, orbiting at an azimuth and
//!   elevation; it looks at the centre of the box of the inside voxels, from the smallest
//!   distance at which the corners of the per-leaf inside boxes fill `fill` of the image,
//!   then re-aims so that their projection is centred.
//! - **Tracing** (`trace`): trilinear φ, sphere-traced in band leaves, empty space jumped
//!   by an `Occupancy` pyramid of leaf cells (8³ … 4096³ blocks; the tree's own nodes when
//!   the region is too large for one), hits refined to ~10⁻³ voxel.
//! - **Shading** (`shade`): key light (Lambert + soft specular, shadow rays with a
//!   penumbra), fill and rim lights, sky/ground ambient darkened by ray-traced ambient
//!   occlusion, albedo from the colour grid (a cubic B-spline over the active voxels of the
//!   4³ around the hit, so colour edges stored per voxel do not step along the lattice),
//!   normals from a smoothed gradient of φ; a quiet gradient background. Linear RGB
//!   throughout; the PNG writer maps to sRGB.
//! - **Antialiasing**, adaptive, in two passes: every pixel's centre ray gives its layers
//!   and a first beauty (shaded with all its occlusion rays); then pixels whose centre ray
//!   differs from a neighbour's (hit/miss, a depth jump, a turn of the normal, a shadow edge)
//!   are re-rendered from `samples²` rays on a grid.
//! - **Layers** (`image`): depth is the distance along the centre ray from the eye (world
//!   units, +∞ on misses), world normals, part ids, thickness.
//!
//! # Guarantees
//! - Each pixel is computed from its own rays and the centre rays of its 8 neighbours only,
//!   so the image is identical at any thread count (work is split into 16×16-pixel tiles
//!   run by rayon, merged in tile order; the second pass starts after the first).
//! - Depth is the trilinear field's zero along the pixel's centre ray, refined to ~10⁻³
//!   voxel; on analytic shapes it lies within the level set's own error of the exact surface
//!   (the unit sphere sampled at 64 voxels: 0.02 voxel, `tests/render.rs`).
//! - Pixels whose centre ray and supersamples all miss hold exactly
//!   [`shade::background`] at the pixel centre.
//!
//! # Cost
//! Per pixel one camera ray, and on a hit one shadow ray and `ao_samples` occlusion rays;
//! per edge pixel in addition `samples²` camera rays, each hit with a shadow ray and
//! `ao_samples / samples²` occlusion rays (rounded up). A ray costs one bit
//! test per empty block it jumps (blocks grow to 4096³ away from the surface) plus a few
//! trilinear samples per band leaf it crosses; the normal 4 samples per hit, the albedo 64
//! colour-voxel reads per hit.
//! [`Image::stats`] counts rays, samples and jumps by block size.
//!
//! # Example
//! ```
//! use whorl::{blobtree::Model, level_set, models, render, sample};
//! let model = Model::compile(&models::builtin("sphere").unwrap()).unwrap();
//! let opts = sample::SampleOptions::for_resolution(&model, 32, 3.0).unwrap();
//! let ls = level_set::narrow_band(sample::sample(&model, &opts).unwrap(), &Default::default());
//! let image = render::render(&ls, &render::RenderOptions::new(64, 48)).unwrap();
//! assert!(image.is_hit(32, 24) && !image.is_hit(0, 0));
//! ```

mod camera;
pub mod chart;
mod image;
mod section;
mod shade;
mod text;
mod trace;

use std::path::PathBuf;

use glam::{DVec3, IVec3, Vec3A};
use rayon::prelude::*;

pub use camera::{Camera, View, fit_distance, fit_distance_points};
pub use image::{Image, MISS_PART, encode_srgb8_png, write_srgb8_png};
pub use section::{Plane, SectionSpec, SectionSpecError, centre, section};
pub use shade::{background, shoulder};
pub use text::{draw_text, line_height, text_width};
pub use trace::TraceStats;

use crate::grid::{Accessor, Grid, GridValue, Probe, TileLevel, Transform};
use crate::level_set::LevelSet;
use shade::{Lights, Surface};
use trace::{Field, Occupancy, clip, trace, visibility};

/// Edge of the pixel tiles that the work is split into.
pub const TILE: u32 = 16;

/// The largest occupancy pyramid (the tracer's empty-space skipping) built, in leaf cells
/// of its finest level (32 MB); larger regions skip empty space by the tree's nodes alone.
pub const MAX_OCCUPANCY_CELLS: u64 = 1 << 28;

/// The default material colour where no colour grid is given (linear RGB).
pub const DEFAULT_ALBEDO: [f32; 3] = [0.8, 0.8, 0.8];

/// Why a render could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// An option is out of range.
    #[error("{0}")]
    BadOption(String),
    /// Writing a file failed.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// How to render. Angles in degrees; see [`Camera`] for the orbit convention.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Azimuth about the y axis (0: camera on +z), degrees.
    pub azimuth: f64,
    /// Elevation (positive: camera above, looking down), degrees, within ±89.
    pub elevation: f64,
    /// Vertical field of view, degrees.
    pub fov_y: f64,
    /// Camera distance from the centre of the surface's box, world units, looking at that
    /// centre (`None`: framed, see [`Frame::camera`]).
    pub distance: Option<f64>,
    /// Fraction of the image (each axis) the surface fills at most when framed; the rest is
    /// margin.
    pub fill: f64,
    /// Supersamples per pixel along each axis for the beauty of edge pixels (1 = one ray per
    /// pixel, no antialiasing).
    pub samples: u32,
    /// Ambient-occlusion rays per pixel (0 = none); an edge pixel shares them among its
    /// supersamples (rounded up to a multiple of `samples²`).
    pub ao_samples: u32,
    /// Length of the occlusion rays, as a fraction of the surface box's diagonal.
    pub ao_radius: f64,
    /// Shadows from the key light.
    pub shadows: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width: 800,
            height: 600,
            azimuth: 30.0,
            elevation: 20.0,
            fov_y: 30.0,
            distance: None,
            fill: 0.85,
            samples: 2,
            ao_samples: 8,
            ao_radius: 0.08,
            shadows: true,
        }
    }
}

impl RenderOptions {
    /// The defaults at a given size.
    pub fn new(width: u32, height: u32) -> RenderOptions {
        RenderOptions {
            width,
            height,
            ..Default::default()
        }
    }

    /// Checks every option's range.
    pub fn validate(&self) -> Result<(), RenderError> {
        let bad = |m: String| Err(RenderError::BadOption(m));
        let (w, h) = (self.width, self.height);
        if !(1..=16384).contains(&w) || !(1..=16384).contains(&h) || (w as u64 * h as u64) > 1 << 27
        {
            return bad(format!(
                "the image size must be within 1..=16384 on each side and at most 2^27 pixels, got {w}x{h}"
            ));
        }
        if !self.azimuth.is_finite() {
            return bad(format!("the azimuth must be finite, got {}", self.azimuth));
        }
        if !(self.elevation.is_finite() && self.elevation.abs() <= 89.0) {
            return bad(format!(
                "the elevation must be within [-89, 89] degrees, got {}",
                self.elevation
            ));
        }
        if !(self.fov_y.is_finite() && (1.0..=150.0).contains(&self.fov_y)) {
            return bad(format!(
                "the field of view must be within [1, 150] degrees, got {}",
                self.fov_y
            ));
        }
        if let Some(d) = self.distance
            && !(d.is_finite() && d > 0.0)
        {
            return bad(format!("the camera distance must be > 0, got {d}"));
        }
        if !(self.fill.is_finite() && self.fill > 0.01 && self.fill <= 1.0) {
            return bad(format!(
                "the framing fill must be within (0.01, 1], got {}",
                self.fill
            ));
        }
        if !(1..=8).contains(&self.samples) {
            return bad(format!(
                "samples must be within 1..=8 per axis, got {}",
                self.samples
            ));
        }
        if self.ao_samples > 256 {
            return bad(format!(
                "ao samples must be at most 256, got {}",
                self.ao_samples
            ));
        }
        if !(self.ao_radius.is_finite() && (0.0..=1.0).contains(&self.ao_radius)) {
            return bad(format!(
                "the occlusion radius must be within [0, 1], got {}",
                self.ao_radius
            ));
        }
        Ok(())
    }

    /// The camera's view (angles, field of view, size).
    pub fn view(&self) -> View {
        View {
            azimuth: self.azimuth,
            elevation: self.elevation,
            fov_y: self.fov_y,
            width: self.width,
            height: self.height,
        }
    }
}

/// The grids a render reads: a level set and, optionally, attribute grids with values at
/// its active voxels.
#[derive(Clone, Copy, Debug)]
pub struct RenderGrids<'a> {
    /// The level set (signed distance, world units, negative inside).
    pub surface: &'a Grid<f32>,
    /// Index to world.
    pub transform: Transform,
    /// Linear RGB colour.
    pub color: Option<&'a Grid<[f32; 3]>>,
    /// Part ids.
    pub part: Option<&'a Grid<i32>>,
    /// Wall thickness (world units).
    pub thickness: Option<&'a Grid<f32>>,
}

impl<'a> RenderGrids<'a> {
    /// The grids of a level set, placed by its transform.
    pub fn level_set(ls: &'a LevelSet) -> RenderGrids<'a> {
        RenderGrids {
            surface: ls.surface(),
            transform: ls.transform(),
            color: Some(ls.color()),
            part: Some(ls.part()),
            thickness: None,
        }
    }

    /// The same with a thickness grid (adds the thickness layer).
    pub fn with_thickness(self, thickness: &'a Grid<f32>) -> RenderGrids<'a> {
        RenderGrids {
            thickness: Some(thickness),
            ..self
        }
    }

    /// Inclusive index boxes of the voxels with φ ≤ 0 (inside or on the surface): one per
    /// leaf holding some, one per tile with a value ≤ 0. The surface lies within them grown
    /// by one voxel.
    pub fn inside_boxes(&self) -> Vec<(IVec3, IVec3)> {
        let g = self.surface;
        let mut boxes: Vec<(IVec3, IVec3)> = g
            .par_leaves()
            .filter_map(|l| {
                let mut b: Option<(IVec3, IVec3)> = None;
                for (o, &v) in l.values().iter().enumerate() {
                    if v <= 0.0 {
                        let c = l.coord_of(o);
                        b = Some(b.map_or((c, c), |(lo, hi)| (lo.min(c), hi.max(c))));
                    }
                }
                b
            })
            .collect();
        boxes.extend(
            TileLevel::ALL
                .into_iter()
                .flat_map(|level| g.tiles(level))
                .filter(|t| t.tile.value <= 0.0)
                .map(|t| (t.origin, t.origin + IVec3::splat(t.level.dim() - 1))),
        );
        boxes
    }

    /// The union of [`RenderGrids::inside_boxes`]; `None` if the surface is empty.
    pub fn inside_box(&self) -> Option<(IVec3, IVec3)> {
        union(&self.inside_boxes())
    }

    /// What the camera frames: see [`Frame`].
    pub fn frame(&self) -> Frame {
        Frame::new(&self.inside_boxes(), &self.transform)
    }
}

fn union(boxes: &[(IVec3, IVec3)]) -> Option<(IVec3, IVec3)> {
    boxes
        .iter()
        .copied()
        .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
}

/// What a camera frames: the world box of the surface (the inside voxels grown by half a
/// voxel) and, for a tight fit, the corners of the per-leaf inside boxes. An empty surface
/// frames the unit box at the origin.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Index box of the inside voxels (`None`: empty surface).
    pub inside: Option<(IVec3, IVec3)>,
    /// World box; the camera looks at its centre.
    pub min: DVec3,
    /// World box, upper corner.
    pub max: DVec3,
    /// World points that must be in view.
    pub points: Vec<DVec3>,
}

impl Frame {
    /// The frame holding every frame of `frames` (their boxes' union and all their points);
    /// `None` for an empty list.
    pub fn union(frames: &[Frame]) -> Option<Frame> {
        let first = frames.first()?;
        let mut f = first.clone();
        for g in &frames[1..] {
            f.inside = match (f.inside, g.inside) {
                (Some(a), Some(b)) => Some((a.0.min(b.0), a.1.max(b.1))),
                (a, b) => a.or(b),
            };
            f.min = f.min.min(g.min);
            f.max = f.max.max(g.max);
            f.points.extend_from_slice(&g.points);
        }
        Some(f)
    }

    fn new(boxes: &[(IVec3, IVec3)], t: &Transform) -> Frame {
        let inside = union(boxes);
        let Some((lo, hi)) = inside else {
            let (min, max) = (DVec3::splat(-0.5), DVec3::splat(0.5));
            return Frame {
                inside,
                min,
                max,
                points: vec![min, max],
            };
        };
        let corners = |(a, b): (IVec3, IVec3)| {
            let (a, b) = (a.as_dvec3() - 0.5, b.as_dvec3() + 0.5);
            (0..8).map(move |i| {
                t.index_to_world_f(DVec3::new(
                    if i & 1 == 0 { a.x } else { b.x },
                    if i & 2 == 0 { a.y } else { b.y },
                    if i & 4 == 0 { a.z } else { b.z },
                ))
            })
        };
        Frame {
            inside,
            min: t.index_to_world_f(lo.as_dvec3() - 0.5),
            max: t.index_to_world_f(hi.as_dvec3() + 0.5),
            points: boxes.iter().copied().flat_map(corners).collect(),
        }
    }

    /// The camera distance that fits the points in `opts`'s view.
    pub fn fit(&self, opts: &RenderOptions) -> f64 {
        fit_distance_points(
            &self.points,
            (self.min + self.max) * 0.5,
            &opts.view(),
            opts.fill,
        )
    }

    /// The camera for `opts`. With `opts.distance` set, it looks at the box centre from that
    /// distance (what a turntable needs: one fixed pivot). Otherwise it starts looking at the
    /// box centre from the [`Frame::fit`] distance, then twice moves the point it looks at
    /// across the view so that the points' projection is centred in the image, and refits
    /// the distance (every point stays within `fill` of the image).
    pub fn camera(&self, opts: &RenderOptions) -> Camera {
        let view = opts.view();
        let mut target = (self.min + self.max) * 0.5;
        if let Some(d) = opts.distance {
            return Camera::orbit(target, d, &view);
        }
        let mut d = fit_distance_points(&self.points, target, &view, opts.fill);
        for _ in 0..2 {
            let cam = Camera::orbit(target, d, &view);
            let (mut lo, mut hi) = (
                glam::DVec2::splat(f64::INFINITY),
                glam::DVec2::splat(f64::NEG_INFINITY),
            );
            for p in &self.points {
                if let Some((x, y)) = cam.project(*p) {
                    lo = lo.min(glam::DVec2::new(x, y));
                    hi = hi.max(glam::DVec2::new(x, y));
                }
            }
            if !(lo.is_finite() && hi.is_finite()) {
                break;
            }
            // Offset of the projection's centre from the image centre, in units of the
            // half image, turned into a shift across the view at the target's depth.
            let c = (lo + hi) * 0.5;
            let nx = c.x / opts.width as f64 * 2.0 - 1.0;
            let ny = 1.0 - c.y / opts.height as f64 * 2.0;
            let aspect = opts.width as f64 / opts.height as f64;
            target += cam.right * (nx * cam.tan_half_fov_y * aspect * d)
                + cam.up * (ny * cam.tan_half_fov_y * d);
            d = fit_distance_points(&self.points, target, &view, opts.fill);
        }
        Camera::orbit(target, d, &view)
    }
}

/// The camera of a render.
pub fn camera(grids: &RenderGrids<'_>, opts: &RenderOptions) -> Camera {
    grids.frame().camera(opts)
}

/// The options of a `k`-view turntable: the azimuth advances by 360°/k from `opts.azimuth`,
/// and the distance is fixed (to `opts.distance`, or the largest framing distance of the
/// views) so that the model keeps its size.
pub fn turntable_views(
    grids: &RenderGrids<'_>,
    opts: &RenderOptions,
    k: u32,
) -> Vec<RenderOptions> {
    let frame = grids.frame();
    let views: Vec<RenderOptions> = (0..k)
        .map(|i| RenderOptions {
            azimuth: opts.azimuth + 360.0 * i as f64 / k as f64,
            ..*opts
        })
        .collect();
    let d = opts
        .distance
        .unwrap_or_else(|| views.iter().map(|v| frame.fit(v)).fold(0.0, f64::max));
    views
        .into_iter()
        .map(|v| RenderOptions {
            distance: Some(d),
            ..v
        })
        .collect()
}

/// Renders a level set with its colour and part grids.
pub fn render(ls: &LevelSet, opts: &RenderOptions) -> Result<Image, RenderError> {
    render_grids(&RenderGrids::level_set(ls), opts)
}

/// [`render`], reporting the stage `"render"` (a unit per 2D tile of pixels and pass) to
/// `progress`.
pub fn render_with(
    ls: &LevelSet,
    opts: &RenderOptions,
    progress: &dyn crate::progress::Progress,
) -> Result<Image, RenderError> {
    render_grids_framed_with(&RenderGrids::level_set(ls), opts, None, progress)
}

/// Renders any level set grid with optional attribute grids (see the module doc).
pub fn render_grids(grids: &RenderGrids<'_>, opts: &RenderOptions) -> Result<Image, RenderError> {
    render_grids_framed(grids, opts, None)
}

/// [`render_grids`] with the camera framing `framing` instead of the grid's own
/// [`RenderGrids::frame`] (e.g. the union of several panels' frames, so that panels rendered
/// one by one share one camera); tracing still uses the grid's own bounds.
pub fn render_grids_framed(
    grids: &RenderGrids<'_>,
    opts: &RenderOptions,
    framing: Option<&Frame>,
) -> Result<Image, RenderError> {
    render_grids_framed_with(grids, opts, framing, &crate::progress::NoProgress)
}

/// [`render_grids_framed`], reporting the stage `"render"` (a unit per tile of pixels and
/// pass) to `progress`.
pub fn render_grids_framed_with(
    grids: &RenderGrids<'_>,
    opts: &RenderOptions,
    framing: Option<&Frame>,
    progress: &dyn crate::progress::Progress,
) -> Result<Image, RenderError> {
    opts.validate()?;
    if !grids.transform.is_valid() {
        return Err(RenderError::BadOption(format!(
            "the grid's transform is not valid: {:?}",
            grids.transform
        )));
    }
    let frame = grids.frame();
    let inside = frame.inside;
    let cam = framing.unwrap_or(&frame).camera(opts);
    let h = grids.transform.voxel_size;
    let bounds = inside.map(|(lo, hi)| (lo.as_dvec3() - 1.0, hi.as_dvec3() + 1.0));
    let diag = bounds.map_or(0.0, |(lo, hi)| (hi - lo).length());
    let occ = inside.and_then(|(lo, hi)| {
        let bg = grids.surface.background().abs();
        Occupancy::build(
            grids.surface,
            lo - 2,
            hi + 2,
            trace::empty_at(bg),
            MAX_OCCUPANCY_CELLS,
        )
    });
    let ctx = Ctx {
        occ: occ.as_ref(),
        grids,
        cam,
        lights: Lights::for_camera(&cam),
        bounds,
        h,
        samples: opts.samples,
        ao_samples: opts.ao_samples,
        ao_per_sample: opts.ao_samples.div_ceil(opts.samples * opts.samples),
        ao_length: (diag * opts.ao_radius) as f32,
        shadows: opts.shadows,
    };
    let (w, hgt) = (opts.width, opts.height);
    let tiles_x = w.div_ceil(TILE);
    let tiles_y = hgt.div_ceil(TILE);
    let n = w as usize * hgt as usize;
    let mut img = Image {
        width: w,
        height: hgt,
        beauty: vec![[0.0; 3]; n],
        depth: vec![f32::INFINITY; n],
        normal: vec![[0.0; 3]; n],
        part: vec![MISS_PART; n],
        thickness: grids.thickness.map(|_| vec![0.0; n]),
        camera: cam,
        stats: TraceStats::default(),
    };
    let passes = if opts.samples > 1 { 2 } else { 1 };
    progress.start("render", (passes * tiles_x * tiles_y) as u64);
    // Pass 1: the centre ray of every pixel (the layers, and the beauty where no pixel
    // around it needs supersampling).
    let tiles: Vec<TileOut<PixelOut>> = (0..tiles_x * tiles_y)
        .into_par_iter()
        .map(|t| {
            let out = ctx.tile(
                (t % tiles_x) * TILE,
                (t / tiles_x) * TILE,
                w,
                hgt,
                Ctx::centre,
            );
            progress.inc(1);
            out
        })
        .collect();
    let mut key = vec![-1.0f32; n];
    for t in &tiles {
        img.stats.add(&t.stats);
        for (k, px) in t.pixels.iter().enumerate() {
            let (x, y) = (t.x0 + k as u32 % t.w, t.y0 + k as u32 / t.w);
            let i = img.index(x, y);
            img.beauty[i] = px.beauty;
            img.depth[i] = px.depth;
            img.normal[i] = px.normal;
            img.part[i] = px.part;
            key[i] = px.key;
            if let Some(th) = &mut img.thickness {
                th[i] = px.thickness;
            }
        }
    }
    drop(tiles);
    // Pass 2: supersample the pixels at edges of the centre-ray picture.
    if opts.samples > 1 {
        let edge = edges(&img, &key, h);
        let tiles: Vec<TileOut<Option<[f32; 3]>>> = (0..tiles_x * tiles_y)
            .into_par_iter()
            .map(|t| {
                let out = ctx.tile(
                    (t % tiles_x) * TILE,
                    (t / tiles_x) * TILE,
                    w,
                    hgt,
                    |c, lk, x, y| {
                        edge[y as usize * w as usize + x as usize].then(|| c.supersampled(lk, x, y))
                    },
                );
                progress.inc(1);
                out
            })
            .collect();
        for t in &tiles {
            img.stats.add(&t.stats);
            for (k, px) in t.pixels.iter().enumerate() {
                if let Some(b) = px {
                    let (x, y) = (t.x0 + k as u32 % t.w, t.y0 + k as u32 / t.w);
                    let i = img.index(x, y);
                    img.beauty[i] = *b;
                }
            }
        }
    }
    progress.finish();
    Ok(img)
}

/// Which pixels to supersample: those whose centre ray differs from a neighbour's (of the 8
/// around it) in hit or miss, in depth by more than 4 pixel footprints (and 3 voxels), in
/// normal by more than ~25°, or in key-light visibility by more than 0.2.
fn edges(img: &Image, key: &[f32], h: f64) -> Vec<bool> {
    let (w, hgt) = (img.width as i64, img.height as i64);
    let footprint = 2.0 * img.camera.tan_half_fov_y / img.height as f64;
    (0..w * hgt)
        .into_par_iter()
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let i = i as usize;
            let (d, nrm, k) = (img.depth[i], Vec3A::from(img.normal[i]), key[i]);
            let tol = (4.0 * footprint * d as f64).max(3.0 * h) as f32;
            (-1..=1i64).any(|dy| {
                (-1..=1i64).any(|dx| {
                    let (nx, ny) = (x + dx, y + dy);
                    if (dx, dy) == (0, 0) || nx < 0 || ny < 0 || nx >= w || ny >= hgt {
                        return false;
                    }
                    let j = (ny * w + nx) as usize;
                    let dj = img.depth[j];
                    if d.is_finite() != dj.is_finite() {
                        return true;
                    }
                    d.is_finite()
                        && ((d - dj).abs() > tol
                            || nrm.dot(Vec3A::from(img.normal[j])) < 0.9
                            || (k - key[j]).abs() > 0.2)
                })
            })
        })
        .collect()
}

/// Everything a tile needs, shared read-only.
struct Ctx<'g, 'a> {
    grids: &'g RenderGrids<'a>,
    occ: Option<&'g Occupancy>,
    cam: Camera,
    lights: Lights,
    /// Index-space box where φ can be ≤ 0 (`None`: empty surface).
    bounds: Option<(DVec3, DVec3)>,
    h: f64,
    samples: u32,
    /// Occlusion rays of a pixel shaded from its centre ray.
    ao_samples: u32,
    /// Occlusion rays of each supersample.
    ao_per_sample: u32,
    /// Occlusion ray length, voxels.
    ao_length: f32,
    shadows: bool,
}

/// One pixel's values from its centre ray.
#[derive(Clone, Copy)]
struct PixelOut {
    beauty: [f32; 3],
    depth: f32,
    normal: [f32; 3],
    part: i32,
    thickness: f32,
    /// Key-light visibility at the hit (−1 on a miss).
    key: f32,
}

/// A rendered tile: one value per pixel, row by row.
struct TileOut<P> {
    x0: u32,
    y0: u32,
    w: u32,
    pixels: Vec<P>,
    stats: TraceStats,
}

/// A camera ray's hit.
struct Hit {
    /// Distance from the eye, world units.
    depth: f64,
    /// Index-space position.
    p: Vec3A,
    /// Unit normal.
    n: Vec3A,
    /// Unit ray direction.
    dir: Vec3A,
}

/// Per-tile lookups: the field and attribute accessors (their caches only speed lookups).
struct Lookups<'a> {
    field: Field<'a>,
    color: Option<Accessor<'a, [f32; 3]>>,
    part: Option<Accessor<'a, i32>>,
    thickness: Option<Accessor<'a, f32>>,
    stats: TraceStats,
}

/// Calls `visit(weight, value)` for each active voxel of the N³ block from `base`, the
/// weight the product of the per-axis weights `w[axis][i]` (x outermost, z innermost).
fn active_stencil<T: GridValue, const N: usize>(
    acc: &mut Accessor<'_, T>,
    base: IVec3,
    w: [[f32; N]; 3],
    mut visit: impl FnMut(f32, T),
) {
    for (i, &ax) in w[0].iter().enumerate() {
        for (j, &ay) in w[1].iter().enumerate() {
            for (k, &az) in w[2].iter().enumerate() {
                let c = base + IVec3::new(i as i32, j as i32, k as i32);
                if let Probe::Voxel { leaf, offset, .. } = acc.probe(c)
                    && leaf.is_active(offset)
                {
                    visit(ax * ay * az, leaf.get(offset));
                }
            }
        }
    }
}

/// Trilinear weights of the 8 corners around `p`, restricted to active voxels: calls
/// `visit(weight, value)` for each active corner.
fn active_corners<T: GridValue>(acc: &mut Accessor<'_, T>, p: Vec3A, visit: impl FnMut(f32, T)) {
    let b = p.floor();
    let f = p - b;
    let lin = |f: f32| [1.0 - f, f];
    active_stencil(acc, b.as_ivec3(), [lin(f.x), lin(f.y), lin(f.z)], visit);
}

/// The cubic B-spline weights of the four voxels `floor(p) − 1 ..= floor(p) + 2` along one
/// axis at fraction `f` ∈ [0, 1) (they sum to 1).
#[inline]
fn bspline_weights(f: f32) -> [f32; 4] {
    let (f2, f3) = (f * f, f * f * f);
    let g = 1.0 - f;
    [
        g * g * g / 6.0,
        (3.0 * f3 - 6.0 * f2 + 4.0) / 6.0,
        (-3.0 * f3 + 3.0 * f2 + 3.0 * f + 1.0) / 6.0,
        f3 / 6.0,
    ]
}

/// Cubic B-spline weights of the 4×4×4 voxels around `p`, restricted to active voxels:
/// calls `visit(weight, value)` for each active one. Wider and smoother than the trilinear
/// 2×2×2 of [`active_corners`]: a colour that steps from one voxel to the next (a texture
/// band's edge, sampled per voxel) is reconstructed with a continuous slope, so the edge
/// no longer follows the voxel lattice in steps.
fn active_bspline<T: GridValue>(acc: &mut Accessor<'_, T>, p: Vec3A, visit: impl FnMut(f32, T)) {
    let b = p.floor();
    let f = p - b;
    let w = [
        bspline_weights(f.x),
        bspline_weights(f.y),
        bspline_weights(f.z),
    ];
    active_stencil(acc, b.as_ivec3() - IVec3::ONE, w, visit);
}

impl Lookups<'_> {
    /// The albedo at `p`: the colour grid's active voxels around it, weighted by the cubic
    /// B-spline (see [`active_bspline`]).
    fn albedo(&mut self, p: Vec3A) -> Vec3A {
        let Some(acc) = &mut self.color else {
            return Vec3A::from(DEFAULT_ALBEDO);
        };
        let (mut sum, mut wsum) = (Vec3A::ZERO, 0.0f32);
        active_bspline(acc, p, |w, c| {
            sum += Vec3A::from(c) * w;
            wsum += w;
        });
        if wsum > 1e-6 {
            (sum / wsum).clamp(Vec3A::ZERO, Vec3A::ONE)
        } else {
            Vec3A::from(DEFAULT_ALBEDO)
        }
    }

    fn part(&mut self, p: Vec3A) -> i32 {
        let Some(acc) = &mut self.part else { return 0 };
        let mut best = (-1.0f32, 0i32);
        active_corners(acc, p, |w, v| {
            if w > best.0 {
                best = (w, v);
            }
        });
        best.1
    }

    fn thickness(&mut self, p: Vec3A) -> f32 {
        let Some(acc) = &mut self.thickness else {
            return 0.0;
        };
        let (mut sum, mut wsum) = (0.0f32, 0.0f32);
        active_corners(acc, p, |w, v| {
            sum += v * w;
            wsum += w;
        });
        if wsum > 1e-6 { sum / wsum } else { 0.0 }
    }
}

impl Ctx<'_, '_> {
    /// Runs `pixel` over the pixels of the tile at `(x0, y0)`, with its own lookups.
    fn tile<P>(
        &self,
        x0: u32,
        y0: u32,
        width: u32,
        height: u32,
        pixel: impl Fn(&Self, &mut Lookups<'_>, u32, u32) -> P,
    ) -> TileOut<P> {
        let w = TILE.min(width - x0);
        let hgt = TILE.min(height - y0);
        let g = self.grids;
        let mut lk = Lookups {
            field: Field::new(g.surface, self.h, self.occ),
            color: g.color.map(Grid::accessor),
            part: g.part.map(Grid::accessor),
            thickness: g.thickness.map(Grid::accessor),
            stats: TraceStats::default(),
        };
        let mut pixels = Vec::with_capacity((w * hgt) as usize);
        for y in y0..y0 + hgt {
            for x in x0..x0 + w {
                pixels.push(pixel(self, &mut lk, x, y));
            }
        }
        TileOut {
            x0,
            y0,
            w,
            pixels,
            stats: lk.stats,
        }
    }

    /// The camera ray through image point `(x, y)`, traced.
    fn primary(&self, lk: &mut Lookups<'_>, x: f64, y: f64) -> Option<Hit> {
        let (lo, hi) = self.bounds?;
        let (o, d) = self.cam.ray(x, y);
        let oi = self.grids.transform.world_to_index(o);
        let (t0, t1) = clip(oi, d, lo, hi)?;
        let start = Vec3A::from((oi + d * t0).as_vec3());
        let dir = Vec3A::from(d.as_vec3());
        let t = trace(&mut lk.field, start, dir, (t1 - t0) as f32, &mut lk.stats)?;
        let p = start + dir * t;
        Some(Hit {
            depth: (t0 + t as f64) * self.h,
            p,
            n: lk.field.normal(p),
            dir,
        })
    }

    /// The index-space length of the ray from `p` along `d` inside the bounds.
    fn remaining(&self, p: Vec3A, d: Vec3A) -> f32 {
        let Some((lo, hi)) = self.bounds else {
            return 0.0;
        };
        let p = DVec3::from(glam::Vec3::from(p));
        let d = DVec3::from(glam::Vec3::from(d));
        clip(p, d, lo, hi).map_or(0.0, |(_, t1)| t1.max(0.0) as f32)
    }

    /// Radiance of a hit and its key-light visibility. Its occlusion rays are points
    /// `s·m .. (s + 1)·m` of the pixel's `m · count` point set (`s` numbers the supersample
    /// among `count`).
    fn radiance(
        &self,
        lk: &mut Lookups<'_>,
        hit: &Hit,
        (px, py): (u32, u32),
        (s, count): (u32, u32),
        m: u32,
    ) -> (Vec3A, f32) {
        let n = hit.n;
        let view = -hit.dir;
        let albedo = lk.albedo(hit.p);
        let key_visibility = if self.shadows {
            let o = hit.p + n * 1.5;
            let d = self.lights.key;
            let len = self.remaining(o, d);
            visibility(&mut lk.field, o, d, len, 0.04, &mut lk.stats)
        } else {
            1.0
        };
        let ambient = if m > 0 && self.ao_length > 0.0 {
            let total = m * count;
            let (r1, r2) = (shade::pixel_noise(px, py, 0), shade::pixel_noise(px, py, 1));
            let o = hit.p + n * 1.0;
            let mut occ = 0.0f32;
            for k in 0..m {
                let (u1, u2) = shade::hammersley(s * m + k, total);
                let d = shade::cosine_direction(n, (u1 + r1).fract(), (u2 + r2).fract());
                let len = self.remaining(o, d).min(self.ao_length);
                if let Some(t) = trace(&mut lk.field, o, d, len, &mut lk.stats) {
                    let x = 1.0 - t / self.ao_length;
                    occ += x.clamp(0.0, 1.0).sqrt();
                }
            }
            1.0 - occ / m as f32
        } else {
            1.0
        };
        let c = shade::shade(
            &Surface {
                normal: n,
                view,
                albedo,
                key_visibility,
                ambient,
            },
            &self.lights,
        );
        (c, key_visibility)
    }

    /// Pass 1: the centre ray of pixel `(px, py)`, shaded with all the pixel's occlusion rays.
    fn centre(&self, lk: &mut Lookups<'_>, px: u32, py: u32) -> PixelOut {
        let (cx, cy) = (px as f64 + 0.5, py as f64 + 0.5);
        let bg = shade::background(cx, cy, self.cam.width, self.cam.height);
        match self.primary(lk, cx, cy) {
            Some(hit) => {
                let (c, key) = self.radiance(lk, &hit, (px, py), (0, 1), self.ao_samples);
                PixelOut {
                    beauty: c.to_array(),
                    depth: hit.depth as f32,
                    normal: hit.n.to_array(),
                    part: lk.part(hit.p),
                    thickness: lk.thickness(hit.p),
                    key,
                }
            }
            None => PixelOut {
                beauty: bg,
                depth: f32::INFINITY,
                normal: [0.0; 3],
                part: MISS_PART,
                thickness: 0.0,
                key: -1.0,
            },
        }
    }

    /// Pass 2: the beauty of pixel `(px, py)` as the mean of `samples²` rays on a regular
    /// grid, each with its share of the occlusion rays; exactly the background if all miss.
    fn supersampled(&self, lk: &mut Lookups<'_>, px: u32, py: u32) -> [f32; 3] {
        let n = self.samples;
        let bg = shade::background(
            px as f64 + 0.5,
            py as f64 + 0.5,
            self.cam.width,
            self.cam.height,
        );
        let mut sum = Vec3A::ZERO;
        let mut hits = 0;
        for sy in 0..n {
            for sx in 0..n {
                let x = px as f64 + (sx as f64 + 0.5) / n as f64;
                let y = py as f64 + (sy as f64 + 0.5) / n as f64;
                match self.primary(lk, x, y) {
                    Some(h) => {
                        let s = (sy * n + sx, n * n);
                        sum += self.radiance(lk, &h, (px, py), s, self.ao_per_sample).0;
                        hits += 1;
                    }
                    None => sum += Vec3A::from(bg),
                }
            }
        }
        if hits == 0 {
            bg
        } else {
            (sum / (n * n) as f32).to_array()
        }
    }
}
