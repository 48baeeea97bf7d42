//! The compiled model: primitives with their inverse transforms, warp spaces, and the full
//! program, built once from a [`Node`] tree.
//!
//! Affine transforms are folded into the primitives below them (each primitive stores the
//! map from its space to its own frame); each warp opens a new *space* whose points are
//! computed once per query from its parent space. So evaluation never walks the tree: it runs
//! the program's instruction list (see [`super::program`]).

use glam::{Affine3A, DAffine3, DMat3, DVec3, Mat3A, Vec3A};

use super::falloff::Falloff;
use super::interval::{Aabb, rounding_margin};
use super::node::{Node, Skeleton};
use super::program::{Instr, Op, Program};
use super::skeleton::Shape;
use super::texture::{Mapped, SupportShape, TexRef};
use super::warp::Warp;

/// The largest tree [`Model::compile`] accepts.
pub const MAX_NODES: usize = 4_000_000;

/// Why a tree could not be compiled.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CompileError {
    /// More than [`MAX_NODES`] nodes.
    #[error("the model has {0} nodes, more than the limit of {MAX_NODES}")]
    TooLarge(usize),
    /// A structural rule is broken (an operator without children).
    #[error("{0}")]
    Invalid(#[from] super::node::Invalid),
    /// More than 65535 warps in one model.
    #[error("the model has more than 65535 warps")]
    TooManyWarps,
}

/// A compiled primitive.
#[derive(Clone, Debug, PartialEq)]
pub struct Prim {
    /// The space its points come from (0 = world).
    pub space: u32,
    /// Space coordinates → the primitive's frame.
    pub to_local: Affine3A,
    /// The transpose of `to_local`'s linear part (pulls local gradients back).
    pub grad_back: Mat3A,
    /// The skeleton in the local frame.
    pub shape: Shape,
    /// Radius of influence R.
    pub r: f32,
    /// 1/R².
    pub inv_r2: f32,
    /// Field multiplier.
    pub strength: f32,
    /// Fall-off filter.
    pub falloff: Falloff,
    /// Linear RGB colour.
    pub color: Vec3A,
    /// Part id.
    pub part: i32,
    /// The texture that colours it (the innermost texture node above it), if any; `color`
    /// then holds the texture's mean colour.
    pub texture: Option<TexRef>,
    /// ‖∂(local point)/∂(world point)‖₂ bound over the support (affine and warp chain).
    pub chain_norm: f32,
    /// ‖∂(local point)/∂(space point)‖₂: the norm of `to_local`'s linear part.
    pub local_norm: f32,
    /// Local-frame rounding scale (for interval margins).
    pub scale: f32,
}

/// A warp space: points are `warp⁻¹(pre(parent point))`.
#[derive(Clone, Debug, PartialEq)]
pub struct Space {
    /// Parent space (0 = world; world's own parent is 0).
    pub parent: u32,
    /// Parent coordinates → the warp's input frame.
    pub pre: Affine3A,
    /// The warp.
    pub warp: Warp,
    /// The union of the supports of the primitives inside, in this space's coordinates.
    pub inner_support: Aabb,
    /// ‖pre‖₂: the norm of `pre`'s linear part.
    pub pre_norm: f32,
    /// sup ‖J_{D⁻¹}‖ over `inner_support` (the fallback when a query region has no local bound).
    pub global_jacobian: f32,
}

/// A compiled BlobTree: immutable, shareable between threads. (It remembers the results of
/// searches that depend only on it, such as the surface box at a tolerance, so that
/// repeating one costs nothing; the results are the same either way.)
#[derive(Clone, Debug)]
pub struct Model {
    pub(crate) prims: Vec<Prim>,
    pub(crate) spaces: Vec<Space>,
    program: Program,
    node_count: usize,
    /// The texture of every texture node, by id (`TexRef::Field(id)` / `TexRef::Gradient(id)`
    /// index it through `gradient` for the latter).
    pub(crate) mapped: Vec<Mapped>,
    /// The gradient-interpolated texture nodes.
    pub(crate) gradient: Vec<GradientTexture>,
    /// Surface boxes already searched, by tolerance.
    boxes: BoxMemo,
}

