//! Fall-off filters g: the field of a primitive as a function of the distance to its skeleton.
//!
//! Both filters are evaluated on the squared, normalised distance q = d²/R² (no square root),
//! are 1 on the skeleton, decrease monotonically and reach 0 at the radius of influence R
//! (q = 1). docs/math.md §1.2 has the table of constants used here.

use serde::{Deserialize, Serialize};

/// The iso-value of every Whorl field: the surface is f = 0.5, inside where f > 0.5.
pub const ISO: f32 = 0.5;

/// The Wyvill g(q) = (1 − q)³ for q < 1, 0 beyond, with no branch (a select), so that a loop
/// of it vectorises (`eval::field_soa`). Values as `if q ≥ 1 { 0 } else { (1 − q)³ }` for every
/// input, NaN included.
#[inline(always)]
pub fn wyvill(q: f32) -> f32 {
    let t = 1.0 - q;
    let t = if t < 0.0 { 0.0 } else { t };
    t * t * t
}

/// The soft-object g(q) = 1 − (4/9)q³ + (17/9)q² − (22/9)q for q < 1, 0 beyond, with no branch.
#[inline(always)]
pub fn soft(q: f32) -> f32 {
    // Horner form. It is (1 − q)²(1 − 4q/9) ≥ 0, but in f32 it rounds to values down to
    // −1.2e-7 just below q = 1: clamp.
    let v = (1.0 + q * (-22.0 / 9.0 + q * (17.0 / 9.0 - q * (4.0 / 9.0)))).max(0.0);
    if q < 1.0 { v } else { 0.0 }
}

/// A fall-off filter g(u), u = d/R.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Falloff {
    /// The Wyvill function (1 − u²)³, the BlobTree default.
    #[default]
    Wyvill,
    /// Wyvill et al.'s soft objects, 1 − (4/9)u⁶ + (17/9)u⁴ − (22/9)u²; its 0.5-crossing is u = 1/2.
    Soft,
}

impl Falloff {
    /// The normalised distance u = d/R at which g(u) = [`ISO`]: the visible radius is u_iso·R.
    pub fn iso_u(self) -> f64 {
        match self {
            // √(1 − 2^(−1/3)) = 0.454202…
            Falloff::Wyvill => (1.0 - 2f64.powf(-1.0 / 3.0)).sqrt(),
            Falloff::Soft => 0.5,
        }
    }

    /// The largest |dg/du| over [0, 1]; divide by R for the slope in world units.
    pub fn max_slope(self) -> f64 {
        match self {
            // 96 / (25 √5), at u = 1/√5.
            Falloff::Wyvill => 96.0 / (25.0 * 5f64.sqrt()),
            // at u² = (51 − √1281)/60
            Falloff::Soft => {
                let q = (51.0 - 1281f64.sqrt()) / 60.0;
                let u: f64 = q.sqrt();
                (24.0 / 9.0) * u.powi(5) - (68.0 / 9.0) * u.powi(3) + (44.0 / 9.0) * u
            }
        }
        .abs()
    }

    /// g at the squared normalised distance q = d²/R²; 0 for q ≥ 1.
    #[inline(always)]
    pub fn value(self, q: f32) -> f32 {
        match self {
            Falloff::Wyvill => wyvill(q),
            Falloff::Soft => soft(q),
        }
    }

    /// g and dg/dq at q = d²/R²; both 0 for q ≥ 1.
    #[inline(always)]
    pub fn value_and_dq(self, q: f32) -> (f32, f32) {
        if q >= 1.0 {
            return (0.0, 0.0);
        }
        match self {
            Falloff::Wyvill => {
                let t = 1.0 - q;
                (t * t * t, -3.0 * t * t)
            }
            Falloff::Soft => {
                // Where `value` clamped the rounding to 0 (just below q = 1, where the true
                // slope is also ~0), the field is flat: keep the gradient consistent with it.
                let v = self.value(q);
                let dq = -22.0 / 9.0 + q * (34.0 / 9.0 - q * (12.0 / 9.0));
                (v, if v > 0.0 { dq } else { 0.0 })
            }
        }
    }

    /// |dg/dd| at distance d for influence radius R (world slope of the fall-off).
    pub fn slope_at(self, d: f64, r: f64) -> f64 {
        if d >= r {
            return 0.0;
        }
        let u = d / r;
        let q = u * u;
        let dq = match self {
            Falloff::Wyvill => -3.0 * (1.0 - q) * (1.0 - q),
            Falloff::Soft => -22.0 / 9.0 + q * (34.0 / 9.0 - q * (12.0 / 9.0)),
        };
        (dq * 2.0 * u / r).abs()
    }

    /// The normalised distance u where |g'| is largest: |g'| increases below it, decreases above.
    pub fn peak_u(self) -> f64 {
        match self {
            Falloff::Wyvill => 1.0 / 5f64.sqrt(),
            Falloff::Soft => ((51.0 - 1281f64.sqrt()) / 60.0).sqrt(),
        }
    }

    /// The largest |dg/dd| over distances in [d_lo, d_hi] (docs/math.md §4.1), for influence radius R.
    pub fn slope_bound(self, d_lo: f64, d_hi: f64, r: f64) -> f64 {
        if d_lo >= r {
            return 0.0;
        }
        let peak = self.peak_u() * r;
        if d_hi <= peak {
            self.slope_at(d_hi, r)
        } else if d_lo >= peak {
            self.slope_at(d_lo, r)
        } else {
            self.max_slope() / r
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iso_crossings_match_the_table() {
        let w = Falloff::Wyvill;
        assert!((w.iso_u() - 0.454202).abs() < 1e-6);
        let q = (w.iso_u() * w.iso_u()) as f32;
        assert!((w.value(q) - 0.5).abs() < 1e-6);
        let s = Falloff::Soft;
        assert!(
            (s.value(0.25) - 0.5).abs() < 1e-6,
            "soft objects cross 0.5 at u = 1/2"
        );
    }

    #[test]
    fn slopes_match_the_table() {
        assert!((Falloff::Wyvill.max_slope() - 1.717300).abs() < 1e-6);
        assert!((Falloff::Soft.max_slope() - 1.58343).abs() < 1e-5);
        // The 0.5-iso slopes of docs/math.md §1.2.
        let w = Falloff::Wyvill;
        assert!((w.slope_at(w.iso_u(), 1.0) - 1.716776).abs() < 1e-6);
        assert!((Falloff::Soft.slope_at(0.5, 1.0) - 19.0 / 12.0).abs() < 1e-9);
    }

    #[test]
    fn derivative_matches_finite_differences() {
        for f in [Falloff::Wyvill, Falloff::Soft] {
            for i in 1..20 {
                let q = i as f32 / 20.0;
                let e = 1e-3;
                let fd = (f.value(q + e) - f.value(q - e)) / (2.0 * e);
                let (_, dq) = f.value_and_dq(q);
                assert!((fd - dq).abs() < 1e-3, "{f:?} q={q}: fd {fd} vs {dq}");
            }
            assert_eq!(f.value(1.0), 0.0);
            assert_eq!(f.value(0.0), 1.0);
        }
    }
}
