//! Varices (§10.4.2): curving spines (eq 10.10) on a toroidal ridge, super-elliptically
//! blended (eq 10.11), placed at the end of each section (eq 10.12).

use super::params::MurexParams;
use super::{color, part, section_index};
use crate::blobtree::{Invalid, Node};

/// B_line (eq 10.5): the unit line, a segment from the origin to (0, 1, 0), with visible
/// radius `radius`.
pub fn b_line(radius: f64) -> Result<Node, Invalid> {
    Node::try_segment([0.0; 3], [0.0, 1.0, 0.0], radius)
}

/// B_spine_i^w = f_bend(30, 4) · f_rot(−90, a_z) · f_taperZ(8/δ) · f_taperX(4/δ) ·
/// f_scale(1, δ, 3) · B_line (eq 10.10): a spine of length δ along +x curling toward +y, its
/// base 3× wider along z (the spiral, once placed) and its tip of the same thickness
/// whatever δ (the taper is inversely proportional to the length). The chapter's constants
/// are the parameters `spine_bend_*`, `spine_taper_*` and `spine_z_scale`.
pub fn spine(p: &MurexParams, delta: f64) -> Result<Node, Invalid> {
    spine_shaped(p, delta, true)
}

/// [`spine`], or with `shaped` false the plain bent tapered line of figure 10.7 (left and
/// centre): no z-scale, equal taper along x and z.
fn spine_shaped(p: &MurexParams, delta: f64, shaped: bool) -> Result<Node, Invalid> {
    let (zs, tz) = if shaped {
        (p.spine_z_scale, p.spine_taper_z)
    } else {
        (1.0, p.spine_taper_x)
    };
    let line = b_line(p.spine_radius)?
        .with_part(part::VARIX)
        .with_color(color::VARIX)
        .try_scale([1.0, delta, zs])?
        .try_taper(p.spine_taper_x / delta, tz / delta)?
        .rotate(-90.0, [0.0, 0.0, 1.0]);
    if p.spine_bend_degrees != 0.0 {
        line.try_bend(p.spine_bend_degrees, p.spine_bend_distance)
    } else {
        Ok(line)
    }
}

/// The stages of figure 10.7.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarixStage {
    /// Left: bent tapered lines placed as curved spines, blended (Σ).
    Spines,
    /// Centre: plus the circle primitive's toroidal ridge (Σ).
    Ridge,
    /// Right: spines scaled and tapered more along z, everything ⊕3 (eq 10.11).
    Final,
}

/// B_varix^w = f_transf(B_circle) ⊕3 ⊕3_{i=1}^{s_count} f_rot(α_i, a_z)(f_transl(r_a, 0,
/// 0)(B_spine_i^w)) (eq 10.11), in the section frame: the ridge is a circle of radius
/// `ridge_ring_radius` around the cross-section (in the xy-plane).
pub fn varix_base(p: &MurexParams, w: usize) -> Result<Node, Invalid> {
    varix_base_staged(p, w, VarixStage::Final)
}

/// [`varix_base`] at one of the stages of figure 10.7.
pub fn varix_base_staged(p: &MurexParams, w: usize, stage: VarixStage) -> Result<Node, Invalid> {
    let shaped = stage == VarixStage::Final;
    let mut parts: Vec<Node> = Vec::new();
    if stage != VarixStage::Spines || p.s_count(w) == 0 {
        parts.push(
            Node::try_circle(
                [0.0; 3],
                [0.0, 0.0, 1.0],
                p.ridge_ring_radius,
                p.ridge_radius,
            )?
            .with_part(part::VARIX)
            .with_color(color::VARIX),
        );
    }
    let (angles, sizes) = (p.spine_angles.get(w), p.spine_sizes.get(w));
    for (&alpha, &delta) in angles
        .into_iter()
        .flatten()
        .zip(sizes.into_iter().flatten())
    {
        parts.push(
            spine_shaped(p, delta, shaped)?
                .try_translate([p.r_a, 0.0, 0.0])?
                .try_rotate(alpha, [0.0, 0.0, 1.0])?,
        );
    }
    if shaped {
        Node::try_super_blend(p.blend_n, parts)
    } else {
        Ok(Node::blend(parts))
    }
}

/// The angle of varix `v` (1-based) of whorl `w` (0-based): (3w + v)θ_varix, the end of
/// section (w, v).
pub fn varix_angle(p: &MurexParams, w: usize, v: usize) -> f64 {
    section_index(p, w, v) as f64 * p.theta_varix
}

/// B_varix_v^w = P(B_varix^w, (3w + v)θ_varix) (eq 10.12).
pub fn varix(p: &MurexParams, w: usize, v: usize) -> Result<Node, Invalid> {
    p.spiral().place(varix_base(p, w)?, varix_angle(p, w, v))
}
