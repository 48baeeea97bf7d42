//! [`MurexParams`]: every number of the *Murex cabritii* model, the chapter's and the
//! estimated ones, loadable from RON and overridable by `key=value`.
//!
//! The chapter publishes the helico-spiral (eq 10.4), the whorl and varix counts and angles
//! (§10.3), the spine construction (eq 10.10: bend 30° over 4 units, taperX 4/δ, taperZ 8/δ,
//! z-scale 3), the bump scale (1.4, 1.0, 1.5) and jitter σ = μ/10 (eq 10.13, 10.16), the blend
//! exponent 3, five bump sets per section, 5–6 spines per axial row bent 3°–9° one to three
//! times, and 7 aperture instances (eq 10.18). Everything else (the spine tables δ_i^w and
//! α_i, r_a, the canal line, the bump size, the aperture shrink factors, the inside wall) is
//! in Galbraith's thesis, which was not available (docs/math.md §8): the defaults below are
//! estimates from the text and the photograph's description, tuned by looking at renders.
//! Lengths are in section-frame units (one unit = D(θ) of the instance, see
//! [`super::spiral`]); angles in degrees.
//!
//! # Estimates changed so the figures match the chapter's captions
//!
//! | parameter | was | now | why |
//! |---|---|---|---|
//! | `canal_start` | (−0.2, 0.6) | (−0.45, 0.55) | starts deeper toward the axis, so the bend reaches it |
//! | `canal_length` | 6 | 9.5 | "a long slender canal": below the body whorl it is about as long as spire + body whorl (H + D at θ_end ≈ 8 D there) |
//! | `canal_radius`, `canal_tip_radius` | 0.6, 0.2 | 0.7, 0.25 | the line is now the canal itself, so a little stouter; it carries the axial rows |
//! | `canal_tilt`, `canal_bend` | 45°, 30° | 70°, 70° | the line runs steeply in to the axis (x = −R/D ≈ −2.93) and then straight down it: every instance of the last whorl lands on the same narrow tube instead of fanning into a funnel |
//! | `canal_bend_length` (new) | (1) | 0.47 | the bend covers the run to the axis (4.5 D); the rest is straight along it |
//! | `spine_radius` | 0.22 | 0.3 | the taper of eq 10.10 leaves r/5 at the tip: 0.3 D keeps the tips of the body whorl's spines about a voxel wide at the figures' resolution instead of dotted |
//! | `spine_sizes` (whorls 0–5) | 0.7–2.5 | 0.9–2.9 | about 1.2–1.3× longer so the spire's varix spines read |
//! | `ridge_ring_radius`, `ridge_radius` | 1.05, 0.35 | 1.2, 0.3 | the ridge crest now stands 0.5 D above the tube (was 0.4 D, mostly swallowed by the blend) |
//! | `axial_span`, `axial_sizes`, `axial_radius` | [0.3, 0.9], [2.2, 1.0], 0.2 | [0.42, 0.88], [1.9, 0.8], 0.24 | rows on the straight canal below the body; shorter, stouter spines that do not turn the canal into a comb |
//! | `aperture_cone_radius`, `aperture_cone_round` | 0.5, 0.15 | 0.8, 0.2 | neighbouring instances' cones (≈ 0.9 D apart at their bases) overlap and form the wall of Fig 10.10 (b) |
//! | `inside_wall_reach` → `inside_wall_center` | 0.45 of the way to the previous whorl | (−1.6, 0.6) | the old plate lay against the previous whorl and changed about 600 pixels of Fig 10.11 (the opening measured 2.82 D wide, 3.24 D tall, its width mostly the canal's bore running off toward the axis in the plane of the lip). The wall is now the parietal lip: centred on the axis side of the tube, a little toward the canal, so its curved face (its right edge, at x ≈ −0.55) bounds the opening on the axis side and it closes the bore's start |
//! | `inside_wall_size` | (0.18, 0.9, 0.9), turned toward the previous whorl | (1.05, 1.8, 0.9) in the section frame | semi-axes (toward the axis, along the axis, along the spiral): 1.8 along the axis covers the tube's whole height (2 D) and the bore down to the window of the measurement; along the spiral 0.9 D against the instances' spacing of ≈ 1.2 D blends the four into one plate. Intersected with the tube, it never stands outside the shell. The opening is then 1.2 D wide, 2.0 D tall (field evaluated in the lip plane, 0.1 D steps), `tests/figures.rs` measures it on the level set |
//!
//! The protoconch ([`super::protoconch`], no parameter) closes the spire's tip.
//!
//! α, the angle of a spine or bump around the cross-section, is measured in the section's
//! xy-plane from local +x (radially away from the shell axis) toward local +y (along the axis,
//! away from the apex, i.e. *down* toward the canal once the shell is upright): α = −90° points
//! toward the apex (the shoulder), α = 0 straight out, α = +90° toward the canal. In the spire
//! the previous whorl covers the directions near −112° and the next whorl those near +67°, so
//! spire spines lie in about [−90°, +55°]; the body whorl (the last) also shows its base.

