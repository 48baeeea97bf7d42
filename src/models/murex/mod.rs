//! The *Murex cabritii* shell of the seed chapter, §10.2–10.6 (eq 10.1–10.23), with the
//! textures of §10.5.
//!
//! ```text
//! B_murex = ((B_body − B_aperture) ∪ B_insidewall) + f_textF(B_axspinerows)          eq 10.23
//! B_body  = f_control({(j, j+1)})(B_vbwhorl_v^w …)                                      eq 10.22
//! B_vbwhorl_v^w = f_textG(B_whorl_v^w) + f_textF(B_varix_v^w) + f_textF(B_bumpsection_v^w)   eq 10.22
//! ```
//!
//! | eq | function |
//! |---|---|
//! | 10.1–10.4 | [`HelicoSpiral::radius`], [`HelicoSpiral::height`], [`HelicoSpiral::size`], [`HelicoSpiral::MUREX`] |
//! | 10.5 | [`b_point`], [`b_line`] |
//! | 10.6 | [`HelicoSpiral::place`] |
//! | 10.7 | [`whorl_section`] |
//! | 10.8 | [`body_from_sections`] (used by [`body`]) |
//! | 10.9 | [`generating_surface`] (with [`canal_line`]) |
//! | 10.10 | [`spine`] |
//! | 10.11 | [`varix_base`] |
//! | 10.12 | [`varix`] |
//! | 10.13 | [`bump`] |
//! | 10.14 | [`bump_set`] |
//! | 10.15 | [`bump_section`] |
//! | 10.16 | [`jittered_bump_scale`] |
//! | §10.4.4 | [`axial_spine`], [`axial_row`], [`axial_spine_rows`] |
//! | 10.17 | [`aperture_generating_surface`] |
//! | 10.18 | [`aperture_whorl`] |
//! | 10.19 | [`aperture`] |
//! | 10.20 | [`body_with_opening`] |
//! | 10.21 | [`body_with_aperture`] (with [`inside_wall`]) |
//! | 10.22 | [`vb_whorl`] (with [`section_support`]), [`body`] |
//! | 10.23 | [`murex`] |
//! | `wall` (hollow shell) | [`cavity`], [`hollow`] (with [`body_tube_radius`]): B_g's point (eq 10.9, `g_point_radius`·D(θ) of eq 10.3) shrunk by the wall along the helico-spiral (eq 10.1–10.6), subtracted from B_body before eq 10.20 |
//! | (ours) | [`protoconch`]: the closed tip of the spire, blended in [`body`] |
//!
//! **Indexing.** Whorls count from 0 (w = 0 is the apex whorl, w_count − 1 the body whorl)
//! and varices within a whorl from 1 (v = 1..=v_count). This is the reading under which the
//! chapter's formulas agree with each other: section (w, v) spans
//! ((3w + v − 1)θ_varix, (3w + v)θ_varix] (eq 10.7), its varix sits at its end, (3w + v)θ_varix
//! (eq 10.12), its bump sets between the two (eq 10.15), and the last section (w = 6, v = 3)
//! starts at (w_count·v_count − 1)θ_varix as eq 10.18 says. The chapter's linear section
//! number is j = 3w + v ∈ 1..=21; the controlled blend's groups are 0-based, {(j − 1, j)}.
//! (With v_count other than 3, "3" reads v_count throughout.)
//!
//! **Frames.** The pieces are built in the chapter frame (spire toward −y, see [`spiral`]);
//! [`murex`] and the figures turn the result upright with [`upright`].
//!
//! **Parts and colours**: body 1, varix (spines + ridge) 2, bump 3, canal (axial) spines 4,
//! inside wall 5, canal line 6 ([`part`]). Colours come from the four shell textures of
//! Fig 10.12 (`blobtree::shell_textures`): gradient-interpolated on each whorl section
//! (support: the helico-spiral), field-interpolated on the varices, the bump sections and
//! the axial spine rows, wrapped in [`vb_whorl`] and [`murex`] only, so textures blend where
//! the parts blend. The constant colours of [`color`] are what the parts carry with
//! `textures: false` and in the figure set-ups built from single pieces (those built from
//! [`vb_whorl`] are textured); the inside wall and the aperture keep theirs (the chapter
//! textures neither).
//!
//! **Randomness.** Every random choice (bump jitter, axial spine bends) comes from a
//! `ChaCha8Rng` seeded with the model seed, one stream per section or row, so a given seed
//! gives the same tree whatever else changes.

mod aperture;
mod body;
mod bumps;
mod canal;
mod cavity;
mod figures;
mod growth;
mod params;
pub mod spiral;
mod varix;

pub use aperture::{
    aperture, aperture_generating_surface, aperture_protected_sections, aperture_whorl,
    body_with_aperture, body_with_opening, inside_wall,
};
pub use body::{
    b_point, body, body_from_sections, generating_surface, protoconch, section_angle,
    section_index, section_support, vb_whorl, whorl_section,
};
pub use bumps::{
    BumpStage, bump, bump_section, bump_section_staged, bump_set, jittered_bump_scale,
};
pub use canal::{
    AxialBend, CanalFrame, axial_row, axial_spine, axial_spine_rows, canal_frame, canal_line,
};
pub use cavity::{body_tube_radius, cavity, cavity_nodes, hollow};
pub use figures::{FIGURE_WALL, SECTION_PANEL, figure_models, figure_models_with};
pub use growth::{GrowthAngle, upright_rotation};
pub use params::{MurexParams, PARAM_NAMES};
pub use spiral::HelicoSpiral;
pub use varix::{VarixStage, b_line, spine, varix, varix_angle, varix_base, varix_base_staged};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::blobtree::{Invalid, Node, shell_textures};
use crate::models::ParamsError;

