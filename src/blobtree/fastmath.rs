//! Branch-free approximations of sin, cos, atan2 and exp in f32, for loops that the compiler
//! vectorises (no libm call, no branch per element: range reduction and polynomials, the
//! special cases by selects).
//!
//! Forms and error bounds (measured against libm in f64 by this module's tests; docs/math.md
//! §3.3):
//! - [`sin_cos`]: reduction by π/2 in three parts (Cody–Waite), degree-7 sine and degree-8
//!   cosine minimax polynomials on [−π/4, π/4]. Absolute error ≤ 2.5e-7 for |x| ≤ 1000 (the
//!   reduction's error grows with |x|: ≤ 2e-6 for |x| ≤ 10⁵); beyond 10⁵ the result is not
//!   accurate (NaN for non-finite x).
//! - [`atan2`]: octant reduction to t = min/max ∈ [0, 1], a further reduction around tan(π/8),
//!   and a degree-9 odd polynomial. Absolute error ≤ 3e-7 rad for all finite inputs; (0, 0)
//!   gives 0 (±0 and ±π by the signs, as libm), infinities and NaN give NaN.
//! - [`exp`]: n = round(x/ln 2), r = x − n·ln 2 (two parts), a degree-6 polynomial, the result
//!   scaled by 2ⁿ through the exponent bits. Relative error ≤ 3e-7 on [−87, 88]; inputs are
//!   clamped to that range (exp(−∞) is about 1.6e-38, not 0).

use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// Rounds to the nearest integer (ties to even) for |x| < 2²²: adding and removing 1.5·2²³
/// leaves no fraction bits. `f32::round` is a libm call on the baseline x86-64 target.
#[inline(always)]
fn round(x: f32) -> f32 {
    const M: f32 = 12_582_912.0;
    (x + M) - M
}

/// sin(x) and cos(x) (see the module doc for the error).
#[inline(always)]
pub(crate) fn sin_cos(x: f32) -> (f32, f32) {
    // π/2 = C1 + C2 + C3, C1 and C2 with few significant bits so that j·C1 and j·C2 are exact
    // for |j| < 2¹⁵.
    const C1: f32 = 1.570_312_5;
    const C2: f32 = 4.837_513e-4;
    const C3: f32 = 7.549_79e-8;
    let j = round(x * (2.0 / PI));
    let r = ((x - j * C1) - j * C2) - j * C3;
    let z = r * r;
    // Minimax on [−π/4, π/4] (the coefficients of Cephes' sinf and cosf).
    let s = r + r * z * (-1.666_665_5e-1 + z * (8.332_161e-3 + z * -1.951_529_6e-4));
    let c = 1.0 - 0.5 * z
        + z * z * (4.166_664_6e-2 + z * (-1.388_731_6e-3 + z * 2.443_315_7e-5));
    let q = (j as i32) & 3;
    let (sin, cos) = (
        if q & 1 == 0 { s } else { c },
        if q & 1 == 0 { c } else { s },
    );
    // Quadrant signs: q = 0 (s, c), 1 (c, −s), 2 (−s, −c), 3 (−c, s).
    let sin = if q & 2 == 0 { sin } else { -sin };
    let cos = if (q + 1) & 2 == 0 { cos } else { -cos };
    (sin, cos)
}

/// atan2(y, x) in (−π, π] (see the module doc for the error).
#[inline(always)]
pub(crate) fn atan2(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = (ax.min(ay), ax.max(ay));
    let t = lo / hi;
    let t = if hi > 0.0 { t } else { 0.0 };
    // t ∈ [0, 1]: above tan(π/8) use atan t = π/4 + atan((t − 1)/(t + 1)).
    let big = t > 0.414_213_57;
    let u = if big { (t - 1.0) / (t + 1.0) } else { t };
    let z = u * u;
    // Minimax on [−tan(π/8), tan(π/8)] (the coefficients of Cephes' atanf).
    let p = u + u * z * (-3.333_295e-1 + z * (1.997_771_1e-1 + z * (-1.387_768_5e-1 + z * 8.053_744_5e-2)));
    let a = if big { FRAC_PI_4 + p } else { p };
    let a = if ay > ax { FRAC_PI_2 - a } else { a };
    let a = if x.is_sign_negative() { PI - a } else { a };
    a.copysign(y)
}

