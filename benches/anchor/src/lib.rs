//! The Fidget anchor benchmark of Whorl: the `helix-N`
//! model meshed by Fidget (interval octree + manifold dual contouring, JIT evaluation)
//! and by Whorl (adaptive narrow-band sampling + marching cubes) at the same voxel size and
//! thread count.
//!
//! The Fidget expression is built from Whorl's *compiled* model, so both evaluate the same
//! function: for each compiled primitive (a point c with 1/R²),
//! `f = 0.5 − Σ_i max(0, 1 − |p − c_i|²/R_i²)³`, negative inside (Fidget's convention),
//! where Whorl's field is `Σ_i g(|p − c_i|²/R_i²)` with the Wyvill g(q) = (1 − q)³ for q < 1
//! and the surface at 0.5. [`check_agreement`] evaluates both at random points.
//!
//! This crate is not a member of the root workspace (the root's `exclude` lists it), so
//! `cargo test --workspace` never builds Fidget.

#![warn(missing_docs)]

use std::time::Instant;

use anyhow::{Context as _, Result, anyhow, bail, ensure};
use fidget::context::{Context, Node};
use fidget::jit::JitShape;
use fidget::mesh::{Octree, Settings};
use fidget::render::ThreadPool;
use fidget::shape::{BoundShape, EzShape};
use glam::{Affine3A, Vec3A};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use whorl::blobtree::{Falloff, Model, Shape};
use whorl::level_set::{NarrowBandOptions, narrow_band};
use whorl::mesh::{self, MeshOptions};
use whorl::sample::{DEFAULT_BAND, SampleOptions, SubLeaf, sample};

/// One point primitive of the compiled helix: its centre (world) and 1/R².
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ball {
    /// The centre, in world coordinates.
    pub center: [f32; 3],
    /// 1/R², R the Wyvill radius of influence (R = visible radius / u_iso).
    pub inv_r2: f32,
}

/// Whorl's compiled `helix-n`.
pub fn whorl_helix(n: usize) -> Result<Model> {
    let name = format!("helix-{n}");
    let node = whorl::models::builtin(&name)?;
    Ok(Model::compile(&node)?)
}

/// The balls of a compiled model made only of untransformed, unit-strength Wyvill point
/// primitives summed at the root (what `helix-N` is); an error for any other model.
pub fn balls(model: &Model) -> Result<Vec<Ball>> {
    ensure!(
        model.spaces().len() == 1,
        "the model has warps; the anchor takes point primitives only"
    );
    model
        .prims()
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let Shape::Point { c } = p.shape else {
                bail!("primitive {i} is not a point");
            };
            ensure!(
                p.falloff == Falloff::Wyvill,
                "primitive {i} does not use the Wyvill fall-off"
            );
            ensure!(
                p.strength == 1.0,
                "primitive {i} has strength {}",
                p.strength
            );
            ensure!(
                p.to_local == Affine3A::IDENTITY,
                "primitive {i} carries a transform"
            );
            Ok(Ball {
                center: c.to_array(),
                inv_r2: p.inv_r2,
            })
        })
        .collect()
}

/// The Fidget expression `0.5 − Σ max(0, 1 − |p − c|²/R²)³` of `balls` in `ctx`; the sum is
/// a balanced tree (depth log₂ n) rather than a chain.
pub fn fidget_expression(ctx: &mut Context, balls: &[Ball]) -> Result<Node> {
    ensure!(!balls.is_empty(), "the model has no primitive");
    let (x, y, z) = (ctx.x(), ctx.y(), ctx.z());
    let mut terms = Vec::with_capacity(balls.len());
    for b in balls {
        let dx = ctx.sub(x, b.center[0])?;
        let dy = ctx.sub(y, b.center[1])?;
        let dz = ctx.sub(z, b.center[2])?;
        let (dx2, dy2, dz2) = (ctx.square(dx)?, ctx.square(dy)?, ctx.square(dz)?);
        let d2 = ctx.add(dx2, dy2)?;
        let d2 = ctx.add(d2, dz2)?;
        let q = ctx.mul(d2, b.inv_r2)?;
        let one_minus_q = ctx.sub(1.0f32, q)?;
        let t = ctx.max(one_minus_q, 0.0f32)?;
        let t2 = ctx.square(t)?;
        terms.push(ctx.mul(t2, t)?);
    }
    while terms.len() > 1 {
        let mut next = Vec::with_capacity(terms.len().div_ceil(2));
        for pair in terms.chunks(2) {
            next.push(match pair {
                [a, b] => ctx.add(*a, *b)?,
                [a] => *a,
                _ => unreachable!("chunks(2) yields one or two"),
            });
        }
        terms = next;
    }
    Ok(ctx.sub(0.5f32, terms[0])?)
}

