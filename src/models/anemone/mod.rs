//! The sea anemone *Stomphia coccinea* on a rock (the chapter's Fig. 10.1): a body
//! column blended from primitives, an oral disc, tentacles as tapered lines placed by spiral
//! phyllotaxis and blended to the body, a procedural rock of blended points with seeded
//! variation, and the anemone's base fitted to the rock by precise contact modelling.
//!
//! ```text
//! B_anemone = Σ(column, pedal disc, oral disc, ∪ tentacle_n)     n = first … first+count−1
//! tentacle_n: tapered line, root at (r_n cos θ_n, y_disc, r_n sin θ_n),
//!             θ_n = n·α (α = 137.5078°, the golden angle), r_n = c·√n    (docs/math.md §5)
//! B_rock    = Σ(main lump, side lumps)                              (seeded jitter)
//! result    = PCM(A = B_anemone, B = B_rock, rigid)                 (docs/math.md §2.6)
//! ```
//!
//! **Layering.** Models do not sample or touch grids: this module builds the two trees and
//! says how they meet ([`ContactPair`]); the contact itself is applied on the grid by the
//! build pipeline (`whorl build anemone`, [`crate::pipeline::sample_pair`]), which samples both
//! trees on one lattice and calls [`crate::ops::contact()`] with the rock rigid, so that only the
//! anemone's base deforms and conforms to the rock. [`crate::models::builtin`]`("anemone")`
//! alone (for `whorl render anemone`, `whorl scene anemone`) is the union of the two trees
//! *before* contact.
//!
//! **Placement of the foot.** On vertical lines through the foot's disc, the rock's top
//! ([`surface_height`]) and the anemone's sole ([`bottom_height`]) are measured on the two
//! fields; the anemone is moved down until it overlaps the rock by at least
//! [`AnemoneParams::sink`] on every line, so the foot interpenetrates the rock all over its
//! footprint and the contact has something to fit.
//!
//! **Parts and colours**: column and foot 1, oral disc 2, tentacles 3, rock 4 (inside each
//! tree; the contact's union labels the anemone 1 and the rock 2).
//!
//! **Randomness.** The rock's variation comes from a `ChaCha8Rng` seeded with the model seed
//! (stream [`ROCK_STREAM`]); the anemone itself is deterministic.

mod body;
mod params;
mod rock;
mod tentacles;

pub use body::{anemone, column, disc_height};
pub use params::{AnemoneParams, GOLDEN_ANGLE_DEG};
pub use rock::{bottom_height, rock, surface_height};
pub use tentacles::{Tentacle, phyllotaxis, tentacle_crown, tentacle_node, tentacles};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::blobtree::{Model, Node};
use crate::models::ParamsError;

/// Part ids (inside each tree).
pub mod part {
    /// Column and pedal disc.
    pub const COLUMN: i32 = 1;
    /// Oral disc.
    pub const ORAL_DISC: i32 = 2;
    /// Tentacles.
    pub const TENTACLE: i32 = 3;
    /// The rock.
    pub const ROCK: i32 = 4;
}

/// Colours (linear RGB): *Stomphia coccinea* is orange-red with a paler disc and tentacles.
pub mod color {
    /// Column: orange-red (sRGB ≈ 220, 110, 70).
    pub const COLUMN: [f64; 3] = [0.72, 0.16, 0.06];
    /// Oral disc: salmon (sRGB ≈ 235, 150, 110).
    pub const ORAL_DISC: [f64; 3] = [0.83, 0.30, 0.16];
    /// Tentacles: pale salmon (sRGB ≈ 245, 190, 160).
    pub const TENTACLE: [f64; 3] = [0.91, 0.51, 0.35];
    /// Rock: grey-brown (sRGB ≈ 120, 110, 95).
    pub const ROCK: [f64; 3] = [0.19, 0.16, 0.11];
}

/// The random stream of the rock.
pub const ROCK_STREAM: u64 = 3 << 20;