/// Results of a search on a model, each with the range of tolerances that make the same
/// search (a handful per build: a short list). Searches are computed outside the lock: two
/// threads asking at once both compute and get the same box.
#[derive(Default)]
struct BoxMemo(std::sync::Mutex<Vec<MemoBox>>);

/// One remembered search: every tolerance in `[below, above)` gives `found`.
#[derive(Clone, Copy)]
struct MemoBox {
    below: f32,
    above: f32,
    found: Option<Aabb>,
}

impl BoxMemo {
    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<MemoBox>> {
        // A panic while holding the lock cannot leave the list half-written (push is the
        // only write): the poisoned list is as good as the sound one.
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl Clone for BoxMemo {
    fn clone(&self) -> BoxMemo {
        BoxMemo(std::sync::Mutex::new(self.lock().clone()))
    }
}

impl std::fmt::Debug for BoxMemo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "BoxMemo({} boxes)", self.lock().len())
    }
}

/// A compiled gradient-interpolated texture node.
#[derive(Clone, Debug)]
pub(crate) struct GradientTexture {
    /// Index into `Model::mapped`.
    pub mapped: u32,
    /// The parameterised support in the node's frame.
    pub support: SupportShape,
    /// The node's space and the map from it to the node's frame.
    pub space: u32,
    pub to_local: Affine3A,
    /// The node's subtree compiled on its own, in the node's frame: the trace follows its
    /// gradient there, so the warps and transforms above the node carry the pattern with the
    /// shape.
    pub model: Box<Model>,
    /// The longest trace step (node-frame units).
    pub max_step: f32,
}

struct Ctx {
    space: u32,
    /// Current space → current frame (f64 while composing).
    to_local: DAffine3,
    /// The innermost texture node above.
    texture: Option<TexRef>,
}

struct Builder {
    prims: Vec<Prim>,
    spaces: Vec<Space>,
    /// Each space's map back to world for support boxes: (pre⁻¹ in f64, as f32 affine).
    space_up: Vec<Affine3A>,
    instrs: Vec<Instr>,
    groups: Vec<u32>,
    mapped: Vec<Mapped>,
    gradient: Vec<GradientTexture>,
}

impl Model {
    /// Compiles a tree. Fails only for trees over [`MAX_NODES`] nodes, operators without
    /// children, or more than 65535 warps; everything else is guaranteed by the node types.
    pub fn compile(root: &Node) -> Result<Model, CompileError> {
        let n = root.count();
        if n > MAX_NODES {
            return Err(CompileError::TooLarge(n));
        }
        root.check_structure()?;
        let mut b = Builder {
            prims: Vec::new(),
            spaces: vec![Space {
                parent: 0,
                pre: Affine3A::IDENTITY,
                warp: Warp::Twist { k: 0.0 },
                inner_support: Aabb::EVERYTHING,
                pre_norm: 1.0,
                global_jacobian: 1.0,
            }],
            space_up: vec![Affine3A::IDENTITY],
            instrs: Vec::new(),
            groups: Vec::new(),
            mapped: Vec::new(),
            gradient: Vec::new(),
        };
        b.node(
            root,
            &Ctx {
                space: 0,
                to_local: DAffine3::IDENTITY,
                texture: None,
            },
        )?;
        if b.spaces.len() > u16::MAX as usize {
            return Err(CompileError::TooManyWarps);
        }
        b.finish_lipschitz();
        let mut model = Model {
            prims: b.prims,
            spaces: b.spaces,
            program: Program::default(),
            node_count: n,
            mapped: b.mapped,
            gradient: b.gradient,
            boxes: BoxMemo::default(),
        };
        let mut program = Program {
            instrs: b.instrs,
            spaces: Vec::new(),
            groups: b.groups,
            max_stack: 0,
        };
        program.finish(&model);
        model.program = program;
        Ok(model)
    }