/// The JIT-compiled Fidget shape of `balls`.
pub fn fidget_shape(balls: &[Ball]) -> Result<JitShape> {
    let mut ctx = Context::new();
    let root = fidget_expression(&mut ctx, balls)?;
    JitShape::new(&ctx, root).map_err(|e| anyhow!("Fidget rejected the expression: {e}"))
}

/// How far Whorl's and Fidget's functions are apart at `count` random points (seeded, so
/// the same every run): half uniform in [−1, 1]³, half within the radius of influence of a
/// random primitive (where the field is non-zero and the surface lies).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Agreement {
    /// Points evaluated.
    pub points: usize,
    /// Of them, points where Whorl's field is non-zero.
    pub nonzero: usize,
    /// max |(0.5 − f_whorl) − f_fidget|.
    pub max_abs_diff: f64,
    /// max |(0.5 − f_whorl) − f_fidget| / max(1, f_whorl): the difference relative to the
    /// size of the sum, which is what f32 rounding of a sum of many terms scales with
    /// (f_whorl is a sum of non-negative terms).
    pub max_scaled_diff: f64,
    /// The largest Whorl field value met.
    pub max_field: f64,
}

/// Evaluates Whorl's `model` and Fidget's `shape` at `count` random points (see [`Agreement`]).
pub fn check_agreement(
    model: &Model,
    balls: &[Ball],
    shape: &JitShape,
    count: usize,
) -> Result<Agreement> {
    ensure!(!balls.is_empty(), "the model has no primitive");
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut xs, mut ys, mut zs) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..count {
        let p = if i % 2 == 0 {
            [
                rng.random_range(-1.0f32..1.0),
                rng.random_range(-1.0f32..1.0),
                rng.random_range(-1.0f32..1.0),
            ]
        } else {
            let b = balls[rng.random_range(0..balls.len())];
            let r = 1.0 / b.inv_r2.sqrt();
            let mut o = || rng.random_range(-r..r);
            let o = [o(), o(), o()];
            [b.center[0] + o[0], b.center[1] + o[1], b.center[2] + o[2]]
        };
        xs.push(p[0]);
        ys.push(p[1]);
        zs.push(p[2]);
    }
    let tape = shape.ez_float_slice_tape();
    let mut eval = JitShape::new_float_slice_eval();
    let mut fid = Vec::with_capacity(count);
    for ((x, y), z) in xs.chunks(256).zip(ys.chunks(256)).zip(zs.chunks(256)) {
        let out = eval
            .eval(&tape, x, y, z)
            .map_err(|e| anyhow!("Fidget evaluation failed: {e}"))?;
        fid.extend_from_slice(out);
    }
    let mut a = Agreement {
        points: count,
        nonzero: 0,
        max_abs_diff: 0.0,
        max_scaled_diff: 0.0,
        max_field: 0.0,
    };
    for i in 0..count {
        let w = model.field(Vec3A::new(xs[i], ys[i], zs[i]));
        if w > 0.0 {
            a.nonzero += 1;
        }
        let d = ((0.5 - w as f64) - fid[i] as f64).abs();
        a.max_abs_diff = a.max_abs_diff.max(d);
        a.max_scaled_diff = a.max_scaled_diff.max(d / f64::from(w).max(1.0));
        a.max_field = a.max_field.max(f64::from(w));
    }
    Ok(a)
}

