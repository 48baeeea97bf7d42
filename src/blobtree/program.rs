//! Programs: a BlobTree compiled to a post-order instruction list for a stack machine, and
//! the per-box pruning that the sampler hands down its octree.
//!
//! A [`Program`] refers to a [`Model`] (primitives and warp spaces). Evaluating it pushes one
//! value per primitive or constant and lets each operator pop its children: the same
//! instruction list serves point, batch and interval evaluation. [`Program::prune`] returns the
//! program of a sub-box: the nodes that can be non-zero there, with operators that bounds prove
//! dominated or constant removed. Pruning never changes a field value at a point of the box;
//! attributes can differ only where the field is identically zero.

use super::interval::{Aabb, Interval};
use super::model::Model;

/// What an instruction does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Op {
    /// Push primitive `prim`'s field, its point taken from space slot `slot`.
    Prim {
        /// Index into the model's primitives.
        prim: u32,
        /// Slot of the program's space list (0 = world).
        slot: u16,
    },
    /// Push a constant (a subtree that bounds prove constant on the box).
    Const {
        /// The field value.
        value: f32,
        /// The primitive whose colour and part the constant carries.
        attr_prim: u32,
    },
    /// Σ of the children.
    Sum,
    /// (Σ max(f_i, 0)^n)^(1/n); `int_n` > 0 when n is an integer (powers by multiplication).
    Ricci {
        /// The exponent.
        n: f32,
        /// n as an integer, or 0.
        int_n: u32,
    },
    /// max of the children.
    Union,
    /// min of the children.
    Intersection,
    /// min(f₀, 1 − f₁, …, 1 − f_k).
    Difference,
    /// max over groups of Σ members; groups are `groups[start..start+len]` of the program's
    /// group table, each a (member count, members…) record with members ascending.
    Control {
        /// First word of the group records.
        start: u32,
        /// Number of groups.
        count: u32,
    },
}

/// One instruction: an operation, how many stack entries it pops, and its node's bounds data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Instr {
    /// The operation.
    pub op: Op,
    /// Number of children (0 for primitives and constants).
    pub arity: u32,
    /// World support box: the node's field is 0 outside it.
    pub support: Aabb,
    /// Global Lipschitz constant of the node's field (may be infinite).
    pub lipschitz: f32,
}

/// A space used by a program: model space `space`, computed from the program's slot `parent`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpaceRef {
    /// Index into the model's spaces.
    pub space: u32,
    /// The program slot of the parent space (0 = world).
    pub parent: u16,
}

/// A compiled (or pruned) instruction list. See the module doc.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Program {
    pub(crate) instrs: Vec<Instr>,
    /// Slots 1.. (slot 0 is world space), parents before children.
    pub(crate) spaces: Vec<SpaceRef>,
    pub(crate) groups: Vec<u32>,
    pub(crate) max_stack: usize,
}

impl Program {
    /// The instructions in evaluation order.
    pub fn instrs(&self) -> &[Instr] {
        &self.instrs
    }

    /// Number of instructions.
    pub fn len(&self) -> usize {
        self.instrs.len()
    }

    /// True for a program with no instruction (never produced by compile or prune).
    pub fn is_empty(&self) -> bool {
        self.instrs.is_empty()
    }

    /// Number of primitive instructions.
    pub fn primitive_count(&self) -> usize {
        self.instrs
            .iter()
            .filter(|i| matches!(i.op, Op::Prim { .. }))
            .count()
    }

    /// The root's support box.
    pub fn support(&self) -> Aabb {
        self.instrs.last().map_or(Aabb::EMPTY, |i| i.support)
    }

    /// Number of space slots, world included.
    pub fn slot_count(&self) -> usize {
        self.spaces.len() + 1
    }

    /// The deepest the value stack gets.
    pub fn max_stack(&self) -> usize {
        self.max_stack
    }

    /// If the program is a single constant, its value.
    pub fn as_constant(&self) -> Option<f32> {
        match self.instrs.as_slice() {
            [
                Instr {
                    op: Op::Const { value, .. },
                    ..
                },
            ] => Some(*value),
            _ => None,
        }
    }

