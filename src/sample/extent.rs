//! The bounding box of a model's surface (of the set f ≥ iso), found by branch and bound on
//! interval bounds: per axis and direction, a depth-first search that visits the most extreme
//! cells first and skips cells that cannot improve the extreme found so far. The six
//! searches run in parallel.
//!
//! The tolerance enters a search only through the size test that stops the subdivision, so
//! a search also returns the range of tolerances that would stop at exactly the same cells
//! (the largest cell side it stopped at, the smallest it went past); the model remembers
//! the box with that range. The several boxes a build asks for (the coarse one, the
//! resolution's, the report's at 1/8 voxel, the plan's at one voxel) are so searched at most
//! once each, and the resolution's and the report's, whose tolerances differ by a fraction of
//! a per cent, are almost always one search: the same box, bit for bit, as searching again.
//!
//! An axis far thinner than the tolerance is not cut (a model flat along one axis and wide
//! along another would otherwise be cut along the thin one far below its own size). The work
//! still grows as the area of a flat extreme face over tol² (a torus's top at 1/4096 of its
//! size: more than 2 M cells); a budget that ended such a search with a looser box broke the
//! promised tolerance for ordinary shapes, so there is none.

use std::rc::Rc;

use glam::Vec3A;
use rayon::prelude::*;

use crate::blobtree::{Aabb, ISO, Model, Program};

/// A box that contains the set {f ≥ iso} and exceeds it by at most `tol` on each side, or
/// `None` if the model has no inside point (an empty surface).
pub fn surface_box(model: &Model, tol: f32) -> Option<Aabb> {
    let support = model.support();
    if support.is_empty() || !support.min.is_finite() || !support.max.is_finite() {
        return None;
    }
    // No finer than a few f32 ulps of the coordinates: below that, cells stop shrinking and
    // the search near an extreme face would visit ever more of them.
    let reach = support.min.abs().max(support.max.abs()).max_element();
    let tol = tol.max(4.0 * reach * f32::EPSILON);
    // Nor finer than 2^-18 of the surface's own size (known first within 1/256 of the
    // support's): the work near each extreme face grows as size / tol, and no buildable
    // resolution needs more (the sampler refuses over 2^20 voxels a side).
    let side = (support.max - support.min).max_element();
    let floor = if tol < side / 256.0 {
        let coarse = search(model, &support, side / 256.0)?;
        (coarse.max - coarse.min).max_element() / (1 << 18) as f32
    } else {
        0.0
    };
    search(model, &support, tol.max(floor))
}

/// The box of the six extremes at `tol` (`support` is the model's), remembered by the model
/// with the tolerances that give the same search (see the module doc).
fn search(model: &Model, support: &Aabb, tol: f32) -> Option<Aabb> {
    model.memo_box(tol, || {
        // Each extreme is its own search, independent of the others: the same values in
        // any order and on any thread.
        let ends: Vec<Extreme> = (0..6)
            .into_par_iter()
            .map(|k| extreme(model, support, k / 2, k % 2 == 1, tol))
            .collect();
        let below = ends
            .iter()
            .map(|e| e.below)
            .fold(f32::NEG_INFINITY, f32::max);
        let above = ends.iter().map(|e| e.above).fold(f32::INFINITY, f32::min);
        let found = (|| {
            let mut lo = Vec3A::ZERO;
            let mut hi = Vec3A::ZERO;
            for axis in 0..3 {
                lo[axis] = ends[2 * axis].value?;
                hi[axis] = ends[2 * axis + 1].value?;
            }
            Some(Aabb::new(lo, hi))
        })();
        (found, below, above)
    })
}

/// An axis is split only while its side is above 1/`THIN` of the tolerance (a power of two,
/// so `side · THIN` is exact).
const THIN: f32 = 1024.0;

/// One extreme of the surface, and the tolerances `[below, above)` that give the same search.
struct Extreme {
    value: Option<f32>,
    /// The largest cell side the size test stopped at (−∞ if none).
    below: f32,
    /// The smallest cell side the size test subdivided (+∞ if none).
    above: f32,
    /// Cells visited (read by the tests).
    #[cfg_attr(not(test), allow(dead_code))]
    visits: usize,
}

