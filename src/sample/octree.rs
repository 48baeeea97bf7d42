//! The octree descent: cells aligned with the 5-4-3 tree, bounded on their pruned programs,
//! culled, filled or subdivided; a leaf's straddling 4³ sub-cells evaluated in one batch each,
//! on the leaf's program pruned again for the sub-cell.

use glam::{DVec3, IVec3, Vec3A};
use rayon::prelude::*;

use super::counters::Counters;
use crate::blobtree::{Aabb, Batch, Evaluator, ISO, Interval, Model, Program, Want};
use crate::grid::{LEAF_SIZE, Leaf, LeafMask, TileLevel};

/// What the descent produces for one region: leaves in a deterministic order and inside tiles.
#[derive(Default)]
pub(crate) struct Region {
    pub leaves: Vec<SampledLeaf>,
    /// Inside tiles: (level, origin).
    pub tiles: Vec<(TileLevel, IVec3)>,
    pub counters: Counters,
    /// The pruned program of each leaf of `leaves` (same order), kept only while a 128-cell
    /// is sampled: its attribute pass ([`attributes`]) evaluates on it (none without attributes).
    pub programs: Vec<Program>,
}

/// One evaluated leaf: φ₀ = iso − f at the evaluated voxels (active), ±∞ at voxels culled as
/// outside/inside (inactive); colour and part at the evaluated voxels that can be interface
/// voxels of the narrow band (see [`attributes`]), zero at the others.
pub(crate) struct SampledLeaf {
    pub phi: Box<Leaf<f32>>,
    pub color: Box<Leaf<[f32; 3]>>,
    pub part: Box<Leaf<i32>>,
}

/// Sampling parameters in index space.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Lattice {
    /// Voxel size.
    pub h: f64,
    /// Band half width in world units.
    pub band: f64,
    /// Culling below the leaves.
    pub sub_leaf: super::SubLeaf,
    /// Evaluate colour and part (the attribute pass).
    pub attributes: bool,
}

impl Lattice {
    /// The world box of the voxel centres of the cell, grown by the band.
    pub fn cell_box(&self, origin: IVec3, size: i32) -> Aabb {
        let lo = origin.as_dvec3() * self.h - DVec3::splat(self.band);
        let hi = (origin + IVec3::splat(size - 1)).as_dvec3() * self.h + DVec3::splat(self.band);
        // Outward rounding to f32.
        let m = 1e-6 * (1.0 + lo.abs().max(hi.abs()).max_element());
        Aabb::new(
            Vec3A::from((lo - DVec3::splat(m)).as_vec3()),
            Vec3A::from((hi + DVec3::splat(m)).as_vec3()),
        )
    }

    /// The world position of a voxel centre.
    pub fn position(&self, ijk: IVec3) -> Vec3A {
        Vec3A::from((ijk.as_dvec3() * self.h).as_vec3())
    }
}

enum Class {
    Outside,
    Inside,
    Straddle(Vec<Interval>),
}

fn classify(model: &Model, prog: &Program, b: &Aabb, size: u32, c: &mut Counters) -> Class {
    let bounds = model.bounds(prog, b);
    c.interval_evaluations += 1;
    let lv = c.level_mut(size);
    lv.visited += 1;
    let iv = *bounds.last().expect("non-empty program");
    if iv.hi < ISO {
        lv.outside += 1;
        Class::Outside
    } else if iv.lo > ISO {
        lv.inside += 1;
        Class::Inside
    } else {
        lv.straddling += 1;
        Class::Straddle(bounds)
    }
}

/// The 8 children of a cell, in a fixed order.
fn children(origin: IVec3, size: i32) -> impl Iterator<Item = IVec3> {
    let half = size / 2;
    (0..8).map(move |k| origin + IVec3::new(k >> 2 & 1, k >> 1 & 1, k & 1) * half)
}

