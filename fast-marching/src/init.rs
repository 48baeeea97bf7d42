//! Interface initialisation from a non-distance field (docs/math.md §6.6).

use crate::domain::Domain;
use crate::extend::{Crossing, Extension, InterfaceNode};
use crate::march::{InitMethod, Options};

/// Finds the interface nodes of φ₀ (negative inside) and returns them
/// without changing anything. See [`init_interface`](crate::init_interface)
/// for the rule.
///
/// Uses [`Options::spacing`] and [`Options::init`].
///
/// # Panics
/// If `phi.len() != domain.len()` or the spacing is not positive and
/// finite.
pub fn interface_nodes<D: Domain + ?Sized>(
    domain: &D,
    phi: &[f32],
    options: &Options,
) -> Vec<InterfaceNode> {
    assert_eq!(
        phi.len(),
        domain.len(),
        "phi length does not match the domain"
    );
    options.check();
    let h = options.spacing as f64;
    let slopes = options.init == InitMethod::CrossingsAndSlopes;
    let mut out = Vec::new();
    let none = Crossing {
        neighbor: 0,
        fraction: 0.0,
    };
    for (node, &p) in phi.iter().enumerate() {
        // An infinite value never has a crossing (its fraction is NaN): skip the neighbours.
        if !p.is_finite() {
            continue;
        }
        let inside = p < 0.0;
        let nbs = domain.neighbors(node);
        let mut crossings = [none; 3];
        let mut deltas = [0.0f64; 3];
        let mut count = 0usize;
        // Squared slope estimates on the axes without a crossing, in units
        // of φ per h (CrossingsAndSlopes only).
        let mut other = 0.0f64;
        for axis in 0..3 {
            let mut best: Option<(usize, f64)> = None;
            for nb in [nbs[2 * axis], nbs[2 * axis + 1]].into_iter().flatten() {
                let q = phi[nb];
                if (q < 0.0) == inside {
                    continue;
                }
                let (pd, qd) = (p as f64, q as f64);
                let delta = (pd / (pd - qd)).abs();
                if delta.is_nan() {
                    continue;
                }
                if best.is_none_or(|(_, d)| delta < d) {
                    best = Some((nb, delta));
                }
            }
            if let Some((nb, d)) = best {
                deltas[count] = d.min(1.0);
                crossings[count] = Crossing {
                    neighbor: nb,
                    fraction: d.min(1.0) as f32,
                };
                count += 1;
            } else if slopes {
                let (m, p1) = (nbs[2 * axis], nbs[2 * axis + 1]);
                let g = match (m, p1) {
                    (Some(m), Some(p1)) => 0.5 * (phi[p1] as f64 - phi[m] as f64),
                    (Some(m), None) => p as f64 - phi[m] as f64,
                    (None, Some(p1)) => phi[p1] as f64 - p as f64,
                    (None, None) => 0.0,
                };
                if g.is_finite() {
                    other += g * g;
                }
            }
        }
        if count == 0 && p != 0.0 {
            continue;
        }
        let distance = if p == 0.0 || deltas[..count].contains(&0.0) {
            0.0
        } else {
            // |φ| = h / sqrt(Σ 1/δ²), evaluated as h δmin / sqrt(Σ (δmin/δ)²).
            let dmin = deltas[..count]
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min);
            let mut s: f64 = deltas[..count]
                .iter()
                .map(|&d| {
                    let r = dmin / d;
                    r * r
                })
                .sum();
            // An axis without a crossing whose slope is g contributes
            // (g h / |φ|)² to Σ 1/δ², i.e. (δmin g / |φ|)² after scaling.
            if other > 0.0 {
                let pd = p as f64;
                s += dmin * dmin * other / (pd * pd);
            }
            let d = (h * dmin / s.sqrt()) as f32;
            if inside { -d } else { d }
        };
        out.push(InterfaceNode::new(node, distance, crossings, count as u8));
    }
    out
}

pub(crate) fn init_interface_impl<D: Domain + ?Sized, E: Extension>(
    domain: &D,
    phi: &mut [f32],
    options: &Options,
    extension: &mut E,
) -> Vec<bool> {
    extension.check_len(domain.len());
    let nodes = interface_nodes(domain, phi, options);
    if E::ACTIVE {
        extension.init_interface(&nodes);
    }
    let mut frozen = vec![false; phi.len()];
    for n in &nodes {
        phi[n.node] = n.distance;
        frozen[n.node] = true;
    }
    frozen
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DenseGrid;

    #[test]
    fn zero_nodes_and_crossing_fractions() {
        // 1-D line along x, h = 0.5: φ₀ = [-2, 0, 1, 3, -1].
        let g = DenseGrid::new([5, 1, 1]);
        let mut phi = vec![-2.0f32, 0.0, 1.0, 3.0, -1.0];
        let frozen = crate::init_interface(&g, &mut phi, &Options::new(0.5));
        // Node 0 crosses to node 1 at δ = 2/2 = 1; node 1 is on the
        // surface; node 2 has no sign change (0 counts as outside); nodes 3
        // and 4 cross at δ = 3/4 and 1/4.
        assert_eq!(frozen, [true, true, false, true, true]);
        assert_eq!(phi, [-0.5, 0.0, 1.0, 0.375, -0.125]);
    }

    #[test]
    fn nearer_crossing_and_inverse_square_sum() {
        // Node (1,1) of a 3x3 plane with crossings on both x sides (0.5
        // and 0.25 of the way) and one y crossing at 0.5: δx = 0.25,
        // δy = 0.5, |φ| = h / sqrt(16 + 4).
        let g = DenseGrid::new([3, 3, 1]);
        let mut phi = vec![1.0f32; 9];
        phi[g.index([1, 1, 0])] = 1.0;
        phi[g.index([0, 1, 0])] = -1.0; // δ = 0.5
        phi[g.index([2, 1, 0])] = -3.0; // δ = 0.25
        phi[g.index([1, 0, 0])] = -1.0; // δ = 0.5
        let nodes = interface_nodes(&g, &phi, &Options::new(2.0));
        let centre = nodes.iter().find(|n| n.node == g.index([1, 1, 0])).unwrap();
        assert_eq!(centre.crossings().len(), 2);
        assert_eq!(centre.crossings()[0].neighbor, g.index([2, 1, 0]));
        assert!((centre.distance - 2.0 / 20f32.sqrt()).abs() < 1e-6);
    }

    #[test]
    fn slopes_make_an_oblique_plane_exact() {
        // φ₀ = x + 0.3 y − 0.45 on a 2-D grid (h = 1): nodes with only an
        // x crossing still get the exact distance |φ₀| / |(1, 0.3)|.
        let g = DenseGrid::new([3, 5, 1]);
        let lin = |n: usize| {
            let c = g.coords(n);
            c[0] as f32 + 0.3 * c[1] as f32 - 0.45
        };
        let phi: Vec<f32> = (0..g.len()).map(lin).collect();
        let o = Options::new(1.0).with_init(InitMethod::CrossingsAndSlopes);
        let norm = (1.0f32 + 0.09).sqrt();
        let nodes = interface_nodes(&g, &phi, &o);
        assert!(!nodes.is_empty());
        for n in &nodes {
            assert!((n.distance - lin(n.node) / norm).abs() < 1e-6, "{n:?}");
        }
        // The plain rule overestimates where the y crossing is missing.
        let plain = interface_nodes(&g, &phi, &Options::new(1.0));
        assert!(
            plain
                .iter()
                .any(|n| n.distance.abs() > lin(n.node).abs() / norm + 1e-3)
        );
    }
}
