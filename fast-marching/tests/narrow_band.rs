//! Narrow band: exactly the nodes within `max_distance` are marched, and
//! they get the same values as in an unbounded march.

#![allow(clippy::needless_range_loop)] // index-based checks read more plainly here

mod common;
use common::*;
use fast_marching::*;

const FAR: f32 = 1234.5;

#[test]
fn band_holds_exactly_the_nodes_within_max_distance() {
    let b = Box3::new(41);
    let exact = b.sample(sphere_sdf);
    for order in [Order::First, Order::Second] {
        let full_o = Options::new(b.h).with_order(order);
        let mut full = exact.clone();
        let full_stats = redistance(&b.grid, &mut full, &full_o);
        assert_eq!(full_stats.frozen + full_stats.accepted, b.len());

        for max in [0.05f32, 0.2] {
            let o = full_o.with_max_distance(max).with_far_value(FAR);
            let mut band = exact.clone();
            let stats = redistance(&b.grid, &mut band, &o);
            let mut marched = 0;
            for i in 0..b.len() {
                if full[i].abs() <= max {
                    // Inside the band: same value as the unbounded march.
                    assert_eq!(band[i].to_bits(), full[i].to_bits(), "node {i}");
                    marched += 1;
                } else {
                    // Beyond it: the far value with the node's sign.
                    assert_eq!(band[i], FAR.copysign(exact[i]), "node {i}");
                }
                // And the analytic check: within the band up to the
                // discretisation error (crossing init: < 0.45 h).
                let tol = 0.45 * b.h;
                if exact[i].abs() < max - tol {
                    assert!(band[i].abs() <= max);
                }
                if exact[i].abs() > max + tol {
                    assert_eq!(band[i].abs(), FAR);
                }
            }
            assert_eq!(stats.frozen + stats.accepted, marched);
            assert!(stats.accepted > 0);
        }
    }
}

#[test]
fn unsigned_band_stops_at_max_distance() {
    // From one plane of known nodes x = 0 the distances are i h, exactly.
    let g = DenseGrid::new([20, 3, 4]);
    let h = 0.25;
    let mut v = vec![-7.0f32; g.len()];
    let known: Vec<bool> = (0..g.len()).map(|i| g.coords(i)[0] == 0).collect();
    for i in 0..g.len() {
        if known[i] {
            v[i] = 0.0;
        }
    }
    let o = Options::new(h).with_max_distance(2.0).with_far_value(FAR);
    let stats = march(&g, &mut v, &known, &o);
    for i in 0..g.len() {
        let x = g.coords(i)[0] as f32 * h;
        if x <= 2.0 {
            assert_eq!(v[i], x);
        } else {
            assert_eq!(v[i], FAR);
        }
    }
    assert_eq!(stats.accepted, 8 * 12);
}

#[test]
fn disconnected_nodes_get_the_far_value() {
    // The sign is correct everywhere but one region has no interface: a
    // positive box with a negative blob, in a domain cut in two (the
    // domain itself has no edges between x = 4 and x = 5).
    struct Cut(DenseGrid);
    impl Domain for Cut {
        fn len(&self) -> usize {
            self.0.len()
        }
        fn neighbor(&self, node: usize, axis: usize, positive: bool) -> Option<usize> {
            let x = self.0.coords(node)[0];
            if axis == 0 && ((x == 4 && positive) || (x == 5 && !positive)) {
                return None;
            }
            self.0.neighbor(node, axis, positive)
        }
    }
    let g = DenseGrid::new([10, 6, 6]);
    let cut = Cut(g);
    let mut phi: Vec<f32> = (0..g.len())
        .map(|i| {
            let c = g.coords(i).map(|x| x as f32);
            ((c[0] - 2.0).powi(2) + (c[1] - 2.5).powi(2) + (c[2] - 2.5).powi(2)).sqrt() - 1.6
        })
        .collect();
    let o = Options::new(1.0).with_far_value(FAR);
    redistance(&cut, &mut phi, &o);
    for i in 0..g.len() {
        if g.coords(i)[0] >= 5 {
            assert_eq!(phi[i], FAR);
        } else {
            assert!(phi[i].abs() < 5.0);
        }
    }
}
