//! Planes: the linear-crossing initialisation is exact for linear fields,
//! and the upwind updates are exact for planes whose normal is an axis or
//! a diagonal, so the results must match `n·x − c` to rounding.

#![allow(clippy::needless_range_loop)] // index-based checks read more plainly here

use fast_marching::*;

const H: f32 = 0.125;

/// A box of `n³` nodes at positions `(i, j, k) h`.
fn grid(n: usize) -> DenseGrid {
    DenseGrid::new([n, n, n])
}

fn pos(g: &DenseGrid, node: usize) -> [f64; 3] {
    g.coords(node).map(|c| c as f64 * H as f64)
}

/// Runs the full pipeline on the non-distance linear field
/// `scale (a·x − c)` and returns (result, exact signed distance).
fn run_plane(n: usize, a: [f64; 3], c: f64, scale: f64, options: &Options) -> (Vec<f32>, Vec<f64>) {
    let g = grid(n);
    let na = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    let lin = |node| {
        let p = pos(&g, node);
        a[0] * p[0] + a[1] * p[1] + a[2] * p[2] - c
    };
    let mut phi: Vec<f32> = (0..g.len()).map(|i| (scale * lin(i)) as f32).collect();
    let exact: Vec<f64> = (0..g.len()).map(|i| lin(i) / na).collect();
    redistance(&g, &mut phi, options);
    (phi, exact)
}

#[test]
fn axis_planes_are_exact() {
    for order in [Order::First, Order::Second] {
        for init in [InitMethod::Crossings, InitMethod::CrossingsAndSlopes] {
            for axis in 0..3 {
                let mut a = [0.0; 3];
                a[axis] = 1.0;
                let o = Options::new(H).with_order(order).with_init(init);
                let (v, exact) = run_plane(12, a, 0.61, 3.0, &o);
                for i in 0..v.len() {
                    assert!(
                        (v[i] as f64 - exact[i]).abs() < 1e-5,
                        "{order:?} {init:?} axis {axis} node {i}: {} vs {}",
                        v[i],
                        exact[i]
                    );
                }
            }
        }
    }
}

/// Whether the node's first-order domain of dependence (the upwind
/// octant, towards the plane) stays inside the box: the box boundary
/// would otherwise cut characteristics that come from outside it.
///
/// Nodes within two steps of a face `x_d = 0` with `a_d != 0` are excluded
/// too: an interface node on such a face lacks its crossing along `d`
/// (the partner would be outside the box), so [`InitMethod::Crossings`]
/// overestimates it, and second-order stencils read it.
fn clean(g: &DenseGrid, node: usize, a: [f64; 3], c: f64, value: f64) -> bool {
    let ijk = g.coords(node);
    if (0..3).any(|d| a[d] != 0.0 && ijk[d] < 2) {
        return false;
    }
    if value < 0.0 {
        // Upwind is towards +a: the octant meets the far faces only if
        // the plane leaves the box there, which it does not (see callers).
        return true;
    }
    // Upwind is towards -a: the octant reaches a near face (coordinate 0
    // on an axis d with a_d > 0) above the plane iff the rest of the
    // coordinates already exceed c.
    let p = pos(g, node);
    (0..3).all(|d| a[d] == 0.0 || (0..3).filter(|&e| e != d).map(|e| a[e] * p[e]).sum::<f64>() <= c)
}

#[test]
fn diagonal_planes_are_exact() {
    let n = 20;
    let g = grid(n);
    for (a, c) in [
        ([1.0, 1.0, 0.0], 1.13),
        ([1.0, 0.0, 1.0], 1.13),
        ([1.0, 1.0, 1.0], 1.7),
    ] {
        // c well inside the box: (n-1) h = 2.375 > c, so the plane leaves
        // the box through the near faces only and the negative side is
        // clean.
        for init in [InitMethod::Crossings, InitMethod::CrossingsAndSlopes] {
            for order in [Order::First, Order::Second] {
                let o = Options::new(H).with_order(order).with_init(init);
                let (v, exact) = run_plane(n, a, c, 7.0, &o);
                let mut checked = 0;
                for i in 0..v.len() {
                    if clean(&g, i, a, c, exact[i]) {
                        checked += 1;
                        assert!(
                            (v[i] as f64 - exact[i]).abs() < 2e-5,
                            "{a:?} {init:?} {order:?} node {:?}: {} vs {}",
                            g.coords(i),
                            v[i],
                            exact[i]
                        );
                    }
                }
                assert!(checked > 250, "{a:?}: {checked}");
            }
        }
    }
}

#[test]
fn oblique_plane_is_near_exact_with_slopes_init() {
    // A generic normal: first order is no longer exact, but stays within a
    // fraction of h; the slope initialisation is exact at the interface.
    let n = 16;
    let g = grid(n);
    let a = [1.0, 0.4, 0.2];
    let c = 0.9;
    let o = Options::new(H)
        .with_order(Order::First)
        .with_init(InitMethod::CrossingsAndSlopes);
    let (v, exact) = run_plane(n, a, c, 2.0, &o);
    let frozen = {
        let mut p: Vec<f32> = exact.iter().map(|&e| e as f32).collect();
        init_interface(&g, &mut p, &o)
    };
    for i in 0..v.len() {
        if frozen[i] {
            assert!((v[i] as f64 - exact[i]).abs() < 1e-5);
        } else if clean(&g, i, a, c, exact[i]) {
            assert!(
                (v[i] as f64 - exact[i]).abs() < 0.15 * H as f64,
                "{} vs {}",
                v[i],
                exact[i]
            );
        }
    }
}

#[test]
fn unsigned_march_from_a_point_and_a_line() {
    // From one known node the first-order distance along an axis is k h,
    // and along a face diagonal it is bounded by the Manhattan and
    // Euclidean distances.
    let g = DenseGrid::new([9, 9, 9]);
    let src = g.index([4, 4, 4]);
    let mut v = vec![0.0f32; g.len()];
    let mut known = vec![false; g.len()];
    known[src] = true;
    let o = Options::new(H).with_order(Order::First);
    let stats = march(&g, &mut v, &known, &o);
    assert_eq!(stats.frozen, 1);
    assert_eq!(stats.accepted, g.len() - 1);
    for k in 0..9usize {
        let d = (k as f32 - 4.0).abs() * H;
        assert!((v[g.index([4, 4, k])] - d).abs() < 1e-6);
        assert!((v[g.index([k, 4, 4])] - d).abs() < 1e-6);
    }
    for i in 0..g.len() {
        let c = g.coords(i).map(|x| (x as f64 - 4.0).abs() * H as f64);
        let euclid = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
        let manhattan = c[0] + c[1] + c[2];
        assert!(v[i] as f64 >= euclid - 1e-6 && v[i] as f64 <= manhattan + 1e-6);
    }
}