/// eˣ (see the module doc for the error and the clamped range).
#[inline(always)]
pub(crate) fn exp(x: f32) -> f32 {
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    let x = x.clamp(-87.0, 88.0);
    let n = round(x * std::f32::consts::LOG2_E);
    let r = (x - n * LN2_HI) - n * LN2_LO;
    // Minimax on [−ln 2/2, ln 2/2] (the coefficients of Cephes' expf).
    let p = 1.0
        + r
        + r * r
            * (5.000_000_1e-1
                + r * (1.666_666_5e-1
                    + r * (4.166_579_6e-2
                        + r * (8.333_452e-3 + r * (1.398_2e-3 + r * 1.987_569_1e-4)))));
    // 2ⁿ: n ∈ [−126, 127] after the clamp (x = −87 gives n = −126).
    let scale = f32::from_bits(((n as i32 + 127) as u32) << 23);
    p * scale
}

/// Rounds to the nearest integer (ties to even) for |x| < 2⁵¹ (see [`round`]).
#[inline(always)]
fn round64(x: f64) -> f64 {
    const M: f64 = 6_755_399_441_055_744.0;
    (x + M) - M
}

/// sin(x) and cos(x) in f64 (see the module doc for the error).
#[inline(always)]
pub(crate) fn sin_cos64(x: f64) -> (f64, f64) {
    // π/2 = P1 + P1T, P1 with 33 significant bits (j·P1 exact for |j| < 2²⁰).
    const P1: f64 = 1.570_796_326_734_125_6;
    const P1T: f64 = 6.077_100_506_506_192e-11;
    let j = round64(x * std::f64::consts::FRAC_2_PI);
    let r = (x - j * P1) - j * P1T;
    let z = r * r;
    // The fdlibm kernels on [−π/4, π/4].
    let s = r + r
        * z
        * (-1.666_666_666_666_663_2e-1
            + z * (8.333_333_333_322_49e-3
                + z * (-1.984_126_982_985_795e-4
                    + z * (2.755_731_370_707_006_8e-6
                        + z * (-2.505_076_025_340_686_3e-8 + z * 1.589_690_995_211_55e-10)))));
    let c = 1.0 - 0.5 * z
        + z * z
            * (4.166_666_666_666_66e-2
                + z * (-1.388_888_888_887_411e-3
                    + z * (2.480_158_728_947_673e-5
                        + z * (-2.755_731_435_139_066_3e-7
                            + z * (2.087_572_321_298_175e-9 + z * -1.135_964_755_778_819_5e-11)))));
    let q = (j as i64) & 3;
    let (sin, cos) = if q & 1 == 0 { (s, c) } else { (c, s) };
    let sin = if q & 2 == 0 { sin } else { -sin };
    let cos = if (q + 1) & 2 == 0 { cos } else { -cos };
    (sin, cos)
}

/// eˣ in f64 (see the module doc for the error and the clamped range).
#[inline(always)]
pub(crate) fn exp64(x: f64) -> f64 {
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    let x = x.clamp(-708.0, 709.0);
    let n = round64(x * std::f64::consts::LOG2_E);
    let r = (x - n * LN2_HI) - n * LN2_LO;
    // Taylor to degree 12 on [−ln 2/2, ln 2/2] (remainder below 2e-16 relative).
    let mut p = 1.0 / 479_001_600.0;
    for k in (1..12).rev() {
        p = p * r + INV_FACT[k];
    }
    let p = p * r + 1.0;
    p * f64::from_bits(((n as i64 + 1023) as u64) << 52)
}

