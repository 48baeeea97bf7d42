//! Ball painting: every interior voxel takes the diameter of the largest ridge ball that
//! contains it, τ(x) = 2·max{ r(y) : |x − c(y)| ≤ r(y) + slack }, and at least its own ball,
//! 2·D(x).
//!
//! The balls are sorted by decreasing radius (ties by centre, so the order is fixed) and
//! painted "first wins": a voxel keeps the first ball that reaches it. The work is split
//! into units of 32×128×128 voxels, each a contiguous run of leaves in VDB file order, and
//! the units are painted in parallel, each with the balls that reach it (in the same sorted
//! order). A unit counts the unpainted voxels of each leaf and skips the leaves already
//! painted, so a ball costs its volume only where it paints something and otherwise the
//! leaves it overlaps; a unit stops as soon as all its interior voxels are painted. Memory:
//! the balls, one list of ball indices per unit (≈ the balls again) and a byte per voxel of
//! the unit.
//!
//! The few voxels that no ball reaches (next to the surface, where the ball centres sampled
//! on the medial surface leave a gap wider than the slack) are cleaned up afterwards: each
//! takes the largest thickness of its ball-painted 26-neighbours when that is more than its
//! own ball, as Fiji's `Clean_Up_Local_Thickness` repairs the boundary voxels.

use std::collections::HashMap;

use glam::IVec3;
use rayon::prelude::*;

use super::ridge::Ball;
use crate::grid::{Grid, LEAF_SIZE, leaf_offset};

/// Edge of a paint unit along x (voxels); along y and z it is 128.
const UNIT_X: i32 = 32;
const UNIT_YZ: i32 = 128;

#[inline]
fn unit_key(p: IVec3) -> [i32; 3] {
    [
        p.x & !(UNIT_X - 1),
        p.y & !(UNIT_YZ - 1),
        p.z & !(UNIT_YZ - 1),
    ]
}

/// Per voxel (linear index of `dist`): thickness in voxels (2·radius; for saturated voxels
/// the lower bound 2·limit; 0 outside) and the saturated flag.
pub(super) struct Painted {
    pub tau: Vec<f32>,
    pub saturated: Vec<bool>,
    /// Interior voxels that no ball reached (sorted linear indices).
    pub uncovered: Vec<usize>,
}

