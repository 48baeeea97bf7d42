//! The canal: the bent, tapered line of B_g (eq 10.9) and the axial rows of spines on the
//! last whorl's canal (§10.4.4).
//!
//! The canal line, in the section frame: a segment of length L along +y from the origin,
//! tapered along +y (Node::taper), turned onto +x (rot −90° about z) so the bend warp (which
//! works along x) curls it, bent by −`canal_bend` over its whole length, turned back and
//! tilted (rot 90° + `canal_tilt` about z: it now starts off along +y tilted by `canal_tilt`
//! toward −x, the shell axis, and curls back toward +y by `canal_bend`) and moved to
//! `canal_start`. With tilt = bend the tip runs parallel to the axis; the defaults bring
//! the tips of all the instances of a whorl together near the axis, where they merge into
//! one canal, while their bases fan out into the base of the whorl. [`canal_frame`] gives the same centreline analytically, to place the axial
//! spines on it.

use glam::DVec3;
use rand::Rng;

use super::params::MurexParams;
use super::{AXIAL_STREAM, color, part, rng_for, varix_angle};
use crate::blobtree::{Invalid, Node};

/// The canal line of B_g (the second term of eq 10.9), with its radius scaled by
/// `radius_factor` and its length by `length_factor` (B_g_aperture's smaller copy, eq 10.17,
/// uses factors below 1; the curvature and the taper profile stay those of B_g's line).
pub fn canal_line(
    p: &MurexParams,
    radius_factor: f64,
    length_factor: f64,
) -> Result<Node, Invalid> {
    canal_line_as(p, radius_factor, length_factor, part::CANAL, color::CANAL)
}

/// [`canal_line`] with another part id and colour.
pub(crate) fn canal_line_as(
    p: &MurexParams,
    radius_factor: f64,
    length_factor: f64,
    id: i32,
    rgb: [f64; 3],
) -> Result<Node, Invalid> {
    let len = p.canal_length * length_factor;
    let r = p.canal_radius * radius_factor;
    let line = Node::try_segment([0.0; 3], [0.0, len, 0.0], r)?
        .with_part(id)
        .with_color(rgb);
    let a = taper_amount(p);
    let tapered = if a > 0.0 { line.try_taper(a, a)? } else { line };
    let turned = tapered.rotate(-90.0, [0.0, 0.0, 1.0]);
    let bent = if p.canal_bend != 0.0 {
        turned.try_bend(-p.canal_bend, p.canal_length * p.canal_bend_length)?
    } else {
        turned
    };
    bent.try_rotate(90.0 + p.canal_tilt, [0.0, 0.0, 1.0])?
        .try_translate([p.canal_start[0], p.canal_start[1], 0.0])
}

/// The taper amount a of the canal line: radius r/(1 + a·y) reaches `canal_tip_radius` at
/// y = `canal_length`.
fn taper_amount(p: &MurexParams) -> f64 {
    (p.canal_radius / p.canal_tip_radius - 1.0) / p.canal_length
}

/// A point of B_g's canal centreline with its frame (section frame, units of D).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CanalFrame {
    /// The centreline point.
    pub center: DVec3,
    /// The unit tangent (toward the tip).
    pub tangent: DVec3,
    /// The unit normal in the section plane pointing away from the shell axis.
    pub normal: DVec3,
    /// The visible radius there (after the taper).
    pub radius: f64,
}

/// The canal centreline at arc length `s` ∈ [0, canal_length]. Along the bend (s ≤ s_b =
/// L·`canal_bend_length`) its direction makes the angle φ(s) = tilt − κs with +y toward the
/// axis (κ = bend/s_b): tangent (−sin φ, cos φ, 0), point start + ((cos t − cos φ)/κ,
/// (sin t − sin φ)/κ, 0) with t = tilt (start + s(−sin t, cos t, 0) when κ = 0); beyond s_b it
/// runs straight on with φ(s_b).
pub fn canal_frame(p: &MurexParams, s: f64) -> CanalFrame {
    let start = DVec3::new(p.canal_start[0], p.canal_start[1], 0.0);
    let sb = p.canal_length * p.canal_bend_length;
    let k = p.canal_bend.to_radians() / sb;
    let t = p.canal_tilt.to_radians();
    let arc = |s: f64| {
        let phi = t - k * s;
        if k.abs() < 1e-12 {
            DVec3::new(-s * t.sin(), s * t.cos(), 0.0)
        } else {
            DVec3::new((t.cos() - phi.cos()) / k, (t.sin() - phi.sin()) / k, 0.0)
        }
    };
    // Along the bend an arc; beyond it straight on along the bend's last direction.
    let phi = t - k * s.min(sb);
    let offset = arc(s.min(sb)) + DVec3::new(-phi.sin(), phi.cos(), 0.0) * (s - sb).max(0.0);
    CanalFrame {
        center: start + offset,
        tangent: DVec3::new(-phi.sin(), phi.cos(), 0.0),
        normal: DVec3::new(phi.cos(), phi.sin(), 0.0),
        radius: p.canal_radius / (1.0 + taper_amount(p) * s),
    }
}

/// One random bend of an axial spine (§10.4.4): the part of the spine beyond `start` (along
/// its length) is bent by `degrees` over `distance`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxialBend {
    /// Bend angle (degrees; the chapter's 3°–9°, either sign).
    pub degrees: f64,
    /// Where the bend starts, along the spine.
    pub start: f64,
    /// Length of the bent region.
    pub distance: f64,
}

