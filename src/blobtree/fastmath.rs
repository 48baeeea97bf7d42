//! Polynomial sin, cos and exp in f64 without libm calls: range reduction, fixed
//! polynomials and the exponent bits, no branch (quadrant signs by selects), so that they
//! inline into the helico-spiral parameterisation (a dozen of each per textured point,
//! where glibc's calls, with their rounding-mode save and restore, were about a fifth of a
//! textured murex build) and vectorise where they sit in a loop over points.
//!
//! Forms and error bounds (against libm, measured by this module's test; docs/math.md §3.1):
//! - [`sin_cos64`]: x − j·π/2 with π/2 in two parts (Cody–Waite; the first with 33
//!   significant bits, so j·P1 is exact for |j| < 2²⁰), then fdlibm's degree-13 sine and
//!   degree-14 cosine kernels on [−π/4, π/4]. Absolute error ≤ 1e-15 for |x| ≤ 700, which
//!   holds the helico-spiral's angles (at most 100 turns, 628 rad). Not accurate beyond
//!   |x| ≈ 10⁶.
//! - [`exp64`]: n = round(x/ln 2), r = x − n·ln 2 in two parts, the Taylor polynomial of
//!   degree 12 on [−ln 2/2, ln 2/2] (remainder < 2e-16), scaled by 2ⁿ through the exponent
//!   bits. Relative error ≤ 1e-15 on [−700, 700]; inputs are clamped to [−708, 709] (no
//!   infinities, no subnormals).

/// Rounds to the nearest integer (ties to even) for |x| < 2⁵¹: adding and removing 1.5·2⁵²
/// leaves no fraction bits (`f64::round` is a libm call on the baseline x86-64 target).
#[inline(always)]
fn round64(x: f64) -> f64 {
    const M: f64 = 6_755_399_441_055_744.0;
    (x + M) - M
}

/// sin(x) and cos(x) (see the module doc for the error).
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

/// eˣ (see the module doc for the error and the clamped range).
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

    #[test]
    fn f64_sin_cos_and_exp_error() {
        let mut worst = 0.0f64;
        let mut s = 99u64;
        for i in 0..2_000_000 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let x = if i % 2 == 0 {
                -700.0 + 1400.0 * i as f64 / 2e6
            } else {
                -700.0 + 1400.0 * (s >> 11) as f64 / (1u64 << 53) as f64
            };
            let (a, b) = sin_cos64(x);
            let (e, f) = x.sin_cos();
            worst = worst.max((a - e).abs()).max((b - f).abs());
        }
        eprintln!("sin_cos64 on ±700: largest absolute error {worst:e}");
        assert!(worst <= 1e-15, "sin_cos64 on ±700: {worst:e}");
        let mut worst = 0.0f64;
        for i in 0..2_000_000 {
            let x = -700.0 + 1400.0 * i as f64 / 2e6;
            let e = x.exp();
            worst = worst.max(((exp64(x) - e) / e).abs());
        }
        eprintln!("exp64 on [−700, 700]: largest relative error {worst:e}");
        assert!(worst <= 1e-15, "exp64: relative {worst:e}");
    }
}