use std::path::Path;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::models::ParamsError;

/// All parameters of the model (see the module doc). `Default` is the tuned model; a RON
/// file may give any subset of the fields (the rest keep their defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MurexParams {
    /// β of eq 10.4 (degrees).
    pub beta: f64,
    /// ρ of eq 10.4.
    pub rho: f64,
    /// R₀ of eq 10.4.
    pub r0: f64,
    /// w_count: whorls (§10.3: 7).
    pub w_count: usize,
    /// v_count: varices, and so sections, per whorl (§10.3: 3).
    pub v_count: usize,
    /// θ_varix: the angle between successive varices (§10.3: 116°, θ_whorl = 348°).
    pub theta_varix: f64,
    /// Instances of B_g per whorl section (eq 10.7: 5, so θ_g = θ_varix/5).
    pub g_count: usize,

    /// Visible radius of B_g's point (eq 10.9), in units of D: 1 is the just-touching circle.
    pub g_point_radius: f64,
    /// Where the canal line of B_g starts, (x, y) in the section frame (eq 10.9): inside the
    /// point, on its side toward the canal (+y) and the axis (−x).
    pub canal_start: [f64; 2],
    /// Length of the canal line (units of D).
    pub canal_length: f64,
    /// Visible radius of the canal line at its start.
    pub canal_radius: f64,
    /// Visible radius of the canal line at its tip, reached through the taper warp
    /// (taper amount = (start/tip − 1)/length).
    pub canal_tip_radius: f64,
    /// Tilt of the canal line's start from +y toward the shell axis (degrees).
    pub canal_tilt: f64,
    /// Bend of the canal line back toward +y, away from the axis (degrees over its first
    /// `canal_bend_length`); = `canal_tilt` makes it run parallel to the axis after the bend.
    pub canal_bend: f64,
    /// The fraction of `canal_length` over which the canal line bends; beyond it the line
    /// runs straight (1: bent over its whole length).
    pub canal_bend_length: f64,

    /// Visible radius of the unit line B_line of a varix spine (eq 10.10), before
    /// scale(1, δ, 3): the spine's base is this wide (3× along the spiral).
    pub spine_radius: f64,
    /// The bend of eq 10.10 (30°).
    pub spine_bend_degrees: f64,
    /// The bend distance of eq 10.10 (4 units).
    pub spine_bend_distance: f64,
    /// The z-scale of eq 10.10 (3): spines are wider along the spiral at their base.
    pub spine_z_scale: f64,
    /// The numerator of taperX = n/δ (eq 10.10: 4).
    pub spine_taper_x: f64,
    /// The numerator of taperZ = n/δ (eq 10.10: 8).
    pub spine_taper_z: f64,
    /// r_a of eq 10.11: the distance of a spine's base from the section centre.
    pub r_a: f64,
    /// α_i per whorl (eq 10.11), degrees; s_count of whorl w is `spine_angles[w].len()`.
    pub spine_angles: Vec<Vec<f64>>,
    /// δ_i^w per whorl (eq 10.10): spine lengths, same shape as `spine_angles`.
    pub spine_sizes: Vec<Vec<f64>>,
    /// Ring radius of the varix's circle primitive (the toroidal ridge of eq 10.11).
    pub ridge_ring_radius: f64,
    /// Visible radius of the ridge.
    pub ridge_radius: f64,
    /// The super-elliptic exponent of the varix and of the bumps (§10.4.2–3: 3).
    pub blend_n: f64,

    /// Visible radius of the point of B_bump, before scale(s_x, s_y, s_z) (eq 10.13).
    pub bump_radius: f64,
    /// (s_x, s_y, s_z) of eq 10.13: (1.4, 1.0, 1.5); x is the height above the surface, y
    /// around the cross-section, z along the spiral.
    pub bump_scale: [f64; 3],
    /// The distance of a bump's centre from the section centre (eq 10.14 uses r_a; the bumps
    /// sit nearer the surface than the spines' bases, so they have their own value).
    pub bump_r_a: f64,
    /// The relative standard deviation of the bump sizes (eq 10.16: 1/10).
    pub bump_jitter: f64,
    /// Extra size of the bumps toward the top and bottom of the whorl (§10.4.3, "a localised
    /// method … additional relief"): sizes are multiplied by 1 + boost·|sin α|.
    pub bump_polar_boost: f64,
    /// Bump sets per section (eq 10.15: 5, at i/6 of the way between two varices).
    pub bump_sets: usize,

    /// Spines in each axial row on the canal of the last whorl, one row per varix (§10.4.4:
    /// 5–6); the number of rows is v_count (missing entries repeat the last).
    pub axial_counts: Vec<usize>,
    /// Where along the canal line the first and last spine of a row sit (fractions of
    /// `canal_length`).
    pub axial_span: [f64; 2],
    /// Lengths δ of the first and last spine of a row (units of D; linear in between).
    pub axial_sizes: [f64; 2],
    /// Visible radius of an axial spine's unit line (like `spine_radius`).
    pub axial_radius: f64,
    /// The z-scale of an axial spine's base (like eq 10.10's 3).
    pub axial_z_scale: f64,
    /// Tilt of the axial spines from the canal's outward normal toward the apex (degrees).
    pub axial_tilt: f64,
    /// Random bend angle range per bend (§10.4.4: 3°–9°).
    pub axial_bend_range: [f64; 2],
    /// Random number of bends per spine (§10.4.4: 1–3).
    pub axial_bend_count: [usize; 2],

    /// Instances of B_g_aperture (eq 10.18: 7, i.e. two past the end of the body).
    pub aperture_count: usize,
    /// Visible radius of B_g_aperture's point relative to B_g's (eq 10.17, "slightly
    /// smaller"); 1 − this is about the wall thickness at the opening, in units of the
    /// blended tube radius.
    pub aperture_shrink: f64,
    /// Canal line radius of B_g_aperture relative to B_g's (a narrowly open canal).
    pub aperture_canal_shrink: f64,
    /// Length of B_g_aperture's canal line relative to B_g's.
    pub aperture_canal_length: f64,
    /// The inverted cone of eq 10.17: its base lies this fraction of the way from the section
    /// centre to the previous whorl's centre.
    pub aperture_cone_reach: f64,
    /// Radius of the cone's base disc (units of D).
    pub aperture_cone_radius: f64,
    /// Visible radius around the cone's solid (rounds its edges).
    pub aperture_cone_round: f64,

    /// Instances of the inside wall (eq 10.21), at the last instances of the aperture.
    pub inside_wall_count: usize,
    /// The centre (x, y) of one inside-wall ellipsoid in the section frame (units of D): on
    /// the axis side (x < 0) of the tube, where the parietal lip lies.
    pub inside_wall_center: [f64; 2],
    /// Semi-axes of one inside-wall ellipsoid in the section frame: (toward the axis, along
    /// the axis, along the spiral).
    pub inside_wall_size: [f64; 3],

    /// Apply the four shell textures of §10.5 (eq 10.22–10.23; `blobtree::shell_textures`).
    /// `false` gives the constant stand-in colours per part (faster: no gradient traces).
    pub textures: bool,

    /// The shell wall thickness in model units: `Some(w)` hollows the body whorls
    /// into a tube of wall w by subtracting the swept cavity of `super::cavity` (B_g's point
    /// of eq 10.9 shrunk by w along the helico-spiral of eq 10.1–10.6); `None` (the default,
    /// also `--param wall=none`) is the chapter's solid body.
    pub wall: Option<f64>,
}

