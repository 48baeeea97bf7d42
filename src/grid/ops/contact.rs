//! Precise contact modelling (after Gascuel 1993) between two narrow-band level sets, voxel by
//! voxel: the objects end on a shared contact surface instead of interpenetrating, and bulge
//! just outside the contact. docs/math.md §2.6 derives the rules implemented here.
//!
//! - In the interpenetration region Ω = {φa < 0, φb < 0}: `φa' = (φa − φb)/2`,
//!   `φb' = (φb − φa)/2`, so both end on {φa = φb}; *rigid*: `φa' = max(φa, −φb)`, `φb' = φb`.
//! - Outside Ω, within the width w: `ψ = φ − h(r)`, r the distance to Ω (fast marching from the
//!   crossings of max(φa, φb)), h the two-cubic [`bulge`] profile with slope
//!   `k = min(slope, 6M/w)` and amplitude `M = α·depth`, or, with
//!   [`ContactOptions::preserve_volume`], the amplitude that keeps each object's grid volume
//!   ([`volume`](super::volume())) within 0.3 %.
//! - Where both bulges meet, the contact rule once more on ψ; the union is `min(ψa, ψb)`.
//!
//! # Grid work
//! The work happens on a fixed set of 8³ blocks: both inputs' leaves, the blocks of Ω
//! (found in the overlap of the inputs' active boxes, tiles included) dilated by one, and, near
//! the contact, the inputs' leaves dilated by enough blocks to hold the bulge. Both distances
//! are first extended by fast marching from the inputs' bands, with colour and part extended
//! along, over the blocks that meet a box around Ω (grown by half its extent, the width, the
//! amplitude and the band); farther away only the sign is needed. Each output is then rebuilt
//! as a narrow band: voxels the construction did not change and that are farther from every
//! changed voxel than from their own surface keep the input's distance exactly; the rest is
//! rebuilt by fast marching from the crossings.
//!
//! Cost: besides the linear passes, two extension marches per object (the first, on the
//! bands and Ω only, finds the depths that set the width and the amplitude), one march for
//! r, and per output one short march for the distance to the changes and one rebuild;
//! preserving volume adds only passes over the changed voxels, plus a rebuild per
//! correction (the report counts them). In a small contact on a large object, the marches
//! stay near the contact.

use fast_marching::{InitMethod, Options, Order};
use glam::IVec3;
use rayon::prelude::*;

use super::band::{self, Blocks, TileSources};
use super::volume::{inside_fraction, volume};
use super::{CsgOp, Input, OpsError, align, csg};
use crate::grid::{LEAF_DIM, LEAF_SIZE, LevelSet, LevelSetParts, Transform};

/// Magnitude given to nodes the distance extension cannot reach (disconnected blocks).
const FAR: f32 = 1e30;

/// The bulge profile h(r) of docs/math.md §2.6: for r in [0, w/2]
/// `c3 r³ + c2 r² + k r` with `c3 = 4(wk − 4M)/w³`, `c2 = 4(3M − wk)/w²`; for r in [w/2, w]
/// `(4M/w³)(r − w)²(4r − w)`; zero for r ≤ 0 and r ≥ w. So h(0) = 0, h'(0) = k,
/// h(w/2) = M, h'(w/2) = 0 and h(w) = h'(w) = 0; h ≥ 0 for k, M ≥ 0.
pub fn bulge(r: f64, w: f64, k: f64, m: f64) -> f64 {
    if r.is_nan() || r <= 0.0 || r >= w {
        return 0.0;
    }
    let w3 = w * w * w;
    if r <= 0.5 * w {
        let c3 = 4.0 * (w * k - 4.0 * m) / w3;
        let c2 = 4.0 * (3.0 * m - w * k) / (w * w);
        ((c3 * r + c2) * r + k) * r
    } else {
        4.0 * m / w3 * (r - w) * (r - w) * (4.0 * r - w)
    }
}

