//! The bounding box of a model's surface (of the set f ≥ iso), found by branch and bound on
//! interval bounds: per axis and direction, a depth-first search that visits the most extreme
//! cells first and skips cells that cannot improve the extreme found so far.

use std::rc::Rc;

use glam::Vec3A;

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

fn search(model: &Model, support: &Aabb, tol: f32) -> Option<Aabb> {
    let mut lo = Vec3A::ZERO;
    let mut hi = Vec3A::ZERO;
    for axis in 0..3 {
        lo[axis] = extreme(model, support, axis, false, tol)?;
        hi[axis] = extreme(model, support, axis, true, tol)?;
    }
    Some(Aabb::new(lo, hi))
}

fn extreme(model: &Model, support: &Aabb, axis: usize, max: bool, tol: f32) -> Option<f32> {
    let far = |b: &Aabb| if max { b.max[axis] } else { b.min[axis] };
    let better = |a: f32, b: f32| if max { a > b } else { a < b };
    let mut best: Option<f32> = None;
    // Children share their parent's pruned program.
    let mut stack: Vec<(Aabb, Rc<Program>)> = vec![(*support, Rc::new(model.program().clone()))];
    while let Some((cell, prog)) = stack.pop() {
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
        let c = cell.center();
        let mask: usize = (0..3)
            .filter(|&a| c[a] > cell.min[a] && c[a] < cell.max[a])
            .map(|a| 1 << a)
            .sum();
        // A cell wholly inside reaches its far face (as its most extreme sub-cell would): no
        // need to subdivide it.
        if iv.lo > ISO || (cell.max - cell.min).max_element() <= tol || mask == 0 {
            best = Some(far(&cell));
            continue;
        }
        let child_prog = Rc::new(prog.prune_with(model, &bounds));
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
    best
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
}
