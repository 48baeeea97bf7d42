//! Point and batch evaluation of a program: field, analytic gradient, colour and part id.
//!
//! The batch evaluator runs the instruction list once per batch, each instruction over all
//! points (structure of arrays), so a sampler leaf of 512 voxels costs one pass over its pruned
//! program, not 512 tree walks. A single point is a batch of one: point and batch results are
//! identical bit for bit.
//!
//! Attribute rules (docs/math.md §3.2): Σ weights colours by the positive child fields (first
//! child's colour where all are 0); ⊕n by f_iⁿ; ∪ and ∩ take the winning child's attributes;
//! the difference keeps the base's colour and part (the cut surface is the base material);
//! a controlled blend takes the winning group's Σ rule. The part id of a blend is the part of
//! its largest child. Warps and transforms carry attributes with the point. A textured
//! primitive's colour is its texture's at the primitive's own coordinates (field-interpolated)
//! or at the end of the gradient trace of its texture node (gradient-interpolated), see
//! [`super::texture`]; texture work is done only when attributes are asked for.

use glam::{Mat3A, Vec2, Vec3A};

use super::interval::Aabb;
use super::model::{GradientTexture, Model};
use super::program::{Op, Program};
use super::texture::{SUPPORT_LEVEL, TRACE_STEPS, TexRef, shape_uv};

/// What a batch evaluation computes besides the field.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Want {
    /// The analytic gradient.
    pub gradient: bool,
    /// Colour and part id.
    pub attributes: bool,
}

impl Want {
    /// Field only.
    pub const FIELD: Want = Want {
        gradient: false,
        attributes: false,
    };
    /// Field, gradient, colour and part.
    pub const ALL: Want = Want {
        gradient: true,
        attributes: true,
    };
}

/// Everything known at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Field value (inside where > 0.5).
    pub field: f32,
    /// Gradient of the field.
    pub gradient: Vec3A,
    /// Linear RGB colour.
    pub color: Vec3A,
    /// Part id.
    pub part: i32,
}

/// Reusable scratch memory for evaluating programs. One per thread.
#[derive(Debug, Default)]
pub struct Evaluator {
    n: usize,
    pts: Vec<Vec3A>,
    /// The space points again as three coordinate arrays per slot (x then y then z), for the
    /// vectorised field loops of point and segment primitives.
    soa: Vec<f32>,
    jac: Vec<Mat3A>,
    f: Vec<f32>,
    g: Vec<Vec3A>,
    c: Vec<Vec3A>,
    part: Vec<i32>,
    /// Σ of positive weights and of weighted colours, per point (attribute scratch).
    w: Vec<f32>,
    wc: Vec<Vec3A>,
    /// The largest child field per point (⊕n attribute scratch).
    m: Vec<f32>,
    /// The winning group per point of a controlled blend (`u32::MAX`: none) and its sum.
    cwin: Vec<u32>,
    cbest: Vec<f32>,
    /// The evaluator of gradient-texture traces (never asked for attributes).
    inner: Option<Box<Evaluator>>,
    /// Colours of the gradient-texture nodes met in this run: (node id, colour per point).
    gcache: Vec<(u32, Vec<Vec3A>)>,
    /// Every instruction's field at every point (instruction-major), from the field pass
    /// that precedes a textured attribute run.
    tape: Vec<f32>,
    /// Per instruction and point: whether the instruction's colour can reach the result
    /// (instruction-major; empty: everywhere). See [`Evaluator::colour_liveness`].
    live: Vec<bool>,
    /// Per gradient-texture node of the program: the points where some primitive it
    /// colours is live.
    glive: Vec<(u32, Vec<bool>)>,
    /// Primitive evaluations performed (points × primitives), for the sampler's counters.
    pub primitive_evaluations: u64,
    /// Of those, the ones with a non-zero field: the point lay in the primitive's support.
    pub supporting_primitives: u64,
}

/// The result buffers of a batch evaluation (field always; the rest as requested).
#[derive(Debug, Default, Clone)]
pub struct Batch {
    /// Field values.
    pub field: Vec<f32>,
    /// Gradients (empty unless requested).
    pub gradient: Vec<Vec3A>,
    /// Colours (empty unless requested).
    pub color: Vec<Vec3A>,
    /// Part ids (empty unless requested).
    pub part: Vec<i32>,
}

impl Evaluator {
    /// A new evaluator with no memory reserved yet.
    pub fn new() -> Evaluator {
        Evaluator::default()
    }

    fn reserve(&mut self, p: &Program, n: usize, want: Want) {
        self.n = n;
        let slots = p.slot_count() * n;
        let stack = p.max_stack().max(1) * n;
        grow(&mut self.pts, slots, Vec3A::ZERO);
        if !want.gradient {
            grow(&mut self.soa, 3 * slots, 0.0);
        }
        grow(&mut self.f, stack, 0.0);
        if want.gradient {
            grow(&mut self.jac, slots, Mat3A::IDENTITY);
            grow(&mut self.g, stack, Vec3A::ZERO);
        }
        if want.attributes {
            grow(&mut self.c, stack, Vec3A::ZERO);
            grow(&mut self.part, stack, 0);
            grow(&mut self.w, n, 0.0);
            grow(&mut self.wc, n, Vec3A::ZERO);
            grow(&mut self.m, n, 1.0);
        }
    }