impl Default for MurexParams {
    fn default() -> Self {
        MurexParams {
            beta: 22.5,
            rho: 1.3,
            r0: 0.2,
            w_count: 7,
            v_count: 3,
            theta_varix: 116.0,
            g_count: 5,

            g_point_radius: 1.0,
            canal_start: [-0.45, 0.55],
            canal_length: 9.5,
            canal_radius: 0.7,
            canal_tip_radius: 0.25,
            canal_tilt: 70.0,
            canal_bend: 70.0,
            canal_bend_length: 0.47,

            spine_radius: 0.3,
            spine_bend_degrees: 30.0,
            spine_bend_distance: 4.0,
            spine_z_scale: 3.0,
            spine_taper_x: 4.0,
            spine_taper_z: 8.0,
            r_a: 0.9,
            spine_angles: vec![
                vec![-45.0, 5.0],
                vec![-55.0, -10.0, 30.0],
                vec![-60.0, -20.0, 20.0],
                vec![-65.0, -30.0, 5.0, 40.0],
                vec![-70.0, -35.0, 0.0, 40.0],
                vec![-75.0, -45.0, -10.0, 20.0, 50.0],
                vec![-80.0, -50.0, -20.0, 10.0, 40.0, 70.0, 100.0],
            ],
            spine_sizes: vec![
                vec![1.2, 0.9],
                vec![1.6, 1.2, 1.0],
                vec![2.0, 1.5, 1.2],
                vec![2.3, 1.7, 1.4, 1.1],
                vec![2.6, 1.9, 1.6, 1.2],
                vec![2.9, 2.1, 1.7, 1.4, 1.1],
                vec![3.2, 2.4, 2.0, 1.8, 1.6, 1.4, 1.2],
            ],
            ridge_ring_radius: 1.2,
            ridge_radius: 0.3,
            blend_n: 3.0,

            bump_radius: 0.2,
            bump_scale: [1.4, 1.0, 1.5],
            bump_r_a: 0.95,
            bump_jitter: 0.1,
            bump_polar_boost: 0.3,
            bump_sets: 5,

            axial_counts: vec![6, 5, 6],
            axial_span: [0.42, 0.88],
            axial_sizes: [1.9, 0.8],
            axial_radius: 0.24,
            axial_z_scale: 2.0,
            axial_tilt: 25.0,
            axial_bend_range: [3.0, 9.0],
            axial_bend_count: [1, 3],

            aperture_count: 7,
            aperture_shrink: 0.8,
            aperture_canal_shrink: 0.45,
            aperture_canal_length: 0.9,
            aperture_cone_reach: 0.9,
            aperture_cone_radius: 0.8,
            aperture_cone_round: 0.2,

            inside_wall_count: 4,
            inside_wall_center: [-1.6, 0.6],
            inside_wall_size: [1.05, 1.8, 0.9],

            textures: true,
            wall: None,
        }
    }
}

