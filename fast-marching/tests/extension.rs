//! Attribute extension: values defined at the interface travel along the
//! normals of the distance field.

#![allow(clippy::needless_range_loop)] // index-based checks read more plainly here

mod common;
use common::*;
use fast_marching::*;

const GARBAGE: [f32; 3] = [9.0, -9.0, 9.0];

fn normal(p: [f64; 3]) -> [f64; 3] {
    let d = sub(p, CENTRE);
    let l = norm(d);
    [d[0] / l, d[1] / l, d[2] / l]
}

struct Setup {
    b: Box3,
    phi: Vec<f32>,
    colour: Vec<[f32; 3]>,
    part: Vec<i32>,
    options: Options,
}

/// A sphere with colour = the outward normal and part = 1 (upper
/// hemisphere, z > c_z) or 2 at the interface nodes; garbage elsewhere,
/// which the extension must overwrite.
fn setup(n: usize, order: Order) -> Setup {
    let b = Box3::with_extent(n, 0.8);
    let exact = b.sample(sphere_sdf);
    let interface = crossing_nodes(&b.grid, &exact);
    let colour = (0..b.len())
        .map(|i| {
            if interface[i] {
                normal(b.pos(i)).map(|x| x as f32)
            } else {
                GARBAGE
            }
        })
        .collect();
    let part = (0..b.len())
        .map(|i| match (interface[i], b.pos(i)[2] > CENTRE[2]) {
            (false, _) => 0,
            (true, true) => 1,
            (true, false) => 2,
        })
        .collect();
    let options = Options::new(b.h)
        .with_order(order)
        .with_max_distance(0.3)
        .with_far_value(1.0);
    Setup {
        phi: exact,
        b,
        colour,
        part,
        options,
    }
}

#[test]
fn colour_stays_constant_along_normals_and_labels_take_the_nearest_side() {
    for order in [Order::First, Order::Second] {
        let mut s = setup(41, order);
        let stats = redistance_with(
            &s.b.grid,
            &mut s.phi,
            &s.options,
            (&mut s.colour[..], &mut s.part[..]),
        );
        let h = s.b.h as f64;
        let (mut max_err, mut sum_err, mut count) = (0.0f64, 0.0f64, 0usize);
        let mut label_checked = 0;
        for i in 0..s.b.len() {
            if s.phi[i].abs() > 0.3 {
                // Not reached: untouched.
                assert_eq!(s.colour[i], GARBAGE);
                assert_eq!(s.part[i], 0);
                continue;
            }
            let p = s.b.pos(i);
            let nrm = normal(p);
            let c = s.colour[i];
            let err = (0..3)
                .map(|k| (c[k] as f64 - nrm[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            max_err = max_err.max(err);
            sum_err += err;
            count += 1;
            // Labels: the closest surface point is on the same side of the
            // plane z = c_z as the node; allow the cells next to the plane.
            let dz = p[2] - CENTRE[2];
            if dz.abs() > 1.5 * h {
                let want = if dz > 0.0 { 1 } else { 2 };
                assert_eq!(s.part[i], want, "{order:?} node at {p:?}");
                label_checked += 1;
            } else {
                assert!(s.part[i] == 1 || s.part[i] == 2);
            }
        }
        let mean_err = sum_err / count as f64;
        println!(
            "{order:?}: colour error max {max_err:.4} mean {mean_err:.5} (h = {h:.4}) over {count} nodes"
        );
        assert_eq!(count, stats.frozen + stats.accepted);
        assert!(label_checked > count / 2);
        // Unit normals; the extension is first-order accurate, and the
        // normals turn by h / r per cell (h / r = 0.08 here).
        assert!(max_err < 4.0 * h, "max colour error {max_err}");
        assert!(mean_err < 0.75 * h, "mean colour error {mean_err}");
    }
}

#[test]
fn colour_error_decreases_with_h() {
    let mean = |n: usize| {
        let mut s = setup(n, Order::Second);
        redistance_with(&s.b.grid, &mut s.phi, &s.options, &mut s.colour[..]);
        let (mut sum, mut count) = (0.0f64, 0usize);
        for i in 0..s.b.len() {
            if s.phi[i].abs() <= 0.25 {
                let nrm = normal(s.b.pos(i));
                sum += (0..3)
                    .map(|k| (s.colour[i][k] as f64 - nrm[k]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                count += 1;
            }
        }
        sum / count as f64
    };
    let (e1, e2) = (mean(31), mean(61));
    println!(
        "mean colour error: {e1:.5} -> {e2:.5}, ratio {:.2}",
        e1 / e2
    );
    assert!(e1 / e2 > 1.5, "{e1} {e2}");
}

#[test]
fn extension_does_not_change_the_distance() {
    let mut a = setup(31, Order::Second);
    let mut plain = a.phi.clone();
    let sa = redistance(&a.b.grid, &mut plain, &a.options);
    let sb = redistance_with(
        &a.b.grid,
        &mut a.phi,
        &a.options,
        (&mut a.colour[..], &mut a.part[..]),
    );
    assert_eq!(sa, sb);
    assert!(
        plain
            .iter()
            .zip(&a.phi)
            .all(|(x, y)| x.to_bits() == y.to_bits())
    );
}

#[test]
fn unsigned_extension_copies_along_straight_characteristics() {
    // Known plane x = 0 with attribute = y + 10 z; the distance is along x,
    // so every marched node gets the attribute of its foot point exactly.
    let g = DenseGrid::new([12, 5, 4]);
    let known: Vec<bool> = (0..g.len()).map(|i| g.coords(i)[0] == 0).collect();
    let mut v = vec![0.0f32; g.len()];
    let foot = |i: usize| {
        let c = g.coords(i);
        c[1] as f32 + 10.0 * c[2] as f32
    };
    let mut attr: Vec<f32> = (0..g.len())
        .map(|i| if known[i] { foot(i) } else { -1.0 })
        .collect();
    let mut label: Vec<u8> = (0..g.len())
        .map(|i| if known[i] { (foot(i) as u8) % 3 } else { 99 })
        .collect();
    for order in [Order::First, Order::Second] {
        let o = Options::new(0.5).with_order(order);
        march_with(&g, &mut v, &known, &o, (&mut attr[..], &mut label[..]));
        for i in 0..g.len() {
            assert_eq!(v[i], g.coords(i)[0] as f32 * 0.5);
            assert_eq!(attr[i], foot(i));
            assert_eq!(label[i], (foot(i) as u8) % 3);
        }
    }
}

#[test]
fn interface_attribute_is_the_weighted_crossing_value() {
    // A plane x = 0.3 (h = 1) with attribute = x: the crossing value is
    // exactly 0.3 at every interface node, whatever the weights.
    let g = DenseGrid::new([4, 3, 3]);
    let mut phi: Vec<f32> = (0..g.len())
        .map(|i| 2.0 * (g.coords(i)[0] as f32 - 0.3))
        .collect();
    let mut attr: Vec<f32> = (0..g.len()).map(|i| g.coords(i)[0] as f32).collect();
    let frozen = init_interface_with(&g, &mut phi, &Options::new(1.0), &mut attr[..]);
    for i in 0..g.len() {
        let x = g.coords(i)[0];
        assert_eq!(frozen[i], x <= 1);
        if frozen[i] {
            assert!((attr[i] - 0.3).abs() < 1e-6);
            assert!((phi[i] - (x as f32 - 0.3)).abs() < 1e-6);
        } else {
            assert_eq!(attr[i], x as f32);
        }
    }
}