    /// Evaluates `program` at every point, writing `out` (resized to the point count).
    pub fn eval_batch(
        &mut self,
        model: &Model,
        program: &Program,
        points: &[Vec3A],
        want: Want,
        out: &mut Batch,
    ) {
        let n = points.len();
        out.field.resize(n, 0.0);
        if want.gradient {
            out.gradient.resize(n, Vec3A::ZERO);
        } else {
            out.gradient.clear();
        }
        if want.attributes {
            out.color.resize(n, Vec3A::ZERO);
            out.part.resize(n, 0);
        } else {
            out.color.clear();
            out.part.clear();
        }
        if n == 0 {
            return;
        }
        self.run(model, program, points, want);
        out.field.copy_from_slice(&self.f[..n]);
        if want.gradient {
            out.gradient.copy_from_slice(&self.g[..n]);
        }
        if want.attributes {
            out.color.copy_from_slice(&self.c[..n]);
            out.part.copy_from_slice(&self.part[..n]);
        }
    }

    /// Evaluates one point.
    pub fn eval_point(&mut self, model: &Model, program: &Program, p: Vec3A, want: Want) -> Sample {
        self.run(model, program, &[p], want);
        Sample {
            field: self.f[0],
            gradient: if want.gradient {
                self.g[0]
            } else {
                Vec3A::ZERO
            },
            color: if want.attributes {
                self.c[0]
            } else {
                Vec3A::ZERO
            },
            part: if want.attributes { self.part[0] } else { 0 },
        }
    }

    /// Runs the program; results are left at stack level 0. `record` (if given) receives
    /// every instruction's field value at point 0 (used by the Lipschitz bounds).
    pub(crate) fn run_recording(
        &mut self,
        model: &Model,
        program: &Program,
        p: Vec3A,
        record: &mut Vec<f32>,
    ) {
        record.clear();
        self.run_inner(model, program, &[p], Want::FIELD, Some(record), false);
    }

    fn run(&mut self, model: &Model, program: &Program, points: &[Vec3A], want: Want) {
        self.live.clear();
        self.glive.clear();
        let textured = want.attributes
            && program.instrs.iter().any(|i| match i.op {
                Op::Prim { prim, .. } => model.prims[prim as usize].texture.is_some(),
                _ => false,
            });
        if textured {
            // A field pass first (not counted: the counters describe the run asked for).
            let counts = (self.primitive_evaluations, self.supporting_primitives);
            self.tape.clear();
            self.run_inner(model, program, points, Want::FIELD, None, true);
            (self.primitive_evaluations, self.supporting_primitives) = counts;
            self.colour_liveness(model, program, points.len());
        }
        self.run_inner(model, program, points, want, None, false);
    }