/// Parses one RON value for `key`. A fixed-size array such as `bump_scale` is a tuple in
/// RON, `(1.4, 1.0, 1.5)`; the list form `[1.4, 1.0, 1.5]` is accepted too.
/// The smallest size (radius, length, scale) a parameter may take, in units of D.
pub const MIN_SIZE: f64 = 1e-4;
/// The largest size or offset a parameter may take, in units of D (and the largest angle,
/// in degrees, of a spine).
pub const MAX_SIZE: f64 = 1e3;
/// The largest spiral growth ρ (D grows by ρ per turn: beyond this a few whorls overflow).
pub const MAX_RHO: f64 = 10.0;

fn parse<T: DeserializeOwned>(key: &str, value: &str) -> Result<T, ParamsError> {
    let v = value.trim();
    ron::from_str(v).or_else(|e| {
        let as_tuple = v
            .strip_prefix('[')
            .and_then(|r| r.strip_suffix(']'))
            .map(|inner| format!("({inner})"));
        as_tuple
            .and_then(|t| ron::from_str(&t).ok())
            .ok_or_else(|| ParamsError::BadValue {
                key: key.to_string(),
                value: value.to_string(),
                reason: Box::new(e),
            })
    })
}

/// The value of `wall`: `none`/`unset` (the solid body), a number or RON's `Some(w)`.
fn parse_wall(value: &str) -> Result<Option<f64>, ParamsError> {
    match value.trim() {
        "none" | "None" | "unset" => Ok(None),
        v => parse::<f64>("wall", v)
            .map(Some)
            .or_else(|_| parse::<Option<f64>>("wall", v)),
    }
}

