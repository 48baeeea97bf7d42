//! Axis-aligned boxes and field intervals: the value types that carry the bounds guarantees.

use glam::{Affine3A, Vec3A};

/// An axis-aligned box `[min, max]` in some coordinate frame. May be empty (min > max on an axis).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Lower corner.
    pub min: Vec3A,
    /// Upper corner.
    pub max: Vec3A,
}

impl Aabb {
    /// The empty box (contains nothing; the identity of [`Aabb::union`]).
    pub const EMPTY: Aabb = Aabb {
        min: Vec3A::splat(f32::INFINITY),
        max: Vec3A::splat(f32::NEG_INFINITY),
    };

    /// All of space.
    pub const EVERYTHING: Aabb = Aabb {
        min: Vec3A::splat(f32::NEG_INFINITY),
        max: Vec3A::splat(f32::INFINITY),
    };

    /// The box with corners `min` and `max`.
    pub fn new(min: Vec3A, max: Vec3A) -> Aabb {
        Aabb { min, max }
    }

    /// The box of centre `c` and half extent `h` on each axis.
    pub fn from_center(c: Vec3A, h: Vec3A) -> Aabb {
        Aabb::new(c - h, c + h)
    }

    /// True if the box contains no point.
    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    /// The centre (meaningless for empty boxes).
    pub fn center(&self) -> Vec3A {
        (self.min + self.max) * 0.5
    }

    /// Half the extent on each axis.
    pub fn half_extent(&self) -> Vec3A {
        (self.max - self.min) * 0.5
    }

    /// Half the length of the diagonal: every point of the box is this close to the centre.
    pub fn half_diagonal(&self) -> f32 {
        self.half_extent().length()
    }

    /// The smallest box containing both.
    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb::new(self.min.min(o.min), self.max.max(o.max))
    }

    /// The intersection (possibly empty).
    pub fn intersection(&self, o: &Aabb) -> Aabb {
        Aabb::new(self.min.max(o.min), self.max.min(o.max))
    }

    /// True if the closed boxes share a point.
    pub fn intersects(&self, o: &Aabb) -> bool {
        !(self.min.cmpgt(o.max).any() || o.min.cmpgt(self.max).any())
    }

    /// True if `p` lies in the closed box.
    pub fn contains(&self, p: Vec3A) -> bool {
        !(p.cmplt(self.min).any() || p.cmpgt(self.max).any())
    }

    /// The box grown by `d` on every side.
    pub fn dilate(&self, d: f32) -> Aabb {
        Aabb::new(self.min - Vec3A::splat(d), self.max + Vec3A::splat(d))
    }

    /// The eight corners.
    pub fn corners(&self) -> [Vec3A; 8] {
        let (a, b) = (self.min, self.max);
        [
            Vec3A::new(a.x, a.y, a.z),
            Vec3A::new(a.x, a.y, b.z),
            Vec3A::new(a.x, b.y, a.z),
            Vec3A::new(a.x, b.y, b.z),
            Vec3A::new(b.x, a.y, a.z),
            Vec3A::new(b.x, a.y, b.z),
            Vec3A::new(b.x, b.y, a.z),
            Vec3A::new(b.x, b.y, b.z),
        ]
    }

    /// An enclosure of the image of the box under an affine map: the box of its 8 mapped
    /// corners (exact for the parallelepiped), grown by a rounding margin.
    pub fn transformed(&self, m: &Affine3A) -> Aabb {
        if self.is_empty() {
            return *self;
        }
        let c = m.transform_point3a(self.center());
        // |M| h per axis: the half extent of the mapped parallelepiped.
        let h = self.half_extent();
        let m3 = m.matrix3;
        let abs_cols = [m3.x_axis.abs(), m3.y_axis.abs(), m3.z_axis.abs()];
        let e = abs_cols[0] * h.x + abs_cols[1] * h.y + abs_cols[2] * h.z;
        let margin = rounding_margin(c.abs().max_element() + e.max_element());
        Aabb::from_center(c, e + Vec3A::splat(margin))
    }

    /// The squared distance from `p` to the box (0 inside).
    pub fn distance_squared_to(&self, p: Vec3A) -> f32 {
        let d = (self.min - p).max(p - self.max).max(Vec3A::ZERO);
        d.length_squared()
    }

    /// The distance between two boxes (0 if they meet).
    pub fn distance_to_box(&self, o: &Aabb) -> f32 {
        let d = (self.min - o.max).max(o.min - self.max).max(Vec3A::ZERO);
        d.length()
    }

    /// The largest distance from `p` to a point of the box.
    pub fn max_distance_to(&self, p: Vec3A) -> f32 {
        (p - self.min).abs().max((p - self.max).abs()).length()
    }
}