/// A mesh summary: triangle and vertex counts, enclosed signed volume and area (f64).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MeshStats {
    /// Triangles.
    pub triangles: usize,
    /// Vertices.
    pub vertices: usize,
    /// Signed volume by the divergence theorem (positive for outward winding).
    pub volume: f64,
    /// Total area.
    pub area: f64,
    /// Mean first-order distance of (up to 4000) vertices to Whorl's surface, in voxels.
    pub mean_distance: f64,
    /// Largest such distance, in voxels.
    pub max_distance: f64,
}

fn stats(tris: impl Iterator<Item = [[f64; 3]; 3]>, vertices: usize) -> MeshStats {
    let mut s = MeshStats {
        vertices,
        ..MeshStats::default()
    };
    for [a, b, c] in tris {
        s.triangles += 1;
        let cross = |u: [f64; 3], v: [f64; 3]| {
            [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ]
        };
        let bc = cross(b, c);
        s.volume += (a[0] * bc[0] + a[1] * bc[1] + a[2] * bc[2]) / 6.0;
        let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = cross(e1, e2);
        s.area += 0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    }
    s
}

/// How far a mesh's vertices are from Whorl's surface f = 0.5, in voxels of size `h`: the
/// first-order distance |f − 0.5| / |∇f| (central differences of Whorl's field, step h/8)
/// at up to `max_points` vertices taken at an even stride. Returns (mean, max).
pub fn surface_distance(
    model: &Model,
    vertices: &[[f32; 3]],
    h: f64,
    max_points: usize,
) -> (f64, f64) {
    if vertices.is_empty() || max_points == 0 {
        return (0.0, 0.0);
    }
    let stride = vertices.len().div_ceil(max_points);
    let e = (h / 8.0) as f32;
    let f = |p: Vec3A| f64::from(model.field(p));
    let (mut sum, mut max, mut n) = (0.0f64, 0.0f64, 0usize);
    for v in vertices.iter().step_by(stride) {
        let p = Vec3A::from_array(*v);
        let g = |axis: Vec3A| (f(p + axis * e) - f(p - axis * e)) / (2.0 * f64::from(e));
        let grad = (g(Vec3A::X).powi(2) + g(Vec3A::Y).powi(2) + g(Vec3A::Z).powi(2)).sqrt();
        let d = if grad > 0.0 {
            (f(p) - 0.5).abs() / grad / h
        } else {
            f64::INFINITY
        };
        sum += d;
        max = max.max(d);
        n += 1;
    }
    (sum / n as f64, max)
}

/// A Fidget mesh's vertices as arrays.
pub fn fidget_vertices(m: &fidget::mesh::Mesh) -> Vec<[f32; 3]> {
    m.vertices.iter().map(|v| [v.x, v.y, v.z]).collect()
}

/// The statistics of a Fidget mesh.
pub fn fidget_stats(m: &fidget::mesh::Mesh) -> MeshStats {
    let p = |i: usize| {
        let v = &m.vertices[i];
        [f64::from(v.x), f64::from(v.y), f64::from(v.z)]
    };
    stats(
        m.triangles.iter().map(|t| [p(t[0]), p(t[1]), p(t[2])]),
        m.vertices.len(),
    )
}

/// The statistics of a Whorl mesh.
pub fn whorl_stats(m: &whorl::mesh::Mesh) -> MeshStats {
    let p = |i: u32| m.positions[i as usize].map(f64::from);
    stats(
        m.triangles.iter().map(|t| [p(t[0]), p(t[1]), p(t[2])]),
        m.vertex_count(),
    )
}

/// CPU seconds (user + system, all threads) used by this process so far.
pub fn cpu_seconds() -> f64 {
    // SAFETY: getrusage only writes the struct it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) } != 0 {
        return f64::NAN;
    }
    let s = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    s(u.ru_utime) + s(u.ru_stime)
}

/// A rayon pool of `threads` threads.
pub fn pool(threads: usize) -> Result<rayon::ThreadPool> {
    ensure!(threads >= 1, "the thread count must be at least 1");
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the thread pool")
}