/// Part ids (set on every primitive; the `part` grid and the meshes carry them). A blend
/// takes the part of its largest contributor, a difference that of its base, so on the
/// surface each id marks where that part dominates.
pub mod part {
    /// The main body whorl (B_g's point, eq 10.9).
    pub const BODY: i32 = 1;
    /// Varices: spines and ridge (eq 10.10–10.12).
    pub const VARIX: i32 = 2;
    /// Bumps (eq 10.13–10.16).
    pub const BUMP: i32 = 3;
    /// The axial spines on the last whorl's canal (§10.4.4).
    pub const CANAL_SPINE: i32 = 4;
    /// The inside wall of the aperture (eq 10.21) and the aperture solid (eq 10.17–10.19,
    /// only seen in its own figures: a difference keeps its base's part).
    pub const INSIDE_WALL: i32 = 5;
    /// The canal: B_g's bent, tapered line (eq 10.9).
    pub const CANAL: i32 = 6;
    /// Every id with its name, in id order (for reports and legends).
    pub const NAMES: &[(i32, &str)] = &[
        (BODY, "body"),
        (VARIX, "varix"),
        (BUMP, "bump"),
        (CANAL_SPINE, "canal spine"),
        (INSIDE_WALL, "inside wall"),
        (CANAL, "canal"),
    ];
}

/// Constant colours (linear RGB) per part: the inside wall's, and every part's with
/// `textures: false`.
pub mod color {
    /// Body: a warm cream (sRGB ≈ 230, 205, 170).
    pub const BODY: [f64; 3] = [0.79, 0.61, 0.40];
    /// Varices: chestnut brown (sRGB ≈ 140, 90, 60).
    pub const VARIX: [f64; 3] = [0.26, 0.10, 0.045];
    /// Bumps: tan (sRGB ≈ 205, 165, 120).
    pub const BUMP: [f64; 3] = [0.61, 0.38, 0.19];
    /// Canal: light brown (sRGB ≈ 175, 125, 85).
    pub const CANAL: [f64; 3] = [0.43, 0.21, 0.09];
    /// Axial canal spines: a darker brown (sRGB ≈ 150, 100, 65).
    pub const CANAL_SPINE: [f64; 3] = [0.30, 0.13, 0.053];
    /// Inside wall: glossy pinkish white (sRGB ≈ 240, 222, 215).
    pub const INSIDE_WALL: [f64; 3] = [0.87, 0.73, 0.68];
    /// Figure 10.5's alternating section colours: dark.
    pub const DARK: [f64; 3] = [0.18, 0.09, 0.05];
    /// Figure 10.5's alternating section colours: light.
    pub const LIGHT: [f64; 3] = [0.85, 0.75, 0.6];
}

/// The random stream for one purpose of a model seed (sections and rows draw from their own
/// streams, so the same seed gives the same choices whatever else changes).
pub(crate) fn rng_for(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

/// Random streams: bumps of section k use `BUMP_STREAM + k`, axial row r `AXIAL_STREAM + r`.
pub(crate) const BUMP_STREAM: u64 = 1 << 20;
pub(crate) const AXIAL_STREAM: u64 = 2 << 20;

/// The end of the body (the last varix, at the aperture's lip): w_count·v_count·θ_varix.
pub fn end_angle(p: &MurexParams) -> f64 {
    p.section_count() as f64 * p.theta_varix
}

/// Turns a chapter-frame model upright: 180° about x (the spire now points +y, later whorls
/// are lower, the canal points −y; a rotation, so the shell stays dextral), then about y so
/// that the aperture of a shell ending at `end_theta` faces +z (toward a default camera).
/// The apex stays at the origin. An error only for an angle that is not a finite number.
pub fn upright(node: Node, end_theta: f64) -> Result<Node, Invalid> {
    node.rotate(180.0, [1.0, 0.0, 0.0])
        .try_rotate(end_theta.rem_euclid(360.0), [0.0, 1.0, 0.0])
}

/// B_murex (eq 10.23): ((B_body − B_aperture) ∪ B_insidewall) + f_textF(B_axspinerows),
/// turned [`upright`] (the textures only when `params.textures`). `seed` drives every random
/// choice.
///
/// The parameters may come from a user: they are checked first ([`MurexParams::validate`]:
/// the first value out of range is the error, naming it), and every number derived from them
/// reaches the tree through the checked (`try_`) node constructors, so values that are each
/// in range but together leave what a node accepts (a spiral grown past the coordinates a
/// scene may hold) are an error too ([`ParamsError::Node`]), never a panic.
pub fn murex(params: &MurexParams, seed: u64) -> Result<Node, ParamsError> {
    let tree = murex_chapter_frame(params, seed)?;
    Ok(upright(tree, end_angle(params))?)
}

/// [`murex`] before [`upright`]: in the chapter frame (checked the same way). With
/// `params.wall` set, B_body is [`hollow`]ed (B_body − B_cavity) before the aperture is cut.
pub fn murex_chapter_frame(params: &MurexParams, seed: u64) -> Result<Node, ParamsError> {
    params.validate()?;
    let shell = body_with_aperture(params, hollow(params, body(params, seed)?)?)?;
    Ok(match axial_spine_rows(params, seed)? {
        Some(rows) if params.textures => {
            Node::blend(vec![shell, rows.texture_f(shell_textures().canal_spines)])
        }
        Some(rows) => Node::blend(vec![shell, rows]),
        None => shell,
    })
}

/// The built-in `murex` model: default parameters, seed 1.
pub fn builtin_murex() -> Node {
    // Unreachable failure: the defaults are constants, in range (the unit test
    // `defaults_are_valid_and_round_trip`) and built by every test of tests/murex.rs.
    murex(&MurexParams::default(), 1).expect("the default murex parameters build")
}
