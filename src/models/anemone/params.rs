//! [`AnemoneParams`]: every number of the sea anemone and its rock.
//!
//! The chapter (Fig. 10.1) and the Liang–Nur–Wyvill papers give no constants (docs/math.md §9:
//! tentacle counts, primitive types and the PCM parameters were not accessible), so every
//! default below is an estimate from photographs of *Stomphia coccinea* (a squat column
//! about as wide as tall, a flat oral disc, a few dozen short tapering tentacles splaying
//! outward, the outer ones longer), chosen so the model reads well at 256 voxels. Lengths
//! are in model units (the column is 1 unit tall); angles in degrees. The frame is y up: the
//! rock's top is near y = 0 under the origin and the anemone stands on it along +y.

use serde::{Deserialize, Serialize};

use crate::models::ParamsError;

/// The golden angle 360°·(2 − φ) = 137.50776…° (docs/math.md §5), in degrees.
pub const GOLDEN_ANGLE_DEG: f64 = 137.507_764_050_037_85;

/// All parameters (see the module doc). `Default` is the built-in model. As RON, any subset
/// of the fields (the rest keep their defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AnemoneParams {
    /// Height of the column from the pedal disc (foot) to the oral disc. Default 1.
    pub column_height: f64,
    /// Visible radius of the column at the foot. Default 0.28.
    pub column_radius_base: f64,
    /// Visible radius of the column under the oral disc. Default 0.24.
    pub column_radius_top: f64,
    /// Radius of the pedal disc's skeleton (the foot spreads beyond the column). Default 0.3.
    pub foot_radius: f64,
    /// Half thickness (visible radius) of the pedal disc. Default 0.08.
    pub foot_thickness: f64,
    /// Radius of the oral disc's skeleton. Default 0.3.
    pub disc_radius: f64,
    /// Half thickness of the oral disc. Default 0.06.
    pub disc_thickness: f64,
    /// How deep the anemone is pushed into the rock where it penetrates least under its
    /// foot (measured on both fields along vertical lines through the foot's disc), so that
    /// the foot interpenetrates the rock everywhere under it and contact makes it conform.
    /// Default 0.04.
    pub sink: f64,

    /// Number of tentacles. Default 40.
    pub tentacle_count: usize,
    /// Index n of the first tentacle (the n < first positions are left free: the mouth).
    /// Default 3.
    pub tentacle_first: usize,
    /// The phyllotaxis constant c of r_n = c·√n (docs/math.md §5). Default 0.048, so the last
    /// root is at 0.048·√42 ≈ 0.31, near the disc's rim, and neighbours are about c/0.624
    /// ≈ 0.077 apart.
    pub phyllotaxis_c: f64,
    /// Divergence angle between successive tentacles, degrees. Default the golden angle.
    pub divergence: f64,
    /// Length of the innermost tentacle. Default 0.3.
    pub tentacle_length_inner: f64,
    /// Length of the outermost tentacle. Default 0.5.
    pub tentacle_length_outer: f64,
    /// Tilt from the vertical of the innermost tentacle (outward). Default 25°.
    pub tentacle_tilt_inner: f64,
    /// Tilt from the vertical of the outermost tentacle. Default 70°.
    pub tentacle_tilt_outer: f64,
    /// Visible radius of a tentacle at its root. Default 0.028.
    pub tentacle_radius_root: f64,
    /// Visible radius of a tentacle at its tip. Default 0.013.
    pub tentacle_radius_tip: f64,

    /// Centre of the rock's main lump (below the origin). Default (0, −0.5, 0).
    pub rock_center: [f64; 3],
    /// Visible radius of the main lump. Default 0.6.
    pub rock_radius: f64,
    /// Number of side lumps around it. Default 9.
    pub rock_lumps: usize,
    /// Horizontal distance of the side lumps from the centre. Default 0.75.
    pub rock_spread: f64,
    /// Visible radius of a side lump. Default 0.42.
    pub rock_lump_radius: f64,
    /// Number of small knobs scattered over the main lump's upper half. Default 14.
    pub rock_knobs: usize,
    /// Visible radius of a knob. Default 0.18 (knobs of 0.1 centred inside the main lump
    /// blended into it and left no visible relief).
    pub rock_knob_radius: f64,
    /// Vertical squash of the whole rock (a scale on y about the main lump's centre).
    /// Default 0.7.
    pub rock_squash: f64,
    /// Relative random variation of every lump's position and radius (seeded). Default 0.2.
    pub rock_jitter: f64,
}