/// A margin that covers f32 rounding in coordinates of magnitude `scale`.
pub(crate) fn rounding_margin(scale: f32) -> f32 {
    4e-6 * (1.0 + scale)
}

/// A closed interval `[lo, hi]` of field values.
///
/// An `Interval` returned by [`crate::blobtree::Model::interval`] **always contains** every
/// value the point and batch evaluators compute for the node anywhere in the box (their f32
/// rounding included).
///
/// # Warning
/// The guarantee is for finite inputs. A box with infinite or NaN corners gives an interval
/// that is conservative but useless (`[-inf, inf]` or, for NaN, unspecified).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Lower bound.
    pub lo: f32,
    /// Upper bound.
    pub hi: f32,
}

impl Interval {
    /// The interval `[lo, hi]`.
    pub fn new(lo: f32, hi: f32) -> Interval {
        debug_assert!(
            lo <= hi || lo.is_nan() || hi.is_nan(),
            "interval [{lo}, {hi}]"
        );
        Interval { lo, hi }
    }

    /// The single value `v`.
    pub fn point(v: f32) -> Interval {
        Interval { lo: v, hi: v }
    }

    /// The identically zero field.
    pub const ZERO: Interval = Interval { lo: 0.0, hi: 0.0 };

    /// True if `v` lies in the interval.
    pub fn contains(&self, v: f32) -> bool {
        self.lo <= v && v <= self.hi
    }

    /// True if the interval is a single value (the node is constant on the box).
    pub fn is_point(&self) -> bool {
        self.lo == self.hi
    }

    /// The intersection of two intervals that both contain the true range (so they overlap).
    pub fn meet(&self, o: &Interval) -> Interval {
        let lo = self.lo.max(o.lo);
        let hi = self.hi.min(o.hi);
        if lo <= hi {
            Interval { lo, hi }
        } else {
            // Only reachable through rounding in one of the two enclosures; keep the union.
            Interval {
                lo: self.lo.min(o.lo),
                hi: self.hi.max(o.hi),
            }
        }
    }

    /// Width hi − lo.
    pub fn width(&self) -> f32 {
        self.hi - self.lo
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Mat3, Quat, Vec3};

    #[test]
    fn transformed_box_contains_mapped_points() {
        let b = Aabb::new(Vec3A::new(-1.0, 0.5, 2.0), Vec3A::new(0.5, 1.5, 3.0));
        let m = Affine3A::from_scale_rotation_translation(
            Vec3::new(2.0, 0.5, 1.5),
            Quat::from_axis_angle(Vec3::new(1.0, 2.0, 3.0).normalize(), 0.7),
            Vec3::new(0.3, -2.0, 5.0),
        );
        let t = b.transformed(&m);
        for c in b.corners() {
            assert!(t.contains(m.transform_point3a(c)));
        }
        // Tight: the mapped box of a pure rotation by 90 degrees is exact.
        let r = Affine3A::from_mat3(Mat3::from_rotation_z(std::f32::consts::FRAC_PI_2));
        let rb = b.transformed(&r);
        assert!((rb.max.x - -0.5).abs() < 1e-4 && (rb.min.y - -1.0).abs() < 1e-4);
    }

    #[test]
    fn distances() {
        let b = Aabb::new(Vec3A::ZERO, Vec3A::ONE);
        assert_eq!(b.distance_squared_to(Vec3A::new(0.5, 0.5, 0.5)), 0.0);
        assert!((b.distance_squared_to(Vec3A::new(2.0, 0.5, 3.0)) - 5.0).abs() < 1e-6);
        assert!((b.max_distance_to(Vec3A::ZERO) - 3f32.sqrt()).abs() < 1e-6);
        let o = Aabb::new(Vec3A::splat(2.0), Vec3A::splat(3.0));
        assert!((b.distance_to_box(&o) - 3f32.sqrt()).abs() < 1e-6);
        assert!(Aabb::EMPTY.is_empty() && !b.is_empty());
    }
}
