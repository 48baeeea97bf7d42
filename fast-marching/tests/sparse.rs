//! A sparse, VDB-like domain: 8³ leaves addressed as
//! `leaf * 512 + offset`, stored in a shuffled order, with holes where no
//! leaf exists. It must give the dense results where the two agree and
//! never panic at the holes.

#![allow(clippy::needless_range_loop)] // index-based checks read more plainly here

mod common;
use common::*;
use fast_marching::*;

const LEAF: usize = 8;
const LEAF_NODES: usize = LEAF * LEAF * LEAF;

/// Leaves on a `blocks³` lattice; `slot[b]` is the storage slot of leaf
/// `b`, or `None` for a hole.
struct Leaves {
    blocks: usize,
    slot: Vec<Option<usize>>,
    origin: Vec<[usize; 3]>,
}

impl Leaves {
    fn new(blocks: usize, present: impl Fn([usize; 3]) -> bool) -> Self {
        let mut coords: Vec<[usize; 3]> = Vec::new();
        for bx in 0..blocks {
            for by in 0..blocks {
                for bz in 0..blocks {
                    if present([bx, by, bz]) {
                        coords.push([bx, by, bz]);
                    }
                }
            }
        }
        // A fixed shuffle, so that storage order is not lattice order.
        let n = coords.len();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by_key(|&i| (i * 7919 + 13) % n.max(1));
        let mut slot = vec![None; blocks * blocks * blocks];
        let mut origin = vec![[0; 3]; n];
        for (s, &i) in order.iter().enumerate() {
            let c = coords[i];
            slot[(c[0] * blocks + c[1]) * blocks + c[2]] = Some(s);
            origin[s] = c.map(|x| x * LEAF);
        }
        Self {
            blocks,
            slot,
            origin,
        }
    }

    /// Global node coordinates of a linear index.
    fn coords(&self, node: usize) -> [usize; 3] {
        let (leaf, off) = (node / LEAF_NODES, node % LEAF_NODES);
        let o = self.origin[leaf];
        [o[0] + off / 64, o[1] + (off / 8) % 8, o[2] + off % 8]
    }

    /// The linear index of global coordinates, if a leaf holds them.
    fn index(&self, c: [usize; 3]) -> Option<usize> {
        let b = c.map(|x| x / LEAF);
        if b.iter().any(|&x| x >= self.blocks) {
            return None;
        }
        let s = self.slot[(b[0] * self.blocks + b[1]) * self.blocks + b[2]]?;
        let l = c.map(|x| x % LEAF);
        Some(s * LEAF_NODES + l[0] * 64 + l[1] * 8 + l[2])
    }
}

impl Domain for Leaves {
    fn len(&self) -> usize {
        self.origin.len() * LEAF_NODES
    }

    fn neighbor(&self, node: usize, axis: usize, positive: bool) -> Option<usize> {
        let mut c = self.coords(node);
        if positive {
            c[axis] += 1;
        } else {
            c[axis] = c[axis].checked_sub(1)?;
        }
        self.index(c)
    }
}

/// Runs `redistance` on the dense 32³ box and on the leaves, with the same
/// field, and returns (dense, sparse, dense grid, leaves).
fn both(
    present: impl Fn([usize; 3]) -> bool,
    options: &Options,
) -> (Vec<f32>, Vec<f32>, DenseGrid, Leaves, Vec<i32>) {
    let b = Box3::new(32);
    let leaves = Leaves::new(4, present);
    let phi_dense = b.sample(sphere_sdf);
    let mut dense = phi_dense.clone();
    redistance(&b.grid, &mut dense, options);
    let mut sparse: Vec<f32> = (0..leaves.len())
        .map(|i| phi_dense[b.grid.index(leaves.coords(i))])
        .collect();
    let mut label: Vec<i32> = (0..leaves.len())
        .map(|i| leaves.coords(i)[2] as i32)
        .collect();
    redistance_with(&leaves, &mut sparse, options, &mut label[..]);
    (dense, sparse, b.grid, leaves, label)
}