impl Default for AnemoneParams {
    fn default() -> Self {
        Self {
            column_height: 1.0,
            column_radius_base: 0.28,
            column_radius_top: 0.24,
            foot_radius: 0.3,
            foot_thickness: 0.08,
            disc_radius: 0.3,
            disc_thickness: 0.06,
            sink: 0.04,
            tentacle_count: 40,
            tentacle_first: 3,
            phyllotaxis_c: 0.048,
            divergence: GOLDEN_ANGLE_DEG,
            tentacle_length_inner: 0.3,
            tentacle_length_outer: 0.5,
            tentacle_tilt_inner: 25.0,
            tentacle_tilt_outer: 70.0,
            tentacle_radius_root: 0.028,
            tentacle_radius_tip: 0.013,
            rock_center: [0.0, -0.5, 0.0],
            rock_radius: 0.6,
            rock_lumps: 9,
            rock_spread: 0.75,
            rock_lump_radius: 0.42,
            rock_knobs: 14,
            rock_knob_radius: 0.18,
            rock_squash: 0.7,
            rock_jitter: 0.2,
        }
    }
}

impl AnemoneParams {
    /// Checks that every number is usable (positive sizes, at least one tentacle, finite
    /// values), with one message naming the first bad field.
    pub fn validate(&self) -> Result<(), ParamsError> {
        let pos = [
            ("column_height", self.column_height),
            ("column_radius_base", self.column_radius_base),
            ("column_radius_top", self.column_radius_top),
            ("foot_radius", self.foot_radius),
            ("foot_thickness", self.foot_thickness),
            ("disc_radius", self.disc_radius),
            ("disc_thickness", self.disc_thickness),
            ("phyllotaxis_c", self.phyllotaxis_c),
            ("tentacle_length_inner", self.tentacle_length_inner),
            ("tentacle_length_outer", self.tentacle_length_outer),
            ("tentacle_radius_root", self.tentacle_radius_root),
            ("tentacle_radius_tip", self.tentacle_radius_tip),
            ("rock_radius", self.rock_radius),
            ("rock_lump_radius", self.rock_lump_radius),
            ("rock_knob_radius", self.rock_knob_radius),
            ("rock_squash", self.rock_squash),
        ];
        for (name, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(ParamsError::range(
                    name,
                    format!("{name} must be > 0, got {v}"),
                ));
            }
        }
        let fin = [
            ("sink", self.sink),
            ("divergence", self.divergence),
            ("tentacle_tilt_inner", self.tentacle_tilt_inner),
            ("tentacle_tilt_outer", self.tentacle_tilt_outer),
            ("rock_spread", self.rock_spread),
            ("rock_jitter", self.rock_jitter),
        ];
        for (name, v) in fin {
            if !v.is_finite() {
                return Err(ParamsError::range(
                    name,
                    format!("{name} must be finite, got {v}"),
                ));
            }
        }
        if !(0.0..0.5).contains(&self.rock_jitter) {
            return Err(ParamsError::range(
                "rock_jitter",
                format!(
                    "rock_jitter must be within [0, 0.5), got {}",
                    self.rock_jitter
                ),
            ));
        }
        if self.rock_lumps > 1000 || self.rock_knobs > 1000 {
            return Err(ParamsError::range(
                "rock_lumps",
                format!(
                    "rock_lumps and rock_knobs must be at most 1000, got {} and {}",
                    self.rock_lumps, self.rock_knobs
                ),
            ));
        }
        if self.tentacle_first > 1_000_000 {
            return Err(ParamsError::range(
                "tentacle_first",
                format!(
                    "tentacle_first must be at most 1000000, got {}",
                    self.tentacle_first
                ),
            ));
        }
        if self.tentacle_count == 0 || self.tentacle_count > 10_000 {
            return Err(ParamsError::range(
                "tentacle_count",
                format!(
                    "tentacle_count must be within 1..=10000, got {}",
                    self.tentacle_count
                ),
            ));
        }
        if self.rock_center.iter().any(|v| !v.is_finite()) {
            return Err(ParamsError::range(
                "rock_center",
                format!("rock_center must be finite, got {:?}", self.rock_center),
            ));
        }
        Ok(())
    }
}