    /// From the field tape of a run over `n` points: which instructions' colours can reach
    /// the root's colour at each point (a superset: every child whose weight in a blend is
    /// positive, the first child of a blend, the winner of a union or intersection, the base
    /// of a difference, the members of a controlled blend's winning group with a positive
    /// field and its first member). A colour that cannot reach the result enters it only
    /// multiplied by a zero weight or not at all, so computing texture colours only where
    /// they are live changes no output; textures (a gradient trace and a parameterisation
    /// per point) are the costliest part of the attribute work.
    fn colour_liveness(&mut self, model: &Model, program: &Program, n: usize) {
        let len = program.instrs.len();
        // Each instruction's children, as instruction indices (post-order).
        let mut kids_of: Vec<usize> = Vec::with_capacity(len);
        let mut kid_start: Vec<usize> = Vec::with_capacity(len + 1);
        let mut stack: Vec<usize> = Vec::new();
        for (idx, ins) in program.instrs.iter().enumerate() {
            let a = ins.arity as usize;
            kid_start.push(kids_of.len());
            kids_of.extend_from_slice(&stack[stack.len() - a..]);
            stack.truncate(stack.len() - a);
            stack.push(idx);
        }
        kid_start.push(kids_of.len());
        let live = &mut self.live;
        live.clear();
        live.resize(len * n, false);
        if len == 0 {
            return;
        }
        live[(len - 1) * n..].fill(true);
        let tape = &self.tape;
        let f = |idx: usize, i: usize| tape[idx * n + i];
        // Parents come after their children: walk backwards.
        for idx in (0..len).rev() {
            let kids = &kids_of[kid_start[idx]..kid_start[idx + 1]];
            if kids.is_empty() {
                continue;
            }
            let ins = &program.instrs[idx];
            for i in 0..n {
                if !live[idx * n + i] {
                    continue;
                }
                let mut mark = |k: usize| live[kids[k] * n + i] = true;
                match ins.op {
                    Op::Sum | Op::Ricci { .. } => {
                        mark(0);
                        for (k, &c) in kids.iter().enumerate().skip(1) {
                            if f(c, i) > 0.0 {
                                mark(k);
                            }
                        }
                    }
                    Op::Union | Op::Intersection => {
                        let mut best = f(kids[0], i);
                        let mut win = 0usize;
                        for (k, &c) in kids.iter().enumerate().skip(1) {
                            let fj = f(c, i);
                            let better = if matches!(ins.op, Op::Union) {
                                fj > best
                            } else {
                                fj < best
                            };
                            if better {
                                best = fj;
                                win = k;
                            }
                        }
                        mark(win);
                    }
                    Op::Difference => mark(0),
                    Op::Control { start, count } => {
                        let mut best = f32::NEG_INFINITY;
                        let mut best_g: &[u32] = &[];
                        for members in program.group_records(start, count) {
                            let mut sum = 0.0f32;
                            for (k, &m) in members.iter().enumerate() {
                                let v = f(kids[m as usize], i);
                                sum = if k == 0 { v } else { sum + v };
                            }
                            if sum > best {
                                best = sum;
                                best_g = members;
                            }
                        }
                        if best_g.is_empty() {
                            for k in 0..kids.len() {
                                mark(k);
                            }
                        } else {
                            mark(best_g[0] as usize);
                            for &m in best_g {
                                if f(kids[m as usize], i) > 0.0 {
                                    mark(m as usize);
                                }
                            }
                        }
                    }
                    Op::Prim { .. } | Op::Const { .. } => {}
                }
            }
        }
        // The points where each gradient-texture node is needed.
        for (idx, ins) in program.instrs.iter().enumerate() {
            if let Op::Prim { prim, .. } = ins.op {
                if let Some(TexRef::Gradient(g)) = model.prims[prim as usize].texture {
                    let k = match self.glive.iter().position(|(id, _)| *id == g) {
                        Some(k) => k,
                        None => {
                            self.glive.push((g, vec![false; n]));
                            self.glive.len() - 1
                        }
                    };
                    let mask = &mut self.glive[k].1;
                    for (m, &l) in mask.iter_mut().zip(&live[idx * n..idx * n + n]) {
                        *m |= l;
                    }
                }
            }
        }
    }

