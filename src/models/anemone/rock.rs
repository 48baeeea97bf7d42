//! The procedural rock: a main lump and a ring of side lumps, blended points (Σ), each
//! position and radius varied by the seed.

use glam::{DVec3, Vec3A};
use rand::Rng;

use super::params::AnemoneParams;
use super::{ROCK_STREAM, color, part, rng_for};
use crate::blobtree::{ISO, Invalid, Model, Node};

/// The rock's tree for a seed: Σ(main lump, side lumps, knobs, top knobs), squashed
/// vertically about the main lump's centre. Side lump i sits near azimuth 2πi/K, a little
/// below the main centre; knobs sit on the main lump's upper half (polar angle 15°–75° from
/// the top) at random azimuths, centred just under the main lump's surface; ⌈knobs/3⌉ larger
/// top knobs (1.3× the knob radius, polar 16°–40°) give the top relief under the rim of the
/// anemone's foot. Positions and radii vary by ±`rock_jitter` (relative, uniform).
pub fn rock(p: &AnemoneParams, seed: u64) -> Result<Node, Invalid> {
    let mut rng = rng_for(seed, ROCK_STREAM);
    let j = p.rock_jitter;
    let mut u = move || rng.random_range(-1.0..=1.0f64);
    let c = DVec3::from_array(p.rock_center);
    let stone = |at: DVec3, r: f64| -> Result<Node, Invalid> {
        Ok(Node::try_point(at.to_array(), r)?
            .with_color(color::ROCK)
            .with_part(part::ROCK))
    };
    let mut lumps = vec![stone(c, p.rock_radius)?];
    let k = p.rock_lumps;
    let step = std::f64::consts::TAU / k.max(1) as f64;
    for i in 0..k {
        let a = i as f64 * step + 0.5 * j * step * u();
        let d = p.rock_spread * (1.0 + j * u());
        let y = c.y - 0.25 * p.rock_radius * (1.0 + j * u());
        let r = p.rock_lump_radius * (1.0 + j * u());
        lumps.push(stone(
            DVec3::new(c.x + d * a.cos(), y, c.z + d * a.sin()),
            r,
        )?);
    }
    for _ in 0..p.rock_knobs {
        let a = std::f64::consts::PI * (1.0 + u());
        let polar = (45.0 + 30.0 * u()).to_radians();
        let d = 0.95 * p.rock_radius * (1.0 + 0.5 * j * u());
        let dir = DVec3::new(polar.sin() * a.cos(), polar.cos(), polar.sin() * a.sin());
        lumps.push(stone(c + dir * d, p.rock_knob_radius * (1.0 + j * u()))?);
    }
    // Relief under the anemone's foot (on a smooth top the fit of the base, the
    // point of Fig 10.1, hardly shows): a third as many again, larger knobs near the top
    // (polar angle 16°–40°, across the rim of the foot, which lies near 30° on the main
    // lump, so the foot is seen draped over them), half of them sunk a little so the top
    // undulates. Their centres sit at the lump's surface or just under it: a knob sunk
    // deeper blends into the lump and leaves no relief.
    for i in 0..p.rock_knobs.div_ceil(3) {
        let a = std::f64::consts::PI * (1.0 + u());
        let polar = (28.0 + 12.0 * u()).to_radians();
        let sunk = if i % 2 == 0 { 0.92 } else { 1.0 };
        let d = sunk * p.rock_radius * (1.0 + 0.25 * j * u());
        let dir = DVec3::new(polar.sin() * a.cos(), polar.cos(), polar.sin() * a.sin());
        lumps.push(stone(
            c + dir * d,
            1.3 * p.rock_knob_radius * (1.0 + j * u()),
        )?);
    }
    Node::blend(lumps)
        .try_translate((-c).to_array())?
        .try_scale([1.0, p.rock_squash, 1.0])?
        .try_translate(c.to_array())
}

/// Height of the lowest surface point of a compiled model on the vertical line through
/// (x, z), searched upward from `bottom` to `top` in steps of `step` and refined by
/// bisection; `None` if the line misses the model.
pub fn bottom_height(m: &Model, x: f64, z: f64, top: f64, bottom: f64, step: f64) -> Option<f64> {
    let inside = |y: f64| m.field(Vec3A::new(x as f32, y as f32, z as f32)) > ISO;
    let mut lo = bottom;
    if inside(lo) {
        return Some(lo);
    }
    // A step too small to move `lo` (far from 0) would loop for ever: at most the steps
    // the line holds, and no more than 10⁷.
    let mut left = line_steps(top, bottom, step);
    while lo < top && left > 0 {
        left -= 1;
        let hi = lo + step;
        if inside(hi) {
            return Some(bisect(&inside, hi, lo));
        }
        lo = hi;
    }
    None
}

/// How many steps of `step` the line from `bottom` to `top` holds (one more for rounding),
/// at most 10⁷; 0 for a step or line that is not a finite number > 0.
fn line_steps(top: f64, bottom: f64, step: f64) -> u64 {
    let n = (top - bottom) / step;
    if n.is_finite() && n > 0.0 && step > 0.0 {
        n.min(1e7) as u64 + 2
    } else {
        0
    }
}

/// The boundary between `a` (inside) and `b` (outside), to 1e-9 or f32 resolution.
fn bisect(inside: &impl Fn(f64) -> bool, mut a: f64, mut b: f64) -> f64 {
    for _ in 0..60 {
        let mid = 0.5 * (a + b);
        if inside(mid) {
            a = mid;
        } else {
            b = mid;
        }
        if (b - a).abs() < 1e-9 {
            break;
        }
    }
    0.5 * (a + b)
}

/// Height of the topmost surface point of a compiled model on the vertical line through
/// (x, z), searched downward from `top` to `bottom` in steps of `step` and refined by
/// bisection to 1e-9; `None` if the line misses the model.
pub fn surface_height(m: &Model, x: f64, z: f64, top: f64, bottom: f64, step: f64) -> Option<f64> {
    let inside = |y: f64| m.field(Vec3A::new(x as f32, y as f32, z as f32)) > ISO;
    let mut hi = top;
    if inside(hi) {
        return Some(hi);
    }
    let mut left = line_steps(top, bottom, step);
    while hi > bottom && left > 0 {
        left -= 1;
        let lo = hi - step;
        if inside(lo) {
            return Some(bisect(&inside, lo, hi));
        }
        hi = lo;
    }
    None
}