fn rng_for(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

/// A built-in that is two models joined by precise contact on the grid: `a` deforms
/// (with `rigid`, only `a`), `b` is the other object. The options mirror
/// `grid::ops::ContactOptions` (models do not depend on the grid layer).
#[derive(Clone, Debug)]
pub struct ContactPair {
    /// The first object (the one that deforms when rigid).
    pub a: Node,
    /// The second object.
    pub b: Node,
    /// Propagation width w (world units); `None`: the operator's default (twice the depth).
    pub width: Option<f64>,
    /// Bulge control α.
    pub alpha: f64,
    /// Only `a` deforms.
    pub rigid: bool,
    /// Choose the bulge so that `a` keeps its volume.
    pub preserve_volume: bool,
}

/// The anemone scene: both trees, where things were put, and the contact.
#[derive(Clone, Debug)]
pub struct AnemoneScene {
    /// The anemone and the rock, and how they meet (A = anemone, rigid rock).
    pub pair: ContactPair,
    /// Every tentacle's placement (index order).
    pub tentacles: Vec<Tentacle>,
    /// Height of the pedal disc's mid-plane.
    pub foot_y: f64,
    /// The vertical lines (x, z) through the foot's disc where the placement measured the
    /// overlap (the centre and rings out to the foot's skeleton radius).
    pub footprint: Vec<[f64; 2]>,
    /// Least vertical overlap of anemone and rock on those lines (= `sink`).
    pub least_overlap: f64,
    /// Largest vertical overlap on those lines.
    pub deepest_overlap: f64,
}

/// The most steps a search along one vertical line of the foot takes: the step grows for a
/// longer line, so the placement's work does not depend on the sizes (the defaults take
/// about 930 steps on the rock and 250 on the anemone, at their own fixed step).
pub const MAX_LINE_STEPS: f64 = 10_000.0;

/// Builds the scene for parameters and a seed (the seed varies the rock). Fails with one
/// error on bad parameters (the first value out of range, or values that together give a
/// node a number its checked constructor refuses), or when a vertical line through the foot
/// misses the rock or the anemone.
pub fn scene(p: &AnemoneParams, seed: u64) -> Result<AnemoneScene, ParamsError> {
    p.validate()?;
    let rock = rock(p, seed)?;
    let compile = |n: &Node, what: &'static str| {
        Model::compile(n).map_err(|e| ParamsError::Compile {
            what,
            reason: Box::new(e),
        })
    };
    let m_rock = compile(&rock, "rock")?;
    // The anemone with its foot at height 0, measured, then moved into place.
    let m_anem = compile(
        &anemone(p, 0.0, &tentacles(p, disc_height(p, 0.0)))?,
        "anemone",
    )?;
    let c = p.rock_center;
    let reach = p.rock_radius + p.rock_lump_radius * (1.0 + p.rock_jitter) + p.rock_spread;
    let (r_top, r_bottom) = (c[1] + 2.0 * reach, c[1] - 2.0 * reach);
    let step = (p.rock_knob_radius.min(p.foot_thickness) * 0.1).max(1e-4);
    let rock_step = step.max((r_top - r_bottom) / MAX_LINE_STEPS);
    let sole_step = step.max(2.0 * p.column_height / MAX_LINE_STEPS);
    let mut footprint = vec![[0.0, 0.0]];
    for ring in 1..=4 {
        let r = p.foot_radius * ring as f64 / 4.0;
        let count = 8 * ring;
        for k in 0..count {
            let a = std::f64::consts::TAU * k as f64 / count as f64;
            footprint.push([r * a.cos(), r * a.sin()]);
        }
    }
    let mut gaps = Vec::with_capacity(footprint.len());
    for &[x, z] in &footprint {
        let top = surface_height(&m_rock, x, z, r_top, r_bottom, rock_step)
            .ok_or(ParamsError::NoRock { x, z })?;
        let bottom = bottom_height(&m_anem, x, z, p.column_height, -p.column_height, sole_step)
            .ok_or(ParamsError::NoSole { x, z })?;
        gaps.push(top - bottom);
    }
    let least = gaps.iter().copied().fold(f64::INFINITY, f64::min);
    let most = gaps.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let foot_y = least - p.sink;
    let ts = tentacles(p, disc_height(p, foot_y));
    Ok(AnemoneScene {
        pair: ContactPair {
            a: anemone(p, foot_y, &ts)?,
            b: rock,
            width: None,
            alpha: 0.5,
            rigid: true,
            preserve_volume: false,
        },
        tentacles: ts,
        foot_y,
        footprint,
        least_overlap: p.sink,
        deepest_overlap: most - least + p.sink,
    })
}

/// The default scene for a seed (the built-in `anemone`).
pub fn builtin_scene(seed: u64) -> AnemoneScene {
    // Unreachable failure: the defaults are constants, in range, and build (the tests of this
    // module and tests/anemone.rs); the seed moves only the side lumps and knobs, never the
    // main lump, which lies under the whole foot, so no seed leaves a line without rock.
    scene(&AnemoneParams::default(), seed).expect("the default anemone parameters are valid")
}

/// The built-in `anemone` as one tree: the anemone ∪ the rock *before* contact (seed 1).
/// `whorl build anemone` applies the contact on the grid instead (module doc).
pub fn builtin_anemone() -> Node {
    let s = builtin_scene(1);
    Node::union(vec![s.pair.a, s.pair.b])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placement_follows_vogel() {
        let p = AnemoneParams::default();
        let s = builtin_scene(1);
        assert_eq!(s.tentacles.len(), p.tentacle_count);
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        for t in &s.tentacles {
            assert!((t.azimuth - t.n as f64 * golden).abs() < 1e-9);
            assert!((t.radius - p.phyllotaxis_c * (t.n as f64).sqrt()).abs() < 1e-12);
            let tip_az = t.tip.z.atan2(t.tip.x);
            let d = (tip_az - t.azimuth).rem_euclid(std::f64::consts::TAU);
            assert!(d.min(std::f64::consts::TAU - d) < 1e-9);
        }
        assert!(s.least_overlap > 0.0 && s.deepest_overlap >= s.least_overlap);
    }

    #[test]
    fn bad_parameters_are_one_error() {
        let p = AnemoneParams {
            tentacle_count: 0,
            ..Default::default()
        };
        assert!(
            scene(&p, 1)
                .unwrap_err()
                .to_string()
                .contains("tentacle_count")
        );
        let p = AnemoneParams {
            disc_radius: -1.0,
            ..Default::default()
        };
        assert!(
            scene(&p, 1)
                .unwrap_err()
                .to_string()
                .contains("disc_radius")
        );
    }

    #[test]
    fn the_seed_varies_the_rock_only() {
        let a = builtin_scene(1);
        let b = builtin_scene(2);
        assert_ne!(format!("{:?}", a.pair.b), format!("{:?}", b.pair.b));
        assert_eq!(a.tentacles.len(), b.tentacles.len());
    }
}
