//! Determinism and properties on random fields.

#![allow(clippy::needless_range_loop)] // index-based checks read more plainly here

mod common;
use common::*;
use fast_marching::*;
use proptest::prelude::*;

/// A lumpy non-distance field: a sum of a few Gaussian-like blobs.
fn lumpy(b: &Box3) -> Vec<f32> {
    let centres = [[0.3, -0.2, 0.1], [-0.35, 0.25, -0.2], [0.05, 0.4, 0.45]];
    b.sample(|p| {
        let f: f64 = centres
            .iter()
            .map(|c| (-norm(sub(p, *c)).powi(2) / 0.08).exp())
            .sum();
        0.4 - f
    })
}

#[test]
fn two_runs_are_bit_identical() {
    let b = Box3::new(33);
    let phi0 = lumpy(&b);
    let run = |marcher: &mut Marcher| {
        let mut phi = phi0.clone();
        let mut colour: Vec<[f32; 3]> = (0..b.len()).map(|i| b.pos(i).map(|x| x as f32)).collect();
        let mut part: Vec<i32> = (0..b.len()).map(|i| (b.pos(i)[0] > 0.0) as i32).collect();
        let o = Options::new(b.h).with_max_distance(0.4);
        marcher.redistance(&b.grid, &mut phi, &o, (&mut colour[..], &mut part[..]));
        (phi, colour, part)
    };
    let mut m = Marcher::new();
    let first = run(&mut m);
    let again = run(&mut m); // reused buffers
    let fresh = run(&mut Marcher::new());
    for other in [&again, &fresh] {
        assert!(
            first
                .0
                .iter()
                .zip(&other.0)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        assert!(
            first
                .1
                .iter()
                .zip(&other.1)
                .all(|(a, b)| a.map(f32::to_bits) == b.map(f32::to_bits))
        );
        assert_eq!(first.2, other.2);
    }
}

#[test]
fn marcher_is_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<Marcher>();
    check::<DenseGrid>();
    check::<Options>();
}

fn field(nx: usize, ny: usize, nz: usize) -> impl Strategy<Value = (DenseGrid, Vec<f32>)> {
    prop::collection::vec(-1.0f32..1.0, nx * ny * nz)
        .prop_map(move |v| (DenseGrid::new([nx, ny, nz]), v))
}

fn any_field() -> impl Strategy<Value = (DenseGrid, Vec<f32>)> {
    (2usize..7, 1usize..6, 2usize..6).prop_flat_map(|(x, y, z)| field(x, y, z))
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 64,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Signs are kept; interface nodes are within h of the surface; in
    /// first order, neighbours on the same side differ by at most h (the
    /// upwind update is h-Lipschitz); every node is reached.
    #[test]
    fn random_fields((g, phi0) in any_field(), h in 0.1f32..2.0, slopes in any::<bool>()) {
        let init = if slopes { InitMethod::CrossingsAndSlopes } else { InitMethod::Crossings };
        for order in [Order::First, Order::Second] {
            let o = Options::new(h).with_order(order).with_init(init);
            let mut phi = phi0.clone();
            let frozen = init_interface(&g, &mut phi, &o);
            let after_init = phi.clone();
            march_signed(&g, &mut phi, &frozen, &o);
            for i in 0..g.len() {
                prop_assert!(phi[i].is_finite() || !frozen.iter().any(|&f| f));
                prop_assert_eq!(phi[i] < 0.0, phi0[i] < 0.0);
                if frozen[i] {
                    prop_assert_eq!(phi[i].to_bits(), after_init[i].to_bits());
                    prop_assert!(phi[i].abs() <= h * (1.0 + 1e-6));
                }
            }
            if order == Order::First {
                for i in 0..g.len() {
                    for j in g.neighbors(i).into_iter().flatten() {
                        if (phi[i] < 0.0) == (phi[j] < 0.0) && phi[i].is_finite() && phi[j].is_finite() {
                            prop_assert!((phi[i].abs() - phi[j].abs()).abs() <= h * (1.0 + 1e-5) + 1e-6,
                                "{} {} h {}", phi[i], phi[j], h);
                        }
                    }
                }
            }
        }
    }

    /// The narrow band is the prefix of the full march (frozen nodes are
    /// kept whatever their value).
    #[test]
    fn band_is_a_prefix((g, phi0) in any_field(), max in 0.0f32..3.0) {
        let o = Options::new(1.0);
        let frozen = init_interface(&g, &mut phi0.clone(), &o);
        let mut full = phi0.clone();
        redistance(&g, &mut full, &o);
        let mut band = phi0.clone();
        redistance(&g, &mut band, &o.with_max_distance(max).with_far_value(-5.0));
        for i in 0..g.len() {
            if frozen[i] || full[i].abs() <= max {
                prop_assert_eq!(band[i].to_bits(), full[i].to_bits());
            } else {
                let want = if phi0[i] < 0.0 { 5.0 } else { -5.0 };
                prop_assert_eq!(band[i], want);
            }
        }
    }
}
