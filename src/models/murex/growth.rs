//! The helico-spiral angle θ of growth at a point of the shell: how far along the coil a
//! point lies (the thickness profile of `whorl thickness --profile` is drawn against it).

use glam::{DQuat, DVec3};

use super::{HelicoSpiral, MurexParams, end_angle};

/// The rotation [`super::upright`] applies (chapter frame → world): 180° about x, then
/// `end_theta` about y.
pub fn upright_rotation(end_theta: f64) -> DQuat {
    DQuat::from_rotation_y(end_theta.rem_euclid(360.0).to_radians())
        * DQuat::from_rotation_x(std::f64::consts::PI)
}

/// θ of growth for world points of the upright murex of some parameters. A point is taken
/// back to the chapter frame (the inverse of [`upright_rotation`]); its angle about the shell
/// axis gives θ modulo 360°, and the whorl it lies in is the turn whose spiral centre (eq
/// 10.1–10.2) is nearest in units of that turn's tube size D(θ) (eq 10.3).
#[derive(Clone, Debug)]
pub struct GrowthAngle {
    spiral: HelicoSpiral,
    /// θ of the body's end (the aperture's lip).
    end: f64,
    /// The rotation from the upright (world) frame back to the chapter frame.
    to_chapter: DQuat,
}

impl GrowthAngle {
    /// The angle of the murex of `params` (the seed changes no part of the coil).
    pub fn new(params: &MurexParams) -> GrowthAngle {
        let end = end_angle(params);
        GrowthAngle {
            spiral: params.spiral(),
            end,
            to_chapter: upright_rotation(end).inverse(),
        }
    }

    /// θ (degrees, from 0 at the apex to the lip's angle) of the world point `w`; `None` on
    /// the shell axis, where every θ is as near.
    pub fn theta(&self, w: DVec3) -> Option<f64> {
        let q = self.to_chapter * w;
        if q.x.hypot(q.z) < 1e-12 {
            return None;
        }
        let base = (-q.z).atan2(q.x).to_degrees().rem_euclid(360.0);
        let turns = (self.end / 360.0).ceil() as i64 + 1;
        (0..=turns)
            .map(|k| base + 360.0 * k as f64)
            .filter(|&t| t <= self.end + 360.0)
            .map(|t| {
                let d = (q - self.spiral.point(t)).length() / self.spiral.size(t);
                (d, t)
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, t)| t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blobtree::{Model, Node};

    /// The rotation is the one the `upright` node applies: a point primitive at q in the
    /// chapter frame compiles to a support box centred on `upright_rotation · q`.
    #[test]
    fn upright_rotation_is_the_nodes() {
        for end in [0.0, 137.5, 2160.0, -45.0] {
            let q = DVec3::new(0.3, -1.2, 2.5);
            let n = Node::point(q.to_array(), 0.1);
            let m = Model::compile(&super::super::upright(n, end).unwrap()).unwrap();
            let b = m.support();
            let c = (b.min.as_dvec3() + b.max.as_dvec3()) * 0.5;
            let want = upright_rotation(end) * q;
            assert!((c - want).length() < 1e-4, "end {end}: {c} against {want}");
        }
    }

    /// Points on the spiral's centre line (eq 10.1–10.2, turned upright) give back their θ,
    /// and points off it by less than half a tube size still do.
    #[test]
    fn theta_of_the_coil_is_its_own_angle() {
        let p = MurexParams::default();
        let g = GrowthAngle::new(&p);
        let r = upright_rotation(end_angle(&p));
        let s = p.spiral();
        for i in 1..200 {
            let t = end_angle(&p) * i as f64 / 200.0;
            let c = s.point(t);
            let got = g.theta(r * c).unwrap();
            assert!((got - t).abs() < 1e-6, "θ {t}: got {got}");
            let off = c + DVec3::new(0.0, 0.3 * s.size(t), 0.0);
            let got = g.theta(r * off).unwrap();
            assert!((got - t).abs() < 1e-6, "θ {t} (off the line): got {got}");
        }
        assert_eq!(g.theta(r * DVec3::new(0.0, 1.0, 0.0)), None);
    }
}