/// Options of [`contact`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactOptions {
    /// Width w of the propagation band, world units. `None`: twice the larger penetration
    /// depth, at least 4 voxels.
    pub width: Option<f64>,
    /// Bulge control α ≥ 0: amplitude M = α·(deepest penetration). 0: no bulge. Default 0.5.
    pub alpha: f64,
    /// Only A deforms, conforming to B's surface; B is kept as it is.
    pub rigid: bool,
    /// Choose each deforming object's amplitude so that its volume is unchanged (within 1 %);
    /// α is then ignored.
    pub preserve_volume: bool,
    /// Slope k = h'(0) of the bulge at the contact region's boundary. Default 1, the slope
    /// of the compression of a distance field (C¹ matching); lowered to 6M/w when the
    /// amplitude M is too small for it (module doc).
    pub slope: f64,
}

impl Default for ContactOptions {
    fn default() -> Self {
        Self {
            width: None,
            alpha: 0.5,
            rigid: false,
            preserve_volume: false,
            slope: 1.0,
        }
    }
}

impl ContactOptions {
    fn check(&self) -> Result<(), OpsError> {
        if let Some(w) = self.width
            && !(w.is_finite() && w > 0.0)
        {
            return Err(OpsError::BadOption(format!(
                "the propagation width must be > 0, got {w}"
            )));
        }
        if !(self.alpha.is_finite() && self.alpha >= 0.0) {
            return Err(OpsError::BadOption(format!(
                "alpha must be >= 0, got {}",
                self.alpha
            )));
        }
        if !(self.slope.is_finite() && self.slope >= 0.0) {
            return Err(OpsError::BadOption(format!(
                "the bulge slope must be >= 0, got {}",
                self.slope
            )));
        }
        Ok(())
    }
}

/// What [`contact`] found and chose.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ContactReport {
    /// Voxels inside both inputs (the interpenetration region Ω).
    pub interpenetration_voxels: u64,
    /// Deepest point of A inside B, max over Ω of −φb (world units).
    pub depth_a: f64,
    /// Deepest point of B inside A, max over Ω of −φa.
    pub depth_b: f64,
    /// Propagation width w used.
    pub width: f64,
    /// Bulge amplitude M of A.
    pub amplitude_a: f64,
    /// Bulge amplitude M of B (0 when rigid).
    pub amplitude_b: f64,
    /// Volume of A before, on the grid.
    pub volume_a_before: f64,
    /// Volume of the deformed A.
    pub volume_a_after: f64,
    /// Volume of B before.
    pub volume_b_before: f64,
    /// Volume of the deformed B.
    pub volume_b_after: f64,
    /// Rebuilds of the deformed objects (more than 1 only when preserving volume).
    pub rebuilds: usize,
}

/// The result of [`contact`]: both deformed objects and their union, on A's index space.
#[derive(Clone, Debug)]
pub struct Contact {
    /// The deformed A (colour and part: A's, extended).
    pub a: LevelSet,
    /// The deformed B (B itself when rigid).
    pub b: LevelSet,
    /// Their union; its `part` is 1 where A decides a voxel and 2 where B does, its colour the
    /// deciding side's.
    pub union: LevelSet,
    /// Depths, width, amplitudes and volumes.
    pub report: ContactReport,
}