/// The serial phase's result: the straddling 128-cells (in descent order) with their pruned
/// programs, and what the coarse levels decided (inside tiles, counters).
pub(crate) struct Coarse {
    /// Straddling 128-cells: (origin, program pruned for the cell).
    pub work: Vec<(IVec3, Program)>,
    /// Inside tiles of the coarse levels (4096 and 128).
    pub tiles: Vec<(TileLevel, IVec3)>,
    /// Counters of the coarse levels.
    pub counters: Counters,
}

/// The serial phase: every 4096-cell overlapping the index box `[imin, imax]`, down to the
/// straddling 128-cells.
pub(crate) fn descend_coarse(model: &Model, lat: &Lattice, imin: IVec3, imax: IVec3) -> Coarse {
    let mut top = Region {
        counters: Counters::new(),
        ..Default::default()
    };
    let mut work: Vec<(IVec3, Program)> = Vec::new();
    let r0 = imin & IVec3::splat(!4095);
    let r1 = imax & IVec3::splat(!4095);
    for x in (r0.x..=r1.x).step_by(4096) {
        for y in (r0.y..=r1.y).step_by(4096) {
            for z in (r0.z..=r1.z).step_by(4096) {
                coarse(
                    model,
                    lat,
                    IVec3::new(x, y, z),
                    4096,
                    model.program(),
                    &mut top,
                    &mut work,
                );
            }
        }
    }
    Coarse {
        work,
        tiles: top.tiles,
        counters: top.counters,
    }
}

/// One 128-cell to sample in the parallel phase.
pub(crate) struct CellJob<'a> {
    /// The cell's origin.
    pub origin: IVec3,
    /// Its pruned program.
    pub program: &'a Program,
    /// `None`: the whole cell, counted. `Some(blocks)`: only the leaves within one leaf of
    /// these 128³ blocks (a halo for them), not counted.
    pub clip: Option<Vec<IVec3>>,
}

