//! The shell cavity: with `wall = Some(w)` the body whorls are a tube of wall
//! thickness w (model units) instead of a solid coil.
//!
//! **Construction.** The chapter builds the body by sweeping the generating surface B_g
//! (eq 10.9) along the helico-spiral (eq 10.1–10.3) with P(B, θ) (eq 10.6), as a blend of
//! point instances of visible radius `g_point_radius`·D(θ) (eq 10.7–10.8). The cavity is the
//! same sweep with B_g's point shrunk by the wall: along the spiral centre curve, its radius
//! at θ is r_body(θ) − w, where r_body(θ) is the radius of the *blended* body tube (the sum of
//! the neighbouring instances' Wyvill fields, eq 10.7, crossing the iso-value), measured
//! outward in the section plane. Since the blended tube bulges between the instances, using
//! the blended radius rather than `g_point_radius`·D keeps the outer wall at w everywhere.
//! The swept cavity is a union of tapered segments between nodes a few degrees apart on the
//! spiral (a union, so the cavity does not bulge where segments meet and neighbouring whorls'
//! cavities never blend through the wall between them). It is subtracted from B_body before
//! the aperture is cut (eq 10.20), so
//! * the aperture opens into one continuous spiral cavity, from the opening back to where
//!   the tube becomes too narrow near the apex (the cavity starts where r_body − w ≥ w: the
//!   first whorls stay solid, as a real protoconch is filled);
//! * the columella is the inner wall of the coil: where consecutive whorls touch, the wall
//!   between their cavities is the two walls together;
//! * varices, bumps and spines (eq 10.10–10.16) and the axial canal spines stay solid and
//!   blend on the outside; only what of them lies inside the tube is removed;
//! * the canal line of B_g (eq 10.9) is not hollowed: the spire's canal lines are buried in
//!   the columella and the body whorl's narrows to less than two walls toward its tip.

use glam::DVec3;

use super::params::MurexParams;
use crate::blobtree::falloff::Falloff;
use crate::blobtree::{Invalid, Node};

/// Cavity nodes per body instance spacing θ_g: the chord of a node step lies within
/// R·(1 − cos(θ_g/12)) of the spiral (under 0.1% of R for the defaults).
const NODES_PER_INSTANCE: usize = 6;

/// The radius, in model units, of the blended body tube at angle `theta`: the distance from
/// the spiral point along the section's outward direction (local +x) at which the sum of the
/// body instances' point fields (eq 10.7: instances at θ_g·n, visible radius
/// `g_point_radius`·D(θ_g·n)) equals the iso-value. The canal line and the varices are left
/// out (the canal lies on the other side of the section, a varix only thickens the wall).
pub fn body_tube_radius(p: &MurexParams, theta: f64) -> f64 {
    let s = p.spiral();
    let tg = p.theta_g();
    let total = p.section_count() * p.g_count;
    let c = s.point(theta);
    let t = theta.to_radians();
    let out = DVec3::new(t.cos(), 0.0, -t.sin());
    let u_iso = Falloff::Wyvill.iso_u();
    let field = |d: f64| -> f64 {
        let q = c + out * d;
        let n0 = (theta / tg).floor() as i64;
        let mut f = 0.0;
        for n in (n0 - 4)..=(n0 + 5) {
            if n < 1 || n as usize > total {
                continue;
            }
            let a = tg * n as f64;
            let big_r = p.g_point_radius * s.size(a) / u_iso;
            let qq = (q - s.point(a)).length_squared() / (big_r * big_r);
            if qq < 1.0 {
                f += (1.0 - qq).powi(3);
            }
        }
        f
    };
    let iso = crate::blobtree::falloff::ISO as f64;
    let d = s.size(theta);
    let (mut lo, mut hi) = (0.0, 4.0 * d * p.g_point_radius);
    if field(lo) < iso {
        return 0.0;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if field(mid) >= iso {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The cavity nodes: (θ, centre in the chapter frame, radius) from the first node where the
/// cavity is at least as wide as the wall to the end of the body (the last instance).
pub fn cavity_nodes(p: &MurexParams, wall: f64) -> Vec<(f64, DVec3, f64)> {
    let s = p.spiral();
    let step = p.theta_g() / NODES_PER_INSTANCE as f64;
    let last = (p.section_count() * p.g_count * NODES_PER_INSTANCE) as i64;
    let mut nodes = Vec::new();
    for k in NODES_PER_INSTANCE as i64..=last {
        let theta = step * k as f64;
        let r = body_tube_radius(p, theta) - wall;
        if nodes.is_empty() && r < wall {
            continue;
        }
        nodes.push((theta, s.point(theta), r.max(0.25 * wall)));
    }
    nodes
}

/// B_cavity: the union of tapered segments through [`cavity_nodes`] (chapter frame), or
/// `None` when `wall` is unset or the tube is nowhere wider than two walls.
pub fn cavity(p: &MurexParams) -> Result<Option<Node>, Invalid> {
    let Some(wall) = p.wall else {
        return Ok(None);
    };
    let nodes = cavity_nodes(p, wall);
    if nodes.len() < 2 {
        return Ok(None);
    }
    Ok(Some(Node::union(
        nodes
            .windows(2)
            .map(|w| {
                let (_, a, ra) = w[0];
                let (_, b, rb) = w[1];
                Node::try_tapered_segment(a.to_array(), b.to_array(), ra, rb)
            })
            .collect::<Result<_, _>>()?,
    )))
}

/// B_body − B_cavity: the hollow body (unchanged when `wall` is unset).
pub fn hollow(p: &MurexParams, body: Node) -> Result<Node, Invalid> {
    Ok(match cavity(p)? {
        Some(c) => Node::difference(vec![body, c]),
        None => body,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blended_tube_is_at_least_the_instance_sphere_and_self_similar() {
        let p = MurexParams::default();
        let s = p.spiral();
        let tg = p.theta_g();
        // At an instance centre the blend only adds to the instance's own sphere.
        let th = 10.0 * tg;
        assert!(body_tube_radius(&p, th) >= s.size(th) * p.g_point_radius * 0.999);
        // Self-similar: r/D is the same one whole instance spacing later (away from the ends).
        let a = body_tube_radius(&p, 30.5 * tg) / s.size(30.5 * tg);
        let b = body_tube_radius(&p, 31.5 * tg) / s.size(31.5 * tg);
        assert!((a - b).abs() < 1e-3, "{a} {b}");
    }

    #[test]
    fn unset_wall_has_no_cavity() {
        assert!(cavity(&MurexParams::default()).unwrap().is_none());
    }
}