/// PCM between two level sets on one lattice (module doc). The outputs are valid
/// narrow bands on `a`'s index space, with the inputs' band widths (the union: the smaller).
/// Without interpenetration the objects are returned unchanged.
pub fn contact(a: &LevelSet, b: &LevelSet, opts: &ContactOptions) -> Result<Contact, OpsError> {
    opts.check()?;
    let (ia, ib, t) = align(a, b)?;
    let h = t.voxel_size;
    let mut report = ContactReport {
        volume_a_before: volume(a),
        volume_b_before: volume(b),
        ..Default::default()
    };
    let omega = contact_blocks(&ia, &ib);
    if omega.is_empty() {
        let la = to_level_set(&ia, t);
        let lb = to_level_set(&ib, t);
        let union = labelled_union(&la, &lb)?;
        report.volume_a_after = report.volume_a_before;
        report.volume_b_after = report.volume_b_before;
        return Ok(Contact {
            a: la,
            b: lb,
            union,
            report,
        });
    }
    // Stage 1: the blocks of both bands and of Ω; distances extended over them.
    let base: Vec<IVec3> = band::leaf_origins(&ia.surface)
        .chain(band::leaf_origins(&ib.surface))
        .chain(band::dilate(&omega, 1, None))
        .collect();
    let blocks = Blocks::new(base.clone());
    // Distances are needed only around the contact: within the box of Ω grown by half its
    // largest extent (so that Ω's depth is found) plus the band.
    let (lo, hi) = block_box(&omega);
    let bands = ia.band.max(ib.band).ceil() as i32 + LEAF_DIM;
    let grow = (hi - lo).max_element() / 2 + bands;
    let around = (lo - IVec3::splat(grow), hi + IVec3::splat(grow));
    let mut sa = Side::extend(&blocks, &ia, h, around);
    let mut sb = Side::extend(&blocks, &ib, h, around);
    let (count, depth_a, depth_b) = depths(&sa.phi, &sb.phi, h);
    // The box was grown by `grow` voxels so that Ω's depth is found within it: a depth is
    // measured up to that and no further. A deeper one comes from band values that are not
    // distances (a damaged file) and would size the dilation and marching below by garbage.
    let deepest = grow as f64 * h;
    let (depth_a, depth_b) = (depth_a.min(deepest), depth_b.min(deepest));
    let w = opts
        .width
        .unwrap_or(2.0 * depth_a.max(depth_b))
        .max(if opts.width.is_some() { 0.0 } else { 4.0 * h });
    let amp_a = opts.alpha * depth_a;
    let amp_b = if opts.rigid {
        0.0
    } else {
        opts.alpha * depth_b
    };
    let amp_cap = if opts.preserve_volume {
        w
    } else {
        amp_a.max(amp_b)
    };
    // Stage 2: room for the bulge near the contact (dilate both bands there) and extend again.
    let margin = ((w + amp_cap) / h).ceil() as i32 + bands;
    let reach = (lo - IVec3::splat(margin), hi + IVec3::splat(margin));
    let around2 = (around.0.min(reach.0), around.1.max(reach.1));
    let n = (((amp_cap + 2.0 * h) / (LEAF_DIM as f64 * h)).ceil() as i32).max(1);
    let near_leaves: Vec<IVec3> = band::leaf_origins(&ia.surface)
        .chain(band::leaf_origins(&ib.surface))
        .collect();
    let grown = band::dilate(&near_leaves, n, Some(reach));
    let blocks = {
        let mut all = base;
        all.extend(grown);
        let b2 = Blocks::new(all);
        if b2.origins.len() != blocks.origins.len() || around2 != around {
            sa = Side::extend(&b2, &ia, h, around2);
            sb = Side::extend(&b2, &ib, h, around2);
            b2
        } else {
            blocks
        }
    };
    report.interpenetration_voxels = count;
    report.depth_a = depth_a;
    report.depth_b = depth_b;
    report.width = w;
    // Distance to Ω.
    let r = distance_to_contact(&blocks, &sa.phi, &sb.phi, h, w);
    let near: Vec<u32> = (0..blocks.len())
        .into_par_iter()
        .filter(|&i| (sa.phi[i] < 0.0 && sb.phi[i] < 0.0) || r[i] < w as f32)
        .map(|i| i as u32)
        .collect();
    let mut params = Params {
        w,
        k: opts.slope,
        ma: amp_a,
        mb: amp_b,
        rigid: opts.rigid,
    };
    let ctx = Ctx {
        blocks: &blocks,
        sa: &sa,
        sb: &sb,
        r: &r,
        near: &near,
        h,
        t,
    };
    let (mut out_a, mut out_b);
    let mut target = [0.0f64; 2];
    let mut rebuilds = 0;
    loop {
        if opts.preserve_volume {
            solve_amplitudes(&ctx, &mut params, target, w);
        }
        let (fa, fb, _) = ctx.fields(&params);
        out_a = ctx.finish(&fa, &sa, &ia, h);
        out_b = if opts.rigid {
            to_level_set(&ib, t)
        } else {
            ctx.finish(&fb, &sb, &ib, h)
        };
        rebuilds += 1;
        if !opts.preserve_volume || rebuilds >= 4 {
            break;
        }
        let h3 = h * h * h;
        let ea = volume(&out_a) - report.volume_a_before;
        let eb = if opts.rigid {
            0.0
        } else {
            volume(&out_b) - report.volume_b_before
        };
        if ea.abs() <= 0.003 * report.volume_a_before && eb.abs() <= 0.003 * report.volume_b_before
        {
            break;
        }
        target[0] -= ea / h3;
        target[1] -= eb / h3;
    }
    let (fa, fb, fu) = ctx.fields(&params);
    let union = ctx.finish_union(&fa, &fb, &fu, &ia, &ib);
    report.amplitude_a = params.ma;
    report.amplitude_b = params.mb;
    report.volume_a_after = volume(&out_a);
    report.volume_b_after = volume(&out_b);
    report.rebuilds = rebuilds;
    Ok(Contact {
        a: out_a,
        b: out_b,
        union,
        report,
    })
}

