//! Interval and Lipschitz bounds of a program over an axis-aligned box (docs/math.md §4).
//!
//! For each instruction: a natural interval (primitives from the distance range of the box to
//! the skeleton, operators by monotone interval rules), and a local Lipschitz constant; the two
//! are combined with a point evaluation at the box centre, f(c) ± λ·h, and the tighter
//! enclosure is kept. Every interval contains every value the evaluators compute in the box
//! (f32 rounding included, by explicit margins where the interval arithmetic differs from the
//! point arithmetic).

use glam::Vec3A;

use super::eval::Evaluator;
use super::falloff::Falloff;
use super::interval::{Aabb, Interval, rounding_margin};
use super::model::Model;
use super::program::{Op, Program};

/// The working space of [`Model::bounds_into`], one per thread.
#[derive(Default)]
struct Scratch {
    ev: Evaluator,
    centre: Vec<f32>,
    boxes: Vec<Aabb>,
    balls: Vec<(Vec3A, f32)>,
    jac: Vec<f32>,
    stack: Vec<Bound>,
    out: Vec<Bound>,
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::default();
}

/// An interval with the local Lipschitz constant of the same node on the same box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound {
    /// Contains the field everywhere in the box.
    pub interval: Interval,
    /// |f(p) − f(q)| ≤ lipschitz·|p − q| for p, q in the box (infinite if unknown).
    pub lipschitz: f32,
}

impl Model {
    /// The interval of the whole model's field over `b`.
    pub fn interval(&self, b: &Aabb) -> Interval {
        *self
            .bounds(self.program(), b)
            .last()
            .expect("non-empty program")
    }

    /// Per instruction of `program`, an interval containing its field over `b`.
    pub fn bounds(&self, program: &Program, b: &Aabb) -> Vec<Interval> {
        SCRATCH.with(|s| {
            let s = &mut *s.borrow_mut();
            self.bounds_into(program, b, s);
            s.out.iter().map(|x| x.interval).collect()
        })
    }

    /// Per instruction of `program`, the interval and local Lipschitz constant over `b`.
    pub fn bounds_detailed(&self, program: &Program, b: &Aabb) -> Vec<Bound> {
        SCRATCH.with(|s| {
            let s = &mut *s.borrow_mut();
            self.bounds_into(program, b, s);
            s.out.clone()
        })
    }

