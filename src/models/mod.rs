//! Built-in models: test shapes with exact analytic surfaces (tests and benchmarks rely on
//! these definitions) and, in later stages, the chapter's models.

use glam::DVec3;

use crate::blobtree::{Falloff, Node};

pub mod anemone;
mod error;
pub mod murex;

pub use anemone::ContactPair;
pub use error::ParamsError;

/// A built-in model: its name pattern and one-line description.
pub struct Builtin {
    /// The name (`helix-N` stands for any positive integer N).
    pub name: &'static str,
    /// One line for `whorl models`.
    pub description: &'static str,
}

/// Every built-in model.
pub const BUILTINS: &[Builtin] = &[
    Builtin {
        name: "sphere",
        description: "a point at the origin, visible radius 1 (exact surface: the unit sphere)",
    },
    Builtin {
        name: "torus",
        description: "a circle of radius 1 in the xz-plane, visible radius 0.25 (exact: a torus R=1, r=0.25)",
    },
    Builtin {
        name: "capsule",
        description: "a segment from (0,-1,0) to (0,1,0), visible radius 0.5 (exact: a capsule)",
    },
    Builtin {
        name: "blend-pair",
        description: "two points at (±0.6,0,0), visible radius 0.5 each, blended (Σ)",
    },
    Builtin {
        name: "murex",
        description: "the Murex cabritii shell of the chapter (eq 10.1-10.23, with the textures of 10.5), default parameters, seed 1",
    },
    Builtin {
        name: "anemone",
        description: "the sea anemone on a rock of Fig. 10.1, base fitted by rigid contact in `whorl build` (seed varies the rock)",
    },
    Builtin {
        name: "helix-N",
        description: "N points on a conical helix, Wyvill fall-off, summed (the benchmark model shared with Fidget)",
    },
];

/// The error for an unknown model name.
#[derive(Debug, thiserror::Error)]
#[error(
    "unknown model '{0}': expected a built-in name (see `whorl models`) or a path to a .ron scene"
)]
pub struct UnknownModel(pub String);

/// The tree of a built-in model.
pub fn builtin(name: &str) -> Result<Node, UnknownModel> {
    Ok(match name {
        "sphere" => Node::point([0.0; 3], 1.0),
        "torus" => Node::circle([0.0; 3], [0.0, 1.0, 0.0], 1.0, 0.25),
        "capsule" => Node::segment([0.0, -1.0, 0.0], [0.0, 1.0, 0.0], 0.5),
        "murex" => murex::builtin_murex(),
        "anemone" => anemone::builtin_anemone(),
        "blend-pair" => Node::blend(vec![
            Node::point([-0.6, 0.0, 0.0], 0.5),
            Node::point([0.6, 0.0, 0.0], 0.5),
        ]),
        _ => match name.strip_prefix("helix-").map(str::parse::<usize>) {
            Some(Ok(n)) if (1..=10_000_000).contains(&n) => helix(n),
            _ => return Err(UnknownModel(name.to_string())),
        },
    })
}

/// The built-ins that are two models joined by contact on the grid (`anemone`), for a seed.
pub fn contact_pair(name: &str, seed: u64) -> Option<ContactPair> {
    (name == "anemone").then(|| anemone::builtin_scene(seed).pair)
}

/// The benchmark helix: point i (t = i/N, i = 0..N) at (ρ cos 6πt, ρ sin 6πt, −0.8 + 1.2t),
/// ρ = 0.15 + 0.6t, Wyvill fall-off with influence radius R, R² = 0.0144·(0.5 + t), all
/// summed, iso 0.5.
pub fn helix(n: usize) -> Node {
    let u = Falloff::Wyvill.iso_u();
    let children = (0..n)
        .map(|i| {
            let t = i as f64 / n as f64;
            let rho = 0.15 + 0.6 * t;
            let a = 6.0 * std::f64::consts::PI * t;
            let r_infl = (0.0144 * (0.5 + t)).sqrt();
            Node::point([rho * a.cos(), rho * a.sin(), -0.8 + 1.2 * t], r_infl * u)
        })
        .collect();
    Node::blend(children)
}

/// The exact signed distance (negative inside) to the analytic surface of a test shape, where
/// one is known: `sphere`, `torus`, `capsule`.
pub fn analytic_distance(name: &str) -> Option<fn(DVec3) -> f64> {
    match name {
        "sphere" => Some(|p| p.length() - 1.0),
        "torus" => Some(|p| {
            let q = (p.x * p.x + p.z * p.z).sqrt() - 1.0;
            (q * q + p.y * p.y).sqrt() - 0.25
        }),
        "capsule" => Some(|p| {
            let y = p.y.clamp(-1.0, 1.0);
            (p - DVec3::new(0.0, y, 0.0)).length() - 0.5
        }),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blobtree::Model;
    use glam::Vec3A;

    #[test]
    fn analytic_shapes_have_their_surface_where_the_field_says() {
        for name in ["sphere", "torus", "capsule"] {
            let m = Model::compile(&builtin(name).unwrap()).unwrap();
            let sd = analytic_distance(name).unwrap();
            for p in [
                DVec3::new(1.0, 0.0, 0.0),
                DVec3::new(0.0, 0.0, 1.25),
                DVec3::new(0.0, 1.5, 0.0),
                DVec3::new(0.5, 0.0, 0.0),
                DVec3::new(0.8, 0.0, 0.6),
            ] {
                let f = m.field(Vec3A::from(p.as_vec3()));
                let d = sd(p);
                if d.abs() < 1e-6 {
                    assert!(
                        (f - 0.5).abs() < 1e-5,
                        "{name} at {p}: field {f} on the surface"
                    );
                } else {
                    assert_eq!(f > 0.5, d < 0.0, "{name} at {p}: field {f}, distance {d}");
                }
            }
        }
    }

    #[test]
    fn names() {
        assert!(builtin("helix-10").is_ok());
        assert!(builtin("helix-0").is_err());
        assert!(builtin("helix-x").is_err());
        assert!(builtin("nope").is_err());
        assert_eq!(builtin("helix-100").unwrap().primitive_count(), 100);
    }
}