macro_rules! param_fields {
    ($($f:ident),* $(,)?) => {
        /// The parameter names (the fields of [`MurexParams`]), for `set` and error messages.
        pub const PARAM_NAMES: &[&str] = &[$(stringify!($f)),*];

        impl MurexParams {
            fn set_field(&mut self, key: &str, value: &str) -> Result<(), ParamsError> {
                match key {
                    $(stringify!($f) => self.$f = parse(key, value)?,)*
                    _ => return Err(ParamsError::UnknownKey(key.to_string())),
                }
                Ok(())
            }
        }
    };
}

param_fields!(
    beta,
    rho,
    r0,
    w_count,
    v_count,
    theta_varix,
    g_count,
    g_point_radius,
    canal_start,
    canal_length,
    canal_radius,
    canal_tip_radius,
    canal_tilt,
    canal_bend,
    canal_bend_length,
    spine_radius,
    spine_bend_degrees,
    spine_bend_distance,
    spine_z_scale,
    spine_taper_x,
    spine_taper_z,
    r_a,
    spine_angles,
    spine_sizes,
    ridge_ring_radius,
    ridge_radius,
    blend_n,
    bump_radius,
    bump_scale,
    bump_r_a,
    bump_jitter,
    bump_polar_boost,
    bump_sets,
    axial_counts,
    axial_span,
    axial_sizes,
    axial_radius,
    axial_z_scale,
    axial_tilt,
    axial_bend_range,
    axial_bend_count,
    aperture_count,
    aperture_shrink,
    aperture_canal_shrink,
    aperture_canal_length,
    aperture_cone_reach,
    aperture_cone_radius,
    aperture_cone_round,
    inside_wall_count,
    inside_wall_center,
    inside_wall_size,
    textures,
    wall,
);