    /// [`Model::bounds_detailed`] into `s.out`, with the working space of `s` (so that a
    /// search asking for many boxes allocates nothing per box).
    fn bounds_into(&self, program: &Program, b: &Aabb, s: &mut Scratch) {
        let Scratch {
            ev,
            centre,
            boxes,
            balls,
            jac,
            stack,
            out,
        } = s;
        boxes.clear();
        balls.clear();
        jac.clear();
        stack.clear();
        out.clear();
        let c = b.center();
        let h = b.half_diagonal();
        let lipschitz_ok = h.is_finite() && c.is_finite();
        if lipschitz_ok {
            ev.run_recording(self, program, c, centre);
        }
        // Per slot, two enclosures of the query region: a box and a ball (a ball maps to a
        // ball under rotations, so chains of rotated warps do not inflate it), and a bound on
        // ‖∂(slot point)/∂(world point)‖ over the region.
        boxes.push(*b);
        balls.push((c, h));
        jac.push(1.0f32);
        for sr in &program.spaces {
            let sp = &self.spaces[sr.space as usize];
            let p = sr.parent as usize;
            let pre = boxes[p].transformed(&sp.pre);
            let inv = sp.warp.inverse_box(&pre).unwrap_or(sp.inner_support);
            let (bc, br) = balls[p];
            let pc = sp.pre.transform_point3a(bc);
            let pr = br * sp.pre_norm + rounding_margin(pc.abs().max_element());
            match sp.warp.inverse_ball(pc, pr) {
                Some((ic, ir, l)) => {
                    boxes.push(inv.intersection(&Aabb::from_center(ic, Vec3A::splat(ir))));
                    balls.push((ic, ir));
                    jac.push(jac[p] * sp.pre_norm * l);
                }
                None => {
                    boxes.push(inv);
                    balls.push((inv.center(), inv.half_diagonal()));
                    jac.push(jac[p] * sp.pre_norm * sp.global_jacobian);
                }
            }
        }
        for (idx, ins) in program.instrs.iter().enumerate() {
            let a = ins.arity as usize;
            let base = stack.len() - a;
            let kids = &stack[base..];
            let mut bd = match ins.op {
                Op::Prim { prim, slot } => {
                    let pr = &self.prims[prim as usize];
                    let sb = &boxes[slot as usize];
                    if !ins.support.intersects(b) {
                        Bound {
                            interval: Interval::ZERO,
                            lipschitz: 0.0,
                        }
                    } else {
                        let lb = sb.transformed(&pr.to_local);
                        let (mut dmin, mut dmax) = pr.shape.distance_range(&lb);
                        let (bc, br) = balls[slot as usize];
                        let lc = pr.to_local.transform_point3a(bc);
                        let lr = br * pr.local_norm;
                        let dc = pr.shape.distance(lc);
                        dmin = dmin.max(dc - lr);
                        dmax = dmax.min(dc + lr).max(dmin);
                        let mag = lb.min.abs().max(lb.max.abs()).max_element();
                        let eps = 2.0 * rounding_margin(mag.max(pr.scale));
                        let (dmin, dmax) = ((dmin - eps).max(0.0), dmax + eps);
                        if dmin >= pr.r {
                            Bound {
                                interval: Interval::ZERO,
                                lipschitz: 0.0,
                            }
                        } else {
                            let q_lo = dmin * dmin * pr.inv_r2;
                            let q_hi = dmax * dmax * pr.inv_r2;
                            let mut lo = pr.strength * pr.falloff.value(q_hi);
                            let mut hi = pr.strength * pr.falloff.value(q_lo);
                            if pr.falloff == Falloff::Soft {
                                lo = (lo - 1e-6 * pr.strength).max(0.0);
                                hi += 1e-6 * pr.strength;
                            }
                            let slope =
                                pr.falloff
                                    .slope_bound(dmin as f64, dmax as f64, pr.r as f64)
                                    as f32;
                            Bound {
                                interval: Interval::new(lo, hi),
                                lipschitz: pr.strength
                                    * slope
                                    * (pr.local_norm * jac[slot as usize]).min(pr.chain_norm)
                                    * (1.0 + 1e-5),
                            }
                        }
                    }
                }
                Op::Const { value, .. } => Bound {
                    interval: Interval::point(value),
                    lipschitz: 0.0,
                },
                Op::Sum => {
                    let mut lo = kids[0].interval.lo;
                    let mut hi = kids[0].interval.hi;
                    let mut l = kids[0].lipschitz;
                    for k in &kids[1..] {
                        lo += k.interval.lo;
                        hi += k.interval.hi;
                        l += k.lipschitz;
                    }
                    Bound {
                        interval: Interval::new(lo, hi),
                        lipschitz: l,
                    }
                }
                Op::Ricci { n, int_n } => {
                    let pw = |f: f32| {
                        let f = f.max(0.0);
                        if int_n > 0 {
                            f.powi(int_n as i32)
                        } else {
                            f.powf(n)
                        }
                    };
                    let root = |s: f32| match int_n {
                        1 => s,
                        2 => s.sqrt(),
                        3 => s.cbrt(),
                        _ => s.powf(1.0 / n),
                    };
                    // The evaluator's max-scaled form m·(Σ (f/m)ⁿ)^(1/n) (no underflow), on
                    // each end; the same scaling for the ℓⁿ norm of the Lipschitz constants.
                    let scale = |m: f32| if int_n == 1 || m == 0.0 { 1.0 } else { m };
                    let mlo = scale(kids.iter().fold(0.0f32, |m, k| m.max(k.interval.lo)));
                    let mhi = scale(kids.iter().fold(0.0f32, |m, k| m.max(k.interval.hi)));
                    let ml = kids.iter().fold(0.0f32, |m, k| m.max(k.lipschitz));
                    let mut slo = 0.0f32;
                    let mut shi = 0.0f32;
                    let mut sl = 0.0f32;
                    for k in kids {
                        slo += pw(k.interval.lo / mlo);
                        shi += pw(k.interval.hi / mhi);
                        if ml > 0.0 {
                            sl += (k.lipschitz / ml).powf(n);
                        }
                    }
                    // powf and cbrt are faithfully rounded, not monotone by contract, and the
                    // scaling rounds: a margin.
                    let (lo, hi) = (mlo * root(slo), mhi * root(shi));
                    Bound {
                        interval: Interval::new((lo * (1.0 - 1e-6)).max(0.0), hi * (1.0 + 1e-6)),
                        lipschitz: if ml.is_finite() {
                            ml * sl.powf(1.0 / n) * (1.0 + 1e-5)
                        } else {
                            ml
                        },
                    }
                }
                Op::Union | Op::Intersection => {
                    let u = matches!(ins.op, Op::Union);
                    let mut lo = kids[0].interval.lo;
                    let mut hi = kids[0].interval.hi;
                    let mut l = kids[0].lipschitz;
                    for k in &kids[1..] {
                        if u {
                            lo = lo.max(k.interval.lo);
                            hi = hi.max(k.interval.hi);
                        } else {
                            lo = lo.min(k.interval.lo);
                            hi = hi.min(k.interval.hi);
                        }
                        l = l.max(k.lipschitz);
                    }
                    Bound {
                        interval: Interval::new(lo, hi),
                        lipschitz: l,
                    }
                }
                Op::Difference => {
                    let mut lo = kids[0].interval.lo;
                    let mut hi = kids[0].interval.hi;
                    let mut l = kids[0].lipschitz;
                    for k in &kids[1..] {
                        lo = lo.min(1.0 - k.interval.hi);
                        hi = hi.min(1.0 - k.interval.lo);
                        l = l.max(k.lipschitz);
                    }
                    Bound {
                        interval: Interval::new(lo, hi),
                        lipschitz: l,
                    }
                }
                Op::Control { start, count } => {
                    let mut lo = f32::NEG_INFINITY;
                    let mut hi = f32::NEG_INFINITY;
                    let mut l = 0.0f32;
                    for members in program.group_records(start, count) {
                        let (mut glo, mut ghi, mut gl) = (0.0f32, 0.0f32, 0.0f32);
                        for (k, &m) in members.iter().enumerate() {
                            let v = kids[m as usize];
                            if k == 0 {
                                glo = v.interval.lo;
                                ghi = v.interval.hi;
                            } else {
                                glo += v.interval.lo;
                                ghi += v.interval.hi;
                            }
                            gl += v.lipschitz;
                        }
                        lo = lo.max(glo);
                        hi = hi.max(ghi);
                        l = l.max(gl);
                    }
                    Bound {
                        interval: Interval::new(lo, hi),
                        lipschitz: l,
                    }
                }
            };
            if lipschitz_ok && bd.lipschitz.is_finite() && !bd.interval.is_point() {
                let fc = centre[idx];
                let r = bd.lipschitz * h * (1.0 + 1e-6) + 2e-5 * (1.0 + fc.abs());
                bd.interval = bd.interval.meet(&Interval::new(fc - r, fc + r));
            }
            stack.truncate(base);
            stack.push(bd);
            out.push(bd);
        }
    }

    /// The root's interval and local Lipschitz constant over `b`.
    pub fn bound(&self, program: &Program, b: &Aabb) -> Bound {
        *self
            .bounds_detailed(program, b)
            .last()
            .expect("non-empty program")
    }

    /// A safe step for sphere tracing from `p`: no surface lies within the returned distance
    /// (|f(p) − iso| / λ with the global Lipschitz constant).
    pub fn safe_distance(&self, p: Vec3A) -> f32 {
        let l = self.lipschitz();
        if l <= 0.0 || !l.is_finite() {
            return 0.0;
        }
        (self.field(p) - super::falloff::ISO).abs() / l
    }
}