#[test]
fn full_leaf_set_matches_dense_exactly() {
    for order in [Order::First, Order::Second] {
        let o = Options::new(2.0 / 31.0).with_order(order);
        let (dense, sparse, grid, leaves, _) = both(|_| true, &o);
        assert_eq!(leaves.len(), grid.len());
        for i in 0..leaves.len() {
            let d = dense[grid.index(leaves.coords(i))];
            assert_eq!(
                sparse[i].to_bits(),
                d.to_bits(),
                "{order:?} at {:?}",
                leaves.coords(i)
            );
        }
    }
}

#[test]
fn holes_outside_the_band_change_nothing() {
    // The eight corner leaves are at least 0.9 from the sphere centre,
    // beyond the band |d| <= 0.3 around r = 0.5.
    let corner = |b: [usize; 3]| b.iter().all(|&x| x == 0 || x == 3);
    for order in [Order::First, Order::Second] {
        let o = Options::new(2.0 / 31.0)
            .with_order(order)
            .with_max_distance(0.3)
            .with_far_value(0.3);
        let (dense, sparse, grid, leaves, _) = both(|b| !corner(b), &o);
        assert_eq!(leaves.len(), grid.len() - 8 * LEAF_NODES);
        for i in 0..leaves.len() {
            let d = dense[grid.index(leaves.coords(i))];
            assert_eq!(
                sparse[i].to_bits(),
                d.to_bits(),
                "{order:?} at {:?}",
                leaves.coords(i)
            );
        }
    }
}

#[test]
fn holes_in_the_band_are_handled() {
    // Remove leaves that the sphere surface passes through.
    let holes = [[1, 1, 1], [2, 1, 1], [1, 2, 2], [2, 2, 1], [0, 1, 2]];
    let present = |b: [usize; 3]| !holes.contains(&b);
    let h = 2.0 / 31.0;
    for order in [Order::First, Order::Second] {
        let o = Options::new(h).with_order(order);
        let (dense, sparse, grid, leaves, label) = both(present, &o);
        let b = Box3::new(32);
        for i in 0..leaves.len() {
            let c = leaves.coords(i);
            let exact = sphere_sdf(b.pos(grid.index(c)));
            let (s, d) = (sparse[i], dense[grid.index(c)]);
            // Sign kept, finite (everything is connected here).
            assert!(s.is_finite(), "{c:?}");
            assert_eq!(s < 0.0, exact < 0.0, "{c:?}");
            // Fewer paths around the holes: never shorter than the dense
            // march by more than rounding in first order, and close to it
            // in second order (the scheme is not monotone).
            if order == Order::First {
                assert!(s.abs() >= d.abs() - 1e-5, "{c:?}: {s} vs {d}");
            }
            assert!(s.abs() >= d.abs() - 0.5 * h, "{order:?} {c:?}: {s} vs {d}");
            // Labels are always some extended label, i.e. a z index.
            assert!((0..32).contains(&label[i]));
        }
    }
}

#[test]
fn an_isolated_leaf_and_an_empty_domain() {
    let leaves = Leaves::new(4, |b| b == [3, 3, 3]);
    let mut phi: Vec<f32> = (0..leaves.len())
        .map(|i| leaves.coords(i)[0] as f32 - 27.5)
        .collect();
    redistance(&leaves, &mut phi, &Options::new(1.0));
    for i in 0..leaves.len() {
        assert_eq!(phi[i], leaves.coords(i)[0] as f32 - 27.5);
    }
    let empty = Leaves::new(4, |_| false);
    assert!(empty.is_empty());
    let mut none: Vec<f32> = Vec::new();
    let stats = redistance(&empty, &mut none, &Options::new(1.0));
    assert_eq!(stats, MarchStats::default());
}