/// B_axspine (§10.4.4): a tapered line spine of length `delta` along +x (the construction of
/// eq 10.10 without its 30° bend: rot(−90°, z)·taperZ·taperX·scale(1, δ, z)·B_line), bent by
/// each of `bends` in turn (nested bend operators, all in the spine's xy-plane), then turned
/// by `roll` degrees about its own axis so the bends leave the varix plane.
///
/// The bends share one plane on purpose: a rotation between two nested bends makes the
/// BlobTree's bend enclosures (a ball per box piece) grow with every level and its inverse
/// meet the bend's cut, so the bounds stop pruning. One roll
/// outside the bends costs nothing.
pub fn axial_spine(
    p: &MurexParams,
    delta: f64,
    roll: f64,
    bends: &[AxialBend],
) -> Result<Node, Invalid> {
    let mut n = Node::try_segment([0.0; 3], [0.0, 1.0, 0.0], p.axial_radius)?
        .with_part(part::CANAL_SPINE)
        .with_color(color::CANAL_SPINE)
        .try_scale([1.0, delta, p.axial_z_scale])?
        .try_taper(p.spine_taper_x / delta, p.spine_taper_z / delta)?
        .rotate(-90.0, [0.0, 0.0, 1.0]);
    for b in bends {
        n = n
            .try_translate([-b.start, 0.0, 0.0])?
            .try_bend(b.degrees, b.distance)?
            .try_translate([b.start, 0.0, 0.0])?;
    }
    if roll != 0.0 {
        n.try_rotate(roll, [1.0, 0.0, 0.0])
    } else {
        Ok(n)
    }
}

/// The random bends of one axial spine of length `delta` and its roll: `axial_bend_count`
/// bends (1–3), each by an angle in `axial_bend_range` (3°–9°) of random sign, starting at a
/// random place in the first 60% of the spine and running to its tip (so the bend radius
/// stays large and the bend's cut far from the spine).
fn random_bends(p: &MurexParams, rng: &mut impl Rng, delta: f64) -> (f64, Vec<AxialBend>) {
    let [c0, c1] = p.axial_bend_count;
    // An empty or unbounded range would panic in the sampler: then no draw (validated
    // parameters always have c0 <= c1 and a finite [a0, a1]).
    let count = if c0 <= c1 {
        rng.random_range(c0..=c1)
    } else {
        c0
    };
    let bends = (0..count)
        .map(|_| {
            let [a0, a1] = p.axial_bend_range;
            let a = if a1 > a0 && (a1 - a0).is_finite() {
                rng.random_range(a0..=a1)
            } else {
                a0
            };
            let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            let start = delta * rng.random_range(0.05..0.6);
            AxialBend {
                degrees: sign * a,
                start,
                distance: delta - start,
            }
        })
        .filter(|b| b.degrees != 0.0)
        .collect();
    (rng.random_range(-60.0..60.0), bends)
}

/// One axial row (§10.4.4) on the canal below varix `v` (1-based) of the last whorl, placed
/// by P at the varix angle: `axial_counts[v − 1]` spines spread over `axial_span` of the
/// canal line, lengths from `axial_sizes[0]` to `[1]`, pointing away from the axis in the
/// varix plane (their bases just behind it), tilted by `axial_tilt` toward the apex;
/// randomly bent when `bent`. `None`
/// for a row of 0 spines (or no `axial_counts`).
pub fn axial_row(
    p: &MurexParams,
    seed: u64,
    v: usize,
    bent: bool,
) -> Result<Option<Node>, Invalid> {
    let w = p.w_count.saturating_sub(1);
    let last = p.axial_counts.len().saturating_sub(1);
    let n = p
        .axial_counts
        .get(v.saturating_sub(1).min(last))
        .copied()
        .unwrap_or(0);
    if n == 0 {
        return Ok(None);
    }
    let mut rng = rng_for(seed, AXIAL_STREAM + v as u64);
    let spines: Vec<Node> = (0..n)
        .map(|k| {
            let t = if n > 1 {
                k as f64 / (n - 1) as f64
            } else {
                0.5
            };
            let lerp = |a: [f64; 2]| a[0] + (a[1] - a[0]) * t;
            let f = canal_frame(p, p.canal_length * lerp(p.axial_span));
            let delta = lerp(p.axial_sizes);
            let (roll, bends) = if bent {
                random_bends(p, &mut rng, delta)
            } else {
                (0.0, Vec::new())
            };
            // The base sits on the canal's outer side, and behind the varix plane by its own
            // half-width (+z, toward the apex along the spiral): on the last varix, the lip,
            // the canal is slit open on the growth side (−z) and the spines must not bridge it.
            let base = f.center
                + f.normal * (0.8 * f.radius)
                + DVec3::Z * (p.axial_z_scale * p.axial_radius);
            let dir = f.normal.y.atan2(f.normal.x).to_degrees() - p.axial_tilt;
            axial_spine(p, delta, roll, &bends)?
                .try_rotate(dir, [0.0, 0.0, 1.0])?
                .try_translate(base.to_array())
        })
        .collect::<Result<_, _>>()?;
    p.spiral()
        .place(Node::blend(spines), varix_angle(p, w, v))
        .map(Some)
}

/// B_axspinerows: one bent axial row below each varix of the last whorl (§10.4.4), blended;
/// `None` when every row is empty.
pub fn axial_spine_rows(p: &MurexParams, seed: u64) -> Result<Option<Node>, Invalid> {
    let mut rows = Vec::new();
    for v in 1..=p.v_count {
        rows.extend(axial_row(p, seed, v, true)?);
    }
    Ok((!rows.is_empty()).then(|| Node::blend(rows)))
}
