//! Convergence of the marcher and of the interface initialisation on a
//! sphere, against the exact distance `|x − c| − r`.

#![allow(clippy::needless_range_loop)] // index-based checks read more plainly here

mod common;
use common::*;
use fast_marching::*;

/// The band over which errors are measured (|d| <= BAND); the march runs a
/// little further so that every node of the band is computed.
const BAND: f64 = 0.25;

/// Max and RMS error of the signed march over the band, with the interface
/// nodes frozen at the exact distance.
fn march_errors(n: usize, order: Order) -> (f64, f64) {
    let b = Box3::with_extent(n, 0.8);
    let exact = b.sample(sphere_sdf);
    let frozen = crossing_nodes(&b.grid, &exact);
    let mut v = exact.clone();
    let o = Options::new(b.h).with_order(order).with_max_distance(0.3);
    march_signed(&b.grid, &mut v, &frozen, &o);
    let (max, rms, count) = errors(&v, &exact, |i| exact[i].abs() as f64 <= BAND);
    assert!(count > 1000);
    (max, rms)
}

fn ratios(e: &[(f64, f64)]) -> Vec<(f64, f64)> {
    e.windows(2)
        .map(|w| (w[0].0 / w[1].0, w[0].1 / w[1].1))
        .collect()
}

/// Resolutions with h = 1.6/30, 1.6/60, 1.6/120 (h halves each time).
const SIZES: [usize; 3] = [31, 61, 121];

#[test]
fn second_order_march_converges_quadratically() {
    let e: Vec<_> = SIZES
        .iter()
        .map(|&n| march_errors(n, Order::Second))
        .collect();
    let r = ratios(&e);
    println!("second order: errors (max, rms) {e:?}, ratios {r:?}");
    for (rmax, rrms) in r {
        assert!(rmax >= 3.0 && rrms >= 3.0, "ratios {rmax} {rrms}");
    }
    // And the error is small in absolute terms: max < 2 h² at every size.
    for (&n, &(max, _)) in SIZES.iter().zip(&e) {
        let h = 1.6 / (n - 1) as f64;
        assert!(max < 2.0 * h * h, "n = {n}: max {max}");
    }
}

#[test]
fn first_order_march_converges_linearly() {
    let e: Vec<_> = SIZES
        .iter()
        .map(|&n| march_errors(n, Order::First))
        .collect();
    let r = ratios(&e);
    println!("first order: errors (max, rms) {e:?}, ratios {r:?}");
    for (rmax, rrms) in r {
        assert!((1.6..=2.6).contains(&rmax), "max ratio {rmax}");
        assert!((1.6..=2.6).contains(&rrms), "rms ratio {rrms}");
    }
}

/// φ₀ = iso − f for f = (1 − |x − c|²/R²)³ with R = 1: zero on the sphere
/// of radius 0.5 when iso = (1 − 0.25)³. Not a distance (|∇φ₀| ≈ 1.7).
fn blob_phi0(p: [f64; 3]) -> f64 {
    let iso = (1.0f64 - RADIUS * RADIUS).powi(3);
    let d2 = norm(sub(p, CENTRE)).powi(2);
    iso - (1.0 - d2).max(0.0).powi(3)
}

/// Max error, RMS error and max error in units of h, of the interface
/// nodes after initialisation from `field`.
fn init_errors(n: usize, init: InitMethod, field: fn([f64; 3]) -> f64) -> (f64, f64, f64) {
    let b = Box3::with_extent(n, 0.8);
    let exact = b.sample(sphere_sdf);
    let mut phi = b.sample(field);
    let frozen = init_interface(&b.grid, &mut phi, &Options::new(b.h).with_init(init));
    assert_eq!(frozen, crossing_nodes(&b.grid, &exact));
    let (max, rms, _) = errors(&phi, &exact, |i| frozen[i]);
    (max, rms, max / b.h as f64)
}

#[test]
fn crossing_init_is_first_order_with_bounded_error() {
    // docs/math.md §6.6 as written: axes without a crossing are ignored, so the
    // error is O(h) (bounded by (1 - 1/sqrt 3) h), and it halves with h.
    for field in [sphere_sdf as fn([f64; 3]) -> f64, blob_phi0] {
        let e: Vec<_> = SIZES
            .iter()
            .map(|&n| init_errors(n, InitMethod::Crossings, field))
            .collect();
        println!("crossings init (max, rms, max/h): {e:?}");
        for &(_, _, per_h) in &e {
            assert!(per_h <= 1.0 - 1.0 / 3f64.sqrt() + 0.01, "max/h = {per_h}");
        }
        for w in e.windows(2) {
            let r = w[0].0 / w[1].0;
            assert!((1.6..=2.6).contains(&r), "max ratio {r}");
        }
    }
}

#[test]
fn slope_init_is_second_order() {
    for field in [sphere_sdf as fn([f64; 3]) -> f64, blob_phi0] {
        let e: Vec<_> = SIZES
            .iter()
            .map(|&n| init_errors(n, InitMethod::CrossingsAndSlopes, field))
            .collect();
        println!("slopes init (max, rms, max/h): {e:?}");
        for w in e.windows(2) {
            let (rmax, rrms) = (w[0].0 / w[1].0, w[0].1 / w[1].1);
            assert!(rmax >= 3.0 && rrms >= 3.0, "ratios {rmax} {rrms}");
        }
    }
}

#[test]
fn full_pipeline_from_a_non_distance_field_is_second_order() {
    let e: Vec<_> = SIZES
        .iter()
        .map(|&n| {
            let b = Box3::with_extent(n, 0.8);
            let exact = b.sample(sphere_sdf);
            let mut phi = b.sample(blob_phi0);
            let o = Options::new(b.h)
                .with_init(InitMethod::CrossingsAndSlopes)
                .with_max_distance(0.3);
            redistance(&b.grid, &mut phi, &o);
            let (max, rms, _) = errors(&phi, &exact, |i| exact[i].abs() as f64 <= BAND);
            (max, rms)
        })
        .collect();
    let r = ratios(&e);
    println!("pipeline (slopes init + second order): {e:?}, ratios {r:?}");
    for (rmax, rrms) in r {
        assert!(rmax >= 3.0 && rrms >= 3.0, "ratios {rmax} {rrms}");
    }
}

#[test]
fn dense_convenience_matches_the_exact_sphere() {
    let b = Box3::with_extent(41, 0.8);
    let exact = b.sample(sphere_sdf);
    let phi0 = ndarray::Array3::from_shape_vec((41, 41, 41), b.sample(blob_phi0)).unwrap();
    let d = distance(&phi0, b.h, Order::Second, Some(0.3));
    let d = d.as_slice().unwrap();
    let (max, _, _) = errors(d, &exact, |i| exact[i].abs() <= 0.25);
    // Crossing init: error <= 0.42 h plus the march error.
    assert!(max < 0.45 * b.h as f64, "max {max}");
    for i in 0..d.len() {
        if exact[i].abs() > 0.32 {
            assert_eq!(d[i].abs(), 0.3);
        }
        assert_eq!(d[i] < 0.0, exact[i] < 0.0);
    }
}