    pub(crate) fn group_records(&self, start: u32, count: u32) -> GroupIter<'_> {
        GroupIter {
            words: &self.groups[start as usize..],
            left: count,
        }
    }

    /// Recomputes the stack depth and the space slots from the instructions; `prim_space`
    /// gives each primitive's model space and `space_parent` each space's parent (0 = world).
    pub(crate) fn finish(&mut self, model: &Model) {
        let mut depth = 0usize;
        let mut max = 0usize;
        for i in &self.instrs {
            depth = depth + 1 - i.arity as usize;
            max = max.max(depth);
        }
        self.max_stack = max;
        // Spaces: every space a primitive uses, with its ancestors, in model (pre-)order.
        // Kept sorted: a binary search per step, not a scan (many spaces in one program).
        let mut used: Vec<u32> = Vec::new();
        for i in &self.instrs {
            if let Op::Prim { prim, .. } = i.op {
                let mut s = model.prims[prim as usize].space;
                while s != 0 {
                    match used.binary_search(&s) {
                        Ok(_) => break,
                        Err(at) => used.insert(at, s),
                    }
                    s = model.spaces[s as usize].parent;
                }
            }
        }
        let slot_of = |s: u32, used: &[u32]| -> u16 {
            if s == 0 {
                0
            } else {
                (used.binary_search(&s).expect("space listed") + 1) as u16
            }
        };
        self.spaces = used
            .iter()
            .map(|&s| SpaceRef {
                space: s,
                parent: slot_of(model.spaces[s as usize].parent, &used),
            })
            .collect();
        for i in &mut self.instrs {
            if let Op::Prim { prim, slot } = &mut i.op {
                *slot = slot_of(model.prims[*prim as usize].space, &used);
            }
        }
    }

    /// The program of the box `b`: see the module doc. `b` is usually a sampler cell dilated
    /// by the narrow band.
    pub fn prune(&self, model: &Model, b: &Aabb) -> Program {
        let bounds = model.bounds(self, b);
        self.prune_with(model, &bounds)
    }

    /// [`Program::prune`] with the per-instruction intervals already computed on the box.
    pub fn prune_with(&self, model: &Model, bounds: &[Interval]) -> Program {
        // Room for every instruction up front: a pruned program is built once per sampler
        // cell, and growing its vectors push by push was a large part of its cost.
        let mut out = Program {
            instrs: Vec::with_capacity(self.instrs.len()),
            ..Program::default()
        };
        // One entry per value on the stack: where its instructions start in `out.instrs`.
        struct Frag {
            start: usize,
            iv: Interval,
            konst: bool,
        }
        let mut stack: Vec<Frag> = Vec::with_capacity(self.max_stack.max(1));
        let mut keep: Vec<bool> = Vec::new();
        for (idx, ins) in self.instrs.iter().enumerate() {
            let iv = bounds[idx];
            let a = ins.arity as usize;
            let base = stack.len() - a;
            let start = if a == 0 {
                out.instrs.len()
            } else {
                stack[base].start
            };
            // A node constant on the box becomes a constant.
            let as_const = |out: &mut Program, stack: &mut Vec<Frag>| {
                out.instrs.truncate(start);
                stack.truncate(base);
                out.instrs.push(Instr {
                    op: Op::Const {
                        value: iv.lo,
                        attr_prim: model.first_prim_of(self, idx),
                    },
                    arity: 0,
                    support: ins.support,
                    lipschitz: 0.0,
                });
                stack.push(Frag {
                    start,
                    iv,
                    konst: true,
                });
            };
            if iv.is_point() && !matches!(ins.op, Op::Const { .. }) {
                as_const(&mut out, &mut stack);
                continue;
            }
            if a == 0 {
                out.instrs.push(*ins);
                stack.push(Frag {
                    start,
                    iv,
                    konst: matches!(ins.op, Op::Const { .. }),
                });
                continue;
            }
            let kids = &stack[base..];
            keep.clear();
            keep.resize(a, true);
            let mut groups_out: Vec<Vec<u32>> = Vec::new();
            match ins.op {
                Op::Sum | Op::Ricci { .. } => {
                    let ricci = matches!(ins.op, Op::Ricci { .. });
                    for (k, f) in kids.iter().enumerate() {
                        let zero = if ricci {
                            f.iv.hi <= 0.0
                        } else {
                            f.iv == Interval::ZERO
                        };
                        if zero {
                            keep[k] = false;
                        }
                    }
                }
                Op::Union => {
                    // The best lower end among the other children: the largest of all, or the
                    // second largest for the child holding the largest (O(a), not O(a²)).
                    let others = TopTwo::of(kids.iter().map(|f| f.iv.lo));
                    for k in 0..a {
                        if kids[k].iv.hi < others.without(k) {
                            keep[k] = false;
                        }
                    }
                }
                Op::Intersection => {
                    let others = TopTwo::of(kids.iter().map(|f| -f.iv.hi));
                    for k in 0..a {
                        if kids[k].iv.lo > -others.without(k) {
                            keep[k] = false;
                        }
                    }
                }
                Op::Difference => {
                    let term = |j: usize| {
                        if j == 0 {
                            kids[0].iv
                        } else {
                            Interval::new(1.0 - kids[j].iv.hi, 1.0 - kids[j].iv.lo)
                        }
                    };
                    let others = TopTwo::of((0..a).map(|j| -term(j).hi));
                    for (k, kept) in keep.iter_mut().enumerate().take(a).skip(1) {
                        if term(k).lo > -others.without(k) {
                            *kept = false;
                        }
                    }
                }
                Op::Control { start: gs, count } => {
                    let zero: Vec<bool> = kids.iter().map(|f| f.iv == Interval::ZERO).collect();
                    let mut gs_list: Vec<(Vec<u32>, Interval)> = Vec::new();
                    for members in self.group_records(gs, count) {
                        let mut m: Vec<u32> = members
                            .iter()
                            .copied()
                            .filter(|&i| !zero[i as usize])
                            .collect();
                        if m.is_empty() {
                            // The group's sum is 0 on the box, but it still takes part in the
                            // max (children can be negative): keep it with one zero member.
                            m.push(members[0]);
                        }
                        let mut lo = 0.0f32;
                        let mut hi = 0.0f32;
                        for (n, &i) in m.iter().enumerate() {
                            let v = kids[i as usize].iv;
                            if n == 0 {
                                lo = v.lo;
                                hi = v.hi;
                            } else {
                                lo += v.lo;
                                hi += v.hi;
                            }
                        }
                        gs_list.push((m, Interval::new(lo, hi)));
                    }
                    let n = gs_list.len();
                    let others = TopTwo::of(gs_list.iter().map(|g| g.1.lo));
                    let alive: Vec<bool> = (0..n)
                        .map(|k| {
                            // Dead only if provably below another group (NaN keeps it).
                            gs_list[k].1.hi.partial_cmp(&others.without(k))
                                != Some(std::cmp::Ordering::Less)
                        })
                        .collect();
                    keep.iter_mut().for_each(|k| *k = false);
                    for (k, (m, _)) in gs_list.iter().enumerate() {
                        if alive[k] {
                            for &i in m {
                                keep[i as usize] = true;
                            }
                        }
                    }
                    // Renumber members over the kept children.
                    let mut new_index = vec![u32::MAX; a];
                    let mut next = 0;
                    for k in 0..a {
                        if keep[k] {
                            new_index[k] = next;
                            next += 1;
                        }
                    }
                    for (k, (m, _)) in gs_list.into_iter().enumerate() {
                        if alive[k] {
                            groups_out.push(m.iter().map(|&i| new_index[i as usize]).collect());
                        }
                    }
                }
                Op::Prim { .. } | Op::Const { .. } => unreachable!("leaves have no children"),
            }
            let kept = keep.iter().filter(|&&k| k).count();
            if kept == 0 {
                // Every child is identically zero (sums) or no group is left.
                let mut zero_iv = iv;
                zero_iv.lo = 0.0;
                zero_iv.hi = 0.0;
                out.instrs.truncate(start);
                stack.truncate(base);
                out.instrs.push(Instr {
                    op: Op::Const {
                        value: 0.0,
                        attr_prim: model.first_prim_of(self, idx),
                    },
                    arity: 0,
                    support: ins.support,
                    lipschitz: 0.0,
                });
                stack.push(Frag {
                    start,
                    iv: zero_iv,
                    konst: true,
                });
                continue;
            }
            // Compact the kept children's fragments in place.
            if kept < a {
                let mut write = start;
                let mut new_frags = Vec::with_capacity(kept);
                for k in 0..a {
                    let fs = stack[base + k].start;
                    let fe = if k + 1 < a {
                        stack[base + k + 1].start
                    } else {
                        out.instrs.len()
                    };
                    if keep[k] {
                        out.instrs.copy_within(fs..fe, write);
                        new_frags.push(Frag {
                            start: write,
                            iv: stack[base + k].iv,
                            konst: stack[base + k].konst,
                        });
                        write += fe - fs;
                    }
                }
                out.instrs.truncate(write);
                stack.truncate(base);
                stack.extend(new_frags);
            }
            // Single-child collapse: exact for Σ, ∪, ∩ and a difference with no subtrahend.
            let collapse = kept == 1
                && matches!(
                    ins.op,
                    Op::Sum | Op::Union | Op::Intersection | Op::Difference
                );
            let op = match ins.op {
                Op::Control { .. } => {
                    if groups_out.len() == 1 {
                        // One group left: its sum, members ascending as the evaluator adds them.
                        if kept == 1 { None } else { Some(Op::Sum) }
                    } else {
                        let start_w = out.groups.len() as u32;
                        for g in &groups_out {
                            out.groups.push(g.len() as u32);
                            out.groups.extend_from_slice(g);
                        }
                        Some(Op::Control {
                            start: start_w,
                            count: groups_out.len() as u32,
                        })
                    }
                }
                op if collapse => {
                    let _ = op;
                    None
                }
                op => Some(op),
            };
            let base_start = stack[base].start;
            stack.truncate(base);
            if let Some(op) = op {
                out.instrs.push(Instr {
                    op,
                    arity: kept as u32,
                    support: ins.support,
                    lipschitz: ins.lipschitz,
                });
            }
            stack.push(Frag {
                start: base_start,
                iv,
                konst: false,
            });
        }
        debug_assert_eq!(stack.len(), 1);
        // Pruned programs are kept per leaf while a cell is sampled: no room left unused.
        if out.instrs.len() < out.instrs.capacity() / 2 {
            out.instrs.shrink_to_fit();
        }
        out.finish(model);
        out
    }
}