/// 1/k! for k = 0..12.
const INV_FACT: [f64; 12] = {
    let mut t = [1.0f64; 12];
    let mut k = 1;
    while k < 12 {
        t[k] = t[k - 1] / k as f64;
        k += 1;
    }
    t
};

#[cfg(test)]
mod tests {
    use super::*;

    /// Points spread over [lo, hi]: a uniform grid plus pseudo-random points.
    fn spread(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f32> {
        let mut s = 0x2545_f491_4f6c_dd1du64;
        (0..n).map(move |i| {
            if i % 2 == 0 {
                (lo + (hi - lo) * i as f64 / n as f64) as f32
            } else {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (lo + (hi - lo) * (s >> 11) as f64 / (1u64 << 53) as f64) as f32
            }
        })
    }

    #[test]
    fn sin_cos_error() {
        for (range, bound) in [(1.0e3, 2.5e-7), (1.0e5, 2.0e-6)] {
            let mut worst = 0.0f64;
            for x in spread(-range, range, 2_000_000) {
                let (s, c) = sin_cos(x);
                let (es, ec) = (x as f64).sin_cos();
                worst = worst.max((s as f64 - es).abs()).max((c as f64 - ec).abs());
            }
            assert!(worst <= bound, "sin_cos on ±{range}: {worst:e} > {bound:e}");
        }
        // Exact at the quadrant points that matter.
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
    }

    #[test]
    fn atan2_error() {
        let mut worst = 0.0f64;
        let mut xs = spread(-10.0, 10.0, 4_000_000);
        while let (Some(y), Some(x)) = (xs.next(), xs.next()) {
            let a = atan2(y, x) as f64;
            let e = (y as f64).atan2(x as f64);
            worst = worst.max((a - e).abs());
        }
        // Tiny and huge ratios, and the axes.
        for &(y, x) in &[
            (1e-30f32, 1.0f32),
            (1.0, 1e-30),
            (-1e30, 3.0),
            (0.0, -2.0),
            (0.0, 2.0),
            (-0.0, -2.0),
            (5.0, 0.0),
            (-5.0, 0.0),
            (0.0, 0.0),
            (-0.0, -0.0),
        ] {
            let a = atan2(y, x) as f64;
            let e = (y as f64).atan2(x as f64);
            assert!((a - e).abs() <= 3e-7, "atan2({y}, {x}) = {a}, libm {e}");
        }
        assert!(worst <= 3e-7, "atan2: {worst:e}");
    }

    #[test]
    fn exp_error() {
        let mut worst = 0.0f64;
        for x in spread(-87.0, 88.0, 2_000_000) {
            let e = (x as f64).exp();
            worst = worst.max(((exp(x) as f64 - e) / e).abs());
        }
        assert!(worst <= 3e-7, "exp: relative {worst:e}");
        assert_eq!(exp(0.0), 1.0);
    }

    #[test]
    fn f64_sin_cos_and_exp_error() {
        let mut worst = 0.0f64;
        let mut s = 99u64;
        for i in 0..2_000_000 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let x = if i % 2 == 0 {
                -200.0 + 400.0 * i as f64 / 2e6
            } else {
                -200.0 + 400.0 * (s >> 11) as f64 / (1u64 << 53) as f64
            };
            let (a, b) = sin_cos64(x);
            let (e, f) = x.sin_cos();
            worst = worst.max((a - e).abs()).max((b - f).abs());
        }
        assert!(worst <= 1e-15, "sin_cos64 on ±200: {worst:e}");
        let mut worst = 0.0f64;
        for i in 0..2_000_000 {
            let x = -700.0 + 1400.0 * i as f64 / 2e6;
            let e = x.exp();
            worst = worst.max(((exp64(x) - e) / e).abs());
        }
        assert!(worst <= 1e-15, "exp64: relative {worst:e}");
    }
}
