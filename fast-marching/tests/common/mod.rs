//! Shared helpers for the integration tests: analytic fields on dense
//! boxes.
#![allow(dead_code)]

use fast_marching::{DenseGrid, Domain};

/// A dense box of `n³` nodes covering `[-l, l]³`.
pub struct Box3 {
    pub grid: DenseGrid,
    pub n: usize,
    pub h: f32,
    pub l: f64,
}

impl Box3 {
    /// `n³` nodes over `[-1, 1]³`.
    pub fn new(n: usize) -> Self {
        Self::with_extent(n, 1.0)
    }

    /// `n³` nodes over `[-l, l]³`; the spacing is exactly representable
    /// when `2l/(n-1)` is.
    pub fn with_extent(n: usize, l: f64) -> Self {
        Self {
            grid: DenseGrid::new([n, n, n]),
            n,
            h: (2.0 * l / (n - 1) as f64) as f32,
            l,
        }
    }

    /// The position of a node, in f64.
    pub fn pos(&self, node: usize) -> [f64; 3] {
        let h = self.h as f64;
        self.grid.coords(node).map(|c| c as f64 * h - self.l)
    }

    pub fn len(&self) -> usize {
        self.grid.len()
    }

    /// A field sampled at every node.
    pub fn sample(&self, f: impl Fn([f64; 3]) -> f64) -> Vec<f32> {
        (0..self.len()).map(|i| f(self.pos(i)) as f32).collect()
    }
}

pub const CENTRE: [f64; 3] = [0.013, -0.021, 0.034];
pub const RADIUS: f64 = 0.5;

pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// Exact signed distance to the test sphere.
pub fn sphere_sdf(p: [f64; 3]) -> f64 {
    norm(sub(p, CENTRE)) - RADIUS
}

/// Nodes with a sign change of `phi` to an axis neighbour (or phi == 0),
/// found independently of the crate's init.
pub fn crossing_nodes<D: Domain>(domain: &D, phi: &[f32]) -> Vec<bool> {
    (0..domain.len())
        .map(|i| {
            phi[i] == 0.0
                || (0..3).any(|a| {
                    [false, true].into_iter().any(|s| {
                        domain
                            .neighbor(i, a, s)
                            .is_some_and(|j| (phi[j] < 0.0) != (phi[i] < 0.0))
                    })
                })
        })
        .collect()
}

/// Max and RMS of |computed - exact| over nodes where `select` holds.
pub fn errors(
    computed: &[f32],
    exact: &[f32],
    select: impl Fn(usize) -> bool,
) -> (f64, f64, usize) {
    let (mut max, mut sum2, mut n) = (0.0f64, 0.0f64, 0usize);
    for i in 0..computed.len() {
        if select(i) {
            let e = (computed[i] as f64 - exact[i] as f64).abs();
            max = max.max(e);
            sum2 += e * e;
            n += 1;
        }
    }
    (max, (sum2 / n.max(1) as f64).sqrt(), n)
}