    /// The box `search(tol)` gives, remembered: `search` returns it with the range
    /// `[below, above)` (holding `tol`) of the tolerances for which it does exactly the same
    /// work, and depends on this model and the tolerance alone; a later call with a
    /// tolerance in a remembered range returns that box without searching.
    pub(crate) fn memo_box(
        &self,
        tol: f32,
        search: impl FnOnce() -> (Option<Aabb>, f32, f32),
    ) -> Option<Aabb> {
        let hit = |m: &MemoBox| m.below <= tol && tol < m.above;
        if let Some(m) = self.boxes.lock().iter().find(|m| hit(m)) {
            return m.found;
        }
        let (found, below, above) = search();
        debug_assert!(below <= tol && tol < above, "{below} <= {tol} < {above}");
        let mut list = self.boxes.lock();
        if !list.iter().any(hit) {
            list.push(MemoBox {
                below,
                above,
                found,
            });
        }
        found
    }

    /// How many searches [`Model::memo_box`] has remembered.
    #[cfg(test)]
    pub(crate) fn boxes_searched(&self) -> usize {
        self.boxes.lock().len()
    }

    /// The full program (the whole tree).
    pub fn program(&self) -> &Program {
        &self.program
    }

    /// Number of primitives.
    pub fn primitive_count(&self) -> usize {
        self.prims.len()
    }

    /// Number of nodes of the source tree (transforms and warps included).
    pub fn node_count(&self) -> usize {
        self.node_count
    }

    /// The compiled primitives.
    pub fn prims(&self) -> &[Prim] {
        &self.prims
    }

    /// The warp spaces (index 0 is world space).
    pub fn spaces(&self) -> &[Space] {
        &self.spaces
    }

    /// The support box of the whole model: its field is 0 outside.
    pub fn support(&self) -> Aabb {
        self.program.support()
    }

    /// The global Lipschitz constant of the whole model's field (may be infinite).
    pub fn lipschitz(&self) -> f32 {
        self.program.instrs.last().map_or(0.0, |i| i.lipschitz)
    }

    /// The point of world point `p` in space `s` (the same operations as evaluation).
    pub(crate) fn space_point(&self, s: u32, p: Vec3A) -> Vec3A {
        if s == 0 {
            return p;
        }
        let sp = &self.spaces[s as usize];
        let q = self.space_point(sp.parent, p);
        sp.warp.inverse(sp.pre.transform_point3a(q))
    }

    /// The first primitive (or constant's primitive) in the subtree of instruction `idx`.
    pub(crate) fn first_prim_of(&self, p: &Program, idx: usize) -> u32 {
        let mut need = 1i64;
        let mut j = idx as i64;
        let mut first = None;
        while j >= 0 {
            let ins = &p.instrs[j as usize];
            match ins.op {
                Op::Prim { prim, .. } => first = Some(prim),
                Op::Const { attr_prim, .. } => first = Some(attr_prim),
                _ => {}
            }
            need += ins.arity as i64 - 1;
            if need == 0 {
                break;
            }
            j -= 1;
        }
        first.unwrap_or(0)
    }
}

