//! The aperture (§10.4.5, eq 10.17–10.21): a solid in the shape of the opening, cut from the
//! body, and the inside wall that makes the opening oval.

use super::body::{generating_surface, section_angle, whorl_section};
use super::canal::canal_line_as;
use super::cavity::hollow;
use super::params::MurexParams;
use super::{color, part};
use crate::blobtree::{Invalid, Node};

/// B_g_aperture = f_transf(B_point) + f_transf(B_cone) + f_transf(f_bend(f_taper(f_transf(
/// B_line)))) (eq 10.17): B_g's point shrunk by `aperture_shrink`, its canal line thinned by
/// `aperture_canal_shrink` (and shortened by `aperture_canal_length`), and an inverted cone
/// whose base lies `aperture_cone_reach` of the way toward the previous whorl's centre, so
/// that no material is left between the outer wall and the previous whorl.
pub fn aperture_generating_surface(p: &MurexParams) -> Result<Node, Invalid> {
    let s = p.spiral();
    let prev = s.previous_whorl_offset() * p.aperture_cone_reach;
    let (id, rgb) = (part::INSIDE_WALL, color::INSIDE_WALL);
    let mut terms = vec![
        Node::try_point([0.0; 3], p.g_point_radius * p.aperture_shrink)?
            .with_part(id)
            .with_color(rgb),
        canal_line_as(p, p.aperture_canal_shrink, p.aperture_canal_length, id, rgb)?,
    ];
    if p.aperture_cone_reach > 0.0 {
        terms.push(
            Node::try_cone(
                prev.to_array(),
                [0.0; 3],
                p.aperture_cone_radius,
                p.aperture_cone_round,
            )?
            .with_part(id)
            .with_color(rgb),
        );
    }
    Ok(Node::blend(terms))
}

/// The angle of aperture instance i: (w_count·v_count − 1)θ_varix + θ_g·i (eq 10.18).
fn aperture_angle(p: &MurexParams, i: usize) -> f64 {
    p.section_count().saturating_sub(1) as f64 * p.theta_varix + p.theta_g() * i as f64
}

/// B_apwhorl = Σ_{i=1}^{7} P(B_g_aperture, (w_count·v_count − 1)θ_varix + θ_g·i) (eq 10.18):
/// the last section's instances plus two beyond the end of the body, for a clean opening.
pub fn aperture_whorl(p: &MurexParams) -> Result<Node, Invalid> {
    let s = p.spiral();
    let g = aperture_generating_surface(p)?;
    Ok(Node::blend(
        (1..=p.aperture_count)
            .map(|i| s.place(g.clone(), aperture_angle(p, i)))
            .collect::<Result<_, _>>()?,
    ))
}

/// The sections (w, v) of the previous whorl that lie under the aperture: those whose angle
/// span meets the aperture's span moved back one full turn (360°), widened by 2θ_g each side,
/// never one that the aperture itself covers. This is how eq 10.19's garbled "Σ_{v}
/// B_whorl^{w_count v − 1}" ("the second to last whorl") is read: with the defaults the
/// aperture spans 2343°–2482°, so the protected sections are (5, 2), (5, 3) and (6, 1)
/// (1856°–2204°); whorl 5 alone (1740°–2088°) would leave the last 80° of the opening free
/// to cut into the columella.
pub fn aperture_protected_sections(p: &MurexParams) -> Vec<(usize, usize)> {
    let first = aperture_angle(p, 1);
    let last = aperture_angle(p, p.aperture_count);
    let margin = 2.0 * p.theta_g();
    let (lo, hi) = (first - 360.0 - margin, last - 360.0 + margin);
    let mut out = Vec::new();
    for w in 0..p.w_count {
        for v in 1..=p.v_count {
            let a = section_angle(p, w, v, 0);
            let b = section_angle(p, w, v, p.g_count);
            if b > lo && a < hi && b < first - p.theta_g() {
                out.push((w, v));
            }
        }
    }
    out
}

/// B_aperture = B_apwhorl − Σ B_whorl (previous whorl) (eq 10.19), the sections of
/// [`aperture_protected_sections`] summed as in the equation.
pub fn aperture(p: &MurexParams) -> Result<Node, Invalid> {
    let ap = aperture_whorl(p)?;
    let g = generating_surface(p)?;
    let prev: Vec<Node> = aperture_protected_sections(p)
        .into_iter()
        .map(|(w, v)| whorl_section(p, &g, w, v))
        .collect::<Result<_, _>>()?;
    Ok(if prev.is_empty() {
        ap
    } else {
        Node::difference(vec![ap, Node::blend(prev)])
    })
}

/// B_bodywithaperture = B_body − B_aperture (eq 10.20): the opening cut, before the inside
/// wall.
pub fn body_with_opening(p: &MurexParams, body: Node) -> Result<Node, Invalid> {
    Ok(Node::difference(vec![body, aperture(p)?]))
}

/// B_insidewall: the inner (parietal) lip that makes the opening oval (§10.4.5, eq 10.21;
/// the chapter gives no construction, this one is ours). A plate of blended ellipsoids, one
/// at each of the last `inside_wall_count` instances of the last section (semi-axes
/// `inside_wall_size`, centred at `inside_wall_center` of the section frame, on the axis
/// side of the tube), intersected with that section's own tube (B_g's point and canal line,
/// eq 10.9, at the same instances), so the wall fills the axis side of the opening and the
/// start of the canal's bore but never stands outside the shell. What the aperture removed
/// and the wall does not give back is the opening: bounded by the outer lip on the outside
/// and the plate's curved face on the axis side, it is an oval taller (along the axis) than
/// wide, as the chapter's "smallish, oval aperture". `None` for a count of 0.
pub fn inside_wall(p: &MurexParams) -> Result<Option<Node>, Invalid> {
    if p.inside_wall_count == 0 {
        return Ok(None);
    }
    let s = p.spiral();
    let (id, rgb) = (part::INSIDE_WALL, color::INSIDE_WALL);
    let [cx, cy] = p.inside_wall_center;
    let plate = Node::point([0.0; 3], 1.0)
        .with_part(id)
        .with_color(rgb)
        .try_scale(p.inside_wall_size)?
        .try_translate([cx, cy, 0.0])?;
    let tube = Node::blend(vec![
        Node::try_point([0.0; 3], p.g_point_radius)?
            .with_part(id)
            .with_color(rgb),
        canal_line_as(p, 1.0, 1.0, id, rgb)?,
    ]);
    let first = p.g_count.saturating_sub(p.inside_wall_count) + 1;
    let at = |n: &Node| -> Result<Node, Invalid> {
        Ok(Node::blend(
            (first..=p.g_count)
                .map(|i| s.place(n.clone(), aperture_angle(p, i)))
                .collect::<Result<_, _>>()?,
        ))
    };
    Ok(Some(Node::intersection(vec![at(&plate)?, at(&tube)?])))
}

/// (B_body − B_aperture) ∪ B_insidewall (eq 10.21). With `wall` set (a hollow body) the
/// inside wall is hollowed by the same cavity ([`hollow`]), so it narrows the opening in
/// the shell's wall but never fills the cavity behind it.
pub fn body_with_aperture(p: &MurexParams, body: Node) -> Result<Node, Invalid> {
    let cut = body_with_opening(p, body)?;
    Ok(match inside_wall(p)? {
        Some(wall) => Node::union(vec![cut, hollow(p, wall)?]),
        None => cut,
    })
}