    fn run_inner(
        &mut self,
        model: &Model,
        program: &Program,
        points: &[Vec3A],
        want: Want,
        mut record: Option<&mut Vec<f32>>,
        tape: bool,
    ) {
        let n = points.len();
        self.reserve(program, n, want);
        self.gcache.clear();
        self.pts[..n].copy_from_slice(points);
        if want.gradient {
            self.jac[..n].fill(Mat3A::IDENTITY);
        }
        // Spaces, parents first.
        for (k, sr) in program.spaces.iter().enumerate() {
            let slot = k + 1;
            let sp = &model.spaces[sr.space as usize];
            let (src, dst) = self.pts.split_at_mut(slot * n);
            let src = &src[sr.parent as usize * n..sr.parent as usize * n + n];
            let dst = &mut dst[..n];
            if want.gradient {
                let (jsrc, jdst) = self.jac.split_at_mut(slot * n);
                let jsrc = &jsrc[sr.parent as usize * n..sr.parent as usize * n + n];
                sp.warp
                    .inverse_with_jacobian_many(&sp.pre, src, jsrc, dst, &mut jdst[..n]);
            } else {
                sp.warp.inverse_many(&sp.pre, src, dst);
            }
        }
        if !want.gradient {
            for slot in 0..=program.spaces.len() {
                let (pts, soa) = (
                    &self.pts[slot * n..slot * n + n],
                    &mut self.soa[3 * slot * n..3 * slot * n + 3 * n],
                );
                let (xs, rest) = soa.split_at_mut(n);
                let (ys, zs) = rest.split_at_mut(n);
                for i in 0..n {
                    xs[i] = pts[i].x;
                    ys[i] = pts[i].y;
                    zs[i] = pts[i].z;
                }
            }
        }
        let mut top = 0usize;
        for (idx, ins) in program.instrs.iter().enumerate() {
            let a = ins.arity as usize;
            match ins.op {
                Op::Prim { prim, slot } => {
                    let pr = &model.prims[prim as usize];
                    let s = slot as usize * n;
                    let o = top * n;
                    self.primitive_evaluations += n as u64;
                    let (f, pts) = (&mut self.f[o..o + n], &self.pts[s..s + n]);
                    if want.gradient {
                        let g = &mut self.g[o..o + n];
                        let jac = &self.jac[s..s + n];
                        let scale = 2.0 * pr.inv_r2 * pr.strength;
                        for i in 0..n {
                            let v = pr.shape.offset(pr.to_local.transform_point3a(pts[i]));
                            let q = v.length_squared() * pr.inv_r2;
                            let (val, dq) = pr.falloff.value_and_dq(q);
                            f[i] = pr.strength * val;
                            let gl = pr.grad_back * (v * (dq * scale));
                            g[i] = if slot == 0 {
                                gl
                            } else {
                                jac[i].transpose() * gl
                            };
                        }
                    } else {
                        let soa = &self.soa[3 * s..3 * s + 3 * n];
                        if !field_soa(pr, soa, f) {
                            for i in 0..n {
                                let v = pr.shape.offset(pr.to_local.transform_point3a(pts[i]));
                                f[i] =
                                    pr.strength * pr.falloff.value(v.length_squared() * pr.inv_r2);
                            }
                        }
                    }
                    self.supporting_primitives +=
                        self.f[o..o + n].iter().filter(|&&v| v > 0.0).count() as u64;
                    if want.attributes {
                        self.c[o..o + n].fill(pr.color);
                        self.part[o..o + n].fill(pr.part);
                        match pr.texture {
                            None => {}
                            Some(TexRef::Field(t)) => {
                                let m = &model.mapped[t as usize];
                                let (c, pts) = (&mut self.c[o..o + n], &self.pts[s..s + n]);
                                let live = self.live.get(idx * n..idx * n + n);
                                let at: Vec<usize> =
                                    (0..n).filter(|&i| live.is_none_or(|l| l[i])).collect();
                                let mut uv: Vec<Vec2> = at
                                    .iter()
                                    .map(|&i| {
                                        shape_uv(&pr.shape, pr.to_local.transform_point3a(pts[i]))
                                    })
                                    .collect();
                                let mut cols = vec![Vec3A::ZERO; at.len()];
                                m.colors(&mut uv, &mut cols);
                                for (&i, &col) in at.iter().zip(&cols) {
                                    c[i] = col;
                                }
                            }
                            Some(TexRef::Gradient(g)) => {
                                let k = match self.gcache.iter().position(|(id, _)| *id == g) {
                                    Some(k) => k,
                                    None => {
                                        let world = self.pts[..n].to_vec();
                                        let inner = self.inner.get_or_insert_with(Default::default);
                                        let live = self
                                            .glive
                                            .iter()
                                            .find(|(id, _)| *id == g)
                                            .map(|(_, l)| l.as_slice());
                                        let cols = gradient_colors(
                                            inner,
                                            model,
                                            &model.gradient[g as usize],
                                            &world,
                                            live,
                                            pr.color,
                                        );
                                        self.gcache.push((g, cols));
                                        self.gcache.len() - 1
                                    }
                                };
                                self.c[o..o + n].copy_from_slice(&self.gcache[k].1);
                            }
                        }
                    }
                    top += 1;
                }
                Op::Const { value, attr_prim } => {
                    let o = top * n;
                    self.f[o..o + n].fill(value);
                    if want.gradient {
                        self.g[o..o + n].fill(Vec3A::ZERO);
                    }
                    if want.attributes {
                        let pr = &model.prims[attr_prim as usize];
                        self.c[o..o + n].fill(pr.color);
                        self.part[o..o + n].fill(pr.part);
                    }
                    top += 1;
                }
                Op::Sum => {
                    let b = top - a;
                    if want.attributes {
                        self.blend_attributes(b, a, false, |f| if f > 0.0 { f } else { 0.0 });
                    }
                    self.accumulate(b, a, want.gradient);
                    top = b + 1;
                }
                Op::Ricci { n: e, int_n } => {
                    let b = top - a;
                    let pw = move |f: f32| -> f32 {
                        let f = f.max(0.0);
                        if int_n > 0 {
                            f.powi(int_n as i32)
                        } else {
                            f.powf(e)
                        }
                    };
                    if want.attributes {
                        self.blend_attributes(b, a, true, pw);
                    }
                    let inv = 1.0 / e;
                    for i in 0..n {
                        // m·(Σ (f_j/m)ⁿ)^(1/n) with m = max f_j (1 for n = 1): the same norm,
                        // but f_jⁿ cannot underflow (in f32 0.2⁶⁴ is 0, so the plain form made
                        // the field of small children jump to 0).
                        let mut m = 0.0f32;
                        for j in 0..a {
                            m = m.max(self.f[(b + j) * n + i]);
                        }
                        if int_n == 1 || m == 0.0 {
                            m = 1.0;
                        }
                        let mut s = 0.0f32;
                        for j in 0..a {
                            s += pw(self.f[(b + j) * n + i] / m);
                        }
                        let root = match int_n {
                            1 => s,
                            2 => s.sqrt(),
                            3 => s.cbrt(),
                            _ => s.powf(inv),
                        };
                        if want.gradient {
                            let mut gs = Vec3A::ZERO;
                            if s > 0.0 {
                                for j in 0..a {
                                    let fj = self.f[(b + j) * n + i] / m;
                                    if fj > 0.0 {
                                        let d = if int_n > 0 {
                                            fj.powi(int_n as i32 - 1)
                                        } else {
                                            fj.powf(e - 1.0)
                                        };
                                        gs += self.g[(b + j) * n + i] * d;
                                    }
                                }
                                gs *= root / s;
                            }
                            self.g[b * n + i] = gs;
                        }
                        self.f[b * n + i] = m * root;
                    }
                    top = b + 1;
                }
                Op::Union | Op::Intersection | Op::Difference => {
                    let b = top - a;
                    let kind = ins.op;
                    for i in 0..n {
                        let mut best = self.f[b * n + i];
                        let mut win = 0usize;
                        for j in 1..a {
                            let fj = self.f[(b + j) * n + i];
                            let better = match kind {
                                Op::Union => fj > best,
                                Op::Intersection => fj < best,
                                _ => 1.0 - fj < best,
                            };
                            if better {
                                best = if matches!(kind, Op::Difference) {
                                    1.0 - fj
                                } else {
                                    fj
                                };
                                win = j;
                            }
                        }
                        self.f[b * n + i] = best;
                        if win != 0 {
                            let src = (b + win) * n + i;
                            if want.gradient {
                                let g = self.g[src];
                                self.g[b * n + i] = if matches!(kind, Op::Difference) {
                                    -g
                                } else {
                                    g
                                };
                            }
                            if want.attributes && !matches!(kind, Op::Difference) {
                                self.c[b * n + i] = self.c[src];
                                self.part[b * n + i] = self.part[src];
                            }
                        }
                    }
                    top = b + 1;
                }
                Op::Control { start, count } => {
                    let b = top - a;
                    // The winning group per point, group by group over the batch (the same
                    // sums and comparisons in the same order as point by point).
                    let groups: Vec<&[u32]> = program.group_records(start, count).collect();
                    let (best_f, best_at) = (&mut self.cbest, &mut self.cwin);
                    best_f.clear();
                    best_f.resize(n, f32::NEG_INFINITY);
                    best_at.clear();
                    best_at.resize(n, u32::MAX);
                    let mut sum = vec![0.0f32; n];
                    for (g, members) in groups.iter().enumerate() {
                        for (k, &m) in members.iter().enumerate() {
                            let src = &self.f[(b + m as usize) * n..(b + m as usize + 1) * n];
                            if k == 0 {
                                sum.copy_from_slice(src);
                            } else {
                                for (s, &v) in sum.iter_mut().zip(src) {
                                    *s += v;
                                }
                            }
                        }
                        for i in 0..n {
                            if sum[i] > best_f[i] {
                                best_f[i] = sum[i];
                                best_at[i] = g as u32;
                            }
                        }
                    }
                    for i in 0..n {
                        let best = self.cbest[i];
                        let best_g: &[u32] = match self.cwin[i] {
                            u32::MAX => &[],
                            g => groups[g as usize],
                        };
                        if want.gradient {
                            let mut g = Vec3A::ZERO;
                            for &m in best_g {
                                g += self.g[(b + m as usize) * n + i];
                            }
                            self.g[b * n + i] = g;
                        }
                        if want.attributes {
                            let (mut w, mut wc) = (0.0f32, Vec3A::ZERO);
                            let mut bf = f32::NEG_INFINITY;
                            let mut bp = self.part[(b + best_g[0] as usize) * n + i];
                            for &m in best_g {
                                let idx = (b + m as usize) * n + i;
                                let fm = self.f[idx];
                                if fm > 0.0 {
                                    w += fm;
                                    wc += self.c[idx] * fm;
                                }
                                if fm > bf {
                                    bf = fm;
                                    bp = self.part[idx];
                                }
                            }
                            self.c[b * n + i] = if w > 0.0 {
                                wc / w
                            } else {
                                self.c[(b + best_g[0] as usize) * n + i]
                            };
                            self.part[b * n + i] = bp;
                        }
                        self.f[b * n + i] = best;
                    }
                    top = b + 1;
                }
            }
            if let Some(r) = record.as_deref_mut() {
                r.push(self.f[(top - 1) * n]);
            }
            if tape {
                self.tape.extend_from_slice(&self.f[(top - 1) * n..top * n]);
            }
        }
        debug_assert_eq!(top, 1);
    }