impl MurexParams {
    /// Reads a RON file holding a (possibly partial) `MurexParams` struct, e.g.
    /// `(w_count: 5, canal_length: 4.0)`, and validates it.
    pub fn from_ron_file(path: impl AsRef<Path>) -> Result<MurexParams, ParamsError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| ParamsError::Read {
            path: path.to_path_buf(),
            reason: e,
        })?;
        MurexParams::from_ron_str(&text).map_err(|e| ParamsError::InFile {
            path: path.to_path_buf(),
            reason: Box::new(e),
        })
    }

    /// Parses RON text (see [`MurexParams::from_ron_file`]).
    pub fn from_ron_str(text: &str) -> Result<MurexParams, ParamsError> {
        let p: MurexParams = ron::from_str(text).map_err(|e| ParamsError::Syntax(Box::new(e)))?;
        p.validate()?;
        Ok(p)
    }

    /// The parameters as RON text (every field).
    pub fn to_ron_string(&self) -> String {
        // Unreachable failure: RON serialises every value of these field types (numbers,
        // NaN and infinities included, lists, tuples, booleans, an option); it fails only for
        // maps with non-string keys and custom serialisers, which the struct has none of.
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default())
            .expect("plain data serialises")
    }

    /// Sets the field `key` (a field name, see [`PARAM_NAMES`]) from a RON value: a number
    /// (`canal_length`, `3`), a list (`[6, 5, 6]`, `[[0.9, 0.7], …]`). On an unknown key, a
    /// value of the wrong type or a value that breaks a rule, returns the reason and leaves
    /// the parameters unchanged.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), ParamsError> {
        let mut next = self.clone();
        if key.trim() == "wall" {
            next.wall = parse_wall(value)?;
        } else {
            next.set_field(key.trim(), value)?;
        }
        next.validate().map_err(|e| ParamsError::Refused {
            key: key.trim().to_string(),
            value: value.to_string(),
            reason: Box::new(e),
        })?;
        *self = next;
        Ok(())
    }

    /// [`MurexParams::set`] from one `key=value` string (the form of `--param`).
    pub fn set_assignment(&mut self, assignment: &str) -> Result<(), ParamsError> {
        let (k, v) = assignment
            .split_once('=')
            .ok_or_else(|| ParamsError::NotAssignment(assignment.to_string()))?;
        self.set(k, v)
    }

    /// Checks the rules the types cannot hold; the first violation, in words.
    pub fn validate(&self) -> Result<(), ParamsError> {
        // Sizes and positions are bounded on both sides so that every number derived from
        // them (products, quotients such as taper = n/δ, the spiral's growth) stays within
        // what the node constructors accept: a parameter is refused here, with its name,
        // rather than by a node deep in the tree.
        let pos = |name: &str, v: f64| {
            if v.is_finite() && (MIN_SIZE..=MAX_SIZE).contains(&v) {
                Ok(())
            } else {
                Err(ParamsError::range(
                    name,
                    format!("{name} must be a number within [{MIN_SIZE:e}, {MAX_SIZE:e}], got {v}"),
                ))
            }
        };
        let fin = |name: &str, v: f64| {
            if v.is_finite() && v.abs() <= MAX_SIZE {
                Ok(())
            } else {
                Err(ParamsError::range(
                    name,
                    format!(
                        "{name} must be a finite number of magnitude at most {MAX_SIZE:e}, got {v}"
                    ),
                ))
            }
        };
        let frac = |name: &str, v: f64| {
            if (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                Err(ParamsError::range(
                    name,
                    format!("{name} must be within [0, 1], got {v}"),
                ))
            }
        };
        if !(self.beta >= 1.0 && self.beta <= 89.0) {
            return Err(ParamsError::range(
                "beta",
                format!("beta must be within [1, 89] degrees, got {}", self.beta),
            ));
        }
        if !(self.rho > 1.0 && self.rho <= MAX_RHO) {
            return Err(ParamsError::range(
                "rho",
                format!("rho must be > 1 and at most {MAX_RHO}, got {}", self.rho),
            ));
        }
        pos("r0", self.r0)?;
        if !(1..=64).contains(&self.w_count) {
            return Err(ParamsError::range(
                "w_count",
                format!("w_count must be within [1, 64], got {}", self.w_count),
            ));
        }
        if !(1..=12).contains(&self.v_count) {
            return Err(ParamsError::range(
                "v_count",
                format!("v_count must be within [1, 12], got {}", self.v_count),
            ));
        }
        if !(1..=64).contains(&self.g_count) {
            return Err(ParamsError::range(
                "g_count",
                format!("g_count must be within [1, 64], got {}", self.g_count),
            ));
        }
        if !(self.theta_varix > 0.0 && self.theta_varix <= 360.0) {
            return Err(ParamsError::range(
                "theta_varix",
                format!(
                    "theta_varix must be within (0, 360] degrees, got {}",
                    self.theta_varix
                ),
            ));
        }
        pos("g_point_radius", self.g_point_radius)?;
        for (i, c) in self.canal_start.iter().enumerate() {
            fin(&format!("canal_start[{i}]"), *c)?;
        }
        pos("canal_length", self.canal_length)?;
        pos("canal_radius", self.canal_radius)?;
        pos("canal_tip_radius", self.canal_tip_radius)?;
        if self.canal_tip_radius > self.canal_radius {
            return Err(ParamsError::range(
                "canal_tip_radius",
                format!(
                    "canal_tip_radius ({}) must not exceed canal_radius ({}): the taper only narrows",
                    self.canal_tip_radius, self.canal_radius
                ),
            ));
        }
        if self.canal_tilt.is_nan() || self.canal_tilt.abs() > 180.0 {
            return Err(ParamsError::range(
                "canal_tilt",
                format!(
                    "canal_tilt must be within [-180, 180] degrees, got {}",
                    self.canal_tilt
                ),
            ));
        }
        if self.canal_bend.is_nan() || self.canal_bend.abs() > 180.0 {
            return Err(ParamsError::range(
                "canal_bend",
                format!(
                    "canal_bend must be within [-180, 180] degrees, got {}",
                    self.canal_bend
                ),
            ));
        }
        if !(0.05..=1.0).contains(&self.canal_bend_length) {
            return Err(ParamsError::range(
                "canal_bend_length",
                format!(
                    "canal_bend_length must be within [0.05, 1], got {}",
                    self.canal_bend_length
                ),
            ));
        }
        pos("spine_radius", self.spine_radius)?;
        if self.spine_bend_degrees.is_nan() || self.spine_bend_degrees.abs() > 180.0 {
            return Err(ParamsError::range(
                "spine_bend_degrees",
                format!(
                    "spine_bend_degrees must be within [-180, 180], got {}",
                    self.spine_bend_degrees
                ),
            ));
        }
        pos("spine_bend_distance", self.spine_bend_distance)?;
        pos("spine_z_scale", self.spine_z_scale)?;
        if !(self.spine_taper_x >= 0.0 && self.spine_taper_x <= MAX_SIZE) {
            return Err(ParamsError::range(
                "spine_taper_x",
                format!(
                    "spine_taper_x must be within [0, {MAX_SIZE:e}], got {}",
                    self.spine_taper_x
                ),
            ));
        }
        if !(self.spine_taper_z >= 0.0 && self.spine_taper_z <= MAX_SIZE) {
            return Err(ParamsError::range(
                "spine_taper_z",
                format!(
                    "spine_taper_z must be within [0, {MAX_SIZE:e}], got {}",
                    self.spine_taper_z
                ),
            ));
        }
        pos("r_a", self.r_a)?;
        if self.spine_angles.len() != self.w_count || self.spine_sizes.len() != self.w_count {
            return Err(ParamsError::range(
                "spine_angles",
                format!(
                    "spine_angles and spine_sizes need one list per whorl (w_count = {}), got {} and {}",
                    self.w_count,
                    self.spine_angles.len(),
                    self.spine_sizes.len()
                ),
            ));
        }
        for (w, (a, s)) in self.spine_angles.iter().zip(&self.spine_sizes).enumerate() {
            if a.len() != s.len() {
                return Err(ParamsError::range(
                    "spine_angles",
                    format!(
                        "whorl {w}: spine_angles has {} spines but spine_sizes has {}",
                        a.len(),
                        s.len()
                    ),
                ));
            }
            for &x in a {
                fin(&format!("spine_angles[{w}]"), x)?;
            }
            for &x in s {
                pos(&format!("spine_sizes[{w}]"), x)?;
            }
        }
        pos("ridge_ring_radius", self.ridge_ring_radius)?;
        pos("ridge_radius", self.ridge_radius)?;
        if !(1.0..=64.0).contains(&self.blend_n) {
            return Err(ParamsError::range(
                "blend_n",
                format!("blend_n must be within [1, 64], got {}", self.blend_n),
            ));
        }
        pos("bump_radius", self.bump_radius)?;
        for (i, s) in self.bump_scale.iter().enumerate() {
            pos(&format!("bump_scale[{i}]"), *s)?;
        }
        pos("bump_r_a", self.bump_r_a)?;
        if !(0.0..=0.3).contains(&self.bump_jitter) {
            return Err(ParamsError::range(
                "bump_jitter",
                format!(
                    "bump_jitter must be within [0, 0.3], got {}",
                    self.bump_jitter
                ),
            ));
        }
        if !(0.0..=4.0).contains(&self.bump_polar_boost) {
            return Err(ParamsError::range(
                "bump_polar_boost",
                format!(
                    "bump_polar_boost must be within [0, 4], got {}",
                    self.bump_polar_boost
                ),
            ));
        }
        if self.bump_sets > 64 {
            return Err(ParamsError::range(
                "bump_sets",
                format!("bump_sets must be at most 64, got {}", self.bump_sets),
            ));
        }
        if self.axial_counts.is_empty() || self.axial_counts.iter().any(|&c| c > 64) {
            return Err(ParamsError::range(
                "axial_counts",
                format!(
                    "axial_counts needs at least one entry, each at most 64, got {:?}",
                    self.axial_counts
                ),
            ));
        }
        frac("axial_span[0]", self.axial_span[0])?;
        frac("axial_span[1]", self.axial_span[1])?;
        pos("axial_sizes[0]", self.axial_sizes[0])?;
        pos("axial_sizes[1]", self.axial_sizes[1])?;
        pos("axial_radius", self.axial_radius)?;
        pos("axial_z_scale", self.axial_z_scale)?;
        fin("axial_tilt", self.axial_tilt)?;
        let [b0, b1] = self.axial_bend_range;
        if !(b0 >= 0.0 && b0 <= b1 && b1 <= 90.0) {
            return Err(ParamsError::range(
                "axial_bend_range",
                format!(
                    "axial_bend_range must be [lo, hi] with 0 <= lo <= hi <= 90, got {:?}",
                    [b0, b1]
                ),
            ));
        }
        let [c0, c1] = self.axial_bend_count;
        if !(c0 <= c1 && c1 <= 8) {
            return Err(ParamsError::range(
                "axial_bend_count",
                format!(
                    "axial_bend_count must be [lo, hi] with lo <= hi <= 8, got {:?}",
                    [c0, c1]
                ),
            ));
        }
        if !(1..=64).contains(&self.aperture_count) {
            return Err(ParamsError::range(
                "aperture_count",
                format!(
                    "aperture_count must be within [1, 64], got {}",
                    self.aperture_count
                ),
            ));
        }
        pos("aperture_shrink", self.aperture_shrink)?;
        pos("aperture_canal_shrink", self.aperture_canal_shrink)?;
        pos("aperture_canal_length", self.aperture_canal_length)?;
        frac("aperture_cone_reach", self.aperture_cone_reach)?;
        if !(self.aperture_cone_radius >= 0.0 && self.aperture_cone_radius <= MAX_SIZE) {
            return Err(ParamsError::range(
                "aperture_cone_radius",
                format!(
                    "aperture_cone_radius must be within [0, {MAX_SIZE:e}], got {}",
                    self.aperture_cone_radius
                ),
            ));
        }
        pos("aperture_cone_round", self.aperture_cone_round)?;
        if self.inside_wall_count > 64 {
            return Err(ParamsError::range(
                "inside_wall_count",
                format!(
                    "inside_wall_count must be at most 64, got {}",
                    self.inside_wall_count
                ),
            ));
        }
        for (i, c) in self.inside_wall_center.iter().enumerate() {
            fin(&format!("inside_wall_center[{i}]"), *c)?;
        }
        for (i, s) in self.inside_wall_size.iter().enumerate() {
            pos(&format!("inside_wall_size[{i}]"), *s)?;
        }
        if let Some(w) = self.wall {
            pos("wall", w)?;
        }
        Ok(())
    }

    /// The helico-spiral of these parameters.
    pub fn spiral(&self) -> super::spiral::HelicoSpiral {
        super::spiral::HelicoSpiral {
            beta: self.beta,
            rho: self.rho,
            r0: self.r0,
        }
    }

    /// θ_g = θ_varix / g_count (eq 10.7).
    pub fn theta_g(&self) -> f64 {
        self.theta_varix / self.g_count as f64
    }

    /// s_count of whorl `w` (0-based): the length of its spine tables.
    pub fn s_count(&self, w: usize) -> usize {
        self.spine_angles.get(w).map_or(0, Vec::len)
    }

    /// The number of whorl sections, w_count · v_count (21).
    pub fn section_count(&self) -> usize {
        self.w_count * self.v_count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_round_trip() {
        let p = MurexParams::default();
        p.validate().unwrap();
        let back = MurexParams::from_ron_str(&p.to_ron_string()).unwrap();
        assert_eq!(back, p);
        // `--param` knows every field: the names match the serialised struct's.
        let json = serde_json::to_value(&p).unwrap();
        let mut fields: Vec<&str> = json
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        let mut names = PARAM_NAMES.to_vec();
        fields.sort_unstable();
        names.sort_unstable();
        assert_eq!(fields, names);
    }

    #[test]
    fn partial_ron_keeps_defaults() {
        let p = MurexParams::from_ron_str("(canal_length: 4.0, axial_counts: [5])").unwrap();
        assert_eq!(p.canal_length, 4.0);
        assert_eq!(p.axial_counts, vec![5]);
        assert_eq!(p.rho, 1.3);
    }
}
