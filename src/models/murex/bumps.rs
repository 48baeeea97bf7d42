//! Bumps, the beaded axial riblets between varices (§10.4.3, eq 10.13–10.16).

use glam::DVec3;
use rand::Rng;
use rand_distr::{Distribution, Normal};

use super::params::MurexParams;
use super::{BUMP_STREAM, color, part, rng_for, section_index};
use crate::blobtree::{Invalid, Node};

/// B_bump = f_scale(s_x, s_y, s_z)(B_point) (eq 10.13), B_point of visible radius
/// `bump_radius`.
pub fn bump(p: &MurexParams, scale: [f64; 3]) -> Result<Node, Invalid> {
    Node::try_point([0.0; 3], p.bump_radius)?
        .with_part(part::BUMP)
        .with_color(color::BUMP)
        .try_scale(scale)
}

/// (s'_x, s'_y, s'_z) = (normal(s_x, s_x/10), normal(s_y, s_y/10), normal(s_z, s_z/10))
/// (eq 10.16), σ = `bump_jitter`·s, times the polar relief 1 + `bump_polar_boost`·|sin α| of
/// a bump at angle α (§10.4.3); each factor is kept ≥ s/4. An error when σ is not a finite
/// number ≥ 0 (a scale or jitter that is not).
pub fn jittered_bump_scale(
    p: &MurexParams,
    rng: &mut impl Rng,
    alpha: f64,
) -> Result<[f64; 3], Invalid> {
    let boost = 1.0 + p.bump_polar_boost * alpha.to_radians().sin().abs();
    let mut out = p.bump_scale;
    for v in &mut out {
        let s = *v;
        let jittered = if p.bump_jitter > 0.0 {
            Normal::new(s, s * p.bump_jitter)
                .map_err(|e| {
                    Invalid(format!(
                        "the bump size jitter: {e} (scale {s}, jitter {})",
                        p.bump_jitter
                    ))
                })?
                .sample(rng)
        } else {
            s
        };
        *v = jittered.max(s / 4.0) * boost;
    }
    Ok(out)
}

/// The stages of figure 10.8.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BumpStage {
    /// Left: round bumps, blended (Σ).
    Plain,
    /// Centre: scaled (1.4, 1.0, 1.5), ⊕3.
    Shaped,
    /// Right: jittered sizes (eq 10.16) and turned so the long axis follows the spiral.
    Final,
}

/// The rotation about x (degrees) that lays a bump's long axis (its local z) along the
/// helico-spiral at its place, angle α around the cross-section at distance `bump_r_a`
/// (§10.4.3): φ = atan2(u, −t_z), u the growth direction's component around the section.
fn bump_tilt(p: &MurexParams, alpha: f64) -> f64 {
    let a = alpha.to_radians();
    let at = DVec3::new(a.cos(), a.sin(), 0.0) * p.bump_r_a;
    let t = p.spiral().local_growth_direction(at);
    let u = -t.x * a.sin() + t.y * a.cos();
    u.atan2(-t.z).to_degrees()
}

/// The bump angles of whorl w: one bump per two spines, at α_2, α_4, … (eq 10.14; the
/// chapter's 1-based α_{2i} are `spine_angles[w][1]`, `[3]`, …).
pub fn bump_angles(p: &MurexParams, w: usize) -> Vec<f64> {
    p.spine_angles
        .get(w)
        .into_iter()
        .flatten()
        .skip(1)
        .step_by(2)
        .copied()
        .collect()
}