impl Builder {
    fn node(&mut self, n: &Node, ctx: &Ctx) -> Result<(), CompileError> {
        match n {
            Node::Primitive {
                skeleton,
                radius,
                strength,
                falloff,
                color,
                part,
            } => self.primitive(
                skeleton,
                radius.get(),
                strength.get(),
                *falloff,
                color.get(),
                *part,
                ctx,
            ),
            Node::Union { children } => self.nary(Op::Union, children, ctx),
            Node::Intersection { children } => self.nary(Op::Intersection, children, ctx),
            Node::Difference { children } => self.nary(Op::Difference, children, ctx),
            Node::Blend { children } => self.nary(Op::Sum, children, ctx),
            Node::SuperBlend { n, children } => {
                let nv = n.get();
                let int_n = if nv.fract() == 0.0 { nv as u32 } else { 0 };
                self.nary(
                    Op::Ricci {
                        n: nv as f32,
                        int_n,
                    },
                    children,
                    ctx,
                )
            }
            Node::Controlled(c) => {
                // Normalise: sorted, deduplicated members; children in no group form their own.
                let m = c.children().len();
                let mut covered = vec![false; m];
                let mut groups: Vec<Vec<u32>> = Vec::new();
                for g in c.groups() {
                    let mut g: Vec<u32> = g.iter().map(|&i| i as u32).collect();
                    g.sort_unstable();
                    g.dedup();
                    for &i in &g {
                        covered[i as usize] = true;
                    }
                    groups.push(g);
                }
                for (i, cov) in covered.iter().enumerate() {
                    if !cov {
                        groups.push(vec![i as u32]);
                    }
                }
                let start = self.groups.len() as u32;
                for g in &groups {
                    self.groups.push(g.len() as u32);
                    self.groups.extend_from_slice(g);
                }
                self.nary(
                    Op::Control {
                        start,
                        count: groups.len() as u32,
                    },
                    c.children(),
                    ctx,
                )
            }
            Node::Translate { offset, child } => {
                self.affine(DAffine3::from_translation(offset.dvec()), child, ctx)
            }
            Node::Scale { factors, child } => self.affine(
                DAffine3::from_scale(DVec3::from_array(factors.0)),
                child,
                ctx,
            ),
            Node::Rotate {
                degrees,
                axis,
                child,
            } => self.affine(
                DAffine3::from_axis_angle(axis.unit(), degrees.get().to_radians()),
                child,
                ctx,
            ),
            Node::Transform { matrix, child } => self.affine(matrix.affine(), child, ctx),
            Node::Twist {
                degrees_per_unit,
                child,
            } => {
                let k = degrees_per_unit.get().to_radians();
                let w = (k != 0.0).then_some(Warp::Twist { k: k as f32 });
                self.warp(w, child, ctx)
            }
            Node::Taper { x, z, child } => {
                let w = (x.get() != 0.0 || z.get() != 0.0).then_some(Warp::Taper {
                    ax: x.get() as f32,
                    az: z.get() as f32,
                });
                self.warp(w, child, ctx)
            }
            Node::Bend {
                degrees,
                distance,
                child,
            } => self.warp(Warp::bend(degrees.get(), distance.get()), child, ctx),
            Node::TextureF {
                texture,
                repeat,
                offset,
                child,
            } => {
                let id = self.mapped.len() as u32;
                self.mapped.push(Mapped::new(texture, *repeat, *offset));
                self.node(
                    child,
                    &Ctx {
                        space: ctx.space,
                        to_local: ctx.to_local,
                        texture: Some(TexRef::Field(id)),
                    },
                )
            }
            Node::TextureG {
                texture,
                support,
                repeat,
                offset,
                child,
            } => {
                let mapped = self.mapped.len() as u32;
                self.mapped.push(Mapped::new(texture, *repeat, *offset));
                let support = match support {
                    super::texture::Support::Skeleton(sk) => {
                        SupportShape::Shape(compile_skeleton(sk, 1.0).0)
                    }
                    super::texture::Support::HelicoSpiral {
                        beta,
                        rho,
                        r0,
                        from,
                        to,
                    } => SupportShape::spiral(
                        beta.get(),
                        rho.get().ln(),
                        r0.get(),
                        from.get(),
                        to.get(),
                    ),
                };
                let sub = Model::compile(child)?;
                // A quarter of the smallest radius of influence, in the node's frame.
                let mut step = f32::INFINITY;
                for p in &sub.prims {
                    let norm = if p.chain_norm.is_finite() && p.chain_norm > 0.0 {
                        p.chain_norm
                    } else {
                        p.local_norm
                    };
                    step = step.min(0.25 * p.r / norm);
                }
                let id = self.gradient.len() as u32;
                self.gradient.push(GradientTexture {
                    mapped,
                    support,
                    space: ctx.space,
                    to_local: to_f32(&ctx.to_local),
                    model: Box::new(sub),
                    max_step: if step.is_finite() { step } else { 0.0 },
                });
                self.node(
                    child,
                    &Ctx {
                        space: ctx.space,
                        to_local: ctx.to_local,
                        texture: Some(TexRef::Gradient(id)),
                    },
                )
            }
        }
    }