/// One Fidget run: `Octree::build` at `depth` on [−1, 1]³ in `pool`, then `walk_dual`.
/// Returns the seconds of both together and the mesh.
pub fn fidget_run(
    shape: &BoundShape<'_, fidget::jit::JitFunction, f32>,
    depth: u8,
    pool: &ThreadPool,
) -> Result<(f64, fidget::mesh::Mesh)> {
    let settings = Settings {
        depth,
        threads: Some(pool),
        ..Default::default()
    };
    let t = Instant::now();
    let octree = Octree::build(shape, &settings).ok_or_else(|| anyhow!("Fidget was cancelled"))?;
    let mesh = octree.walk_dual();
    Ok((t.elapsed().as_secs_f64(), mesh))
}

/// The seconds of one Whorl run, per step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WhorlTimes {
    /// `sample::sample`.
    pub sample_s: f64,
    /// `level_set::narrow_band` (0 on the mesh path, which has none).
    pub band_s: f64,
    /// `mesh::extract`.
    pub mesh_s: f64,
}

impl WhorlTimes {
    /// All steps.
    pub fn total(&self) -> f64 {
        self.sample_s + self.band_s + self.mesh_s
    }
}

/// The band of Whorl's mesh path, in voxels: the narrowest the sampler takes. A voxel the
/// bounds decide is more than one voxel from the surface, so no edge it ends is crossed and
/// every vertex of the mesh comes from two evaluated field values.
pub const MESH_BAND: f64 = 1.0;

/// One run of Whorl's mesh path in `pool`, what Fidget's octree + dual contouring does:
/// `sample` at voxel size `h` with a [`MESH_BAND`]-voxel band, no attributes (Fidget's mesh
/// has no colours either) and whole leaves ([`SubLeaf::Whole`]: in a one-voxel band the
/// 4³ culling saves fewer evaluations than its bounds cost; depth 9 samples in 0.34 s
/// against 0.51 s with it), then `mesh::extract` (positions and normals, adaptivity 0)
/// of the sampled φ₀ = 0.5 − f itself. Returns the seconds of each step and the mesh.
pub fn whorl_run(
    model: &Model,
    h: f64,
    pool: &rayon::ThreadPool,
) -> Result<(WhorlTimes, whorl::mesh::Mesh)> {
    let opts = SampleOptions {
        attributes: false,
        sub_leaf: SubLeaf::Whole,
        ..SampleOptions::new(h, MESH_BAND)?
    };
    pool.install(|| -> Result<(WhorlTimes, whorl::mesh::Mesh)> {
        let t = Instant::now();
        let sampled = sample(model, &opts)?;
        let sample_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let m = mesh::extract(&sampled.phi, h, &MeshOptions::default());
        let mesh_s = t.elapsed().as_secs_f64();
        Ok((
            WhorlTimes {
                sample_s,
                band_s: 0.0,
                mesh_s,
            },
            m,
        ))
    })
}

/// One run of Whorl's level-set path in `pool`, what `whorl build --mesh` does (less the
/// file writes): `sample` with the default band ([`DEFAULT_BAND`] voxels) and attributes,
/// `narrow_band` (signed distance, colour and part), then `mesh::extract` of the distance.
pub fn whorl_level_set_run(
    model: &Model,
    h: f64,
    pool: &rayon::ThreadPool,
) -> Result<(WhorlTimes, whorl::mesh::Mesh)> {
    let opts = SampleOptions::new(h, DEFAULT_BAND)?;
    pool.install(|| -> Result<(WhorlTimes, whorl::mesh::Mesh)> {
        let t = Instant::now();
        let sampled = sample(model, &opts)?;
        let sample_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let ls = narrow_band(sampled, &NarrowBandOptions::default());
        let band_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let m = mesh::extract(ls.surface(), ls.voxel_size(), &MeshOptions::default());
        let mesh_s = t.elapsed().as_secs_f64();
        Ok((
            WhorlTimes {
                sample_s,
                band_s,
                mesh_s,
            },
            m,
        ))
    })
}

