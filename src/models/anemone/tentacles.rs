//! Tentacles placed by spiral phyllotaxis (Vogel 1979, docs/math.md §5): the n-th sits at azimuth
//! θ_n = n·α (α the divergence, by default the golden angle) and radius r_n = c·√n on the
//! oral disc, and is a tapered line leaning outward in its own azimuthal plane, so its tip
//! has the same azimuth θ_n. Inner tentacles are short and nearly upright, outer ones longer
//! and splayed (lengths and tilts interpolate linearly in r_n between the innermost and the
//! outermost).

use glam::DVec3;

use super::params::AnemoneParams;
use super::{color, part};
use crate::blobtree::{Invalid, Node};

/// Vogel's placement of element `n`: (θ_n = n·α in radians, r_n = c·√n), with α in degrees.
pub fn phyllotaxis(n: usize, c: f64, divergence_deg: f64) -> (f64, f64) {
    (
        n as f64 * divergence_deg.to_radians(),
        c * (n as f64).sqrt(),
    )
}

/// One tentacle: where the placement put it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tentacle {
    /// Its phyllotaxis index n.
    pub n: usize,
    /// θ_n = n·α, radians (unreduced); the tentacle lies in the half plane of this azimuth,
    /// measured in the xz-plane from +x toward +z: (cos θ, ·, sin θ).
    pub azimuth: f64,
    /// r_n = c·√n, the root's distance from the column axis.
    pub radius: f64,
    /// The root, on the oral disc's mid-plane.
    pub root: DVec3,
    /// The tip.
    pub tip: DVec3,
    /// Visible radius at the root.
    pub root_radius: f64,
    /// Visible radius at the tip.
    pub tip_radius: f64,
}

impl Tentacle {
    /// The point a fraction `t` of the way from root to tip along the axis.
    pub fn along(&self, t: f64) -> DVec3 {
        self.root.lerp(self.tip, t)
    }

    /// The visible radius a fraction `t` of the way (linear taper).
    pub fn radius_at(&self, t: f64) -> f64 {
        self.root_radius + (self.tip_radius - self.root_radius) * t
    }
}

/// Every tentacle of the model, for the oral disc's mid-plane at height `disc_y`, in index
/// order n = first, first + 1, …
pub fn tentacles(p: &AnemoneParams, disc_y: f64) -> Vec<Tentacle> {
    let first = p.tentacle_first;
    let last = (first + p.tentacle_count).saturating_sub(1);
    let r_first = p.phyllotaxis_c * (first as f64).sqrt();
    let r_last = p.phyllotaxis_c * (last as f64).sqrt();
    (first..=last)
        .map(|n| {
            let (theta, r) = phyllotaxis(n, p.phyllotaxis_c, p.divergence);
            let s = if r_last > r_first {
                (r - r_first) / (r_last - r_first)
            } else {
                1.0
            };
            let len =
                p.tentacle_length_inner + s * (p.tentacle_length_outer - p.tentacle_length_inner);
            let tilt = (p.tentacle_tilt_inner
                + s * (p.tentacle_tilt_outer - p.tentacle_tilt_inner))
                .to_radians();
            let out = DVec3::new(theta.cos(), 0.0, theta.sin());
            let root = out * r + DVec3::new(0.0, disc_y, 0.0);
            let dir = out * tilt.sin() + DVec3::Y * tilt.cos();
            Tentacle {
                n,
                azimuth: theta,
                radius: r,
                root,
                tip: root + dir * len,
                root_radius: p.tentacle_radius_root,
                tip_radius: p.tentacle_radius_tip,
            }
        })
        .collect()
}

/// The primitive of one tentacle: a tapered line from root to tip.
pub fn tentacle_node(t: &Tentacle) -> Result<Node, Invalid> {
    Ok(Node::try_tapered_segment(
        t.root.to_array(),
        t.tip.to_array(),
        t.root_radius,
        t.tip_radius,
    )?
    .with_color(color::TENTACLE)
    .with_part(part::TENTACLE))
}

/// All tentacles as one node: their union (∪), so that neighbouring tentacles do not swell
/// into each other; the caller blends this with the oral disc.
pub fn tentacle_crown(ts: &[Tentacle]) -> Result<Node, Invalid> {
    Ok(Node::union(
        ts.iter().map(tentacle_node).collect::<Result<_, _>>()?,
    ))
}