/// B_bumpset^w = Σ_{i=1}^{s_count/2} f_rot(α_2i, a_z)(f_transl(r_a, 0, 0)(B_bump)) (eq 10.14),
/// with ⊕3 in place of Σ from the centre stage of figure 10.8 on, as the text says. `None`
/// for a whorl with fewer than two spines.
pub fn bump_set(
    p: &MurexParams,
    w: usize,
    rng: &mut impl Rng,
    stage: BumpStage,
) -> Result<Option<Node>, Invalid> {
    let angles = bump_angles(p, w);
    if angles.is_empty() {
        return Ok(None);
    }
    let mut bumps = Vec::with_capacity(angles.len());
    for &alpha in &angles {
        let b = match stage {
            BumpStage::Plain => Node::try_point([0.0; 3], p.bump_radius * plain_scale(p))?
                .with_part(part::BUMP)
                .with_color(color::BUMP),
            BumpStage::Shaped => bump(p, p.bump_scale)?,
            BumpStage::Final => bump(p, jittered_bump_scale(p, rng, alpha)?)?
                .try_rotate(bump_tilt(p, alpha), [1.0, 0.0, 0.0])?,
        };
        bumps.push(
            b.try_translate([p.bump_r_a, 0.0, 0.0])?
                .try_rotate(alpha, [0.0, 0.0, 1.0])?,
        );
    }
    combine(p, stage, bumps).map(Some)
}

/// The size of a plain (unscaled) bump relative to `bump_radius`: the mean of
/// `bump_scale`, so that the plain bumps of Fig 10.8 (a) are as large as the scaled ones
/// and their sum blend shows the over-blending the chapter describes.
fn plain_scale(p: &MurexParams) -> f64 {
    p.bump_scale.iter().sum::<f64>() / 3.0
}

fn combine(p: &MurexParams, stage: BumpStage, nodes: Vec<Node>) -> Result<Node, Invalid> {
    match stage {
        BumpStage::Plain => Ok(Node::blend(nodes)),
        _ => Node::try_super_blend(p.blend_n, nodes),
    }
}

/// B_bumpsection_v^w = Σ_{i=1}^{5} P(B_bumpset^w, (3w + v − 1 + i/6)θ_varix) (eq 10.15): the
/// five bump sets between varix v − 1 and varix v, ⊕3-blended; jitter drawn from the seed's
/// stream of this section. `None` when whorl w has no bumps.
pub fn bump_section(
    p: &MurexParams,
    seed: u64,
    w: usize,
    v: usize,
) -> Result<Option<Node>, Invalid> {
    bump_section_staged(p, seed, w, v, BumpStage::Final)
}

/// [`bump_section`] at one of the stages of figure 10.8.
pub fn bump_section_staged(
    p: &MurexParams,
    seed: u64,
    w: usize,
    v: usize,
    stage: BumpStage,
) -> Result<Option<Node>, Invalid> {
    let j = section_index(p, w, v);
    let mut rng = rng_for(seed, BUMP_STREAM + j as u64);
    let s = p.spiral();
    let n = p.bump_sets;
    let mut sets = Vec::with_capacity(n);
    for i in 1..=n {
        let theta = (j.saturating_sub(1) as f64 + i as f64 / (n + 1) as f64) * p.theta_varix;
        match bump_set(p, w, &mut rng, stage)? {
            Some(b) => sets.push(s.place(b, theta)?),
            None => return Ok(None),
        }
    }
    if sets.is_empty() {
        return Ok(None);
    }
    combine(p, stage, sets).map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tilt_is_the_spiral_pitch_at_the_outer_side() {
        // At α = 0 the bump's around-section direction is local +y: the tilt is the pitch of
        // the curve traced at x = r_a, ≈ atan(g·H/D / (R/D + r_a)) ≈ 5.7° for eq 10.4.
        let p = MurexParams::default();
        let t = bump_tilt(&p, 0.0);
        let s = p.spiral();
        let g = s.rho.ln() / std::f64::consts::TAU;
        let r = 1.0 / s.size_ratio();
        let h = r / s.beta.to_radians().tan();
        let expect = (g * h / (r + p.bump_r_a - g * 0.0)).atan().to_degrees();
        assert!((t - expect).abs() < 0.05, "{t} vs {expect}");
        assert!(t > 4.0 && t < 7.0);
    }
}