/// One row of the table: the best of the runs of each side at one depth.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Fidget octree depth.
    pub depth: u8,
    /// Voxel size 2/2^depth.
    pub voxel_size: f64,
    /// Best Fidget `Octree::build` + `walk_dual` seconds.
    pub fidget_s: f64,
    /// Least CPU seconds (all threads) of a Fidget run.
    pub fidget_cpu_s: f64,
    /// Fidget mesh.
    pub fidget: MeshStats,
    /// Best `sample` seconds of Whorl's mesh path ([`whorl_run`]).
    pub whorl_sample_s: f64,
    /// Best meshing seconds of the mesh path.
    pub whorl_mesh_s: f64,
    /// Best total of the mesh path (per run sum, best over runs).
    pub whorl_total_s: f64,
    /// Least CPU seconds (all threads) of a mesh-path run.
    pub whorl_cpu_s: f64,
    /// The mesh path's mesh.
    pub whorl: MeshStats,
    /// Best total of Whorl's level-set path ([`whorl_level_set_run`]: sample with the
    /// default band + narrow band + mesh).
    pub whorl_level_set_s: f64,
    /// Least CPU seconds of a level-set-path run.
    pub whorl_level_set_cpu_s: f64,
}

impl Row {
    /// Fidget time over Whorl time (> 1: Whorl is faster).
    pub fn ratio(&self) -> f64 {
        self.fidget_s / self.whorl_total_s
    }

    /// Fidget CPU time over Whorl CPU time: the ratio less sensitive to other load.
    pub fn cpu_ratio(&self) -> f64 {
        self.fidget_cpu_s / self.whorl_cpu_s
    }

    /// Fidget time over the time of Whorl's level-set path.
    pub fn level_set_ratio(&self) -> f64 {
        self.fidget_s / self.whorl_level_set_s
    }
}

/// Measures one depth: `runs` runs of each side, best time of each.
pub fn measure(
    model: &Model,
    shape: &BoundShape<'_, fidget::jit::JitFunction, f32>,
    depth: u8,
    threads: usize,
    runs: usize,
) -> Result<Row> {
    ensure!(runs >= 1, "the number of runs must be at least 1");
    ensure!(
        (1..=12).contains(&depth),
        "the depth must be within [1, 12], got {depth}"
    );
    let h = 2.0 / f64::from(1u32 << depth);
    let fpool = ThreadPool::Custom(pool(threads)?);
    let wpool = pool(threads)?;
    let mut row = Row {
        depth,
        voxel_size: h,
        fidget_s: f64::INFINITY,
        fidget_cpu_s: f64::INFINITY,
        fidget: MeshStats::default(),
        whorl_sample_s: f64::INFINITY,
        whorl_mesh_s: f64::INFINITY,
        whorl_total_s: f64::INFINITY,
        whorl_cpu_s: f64::INFINITY,
        whorl: MeshStats::default(),
        whorl_level_set_s: f64::INFINITY,
        whorl_level_set_cpu_s: f64::INFINITY,
    };
    for _ in 0..runs {
        let c = cpu_seconds();
        let (t, m) = fidget_run(shape, depth, &fpool)?;
        row.fidget_cpu_s = row.fidget_cpu_s.min(cpu_seconds() - c);
        row.fidget_s = row.fidget_s.min(t);
        row.fidget = fidget_stats(&m);
        (row.fidget.mean_distance, row.fidget.max_distance) =
            surface_distance(model, &fidget_vertices(&m), h, 4000);
        drop(m);
        let c = cpu_seconds();
        let (wt, m) = whorl_run(model, h, &wpool)?;
        row.whorl_cpu_s = row.whorl_cpu_s.min(cpu_seconds() - c);
        row.whorl_sample_s = row.whorl_sample_s.min(wt.sample_s);
        row.whorl_mesh_s = row.whorl_mesh_s.min(wt.mesh_s);
        row.whorl_total_s = row.whorl_total_s.min(wt.total());
        row.whorl = whorl_stats(&m);
        (row.whorl.mean_distance, row.whorl.max_distance) =
            surface_distance(model, &m.positions, h, 4000);
        drop(m);
        let c = cpu_seconds();
        let (lt, _) = whorl_level_set_run(model, h, &wpool)?;
        row.whorl_level_set_cpu_s = row.whorl_level_set_cpu_s.min(cpu_seconds() - c);
        row.whorl_level_set_s = row.whorl_level_set_s.min(lt.total());
    }
    Ok(row)
}