/// An input as a level set on the common index space.
fn to_level_set(i: &Input<'_>, t: Transform) -> LevelSet {
    LevelSet::new_unchecked(LevelSetParts {
        surface: i.surface.clone().into_owned(),
        color: i.color.clone().into_owned(),
        part: i.part.clone().into_owned(),
        transform: t,
        band: i.band,
    })
}

/// The CSG union with part 1 where A decides and 2 where B does.
fn labelled_union(a: &LevelSet, b: &LevelSet) -> Result<LevelSet, OpsError> {
    let labelled = |ls: &LevelSet, id: i32| {
        let mut parts = ls.clone().into_parts();
        parts.part = ls.part().map_values(|_| id);
        LevelSet::new_unchecked(parts)
    };
    let (la, lb) = (labelled(a, 1), labelled(b, 2));
    csg(CsgOp::Union, &la, &lb)
}

/// The 8³ blocks (origins) holding a voxel inside both inputs, searched over the overlap of
/// their active boxes (inside tiles lie within a closed band, hence within the box).
fn contact_blocks(a: &Input<'_>, b: &Input<'_>) -> Vec<IVec3> {
    let (Some((alo, ahi)), Some((blo, bhi))) = (a.surface.active_bbox(), b.surface.active_bbox())
    else {
        return Vec::new();
    };
    let lo = alo.max(blo) & !(LEAF_DIM - 1);
    let hi = ahi.min(bhi);
    if lo.cmpgt(hi).any() {
        return Vec::new();
    }
    let n = (hi - lo) / LEAF_DIM + IVec3::ONE;
    let total = n.x as usize * n.y as usize * n.z as usize;
    (0..total)
        .into_par_iter()
        .filter_map(|k| {
            let (x, y, z) = (
                k / (n.y as usize * n.z as usize),
                (k / n.z as usize) % n.y as usize,
                k % n.z as usize,
            );
            let o = lo + IVec3::new(x as i32, y as i32, z as i32) * LEAF_DIM;
            let (va, _) = band::block(&a.surface, o);
            if va.iter().all(|&v| v >= 0.0) {
                return None;
            }
            let (vb, _) = band::block(&b.surface, o);
            va.iter()
                .zip(vb.iter())
                .any(|(&x, &y)| x < 0.0 && y < 0.0)
                .then_some(o)
        })
        .collect()
}

/// Inclusive voxel box of a set of blocks.
fn block_box(blocks: &[IVec3]) -> (IVec3, IVec3) {
    let lo = blocks
        .iter()
        .copied()
        .reduce(IVec3::min)
        .unwrap_or(IVec3::ZERO);
    let hi = blocks
        .iter()
        .copied()
        .reduce(IVec3::max)
        .unwrap_or(IVec3::ZERO);
    (lo, hi + IVec3::splat(LEAF_DIM - 1))
}

/// Count of Ω voxels and the two penetration depths, of A into B and of B into A (module
/// doc: the deepest point of A inside B, max over Ω of −φb, taken at A's surface by
/// extrapolating −φb − φa from the voxels within a voxel of it).
fn depths(pa: &[f32], pb: &[f32], h: f64) -> (u64, f64, f64) {
    let h = h as f32;
    pa.par_iter()
        .zip(pb.par_iter())
        .map(|(&a, &b)| {
            let omega = a < 0.0 && b < 0.0;
            let mut da = if omega { -b } else { 0.0 };
            let mut db = if omega { -a } else { 0.0 };
            if b < 0.0 && a.abs() < h {
                da = da.max(-b - a);
            }
            if a < 0.0 && b.abs() < h {
                db = db.max(-a - b);
            }
            (omega as u64, da as f64, db as f64)
        })
        .reduce(
            || (0, 0.0, 0.0),
            |x, y| (x.0 + y.0, x.1.max(y.1), x.2.max(y.2)),
        )
}