    /// Σ of the children's fields (and gradients) into level `b`, in child order.
    fn accumulate(&mut self, b: usize, a: usize, gradient: bool) {
        let n = self.n;
        let (head, tail) = self.f.split_at_mut((b + 1) * n);
        let acc = &mut head[b * n..];
        for j in 1..a {
            let src = &tail[(j - 1) * n..j * n];
            for (d, &v) in acc.iter_mut().zip(src) {
                *d += v;
            }
        }
        if gradient {
            let (head, tail) = self.g.split_at_mut((b + 1) * n);
            let acc = &mut head[b * n..];
            for j in 1..a {
                let src = &tail[(j - 1) * n..j * n];
                for i in 0..n {
                    acc[i] += src[i];
                }
            }
        }
    }

    /// Weighted colour and largest-child part of levels b..b+a into level b. With `scaled`
    /// the weights are taken of f_j/m, m the largest child field at the point: the same
    /// normalised weights, but ⊕n's f_jⁿ alone underflows for small fields.
    fn blend_attributes(&mut self, b: usize, a: usize, scaled: bool, weight: impl Fn(f32) -> f32) {
        let n = self.n;
        let (w, wc, m) = (&mut self.w[..n], &mut self.wc[..n], &mut self.m[..n]);
        w.fill(0.0);
        wc.fill(Vec3A::ZERO);
        if scaled {
            m.fill(0.0);
            for j in 0..a {
                let o = (b + j) * n;
                for (mi, &f) in m.iter_mut().zip(&self.f[o..o + n]) {
                    *mi = mi.max(f);
                }
            }
            for v in m.iter_mut() {
                if *v == 0.0 {
                    *v = 1.0;
                }
            }
        }
        for j in 0..a {
            let o = (b + j) * n;
            for i in 0..n {
                let wt = if scaled {
                    weight(self.f[o + i] / m[i])
                } else {
                    weight(self.f[o + i])
                };
                w[i] += wt;
                wc[i] += self.c[o + i] * wt;
            }
        }
        for i in 0..n {
            let mut best = self.f[b * n + i];
            let mut part = self.part[b * n + i];
            for j in 1..a {
                let fj = self.f[(b + j) * n + i];
                if fj > best {
                    best = fj;
                    part = self.part[(b + j) * n + i];
                }
            }
            self.part[b * n + i] = part;
            if w[i] > 0.0 {
                self.c[b * n + i] = wc[i] / w[i];
            }
        }
    }
}

