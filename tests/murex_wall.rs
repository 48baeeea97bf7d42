//! The hollow murex (`wall`), checked on the sampled level set, with expected values
//! from the construction's own definition (the wall thickness asked for, the spiral of
//! eq 10.1–10.3), never from Whorl's earlier output:
//! * `wall` unset (or `wall=none`) is the tree of eq 10.23 exactly as the chapter's pieces
//!   assemble it without a cavity;
//! * the cavity is one continuous spiral: a flood fill of the complement, started in the
//!   opening of the aperture and kept inside the body tube, reaches every cavity node from the
//!   aperture back to the first hollow whorl, and the complement inside the tube has no
//!   sealed void;
//! * the wall's median local thickness, on the body's outer half away from the varices (the
//!   model built without bumps, whose solid sculpture thickens the wall), is within 10 % of
//!   `wall`;
//! * a cross-section (`whorl::render::section`) of the hollow shell through its axis shows
//!   the cavity: along the cut, inside the tube, the cut solid is empty where the cavity is.

use std::collections::VecDeque;
use std::sync::OnceLock;

use glam::{DQuat, DVec3, IVec3};
use whorl::blobtree::Node;
use whorl::level_set::LevelSet;
use whorl::level_set::thickness::{ThicknessOptions, thickness};
use whorl::models::murex::{
    self, MurexParams, axial_spine_rows, body, body_with_aperture, cavity_nodes, end_angle, part,
};
use whorl::{BuildOptions, ModelSpec};

/// The wall of the tests (model units) and the resolution: about 4 voxels across the wall.
const WALL: f64 = 0.08;
const RES: u32 = 256;

fn params() -> MurexParams {
    let mut p = MurexParams::default();
    p.set_assignment("textures=false").unwrap();
    // No bumps: they are solid sculpture on the outside and would thicken the wall they sit on.
    p.set_assignment("bump_sets=0").unwrap();
    p.set_assignment(&format!("wall={WALL}")).unwrap();
    p
}

/// The hollow murex, sampled once for every test of this file.
fn hollow() -> &'static LevelSet {
    static LS: OnceLock<LevelSet> = OnceLock::new();
    LS.get_or_init(|| {
        let spec = ModelSpec::node("murex", murex::murex(&params(), 1).unwrap());
        whorl::build(&spec, &BuildOptions::at_resolution(RES).band(3.0))
            .unwrap()
            .into_level_set()
    })
}

/// Chapter frame → the upright frame of `murex::upright` (180° about x, then `end` about y).
fn to_upright(p: &MurexParams, q: DVec3) -> DVec3 {
    let e = end_angle(p).rem_euclid(360.0).to_radians();
    DQuat::from_rotation_y(e) * (DQuat::from_rotation_x(std::f64::consts::PI) * q)
}

fn from_upright(p: &MurexParams, q: DVec3) -> DVec3 {
    let e = end_angle(p).rem_euclid(360.0).to_radians();
    DQuat::from_rotation_x(-std::f64::consts::PI) * (DQuat::from_rotation_y(-e) * q)
}

#[test]
fn unset_wall_is_the_solid_model() {
    let mut p = MurexParams::default();
    assert_eq!(p.wall, None);
    p.set_assignment("wall=0.04").unwrap();
    assert_eq!(p.wall, Some(0.04));
    p.set_assignment("wall=none").unwrap();
    assert_eq!(p, MurexParams::default());
    assert!(
        MurexParams::default()
            .set_assignment("wall=-1")
            .unwrap_err()
            .to_string()
            .contains("wall")
    );
    // Eq 10.23 assembled from the chapter's pieces, with no cavity.
    let q = MurexParams::default();
    let shell = body_with_aperture(&q, body(&q, 1).unwrap()).unwrap();
    let rows = axial_spine_rows(&q, 1).unwrap().unwrap();
    let textures = whorl::blobtree::shell_textures();
    let by_hand = murex::upright(
        Node::blend(vec![shell, rows.texture_f(textures.canal_spines)]),
        end_angle(&q),
    )
    .unwrap();
    assert!(murex::murex(&p, 1).unwrap() == by_hand);
}