/// One input over the blocks: its values there, and its distance and attributes extended
/// over all of them.
struct Side {
    /// Signed distance extended from the input's band over every block.
    phi: Vec<f32>,
    /// The input's own values (±band·h off its band).
    orig: Vec<f32>,
    /// The input's active voxels (its band).
    active: Vec<bool>,
    color: Vec<[f32; 3]>,
    part: Vec<i32>,
}

impl Side {
    /// Marches the input's distance out of its band over the blocks that meet the voxel box
    /// `around`, colour and part along. Off the band, the other blocks get ±[`FAR`] by side
    /// (as frozen nodes, which never lower a neighbour's distance).
    fn extend(blocks: &Blocks, input: &Input<'_>, h: f64, around: (IVec3, IVec3)) -> Side {
        let (orig, active) = band::gather(blocks, &input.surface);
        let (mut color, _) = band::gather(blocks, &input.color);
        let (mut part, _) = band::gather(blocks, &input.part);
        let mut phi = orig.clone();
        let mut frozen = active.clone();
        phi.par_chunks_mut(LEAF_SIZE)
            .zip(frozen.par_chunks_mut(LEAF_SIZE))
            .enumerate()
            .for_each(|(li, (p, f))| {
                let o = blocks.origins[li];
                let meets = o.cmple(around.1).all()
                    && (o + IVec3::splat(LEAF_DIM - 1)).cmpge(around.0).all();
                if meets {
                    return;
                }
                for (v, fr) in p.iter_mut().zip(f.iter_mut()) {
                    if !*fr {
                        *v = if *v < 0.0 { -FAR } else { FAR };
                        *fr = true;
                    }
                }
            });
        let opts = Options::new(h as f32)
            .with_order(Order::Second)
            .with_far_value(FAR);
        fast_marching::march_signed_with(
            &blocks.domain,
            &mut phi,
            &frozen,
            &opts,
            (&mut color[..], &mut part[..]),
        );
        Side {
            phi,
            orig,
            active,
            color,
            part,
        }
    }
}

/// Distance to Ω = {φa < 0, φb < 0}: the positive side of max(φa, φb) redistanced from its
/// crossings, up to `w` (infinity beyond; 0 inside Ω).
fn distance_to_contact(blocks: &Blocks, pa: &[f32], pb: &[f32], h: f64, w: f64) -> Vec<f32> {
    let mut psi: Vec<f32> = pa
        .par_iter()
        .zip(pb.par_iter())
        .map(|(&a, &b)| a.max(b))
        .collect();
    let opts = Options::new(h as f32)
        .with_order(Order::Second)
        .with_max_distance(w as f32 + h as f32)
        .with_far_value(f32::INFINITY)
        .with_init(InitMethod::CrossingsAndSlopes);
    fast_marching::redistance(&blocks.domain, &mut psi, &opts);
    psi.par_iter_mut().for_each(|v| *v = v.max(0.0));
    psi
}

/// Bulge parameters.
#[derive(Clone, Copy, Debug)]
struct Params {
    w: f64,
    k: f64,
    ma: f64,
    mb: f64,
    rigid: bool,
}

impl Params {
    /// The slope used with amplitude `m` (module doc: never above 6M/w).
    #[inline]
    fn slope(&self, m: f64) -> f64 {
        self.k.min(6.0 * m / self.w)
    }

    /// The deformed A, B and their union at one voxel (module doc).
    #[inline]
    fn at(&self, pa: f32, pb: f32, r: f32) -> (f32, f32, f32) {
        let r = r as f64;
        let bump_a = if pb > 0.0 {
            bulge(r, self.w, self.slope(self.ma), self.ma) as f32
        } else {
            0.0
        };
        let psi_a = pa - bump_a;
        if self.rigid {
            return (psi_a.max(-pb), pb, psi_a.min(pb));
        }
        let bump_b = if pa > 0.0 {
            bulge(r, self.w, self.slope(self.mb), self.mb) as f32
        } else {
            0.0
        };
        let psi_b = pb - bump_b;
        let (fa, fb) = if psi_a < 0.0 && psi_b < 0.0 {
            (0.5 * (psi_a - psi_b), 0.5 * (psi_b - psi_a))
        } else {
            (psi_a, psi_b)
        };
        (fa, fb, psi_a.min(psi_b))
    }
}