/// The largest and second largest of a list of values, to get the maximum over all but one
/// entry in O(1): pruning a node with `a` children costs O(a), not O(a²).
struct TopTwo {
    first: f32,
    at: usize,
    second: f32,
}

impl TopTwo {
    fn of(values: impl Iterator<Item = f32>) -> TopTwo {
        let mut t = TopTwo {
            first: f32::NEG_INFINITY,
            at: usize::MAX,
            second: f32::NEG_INFINITY,
        };
        for (k, v) in values.enumerate() {
            // NaN is skipped, as `f32::max` skips it.
            if v > t.first {
                t.second = t.first;
                t.first = v;
                t.at = k;
            } else if v > t.second {
                t.second = v;
            }
        }
        t
    }

    /// The maximum over every entry but `k` (−∞ if there is no other).
    fn without(&self, k: usize) -> f32 {
        if k == self.at {
            self.second
        } else {
            self.first
        }
    }
}

/// Iterates over the groups of a [`Op::Control`] as member slices.
pub(crate) struct GroupIter<'a> {
    words: &'a [u32],
    left: u32,
}

impl<'a> Iterator for GroupIter<'a> {
    type Item = &'a [u32];
    fn next(&mut self) -> Option<&'a [u32]> {
        if self.left == 0 {
            return None;
        }
        self.left -= 1;
        let n = self.words[0] as usize;
        let g = &self.words[1..1 + n];
        self.words = &self.words[1 + n..];
        Some(g)
    }
}