/// The sign of φ over the active box grown by 2 voxels: (outside?, dims, lower corner).
fn outside_mask(ls: &LevelSet) -> (Vec<bool>, IVec3, IVec3) {
    let (lo, hi) = ls.surface().active_bbox().unwrap();
    let (lo, hi) = (lo - IVec3::splat(2), hi + IVec3::splat(2));
    let n = hi - lo + IVec3::ONE;
    let mut out = vec![false; (n.x * n.y * n.z) as usize];
    let mut acc = ls.surface().accessor();
    for x in 0..n.x {
        for y in 0..n.y {
            for z in 0..n.z {
                out[((x * n.y + y) * n.z + z) as usize] = acc.get(lo + IVec3::new(x, y, z)) > 0.0;
            }
        }
    }
    (out, n, lo)
}

/// 6-connected flood fill over `open` voxels from `seeds`.
fn flood(open: &[bool], n: IVec3, seeds: &[IVec3]) -> Vec<bool> {
    let idx = |c: IVec3| ((c.x * n.y + c.y) * n.z + c.z) as usize;
    let inside = |c: IVec3| c.cmpge(IVec3::ZERO).all() && c.cmplt(n).all();
    let mut seen = vec![false; open.len()];
    let mut q: VecDeque<IVec3> = VecDeque::new();
    for &s in seeds {
        if inside(s) && open[idx(s)] && !seen[idx(s)] {
            seen[idx(s)] = true;
            q.push_back(s);
        }
    }
    while let Some(c) = q.pop_front() {
        for d in [
            IVec3::X,
            IVec3::NEG_X,
            IVec3::Y,
            IVec3::NEG_Y,
            IVec3::Z,
            IVec3::NEG_Z,
        ] {
            let m = c + d;
            if inside(m) && open[idx(m)] && !seen[idx(m)] {
                seen[idx(m)] = true;
                q.push_back(m);
            }
        }
    }
    seen
}

#[test]
fn the_cavity_is_one_spiral_reached_from_the_aperture() {
    let p = params();
    let ls = hollow();
    let h = ls.voxel_size();
    let (outside, n, lo) = outside_mask(ls);
    let idx = |c: IVec3| ((c.x * n.y + c.y) * n.z + c.z) as usize;
    let to_voxel = |q: DVec3| (to_upright(&p, q) / h).round().as_ivec3() - lo;
    let nodes = cavity_nodes(&p, WALL);
    assert!(nodes.len() > 100);
    // The cavity as built: the union of the balls about the nodes.
    let mut tube = vec![false; outside.len()];
    for &(_, c, r) in &nodes {
        let centre = to_upright(&p, c) / h - lo.as_dvec3();
        let rr = r / h;
        let b0 = (centre - DVec3::splat(rr))
            .floor()
            .as_ivec3()
            .max(IVec3::ZERO);
        let b1 = (centre + DVec3::splat(rr))
            .ceil()
            .as_ivec3()
            .min(n - IVec3::ONE);
        for x in b0.x..=b1.x {
            for y in b0.y..=b1.y {
                for z in b0.z..=b1.z {
                    let v = IVec3::new(x, y, z);
                    if (v.as_dvec3() - centre).length() <= rr {
                        tube[idx(v)] = true;
                    }
                }
            }
        }
    }
    let open: Vec<bool> = outside.iter().zip(&tube).map(|(&o, &t)| o && t).collect();
    // Seed in the opening: the last node (the end of the body, inside the aperture).
    let (_, last, _) = *nodes.last().unwrap();
    let seen = flood(&open, n, &[to_voxel(last)]);
    // Every node wide enough to hold a voxel is reached, back to the first hollow whorl.
    let mut missed = Vec::new();
    for &(theta, c, r) in &nodes {
        if r >= 1.5 * h && !seen[idx(to_voxel(c))] {
            missed.push(theta);
        }
    }
    let first = nodes.iter().find(|(_, _, r)| *r >= 1.5 * h).unwrap().0;
    println!(
        "{} cavity nodes from θ = {first:.0}° to {:.0}°, {} not reached from the aperture",
        nodes.len(),
        last_theta(&nodes),
        missed.len()
    );
    assert!(missed.is_empty(), "nodes not reached: {missed:?}");
    assert!(
        last_theta(&nodes) - first > 3.0 * 360.0,
        "the cavity spans the whorls"
    );
    // No sealed void: every outside voxel is reached from the box boundary.
    let mut boundary = Vec::new();
    for x in 0..n.x {
        for y in 0..n.y {
            boundary.push(IVec3::new(x, y, 0));
            boundary.push(IVec3::new(x, y, n.z - 1));
        }
    }
    let ext = flood(&outside, n, &boundary);
    let sealed = outside
        .iter()
        .zip(&ext)
        .filter(|(o, e)| **o && !**e)
        .count();
    let sealed_in_tube = (0..outside.len()).filter(|&i| open[i] && !ext[i]).count();
    let cavity = open.iter().filter(|&&o| o).count();
    let reached = seen.iter().filter(|&&s| s).count();
    println!(
        "{cavity} cavity voxels, {reached} reached from the aperture; {sealed} outside voxels sealed off, {sealed_in_tube} of them inside the cavity (the rest lie outside the cavity)"
    );
    // One component: the whole open cavity is reached from the aperture, and none is sealed.
    assert_eq!(
        reached, cavity,
        "parts of the cavity not reached from the aperture"
    );
    assert_eq!(sealed_in_tube, 0, "a sealed void inside the cavity");
}