/// The colours of gradient-interpolated texture node `gt` at world points `world`: each point,
/// taken to the node's frame, follows the gradient of the node's subtree there to the support
/// level, then is parameterised by the support (see [`super::texture`]).
///
/// Only the points where `live` (if given) is true are traced and coloured; the others get
/// `fill`. The trace's program is pruned to the box of all the points either way.
fn gradient_colors(
    inner: &mut Evaluator,
    model: &Model,
    gt: &GradientTexture,
    world: &[Vec3A],
    live: Option<&[bool]>,
    fill: Vec3A,
) -> Vec<Vec3A> {
    let n = world.len();
    let mut q: Vec<Vec3A> = world
        .iter()
        .map(|&p| {
            gt.to_local
                .transform_point3a(model.space_point(gt.space, p))
        })
        .collect();
    let sub = &*gt.model;
    if gt.max_step > 0.0 && q.iter().all(|p| p.is_finite()) {
        let (lo, hi) = q
            .iter()
            .fold((q[0], q[0]), |(lo, hi), &p| (lo.min(p), hi.max(p)));
        // The trace moves no point further than this: the pruned program is exact on it.
        let reach = gt.max_step * TRACE_STEPS as f32 * (1.0 + 1e-3) + 1e-6;
        let prog = sub.program().prune(sub, &Aabb::new(lo, hi).dilate(reach));
        let want = Want {
            gradient: true,
            attributes: false,
        };
        let mut out = Batch::default();
        // Only the points still moving are evaluated (a point's values do not depend on the
        // other points of its batch, so this changes no result).
        let mut active: Vec<usize> = (0..n).filter(|&i| live.is_none_or(|l| l[i])).collect();
        let mut prev_f = vec![f32::NEG_INFINITY; n];
        let mut prev_q = q.clone();
        let mut qa: Vec<Vec3A> = Vec::with_capacity(n);
        for _ in 0..TRACE_STEPS {
            if active.is_empty() {
                break;
            }
            qa.clear();
            qa.extend(active.iter().map(|&i| q[i]));
            inner.eval_batch(sub, &prog, &qa, want, &mut out);
            let mut still = 0;
            for k in 0..active.len() {
                let i = active[k];
                let f = out.field[k];
                let g = out.gradient[k];
                let gl = g.length();
                if f < prev_f[i] {
                    // The last step went past the top: keep the point before it.
                    q[i] = prev_q[i];
                    continue;
                }
                if f <= 0.0 || f >= SUPPORT_LEVEL || !gl.is_finite() || gl <= 0.0 {
                    continue;
                }
                prev_f[i] = f;
                prev_q[i] = q[i];
                let t = ((SUPPORT_LEVEL - f) / gl).min(gt.max_step);
                q[i] += g * (t / gl);
                active[still] = i;
                still += 1;
            }
            active.truncate(still);
        }
    }
    let m = &model.mapped[gt.mapped as usize];
    // The parameterisation per live point, then the colours in one batch.
    let at: Vec<usize> = (0..n).filter(|&i| live.is_none_or(|l| l[i])).collect();
    let mut uv: Vec<Vec2> = at.iter().map(|&i| gt.support.uv(q[i])).collect();
    let mut cols = vec![Vec3A::ZERO; at.len()];
    m.colors(&mut uv, &mut cols);
    let mut out = vec![fill; n];
    for (&i, &c) in at.iter().zip(&cols) {
        out[i] = c;
    }
    out
}

fn grow<T: Copy>(v: &mut Vec<T>, n: usize, fill: T) {
    if v.len() < n {
        v.resize(n, fill);
    }
}

impl Model {
    /// The field at `p` (allocates scratch; use an [`Evaluator`] in loops).
    pub fn field(&self, p: Vec3A) -> f32 {
        Evaluator::new()
            .eval_point(self, self.program(), p, Want::FIELD)
            .field
    }

    /// Field, gradient, colour and part at `p`.
    pub fn sample(&self, p: Vec3A) -> Sample {
        Evaluator::new().eval_point(self, self.program(), p, Want::ALL)
    }
}