    fn affine(&mut self, forward: DAffine3, child: &Node, ctx: &Ctx) -> Result<(), CompileError> {
        let c = Ctx {
            space: ctx.space,
            to_local: forward.inverse() * ctx.to_local,
            texture: ctx.texture,
        };
        self.node(child, &c)
    }

    fn warp(&mut self, w: Option<Warp>, child: &Node, ctx: &Ctx) -> Result<(), CompileError> {
        let Some(warp) = w else {
            return self.node(child, ctx);
        };
        let id = self.spaces.len() as u32;
        self.spaces.push(Space {
            parent: ctx.space,
            pre: to_f32(&ctx.to_local),
            warp,
            inner_support: Aabb::EMPTY,
            pre_norm: spectral_norm(&ctx.to_local.matrix3) as f32 * (1.0 + 1e-6),
            global_jacobian: f32::INFINITY,
        });
        self.space_up.push(to_f32(&ctx.to_local.inverse()));
        self.node(
            child,
            &Ctx {
                space: id,
                to_local: DAffine3::IDENTITY,
                texture: ctx.texture,
            },
        )
    }

    fn nary(&mut self, op: Op, children: &[Node], ctx: &Ctx) -> Result<(), CompileError> {
        let first = self.instrs.len();
        let mut kids = Vec::with_capacity(children.len());
        for c in children {
            self.node(c, ctx)?;
            kids.push(self.instrs.len() - 1);
        }
        let _ = first;
        let boxes: Vec<Aabb> = kids.iter().map(|&k| self.instrs[k].support).collect();
        let support = match op {
            Op::Intersection => boxes
                .iter()
                .fold(Aabb::EVERYTHING, |a, b| a.intersection(b)),
            Op::Difference => boxes[0],
            _ => boxes.iter().fold(Aabb::EMPTY, |a, b| a.union(b)),
        };
        self.instrs.push(Instr {
            op,
            arity: children.len() as u32,
            support,
            lipschitz: 0.0,
        });
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn primitive(
        &mut self,
        skeleton: &Skeleton,
        radius: f64,
        strength: f64,
        falloff: Falloff,
        color: [f64; 3],
        part: i32,
        ctx: &Ctx,
    ) -> Result<(), CompileError> {
        let (shape, visible) = compile_skeleton(skeleton, radius);
        let r = visible / falloff.iso_u();
        let to_local = to_f32(&ctx.to_local);
        let local_support = shape.reach_box(r as f32 * (1.0 + 1e-6));
        let scale = local_support
            .min
            .abs()
            .max(local_support.max.abs())
            .max_element();
        // Up to the primitive's space, then up the warp chain to world.
        let inv = to_f32(&ctx.to_local.inverse());
        let mut support = local_support.transformed(&inv);
        let mut s = ctx.space;
        while s != 0 {
            let sp = &mut self.spaces[s as usize];
            sp.inner_support = sp.inner_support.union(&support);
            support = sp
                .warp
                .forward_box(&support)
                .transformed(&self.space_up[s as usize]);
            s = sp.parent;
        }
        let lin = ctx.to_local.matrix3;
        let prim = Prim {
            space: ctx.space,
            to_local,
            grad_back: Mat3A::from(lin.transpose().as_mat3()),
            shape,
            r: r as f32,
            inv_r2: (1.0 / (r * r)) as f32,
            strength: strength as f32,
            falloff,
            color: match ctx.texture {
                Some(TexRef::Field(id)) => self.mapped[id as usize].mean,
                Some(TexRef::Gradient(id)) => {
                    let m = self.gradient[id as usize].mapped;
                    self.mapped[m as usize].mean
                }
                None => Vec3A::from(DVec3::from_array(color).as_vec3()),
            },
            part,
            texture: ctx.texture,
            chain_norm: spectral_norm(&lin) as f32 * (1.0 + 1e-6),
            local_norm: spectral_norm(&lin) as f32 * (1.0 + 1e-6),
            scale: scale.max(1.0),
        };
        self.prims.push(prim);
        let lip = (strength * falloff.max_slope() / r) as f32
            * self.prims.last().map_or(1.0, |p| p.chain_norm);
        self.instrs.push(Instr {
            op: Op::Prim {
                prim: self.prims.len() as u32 - 1,
                slot: 0,
            },
            arity: 0,
            support: support.dilate(rounding_margin(
                support.min.abs().max(support.max.abs()).max_element(),
            )),
            lipschitz: lip,
        });
        Ok(())
    }

    /// Folds the warp chains into each primitive's `chain_norm` and Lipschitz constant, then
    /// propagates the constants up the program (docs/math.md §4.2).
    fn finish_lipschitz(&mut self) {
        // Per space: ‖pre‖ · sup ‖J_{D⁻¹}‖ over the space's inner support, times its parent's.
        let mut factor = vec![1.0f32; self.spaces.len()];
        for s in 1..self.spaces.len() {
            let sp = &mut self.spaces[s];
            sp.global_jacobian = sp.warp.inverse_jacobian_bound(&sp.inner_support);
            let f = sp.pre_norm * sp.global_jacobian;
            let parent = sp.parent as usize;
            factor[s] = f * factor[parent];
        }
        for p in &mut self.prims {
            p.chain_norm *= factor[p.space as usize];
        }
        let mut stack: Vec<f32> = Vec::new();
        for ins in &mut self.instrs {
            let a = ins.arity as usize;
            let base = stack.len() - a;
            let kids = &stack[base..];
            let l = match ins.op {
                Op::Prim { prim, .. } => {
                    let p = &self.prims[prim as usize];
                    (p.strength as f64 * p.falloff.max_slope() / p.r as f64) as f32 * p.chain_norm
                }
                Op::Const { .. } => 0.0,
                Op::Sum => kids.iter().sum(),
                Op::Ricci { n, .. } => {
                    // ℓⁿ norm, scaled by the largest constant so that the powers cannot
                    // underflow (0.1⁶⁴ is 0 in f32).
                    let m = kids.iter().copied().fold(0.0f32, f32::max);
                    if m > 0.0 && m.is_finite() {
                        m * kids
                            .iter()
                            .map(|l| (l / m).powf(n))
                            .sum::<f32>()
                            .powf(1.0 / n)
                            * (1.0 + 1e-6)
                    } else {
                        m
                    }
                }
                Op::Union | Op::Intersection | Op::Difference => {
                    kids.iter().copied().fold(0.0, f32::max)
                }
                Op::Control { start, count } => {
                    let mut best = 0.0f32;
                    let mut w = start as usize;
                    for _ in 0..count {
                        let n = self.groups[w] as usize;
                        let s: f32 = self.groups[w + 1..w + 1 + n]
                            .iter()
                            .map(|&i| kids[i as usize])
                            .sum();
                        best = best.max(s);
                        w += 1 + n;
                    }
                    best
                }
            };
            let l = l * (1.0 + 1e-6);
            stack.truncate(base);
            stack.push(l);
            ins.lipschitz = l;
        }
    }
}

/// A skeleton in its frame as a [`Shape`], with the radius that bounds its visible extent.
pub(crate) fn compile_skeleton(skeleton: &Skeleton, radius: f64) -> (Shape, f64) {
    let v = |x: &super::node::Vector| Vec3A::from(x.dvec().as_vec3());
    match skeleton {
        Skeleton::Point { center } => (Shape::Point { c: v(center) }, radius),
        Skeleton::Segment { a, b } => {
            let ab = v(b) - v(a);
            let l2 = ab.length_squared();
            (
                Shape::Segment {
                    a: v(a),
                    ab,
                    inv_len2: if l2 > 0.0 { 1.0 / l2 } else { 0.0 },
                },
                radius,
            )
        }
        Skeleton::TaperedSegment { a, b, end_radius } => (
            Shape::round_cone(v(a), v(b), radius as f32, end_radius.get() as f32),
            radius.max(end_radius.get()),
        ),
        Skeleton::Cone {
            base,
            apex,
            base_radius,
        } => {
            let axis = apex.dvec() - base.dvec();
            let h = axis.length();
            let br = base_radius.get();
            if h == 0.0 {
                (
                    Shape::Disc {
                        c: v(base),
                        n: Vec3A::Y,
                        rho: br as f32,
                    },
                    radius,
                )
            } else {
                (
                    Shape::Cone {
                        base: v(base),
                        axis: Vec3A::from((axis / h).as_vec3()),
                        h: h as f32,
                        b: br as f32,
                        slant: (br * br + h * h).sqrt() as f32,
                    },
                    radius,
                )
            }
        }
        Skeleton::Circle {
            center,
            normal,
            ring_radius,
        } => (
            Shape::Circle {
                c: v(center),
                n: Vec3A::from(normal.unit().as_vec3()),
                rho: ring_radius.get() as f32,
            },
            radius,
        ),
        Skeleton::Disc {
            center,
            normal,
            disc_radius,
        } => (
            Shape::Disc {
                c: v(center),
                n: Vec3A::from(normal.unit().as_vec3()),
                rho: disc_radius.get() as f32,
            },
            radius,
        ),
    }
}

fn to_f32(a: &DAffine3) -> Affine3A {
    Affine3A::from_mat3_translation(a.matrix3.as_mat3(), a.translation.as_vec3())
}

/// The largest singular value of a 3×3 matrix (√ of the largest eigenvalue of MᵀM).
pub(crate) fn spectral_norm(m: &DMat3) -> f64 {
    let a = m.transpose() * *m;
    // Eigenvalues of a symmetric 3×3 matrix (trigonometric method).
    let p1 = a.x_axis.y.powi(2) + a.x_axis.z.powi(2) + a.y_axis.z.powi(2);
    let tr = a.x_axis.x + a.y_axis.y + a.z_axis.z;
    if p1 <= 1e-300 {
        return a.x_axis.x.max(a.y_axis.y).max(a.z_axis.z).max(0.0).sqrt();
    }
    let q = tr / 3.0;
    let p2 =
        (a.x_axis.x - q).powi(2) + (a.y_axis.y - q).powi(2) + (a.z_axis.z - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    let b = (a - DMat3::from_diagonal(DVec3::splat(q))) * (1.0 / p);
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let largest = q + 2.0 * p * phi.cos();
    largest.max(0.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spectral_norm_of_known_matrices() {
        let d = DMat3::from_diagonal(DVec3::new(0.5, 3.0, -2.0));
        assert!((spectral_norm(&d) - 3.0).abs() < 1e-12);
        let r = DMat3::from_axis_angle(DVec3::new(1.0, 2.0, 2.0).normalize(), 0.9);
        assert!((spectral_norm(&(r * 2.5)) - 2.5).abs() < 1e-9);
        // Shear [[1, 1], [0, 1]] has norm the golden ratio.
        let s = DMat3::from_cols(DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Z);
        assert!((spectral_norm(&s) - (1.0 + 5f64.sqrt()) / 2.0).abs() < 1e-9);
    }
}