fn last_theta(nodes: &[(f64, DVec3, f64)]) -> f64 {
    nodes.last().unwrap().0
}

#[test]
fn the_wall_median_is_the_wall_away_from_the_varices() {
    let p = params();
    let ls = hollow();
    let h = ls.voxel_size();
    let t = thickness(ls, &ThicknessOptions::default()).unwrap();
    let nodes = cavity_nodes(&p, WALL);
    let start = nodes[0].0;
    let mut part_acc = ls.part().accessor();
    let mut values = Vec::new();
    for s in t.surface.iter().step_by(3) {
        let ijk = IVec3::from_array(s.ijk);
        if s.saturated || part_acc.get(ijk) != part::BODY {
            continue;
        }
        let q = from_upright(&p, ijk.as_dvec3() * h);
        let (theta, c, r) = nodes
            .iter()
            .copied()
            .min_by(|a, b| {
                (q - a.1)
                    .length_squared()
                    .total_cmp(&(q - b.1).length_squared())
            })
            .unwrap();
        // On this whorl's tube (its cavity face or its outer face), not the canal.
        if (q - c).length() > r + WALL + 3.0 * h || theta < start + 360.0 {
            continue;
        }
        let phase = theta.rem_euclid(p.theta_varix);
        let to_varix = phase.min(p.theta_varix - phase);
        if to_varix < p.theta_varix / 4.0 {
            continue;
        }
        // The direction from the tube centre in the section frame: local +x is outward.
        let tr = theta.to_radians();
        let out = DVec3::new(tr.cos(), 0.0, -tr.sin());
        // The outer half of the tube: where it touches no other whorl (toward the axis the
        // wall it shares with the previous whorl, the columella, is two walls thick).
        if (q - c).normalize().dot(out) < 0.3 {
            continue;
        }
        values.push(s.thickness as f64);
    }
    values.sort_by(f64::total_cmp);
    assert!(values.len() > 2000, "{} wall points", values.len());
    let median = values[values.len() / 2];
    println!(
        "{} wall points, median thickness {median:.4} (wall {WALL}, voxel {h:.4}), quartiles {:.4} {:.4}",
        values.len(),
        values[values.len() / 4],
        values[3 * values.len() / 4]
    );
    assert!(
        (median - WALL).abs() <= 0.1 * WALL,
        "median {median} vs wall {WALL}"
    );
}

#[test]
fn a_section_through_the_axis_opens_the_cavity() {
    use whorl::render::RenderGrids;
    use whorl::render::{Plane, section};
    let p = params();
    let ls = hollow();
    let h = ls.voxel_size();
    let grids = RenderGrids::level_set(ls);
    let cut = section(
        &grids,
        &[Plane {
            point: DVec3::ZERO,
            normal: DVec3::Z,
        }],
    );
    let mut a = ls.surface().accessor();
    let mut b = cut.accessor();
    let (mut kept, mut removed, mut hollow_on_cut) = (0, 0, 0);
    for &(_, c, r) in cavity_nodes(&p, WALL).iter().step_by(5) {
        let u = to_upright(&p, c);
        let v = (u / h).round().as_ivec3();
        let inside_cut = b.get(v) < 0.0;
        let inside = a.get(v) < 0.0;
        // The cut solid is the solid on the kept side (z < 0) and nothing beyond.
        if u.z > 2.0 * h {
            assert!(!inside_cut, "solid left beyond the plane at {u}");
            removed += 1;
        } else if u.z < -2.0 * h {
            assert_eq!(inside_cut, inside, "the kept side is unchanged at {u}");
            kept += 1;
        }
        // The cavity centre is never solid, before or after the cut.
        if r > 2.0 * h {
            assert!(!inside && !inside_cut);
            hollow_on_cut += 1;
        }
    }
    assert!(kept > 10 && removed > 10 && hollow_on_cut > 10);
}