/// Paints `balls` (sorted here) into the interior voxels of `dist` (see the module doc).
pub(super) fn paint(dist: &Grid<f32>, balls: &mut [Ball], limit: f32, slack: f32) -> Painted {
    balls.sort_unstable_by(|a, b| {
        b.r.total_cmp(&a.r)
            .then(a.c.x.total_cmp(&b.c.x))
            .then(a.c.y.total_cmp(&b.c.y))
            .then(a.c.z.total_cmp(&b.c.z))
            .then(b.saturated.cmp(&a.saturated))
    });
    // Units: maximal runs of consecutive leaves with one key (file order makes each key one run).
    let nl = dist.leaf_count();
    let mut units: Vec<(IVec3, usize, usize)> = Vec::new();
    let mut index: HashMap<[i32; 3], usize> = HashMap::new();
    for li in 0..nl {
        let k = unit_key(dist.leaf(li).origin());
        match units.last_mut() {
            Some(u) if unit_key(u.0) == k => u.2 = li + 1,
            _ => {
                debug_assert!(!index.contains_key(&k), "leaves not in file order");
                index.insert(k, units.len());
                units.push((IVec3::from_array(k), li, li + 1));
            }
        }
    }
    // Ball lists per unit, in ball order. A ball's box is walked unit by unit (in i64, so
    // that a radius taken from a garbage distance cannot wrap the walk) when it spans fewer
    // unit keys than there are units, and otherwise the units are tested one by one: the
    // work per ball is bounded by the number of units whatever its radius.
    let mut lists: Vec<Vec<u32>> = vec![Vec::new(); units.len()];
    for (bi, b) in balls.iter().enumerate() {
        let re = b.r + slack;
        let lo = (b.c - re).ceil().as_ivec3();
        let hi = (b.c + re).floor().as_ivec3();
        let k0 = unit_key(lo);
        let span = |a: i32, b: i32, step: i32| {
            if b < a {
                0
            } else {
                (b as i64 - a as i64) / step as i64 + 1
            }
        };
        let keys = span(k0[0], hi.x, UNIT_X)
            .saturating_mul(span(k0[1], hi.y, UNIT_YZ))
            .saturating_mul(span(k0[2], hi.z, UNIT_YZ));
        if keys > units.len() as i64 {
            let extent = IVec3::new(UNIT_X - 1, UNIT_YZ - 1, UNIT_YZ - 1);
            for (u, list) in units.iter().zip(lists.iter_mut()) {
                let (ulo, uhi) = (u.0, u.0 + extent);
                if !(ulo.cmpgt(hi).any() || uhi.cmplt(lo).any()) {
                    list.push(bi as u32);
                }
            }
            continue;
        }
        let mut x = k0[0] as i64;
        while x <= hi.x as i64 {
            let mut y = k0[1] as i64;
            while y <= hi.y as i64 {
                let mut z = k0[2] as i64;
                while z <= hi.z as i64 {
                    if let Some(&u) = index.get(&[x as i32, y as i32, z as i32]) {
                        lists[u].push(bi as u32);
                    }
                    z += UNIT_YZ as i64;
                }
                y += UNIT_YZ as i64;
            }
            x += UNIT_X as i64;
        }
    }

    let n = dist.linear_len();
    let mut tau = vec![0.0f32; n];
    let mut saturated = vec![false; n];
    // Split the outputs into one slice pair per unit.
    let mut work = Vec::with_capacity(units.len());
    {
        let (mut t_rest, mut s_rest) = (&mut tau[..], &mut saturated[..]);
        for (u, list) in units.iter().zip(&lists) {
            let len = (u.2 - u.1) * LEAF_SIZE;
            let (t, tr) = t_rest.split_at_mut(len);
            let (s, sr) = s_rest.split_at_mut(len);
            t_rest = tr;
            s_rest = sr;
            work.push((*u, list, t, s));
        }
    }
    let uncovered: Vec<Vec<usize>> = work
        .into_par_iter()
        .map(|((origin, l0, l1), list, t, s)| {
            paint_unit(dist, balls, list, origin, l0, l1, t, s, limit, slack)
        })
        .collect();
    let mut painted = Painted {
        tau,
        saturated,
        uncovered: uncovered.into_iter().flatten().collect(),
    };
    clean_up(dist, &mut painted);
    painted
}