/// Everything the amplitude does not change.
struct Ctx<'a> {
    blocks: &'a Blocks,
    sa: &'a Side,
    sb: &'a Side,
    r: &'a [f32],
    /// The voxels the construction can change: Ω and r < w.
    near: &'a [u32],
    h: f64,
    /// The result's transform (the first input's).
    t: Transform,
}

impl Ctx<'_> {
    /// The deformed fields over all blocks (before redistancing).
    fn fields(&self, p: &Params) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let mut fa = self.sa.phi.clone();
        let mut fb = self.sb.phi.clone();
        let mut fu: Vec<f32> = fa
            .par_iter()
            .zip(fb.par_iter())
            .map(|(a, b)| a.min(*b))
            .collect();
        let changed: Vec<(u32, (f32, f32, f32))> = self
            .near
            .par_iter()
            .map(|&i| {
                let i = i as usize;
                (i as u32, p.at(self.sa.phi[i], self.sb.phi[i], self.r[i]))
            })
            .collect();
        for (i, (a, b, u)) in changed {
            fa[i as usize] = a;
            fb[i as usize] = b;
            fu[i as usize] = u;
        }
        (fa, fb, fu)
    }

    /// Volume changes (in voxels) of A and B the parameters make, estimated before
    /// redistancing: Σ over the changed voxels of the change in inside fraction.
    fn volume_change(&self, p: &Params) -> (f64, f64) {
        let h = self.h;
        let terms: Vec<(f64, f64)> = self
            .near
            .par_iter()
            .map(|&i| {
                let i = i as usize;
                let (pa, pb) = (self.sa.phi[i], self.sb.phi[i]);
                let (a, b, _) = p.at(pa, pb, self.r[i]);
                (
                    inside_fraction(a, h) - inside_fraction(pa, h),
                    inside_fraction(b, h) - inside_fraction(pb, h),
                )
            })
            .collect();
        // An ordered sum: the amplitudes, hence the output, do not depend on the thread count.
        terms.iter().fold((0.0, 0.0), |x, y| (x.0 + y.0, x.1 + y.1))
    }

    /// The narrow band of one deformed object: `f` (its deformed field over the blocks)
    /// rebuilt, keeping the input's exact distance wherever the construction did not reach.
    fn finish(&self, f: &[f32], side: &Side, input: &Input<'_>, h: f64) -> LevelSet {
        let bg = input.bg;
        let changed: Vec<bool> = f
            .par_iter()
            .zip(side.phi.par_iter())
            .map(|(a, b)| a != b)
            .collect();
        let dc = band::distance_from(self.blocks, &changed, h, bg + 2.0 * h as f32);
        let mut phi = f.to_vec();
        let keep: Vec<bool> = phi
            .par_iter_mut()
            .enumerate()
            .map(|(i, v)| {
                let own = side.phi[i].abs().min(bg);
                let exact = side.active[i] || side.phi[i].abs() >= bg;
                let keep = !changed[i] && exact && dc[i] > own + h as f32;
                if keep {
                    *v = side.orig[i].clamp(-bg, bg);
                }
                keep
            })
            .collect();
        let mut color = side.color.clone();
        let mut part = side.part.clone();
        band::rebuild(
            self.blocks,
            &mut phi,
            &keep,
            h,
            bg,
            (&mut color[..], &mut part[..]),
        );
        let combine = |v: &[f32]| v[0];
        let packed = band::pack(
            self.blocks,
            &phi,
            &color,
            &part,
            bg,
            TileSources {
                grids: vec![&input.surface],
                combine: &combine,
            },
        );
        packed.into_level_set(self.t, input.band)
    }

    /// The narrow band of the union `fu` (part 1 where A decides, 2 where B does).
    fn finish_union(
        &self,
        fa: &[f32],
        fb: &[f32],
        fu: &[f32],
        ia: &Input<'_>,
        ib: &Input<'_>,
    ) -> LevelSet {
        let h = self.h;
        let band_voxels = ia.band.min(ib.band);
        let bg = ia.bg.min(ib.bg);
        let (sa, sb) = (self.sa, self.sb);
        let changed: Vec<bool> = fu
            .par_iter()
            .enumerate()
            .map(|(i, &u)| u != sa.phi[i].min(sb.phi[i]))
            .collect();
        let dc = band::distance_from(self.blocks, &changed, h, bg + 2.0 * h as f32);
        let mut phi = fu.to_vec();
        let mut color = vec![[0.0f32; 3]; phi.len()];
        let mut part = vec![0i32; phi.len()];
        let keep: Vec<bool> = phi
            .par_iter_mut()
            .zip(color.par_iter_mut().zip(part.par_iter_mut()))
            .enumerate()
            .map(|(i, (v, (c, p)))| {
                (*c, *p) = if fa[i] <= fb[i] {
                    (sa.color[i], 1)
                } else {
                    (sb.color[i], 2)
                };
                let (a, b) = (sa.orig[i].clamp(-bg, bg), sb.orig[i].clamp(-bg, bg));
                let u = a.min(b);
                let exact = CsgOp::Union.is_exact(a, b) || u.abs() >= bg;
                let keep = !changed[i] && exact && dc[i] > u.abs() + h as f32;
                if keep {
                    *v = u;
                }
                keep
            })
            .collect();
        band::rebuild(
            self.blocks,
            &mut phi,
            &keep,
            h,
            bg,
            (&mut color[..], &mut part[..]),
        );
        // Attributes from the deciding side at every voxel, also where the distance was
        // rebuilt (the march would carry the nearest crossing's side into the other object's
        // inside); each side's colour is already extended over the blocks.
        color
            .par_iter_mut()
            .zip(part.par_iter_mut())
            .enumerate()
            .for_each(|(i, (c, p))| {
                (*c, *p) = if fa[i] <= fb[i] {
                    (sa.color[i], 1)
                } else {
                    (sb.color[i], 2)
                };
            });
        let combine = |v: &[f32]| v[0].min(v[1]);
        let packed = band::pack(
            self.blocks,
            &phi,
            &color,
            &part,
            bg,
            TileSources {
                grids: vec![&ia.surface, &ib.surface],
                combine: &combine,
            },
        );
        packed.into_level_set(self.t, band_voxels)
    }
}