/// The field of a point or segment primitive at the points of one slot given as coordinate
/// arrays (`soa` = x‥, y‥, z‥), written to `f`: the same operations in the same order as
/// `strength · falloff(|offset(to_local(p))|²/R²)` (glam's affine map is
/// `((m₀x + m₁y) + m₂z) + t`, its dot product `(x² + y²) + z²`), so the values are those of
/// the point-by-point loop bit for bit, but each line is a loop over plain `f32` arrays that
/// the compiler vectorises, with no branch per point. `false` (nothing written) for the
/// other shapes.
#[inline(never)]
fn field_soa(pr: &super::model::Prim, soa: &[f32], f: &mut [f32]) -> bool {
    use super::falloff::Falloff;
    use super::skeleton::{Shape, any_perpendicular};
    let n = f.len();
    let (xs, rest) = soa.split_at(n);
    let (ys, zs) = rest.split_at(n);
    let zs = &zs[..n];
    let identity = pr.to_local == glam::Affine3A::IDENTITY;
    let (m, t) = (pr.to_local.matrix3, pr.to_local.translation);
    let (k, s) = (pr.inv_r2, pr.strength);
    // strength · g(q), q = |v|²/R², with the branch-free forms `Falloff::value` uses.
    let wyvill = move |q: f32| s * super::falloff::wyvill(q);
    let soft = move |q: f32| s * super::falloff::soft(q);
    // One loop per (transform, fall-off): no branch inside, no bounds checks (zipped slices).
    macro_rules! run_with {
        ($map:expr, $offset:expr, $falloff:expr) => {
            for (((f, &x), &y), &z) in f.iter_mut().zip(xs).zip(ys).zip(zs) {
                let (x, y, z) = $map(x, y, z);
                let (dx, dy, dz) = $offset(x, y, z);
                *f = $falloff(((dx * dx + dy * dy) + dz * dz) * k);
            }
        };
    }
    // Plain scalars (a glam vector's lanes would be extracted in every iteration).
    let [m00, m01, m02] = m.x_axis.to_array();
    let [m10, m11, m12] = m.y_axis.to_array();
    let [m20, m21, m22] = m.z_axis.to_array();
    let [t0, t1, t2] = t.to_array();
    let affine = move |x: f32, y: f32, z: f32| {
        (
            ((m00 * x + m10 * y) + m20 * z) + t0,
            ((m01 * x + m11 * y) + m21 * z) + t1,
            ((m02 * x + m12 * y) + m22 * z) + t2,
        )
    };
    let same = |x: f32, y: f32, z: f32| (x, y, z);
    macro_rules! run {
        ($offset:expr) => {
            match (identity, pr.falloff) {
                (true, Falloff::Wyvill) => run_with!(same, $offset, wyvill),
                (true, Falloff::Soft) => run_with!(same, $offset, soft),
                (false, Falloff::Wyvill) => run_with!(affine, $offset, wyvill),
                (false, Falloff::Soft) => run_with!(affine, $offset, soft),
            }
        };
    }
    match pr.shape {
        Shape::Point { c } => {
            let [cx, cy, cz] = c.to_array();
            run!(|x: f32, y: f32, z: f32| (x - cx, y - cy, z - cz))
        }
        Shape::Segment { a, ab, inv_len2 } => {
            let [ax, ay, az] = a.to_array();
            let [bx, by, bz] = ab.to_array();
            run!(|x: f32, y: f32, z: f32| {
                let (wx, wy, wz) = (x - ax, y - ay, z - az);
                let t = ((wx * bx + wy * by) + wz * bz) * inv_len2;
                let t = t.clamp(0.0, 1.0);
                (x - (ax + bx * t), y - (ay + by * t), z - (az + bz * t))
            })
        }
        Shape::RoundCone {
            a,
            axis,
            h,
            r1,
            r2,
            sb,
            sa,
            rmax,
        } => {
            let [ax, ay, az] = a.to_array();
            let [nx, ny, nz] = axis.to_array();
            let [px, py, pz] = any_perpendicular(axis).to_array();
            let (sah, degenerate) = (sa * h, h == 0.0);
            run!(|x: f32, y: f32, z: f32| {
                // `Shape::offset`'s three cases, each computed, then selected.
                let (wx, wy, wz) = (x - ax, y - ay, z - az);
                let t = (wx * nx + wy * ny) + wz * nz;
                let (rx, ry, rz) = (wx - nx * t, wy - ny * t, wz - nz * t);
                let d = (rx * nx + ry * ny) + rz * nz;
                let (rx, ry, rz) = (rx - nx * d, ry - ny * d, rz - nz * d);
                let r = ((rx * rx + ry * ry) + rz * rz).sqrt();
                let k = -sb * r + sa * t;
                // Near the start sphere.
                let l1 = ((wx * wx + wy * wy) + wz * wz).sqrt();
                let (sd1, d1) = (l1 - r1, safe_dir3(wx, wy, wz, l1));
                // Near the end sphere.
                let (bx, by, bz) = (wx - nx * h, wy - ny * h, wz - nz * h);
                let l2 = ((bx * bx + by * by) + bz * bz).sqrt();
                let (sd2, d2) = (l2 - r2, safe_dir3(bx, by, bz, l2));
                // On the lateral side.
                let rd = if r > 0.0 {
                    (rx / r, ry / r, rz / r)
                } else {
                    (px, py, pz)
                };
                let sd3 = sa * r + sb * t - r1;
                let d3 = (
                    rd.0 * sa + nx * sb,
                    rd.1 * sa + ny * sb,
                    rd.2 * sa + nz * sb,
                );
                let start = degenerate || k < 0.0;
                let end = k > sah;
                let sd = if start {
                    sd1
                } else if end {
                    sd2
                } else {
                    sd3
                };
                let dir = if start {
                    d1
                } else if end {
                    d2
                } else {
                    d3
                };
                let m = (sd + rmax).max(0.0);
                (dir.0 * m, dir.1 * m, dir.2 * m)
            })
        }
        Shape::Cone {
            base,
            axis,
            h,
            b,
            slant,
        } => {
            let [cx, cy, cz] = base.to_array();
            let [nx, ny, nz] = axis.to_array();
            let (ex, ey) = (-b / slant, h / slant);
            run!(|x: f32, y: f32, z: f32| {
                let (wx, wy, wz) = (x - cx, y - cy, z - cz);
                let t = (wx * nx + wy * ny) + wz * nz;
                let (rx, ry, rz) = (wx - nx * t, wy - ny * t, wz - nz * t);
                let r = ((rx * rx + ry * ry) + rz * rz).sqrt();
                let inside = t >= 0.0 && t <= h && r * h <= b * (h - t);
                // Closest point of the meridian triangle: base or slant edge.
                let base_r = r.clamp(0.0, b);
                let s = ((r - b) * ex + t * ey).clamp(0.0, slant);
                let (sx, sy) = (b + ex * s, ey * s);
                let d_base = (r - base_r) * (r - base_r) + (t - 0.0) * (t - 0.0);
                let d_slant = (r - sx) * (r - sx) + (t - sy) * (t - sy);
                let on_base = d_base <= d_slant;
                let (qr, qy) = if on_base { (base_r, 0.0) } else { (sx, sy) };
                let rd = if r > 0.0 {
                    (rx / r, ry / r, rz / r)
                } else {
                    (0.0, 0.0, 0.0)
                };
                let (u, v) = (r - qr, t - qy);
                let o = (rd.0 * u + nx * v, rd.1 * u + ny * v, rd.2 * u + nz * v);
                if inside { (0.0, 0.0, 0.0) } else { o }
            })
        }
        Shape::Circle { c, n, rho } => {
            let [cx, cy, cz] = c.to_array();
            let [nx, ny, nz] = n.to_array();
            let [px, py, pz] = any_perpendicular(n).to_array();
            run!(|x: f32, y: f32, z: f32| {
                let (vx, vy, vz) = (x - cx, y - cy, z - cz);
                let hgt = (vx * nx + vy * ny) + vz * nz;
                let (qx, qy, qz) = (vx - nx * hgt, vy - ny * hgt, vz - nz * hgt);
                let e = (qx * nx + qy * ny) + qz * nz;
                let (qx, qy, qz) = (qx - nx * e, qy - ny * e, qz - nz * e);
                let l = ((qx * qx + qy * qy) + qz * qz).sqrt();
                let f = rho / l;
                let ring = (vx - qx * f, vy - qy * f, vz - qz * f);
                // On the axis: along it with the full distance √(ρ² + h²).
                let d = (rho * rho + hgt * hgt).sqrt();
                let along = d * hgt.signum();
                let axial = if hgt != 0.0 {
                    (nx * along, ny * along, nz * along)
                } else {
                    (px * d, py * d, pz * d)
                };
                if l > 1e-20 { ring } else { axial }
            })
        }
        Shape::Disc { c, n, rho } => {
            let [cx, cy, cz] = c.to_array();
            let [nx, ny, nz] = n.to_array();
            run!(|x: f32, y: f32, z: f32| {
                let (vx, vy, vz) = (x - cx, y - cy, z - cz);
                let hgt = (vx * nx + vy * ny) + vz * nz;
                let (qx, qy, qz) = (vx - nx * hgt, vy - ny * hgt, vz - nz * hgt);
                let l = ((qx * qx + qy * qy) + qz * qz).sqrt();
                let f = rho / l;
                let rim = (vx - qx * f, vy - qy * f, vz - qz * f);
                if l <= rho {
                    (nx * hgt, ny * hgt, nz * hgt)
                } else {
                    rim
                }
            })
        }
    }
    true
}

/// `v / l` as three coordinates, +x where `l` is 0 (as `Shape::offset`'s `safe_dir`).
#[inline(always)]
fn safe_dir3(x: f32, y: f32, z: f32, l: f32) -> (f32, f32, f32) {
    if l > 0.0 {
        (x / l, y / l, z / l)
    } else {
        (1.0, 0.0, 0.0)
    }
}