/// The parallel phase over `jobs`: results merged in the order of `jobs`.
pub(crate) fn descend_fine(
    model: &Model,
    lat: &Lattice,
    jobs: &[CellJob<'_>],
    progress: &dyn crate::progress::Progress,
) -> Region {
    let parts: Vec<Region> = jobs
        .par_iter()
        .map(|job| {
            let mut r = Region {
                counters: Counters::new(),
                ..Default::default()
            };
            let mut ev = Evaluator::new();
            let mut batch = Batch::default();
            let mut cx = Fine {
                model,
                lat,
                clip: job.clip.as_deref(),
                ev: &mut ev,
                batch: &mut batch,
            };
            cx.fine(job.origin, 128, job.program, &mut r);
            if lat.attributes {
                attributes(model, lat, job.origin, &mut r, &mut ev, &mut batch);
            }
            if job.clip.is_some() {
                r.counters = Counters::new();
                r.tiles.clear();
            } else {
                r.counters.primitive_evaluations += ev.primitive_evaluations;
                r.counters.supporting_primitives += ev.supporting_primitives;
            }
            progress.inc(1);
            r
        })
        .collect();
    let mut top = Region {
        counters: Counters::new(),
        ..Default::default()
    };
    for p in parts {
        top.leaves.extend(p.leaves);
        top.tiles.extend(p.tiles);
        top.counters.add(&p.counters);
    }
    top
}

/// Whether the cell `[origin, origin + size)` meets a 128³ block grown by one leaf.
fn meets_halo(origin: IVec3, size: i32, blocks: &[IVec3]) -> bool {
    blocks.iter().any(|&b| {
        let lo = b - IVec3::splat(8);
        let hi = b + IVec3::splat(128 + 8);
        (origin.cmplt(hi) & (origin + IVec3::splat(size)).cmpgt(lo)).all()
    })
}

fn coarse(
    model: &Model,
    lat: &Lattice,
    origin: IVec3,
    size: i32,
    prog: &Program,
    out: &mut Region,
    work: &mut Vec<(IVec3, Program)>,
) {
    let b = lat.cell_box(origin, size);
    match classify(model, prog, &b, size as u32, &mut out.counters) {
        Class::Outside => {}
        Class::Inside => {
            if size == 4096 {
                out.tiles.push((TileLevel::Tile4096, origin));
            } else {
                for z in 0..size / 128 {
                    for y in 0..size / 128 {
                        for x in 0..size / 128 {
                            out.tiles
                                .push((TileLevel::Tile128, origin + IVec3::new(x, y, z) * 128));
                        }
                    }
                }
            }
        }
        Class::Straddle(bounds) => {
            let p = prog.prune_with(model, &bounds);
            if size == 128 {
                // Re-bounded in the parallel phase with its own box.
                work.push((origin, p));
            } else {
                for c in children(origin, size) {
                    coarse(model, lat, c, size / 2, &p, out, work);
                }
            }
        }
    }
}

/// The parallel phase's context for one 128-cell.
struct Fine<'a, 'b> {
    model: &'a Model,
    lat: &'a Lattice,
    /// Blocks whose one-leaf halo is wanted (`None`: everything).
    clip: Option<&'a [IVec3]>,
    ev: &'b mut Evaluator,
    batch: &'b mut Batch,
}

impl Fine<'_, '_> {
    fn fine(&mut self, origin: IVec3, size: i32, prog: &Program, out: &mut Region) {
        if let Some(blocks) = self.clip {
            if !meets_halo(origin, size, blocks) {
                return;
            }
        }
        let (model, lat) = (self.model, self.lat);
        let b = lat.cell_box(origin, size);
        let cls = if size == 128 {
            // The coarse phase already classified this cell as straddling and pruned for it.
            Class::Straddle(Vec::new())
        } else {
            classify(model, prog, &b, size as u32, &mut out.counters)
        };
        match cls {
            Class::Outside => {}
            Class::Inside => {
                for z in 0..size / 8 {
                    for y in 0..size / 8 {
                        for x in 0..size / 8 {
                            out.tiles
                                .push((TileLevel::Tile8, origin + IVec3::new(x, y, z) * 8));
                        }
                    }
                }
            }
            Class::Straddle(bounds) => {
                // A 128-cell comes pruned from the coarse phase: borrowed, not copied.
                let p = if bounds.is_empty() {
                    std::borrow::Cow::Borrowed(prog)
                } else {
                    std::borrow::Cow::Owned(prog.prune_with(model, &bounds))
                };
                if size == 8 {
                    leaf(model, lat, origin, p.into_owned(), out, self.ev, self.batch);
                } else if size == 128 {
                    // The eight 64-children in parallel, so that a model with fewer straddling
                    // 128-cells than threads still uses them all; merged in child order, as
                    // the serial loop below would produce them.
                    let clip = self.clip;
                    let kids: Vec<IVec3> = children(origin, size).collect();
                    let parts: Vec<(Region, u64, u64)> = kids
                        .into_par_iter()
                        .map(|c| {
                            let mut r = Region {
                                counters: Counters::new(),
                                ..Default::default()
                            };
                            let (mut ev, mut batch) = (Evaluator::new(), Batch::default());
                            let mut cx = Fine {
                                model,
                                lat,
                                clip,
                                ev: &mut ev,
                                batch: &mut batch,
                            };
                            cx.fine(c, size / 2, &p, &mut r);
                            (r, ev.primitive_evaluations, ev.supporting_primitives)
                        })
                        .collect();
                    for (r, prims, supporting) in parts {
                        out.leaves.extend(r.leaves);
                        out.tiles.extend(r.tiles);
                        out.programs.extend(r.programs);
                        out.counters.add(&r.counters);
                        self.ev.primitive_evaluations += prims;
                        self.ev.supporting_primitives += supporting;
                    }
                } else {
                    for c in children(origin, size) {
                        self.fine(c, size / 2, &p, out);
                    }
                }
            }
        }
    }
}

/// Evaluates one leaf: culls 4³ and 2³ sub-cells whose band-dilated box the bounds decide,
/// then evaluates the remaining voxels, one batch per straddling 4³ sub-cell.
fn leaf(
    model: &Model,
    lat: &Lattice,
    origin: IVec3,
    prog: Program,
    out: &mut Region,
    ev: &mut Evaluator,
    batch: &mut Batch,
) {
    let mut phi = [f32::INFINITY; LEAF_SIZE];
    let mut todo = LeafMask::default();
    let set_block =
        |phi: &mut [f32; LEAF_SIZE], todo: &mut LeafMask, o: IVec3, n: i32, v: Option<f32>| {
            for x in 0..n {
                for y in 0..n {
                    for z in 0..n {
                        let off = crate::grid::leaf_offset(o + IVec3::new(x, y, z));
                        match v {
                            Some(v) => phi[off] = v,
                            None => todo.set_on(off),
                        }
                    }
                }
            }
        };
    // The voxels to evaluate, in batches of one program each: a straddling 4³ sub-cell is
    // evaluated on the leaf's program pruned again with the sub-cell's own bounds (computed
    // to classify it), which holds fewer primitives and gives the same field values there
    // (pruning never changes a value in its box, and the sub-cell's box holds its voxels).
    let mut batches: Vec<(LeafMask, Option<Program>)> = Vec::new();
    if lat.sub_leaf != super::SubLeaf::Whole {
        for c4 in children(origin, 8) {
            match classify(model, &prog, &lat.cell_box(c4, 4), 4, &mut out.counters) {
                Class::Outside => set_block(&mut phi, &mut todo, c4, 4, Some(f32::INFINITY)),
                Class::Inside => set_block(&mut phi, &mut todo, c4, 4, Some(f32::NEG_INFINITY)),
                Class::Straddle(bounds) => {
                    let mut mask = LeafMask::default();
                    if lat.sub_leaf == super::SubLeaf::Cells4 {
                        set_block(&mut phi, &mut mask, c4, 4, None);
                    } else {
                        for c2 in children(c4, 4) {
                            match classify(model, &prog, &lat.cell_box(c2, 2), 2, &mut out.counters)
                            {
                                Class::Outside => {
                                    set_block(&mut phi, &mut mask, c2, 2, Some(f32::INFINITY))
                                }
                                Class::Inside => {
                                    set_block(&mut phi, &mut mask, c2, 2, Some(f32::NEG_INFINITY))
                                }
                                Class::Straddle(_) => set_block(&mut phi, &mut mask, c2, 2, None),
                            }
                        }
                    }
                    for o in mask.iter_ones() {
                        todo.set_on(o);
                    }
                    batches.push((mask, Some(prog.prune_with(model, &bounds))));
                }
            }
        }
    } else {
        set_block(&mut phi, &mut todo, origin, 8, None);
        batches.push((todo, None));
    }
    for (mask, sub) in &batches {
        let offsets: Vec<usize> = mask.iter_ones().collect();
        if offsets.is_empty() {
            continue;
        }
        let points: Vec<Vec3A> = offsets
            .iter()
            .map(|&o| lat.position(origin + crate::grid::coord::leaf_offset_to_local(o)))
            .collect();
        ev.eval_batch(
            model,
            sub.as_ref().unwrap_or(&prog),
            &points,
            Want {
                gradient: false,
                attributes: false,
            },
            batch,
        );
        out.counters.field_evaluations += points.len() as u64;
        for (k, &o) in offsets.iter().enumerate() {
            phi[o] = ISO - batch.field[k];
        }
    }
    out.counters.leaves_evaluated += 1;
    out.counters.leaf_program_primitives += prog.primitive_count() as u64;
    out.leaves.push(SampledLeaf {
        phi: Box::new(Leaf::from_parts(origin, phi, todo)),
        color: Box::new(Leaf::from_parts(origin, [[0.0; 3]; LEAF_SIZE], todo)),
        part: Box::new(Leaf::from_parts(origin, [0; LEAF_SIZE], todo)),
    });
    if lat.attributes {
        // Kept for the cell's attribute pass.
        out.programs.push(prog);
    }
}

/// The attribute pass of one 128-cell whose leaves `fine` has sampled: colour and part are
/// evaluated, on each leaf's own program, only at the evaluated voxels whose attributes the
/// narrow band can read. The narrow band reads the attributes of its interface voxels only
/// (docs/math.md §6.7: a voxel with φ₀ = 0 or a face neighbour of the other sign, `φ₀ < 0`
/// deciding the side; the crossing's other voxel is an interface voxel too) and extends them
/// along the distance, so the others are never read. A face neighbour in another leaf of the
/// cell is looked up; one outside the cell is unknown here, so a voxel on the cell's boundary
/// facing out is evaluated whenever it was evaluated at all. The values at the voxels kept
/// are those a single pass would give (a batch's values do not depend on the other points in
/// it), so the narrow band is unchanged; colour (textures above all: a gradient-interpolated
/// texture traces the gradient per point) is computed at about a third of the voxels.
fn attributes(
    model: &Model,
    lat: &Lattice,
    cell: IVec3,
    out: &mut Region,
    ev: &mut Evaluator,
    batch: &mut Batch,
) {
    use crate::grid::coord::{leaf_offset, leaf_offset_to_local};
    // Leaf index by the leaf's position in the cell (16³ slots; usize::MAX: no leaf).
    let slot = |g: IVec3| -> usize {
        let l: IVec3 = (g - cell) / 8;
        ((l.x * 16 + l.y) * 16 + l.z) as usize
    };
    let mut index = vec![usize::MAX; 16 * 16 * 16];
    for (i, l) in out.leaves.iter().enumerate() {
        index[slot(l.phi.origin())] = i;
    }
    let programs = std::mem::take(&mut out.programs);
    // The cost counters of the evaluator describe field evaluation; this pass's primitive
    // evaluations are counted on their own.
    let (prim0, supp0) = (ev.primitive_evaluations, ev.supporting_primitives);
    let cell_hi = cell + IVec3::splat(128);
    let mut offsets = Vec::new();
    let mut points = Vec::new();
    for (i, prog) in programs.iter().enumerate() {
        let origin = out.leaves[i].phi.origin();
        let values = out.leaves[i].phi.values();
        offsets.clear();
        for o in out.leaves[i].phi.value_mask().iter_ones() {
            let p = values[o];
            let local = leaf_offset_to_local(o);
            let needed = p == 0.0
                || (0..6).any(|k| {
                    let mut d = IVec3::ZERO;
                    d[k / 2] = if k % 2 == 0 { -1 } else { 1 };
                    let n = local + d;
                    let q = if n.cmpge(IVec3::ZERO).all() && n.cmplt(IVec3::splat(8)).all() {
                        values[leaf_offset(n)]
                    } else {
                        let g = origin + n;
                        if g.cmplt(cell).any() || g.cmpge(cell_hi).any() {
                            return true;
                        }
                        match index[slot(g)] {
                            usize::MAX => return false,
                            j => out.leaves[j].phi.values()[leaf_offset(g)],
                        }
                    };
                    (q < 0.0) != (p < 0.0)
                });
            if needed {
                offsets.push(o);
            }
        }
        if offsets.is_empty() {
            continue;
        }
        points.clear();
        points.extend(
            offsets
                .iter()
                .map(|&o| lat.position(origin + leaf_offset_to_local(o))),
        );
        ev.eval_batch(
            model,
            prog,
            &points,
            Want {
                gradient: false,
                attributes: true,
            },
            batch,
        );
        out.counters.attribute_evaluations += offsets.len() as u64;
        let leaf = &mut out.leaves[i];
        for (k, &o) in offsets.iter().enumerate() {
            let c = batch.color[k];
            leaf.color.values_mut()[o] = [c.x, c.y, c.z];
            leaf.part.values_mut()[o] = batch.part[k];
        }
    }
    out.counters.attribute_primitive_evaluations += ev.primitive_evaluations - prim0;
    ev.primitive_evaluations = prim0;
    ev.supporting_primitives = supp0;
}