/// Sets the amplitudes so that each deforming object's estimated volume change is `target`
/// voxels (A first, then B, three rounds: they interact only where both bulges meet).
fn solve_amplitudes(ctx: &Ctx<'_>, p: &mut Params, target: [f64; 2], w: f64) {
    let rounds = if p.rigid { 1 } else { 3 };
    for _ in 0..rounds {
        let base = *p;
        p.ma = solve_increasing(
            |m| ctx.volume_change(&Params { ma: m, ..base }).0 - target[0],
            w,
        );
        if !p.rigid {
            let base = *p;
            p.mb = solve_increasing(
                |m| ctx.volume_change(&Params { mb: m, ..base }).1 - target[1],
                w,
            );
        }
    }
}

/// A root in [0, cap] of the non-decreasing `g` (0 if g(0) ≥ 0, `cap` if g(cap) < 0), by
/// bracketing and regula falsi (Illinois), to a hundredth of a voxel of volume or 1e-9·cap.
fn solve_increasing(g: impl Fn(f64) -> f64, cap: f64) -> f64 {
    let (mut lo, mut glo) = (0.0, g(0.0));
    if glo >= 0.0 {
        return 0.0;
    }
    let mut hi = cap / 16.0;
    let mut ghi = g(hi);
    while ghi < 0.0 {
        if hi >= cap {
            return cap;
        }
        (lo, glo) = (hi, ghi);
        hi = (2.0 * hi).min(cap);
        ghi = g(hi);
    }
    let mut side = 0;
    for _ in 0..100 {
        let m = if ghi > glo {
            (lo * ghi - hi * glo) / (ghi - glo)
        } else {
            0.5 * (lo + hi)
        };
        let gm = g(m);
        if gm.abs() <= 0.01 || hi - lo <= 1e-9 * cap {
            return m;
        }
        if gm < 0.0 {
            (lo, glo) = (m, gm);
            if side == -1 {
                ghi *= 0.5;
            }
            side = -1;
        } else {
            (hi, ghi) = (m, gm);
            if side == 1 {
                glo *= 0.5;
            }
            side = 1;
        }
    }
    0.5 * (lo + hi)
}