fn extreme(model: &Model, support: &Aabb, axis: usize, max: bool, tol: f32) -> Extreme {
    let far = |b: &Aabb| if max { b.max[axis] } else { b.min[axis] };
    let better = |a: f32, b: f32| if max { a > b } else { a < b };
    let mut best: Option<f32> = None;
    let (mut below, mut above) = (f32::NEG_INFINITY, f32::INFINITY);
    // Children share their parent's pruned program.
    let mut stack: Vec<(Aabb, Rc<Program>)> = vec![(*support, Rc::new(model.program().clone()))];
    let mut visits = 0usize;
    while let Some((cell, prog)) = stack.pop() {
        visits += 1;
        if let Some(b) = best {
            if !better(far(&cell), b) {
                continue;
            }
        }
        let bounds = model.bounds(&prog, &cell);
        let iv = *bounds.last().expect("non-empty program");
        if iv.hi < ISO {
            continue;
        }
        // Split only the axes whose midpoint f32 can tell from the ends: far from the origin
        // (or with a `tol` below the coordinates' ulp) a cell stops shrinking at one ulp, and
        // splitting it further would only copy it, without end.
        // Nor the axes far thinner than the tolerance (below 1/1024 of it): a model thin
        // along one axis and wide along another would otherwise be cut along the thin one
        // down to 1/1024 and less of its own size, without need. Whether an axis is split
        // depends on `tol`: each outcome bounds the tolerances that search the same way.
        let c = cell.center();
        let mut mask = 0usize;
        let side = cell.max - cell.min;
        let mut thin = (f32::NEG_INFINITY, f32::INFINITY);
        for a in 0..3 {
            if !(c[a] > cell.min[a] && c[a] < cell.max[a]) {
                continue;
            }
            let s = side[a] * THIN;
            if s <= tol {
                thin.0 = thin.0.max(s);
            } else {
                thin.1 = thin.1.min(s);
                mask |= 1 << a;
            }
        }
        // A cell wholly inside reaches its far face (as its most extreme sub-cell would): no
        // need to subdivide it. The size test is the only use of `tol`: its outcomes bound
        // the tolerances that search the same way.
        let inside = iv.lo > ISO;
        let small = !inside && {
            let side = (cell.max - cell.min).max_element();
            if side <= tol {
                below = below.max(side);
                true
            } else {
                above = above.min(side);
                false
            }
        };
        if !inside && !small {
            below = below.max(thin.0);
            above = above.min(thin.1);
        }
        if inside || small || mask == 0 {
            best = Some(far(&cell));
            continue;
        }
        // A single instruction has nothing to prune (the cell straddles: it is not zero).
        let child_prog = if prog.len() == 1 {
            Rc::clone(&prog)
        } else {
            Rc::new(prog.prune_with(model, &bounds))
        };
        let mut kids: Vec<Aabb> = (0..8)
            .filter(|k| k & !mask == 0)
            .map(|k| {
                let mut mn = cell.min;
                let mut mx = cell.max;
                for a in (0..3).filter(|a| mask >> a & 1 == 1) {
                    if k >> a & 1 == 0 {
                        mx[a] = c[a];
                    } else {
                        mn[a] = c[a];
                    }
                }
                Aabb::new(mn, mx)
            })
            .collect();
        // Least extreme first on the stack, so the most extreme is popped next.
        kids.sort_by(|a, b| {
            let (fa, fb) = (far(a), far(b));
            if max {
                fa.total_cmp(&fb)
            } else {
                fb.total_cmp(&fa)
            }
        });
        for k in kids {
            stack.push((k, Rc::clone(&child_prog)));
        }
    }
    Extreme {
        value: best,
        below,
        above,
        visits,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::builtin;

    #[test]
    fn sphere_and_torus_boxes() {
        let m = Model::compile(&builtin("sphere").unwrap()).unwrap();
        let b = surface_box(&m, 1e-3).unwrap();
        for a in 0..3 {
            assert!(b.min[a] <= -1.0 && b.min[a] > -1.0 - 2e-3, "{b:?}");
            assert!(b.max[a] >= 1.0 && b.max[a] < 1.0 + 2e-3, "{b:?}");
        }
        let m = Model::compile(&builtin("torus").unwrap()).unwrap();
        let b = surface_box(&m, 1e-3).unwrap();
        assert!(
            b.max.x >= 1.25 && b.max.x < 1.252 && b.max.y >= 0.25 && b.max.y < 0.252,
            "{b:?}"
        );
    }

    /// A ball flattened to (1e9, 1e-9, 1): the searches cut the wide axis, not the thin ones
    /// below a thousandth of the tolerance (they visited 45 million cells), and the box holds
    /// the surface. (It is not tight: rounding margins at coordinates of 1e9 keep the bounds
    /// from deciding cells, so it is about the support box, as before.)
    #[test]
    fn a_flat_wide_model_is_searched_in_few_cells() {
        let node = crate::blobtree::Node::point([0.0; 3], 1.0).scale([1e9, 1e-9, 1.0]);
        let m = Model::compile(&node).unwrap();
        let support = m.support();
        for k in 0..6 {
            let e = extreme(&m, &support, k / 2, k % 2 == 1, 1e6);
            let surface = [1e9f32, 1e-9, 1.0][k / 2];
            let got = e.value.unwrap();
            assert!(
                e.visits < 20_000
                    && if k % 2 == 1 {
                        got >= surface
                    } else {
                        got <= -surface
                    },
                "extreme {k}: {got} in {} cells",
                e.visits
            );
        }
    }

    /// The box of six plain searches at `tol` after `surface_box`'s clamps, never remembered.
    fn plain_box(m: &Model, tol: f32) -> [u32; 6] {
        let support = m.support();
        let reach = support.min.abs().max(support.max.abs()).max_element();
        let side = (support.max - support.min).max_element();
        let mut coarse = [0.0f32; 6];
        for (k, c) in coarse.iter_mut().enumerate() {
            *c = extreme(m, &support, k / 2, k % 2 == 1, side / 256.0)
                .value
                .unwrap();
        }
        let coarse_side = (0..3)
            .map(|a| coarse[2 * a + 1] - coarse[2 * a])
            .fold(0.0f32, f32::max);
        let t = tol
            .max(4.0 * reach * f32::EPSILON)
            .max(coarse_side / (1 << 18) as f32);
        std::array::from_fn(|k| {
            extreme(m, &support, k / 2, k % 2 == 1, t)
                .value
                .unwrap()
                .to_bits()
        })
    }

    /// What a build asks for (the resolution's box, the report's at 1/8 voxel, the plan's at
    /// one voxel) costs at most one search per range of equivalent tolerances, and every
    /// remembered box is, bit for bit, the one plain searches give.
    #[test]
    fn remembered_boxes_are_the_searched_ones() {
        let m = Model::compile(&builtin("helix-200").unwrap()).unwrap();
        let o = crate::sample::SampleOptions::for_resolution(&m, 200, 3.0).unwrap();
        let tol = (o.voxel_size / 8.0) as f32;
        crate::sample::model_box(&m, tol).unwrap();
        crate::sample::plan(&m, &o).unwrap();
        // The coarse search, the resolution's and the report's (one search unless a cell
        // side lies between their tolerances), the plan's.
        let n = m.boxes_searched();
        assert!((3..=4).contains(&n), "{n} searches");
        crate::sample::plan(&m, &o).unwrap();
        assert_eq!(m.boxes_searched(), n);
        // Tolerances within ±10 %: at most two ranges (cell sides halve), each box exact.
        let fresh = Model::compile(&builtin("helix-200").unwrap()).unwrap();
        for k in 0..9 {
            let t = tol * (0.9 + 0.025 * k as f32);
            let b = surface_box(&fresh, t).unwrap();
            let got: [u32; 6] =
                std::array::from_fn(|i| if i % 2 == 0 { b.min } else { b.max }[i / 2].to_bits());
            assert_eq!(got, plain_box(&fresh, t), "tolerance {t}");
        }
        assert!(fresh.boxes_searched() <= 3, "{}", fresh.boxes_searched());
    }
}