#[allow(clippy::too_many_arguments)]
fn paint_unit(
    dist: &Grid<f32>,
    balls: &[Ball],
    list: &[u32],
    origin: IVec3,
    l0: usize,
    l1: usize,
    tau: &mut [f32],
    sat: &mut [bool],
    limit: f32,
    slack: f32,
) -> Vec<usize> {
    let cells = IVec3::new(UNIT_X / 8, UNIT_YZ / 8, UNIT_YZ / 8);
    let mut table = vec![u32::MAX; (cells.x * cells.y * cells.z) as usize];
    let slot = |c: IVec3| ((c.x * cells.y + c.y) * cells.z + c.z) as usize;
    let mut done = vec![true; (l1 - l0) * LEAF_SIZE];
    let mut left = vec![0u16; l1 - l0];
    let mut remaining = 0usize;
    for li in l0..l1 {
        let leaf = dist.leaf(li);
        table[slot((leaf.origin() - origin) / 8)] = (li - l0) as u32;
        let base = (li - l0) * LEAF_SIZE;
        for (o, &d) in leaf.values().iter().enumerate() {
            if d > 0.0 {
                if d >= limit {
                    tau[base + o] = 2.0 * limit;
                    sat[base + o] = true;
                } else {
                    done[base + o] = false;
                    left[li - l0] += 1;
                    remaining += 1;
                }
            }
        }
    }
    let ulo = origin;
    let uhi = origin + IVec3::new(UNIT_X - 1, UNIT_YZ - 1, UNIT_YZ - 1);
    for &bi in list {
        if remaining == 0 {
            break;
        }
        let b = balls[bi as usize];
        let re = b.r + slack;
        let re2 = re * re;
        let lo = (b.c - re).ceil().as_ivec3().max(ulo);
        let hi = (b.c + re).floor().as_ivec3().min(uhi);
        if lo.cmpgt(hi).any() {
            continue;
        }
        let value = if b.saturated { 2.0 * limit } else { 2.0 * b.r };
        let clo = (lo - origin) / 8;
        let chi = (hi - origin) / 8;
        for cx in clo.x..=chi.x {
            for cy in clo.y..=chi.y {
                for cz in clo.z..=chi.z {
                    let c = IVec3::new(cx, cy, cz);
                    let local = table[slot(c)];
                    if local == u32::MAX || left[local as usize] == 0 {
                        continue;
                    }
                    let base = local as usize * LEAF_SIZE;
                    let vlo = (origin + c * 8).max(lo);
                    let vhi = (origin + c * 8 + IVec3::splat(7)).min(hi);
                    for x in vlo.x..=vhi.x {
                        let dx = x as f32 - b.c.x;
                        let rx = re2 - dx * dx;
                        if rx < 0.0 {
                            continue;
                        }
                        for y in vlo.y..=vhi.y {
                            let dy = y as f32 - b.c.y;
                            let ry = rx - dy * dy;
                            if ry < 0.0 {
                                continue;
                            }
                            let w = ry.sqrt();
                            let z0 = ((b.c.z - w).ceil() as i32).max(vlo.z);
                            let z1 = ((b.c.z + w).floor() as i32).min(vhi.z);
                            for z in z0..=z1 {
                                let k = base + leaf_offset(IVec3::new(x, y, z));
                                if !done[k] {
                                    done[k] = true;
                                    tau[k] = value;
                                    sat[k] = b.saturated;
                                    left[local as usize] -= 1;
                                    remaining -= 1;
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    // Every voxel is at least as thick as its own ball; the voxels no ridge ball reached
    // are listed (linear indices) for the clean-up.
    let mut uncovered = Vec::new();
    for li in l0..l1 {
        let base = (li - l0) * LEAF_SIZE;
        for (o, &d) in dist.leaf(li).values().iter().enumerate() {
            let k = base + o;
            if d > 0.0 && !sat[k] {
                tau[k] = tau[k].max(2.0 * d);
                if !done[k] {
                    uncovered.push(l0 * LEAF_SIZE + k);
                }
            }
        }
    }
    uncovered
}

/// The clean-up of the voxels that no ridge ball reached (a few, next to the surface, where
/// the ball centres sampled on the medial surface leave a gap): each takes the largest
/// thickness among its ball-painted 26-neighbours, if that is more than its own ball (as
/// Fiji's `Clean_Up_Local_Thickness` repairs the voxels at the boundary).
fn clean_up(dist: &Grid<f32>, painted: &mut Painted) {
    let list = &painted.uncovered;
    let updates: Vec<(usize, f32)> = list
        .par_iter()
        .filter_map(|&u| {
            let p = dist.linear_coord(u);
            let mut best = 0.0f32;
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let Some(j) = dist.linear_index(p + IVec3::new(dx, dy, dz)) else {
                            continue;
                        };
                        if dist.value_at(j) > 0.0
                            && !painted.saturated[j]
                            && list.binary_search(&j).is_err()
                        {
                            best = best.max(painted.tau[j]);
                        }
                    }
                }
            }
            (best > painted.tau[u]).then_some((u, best))
        })
        .collect();
    for (u, v) in updates {
        painted.tau[u] = v;
    }
}
