//! The grid abstraction the algorithms run on, and its dense implementation.

/// A set of grid nodes with axis-neighbour connectivity.
///
/// Nodes are addressed by a linear index in `0..len()`. The algorithms of
/// this crate only ever use [`len`](Domain::len),
/// [`neighbor`](Domain::neighbor) and [`neighbors`](Domain::neighbors): they
/// never assume a box shape, so a sparse tree of leaves (for example
/// `index = leaf * 512 + offset`, with `None` where no leaf exists) works as
/// well as a dense array.
///
/// The connectivity must be symmetric: if `neighbor(a, axis, true) ==
/// Some(b)` then `neighbor(b, axis, false) == Some(a)`. Every node is
/// assumed to lie on a grid of uniform spacing (given to the algorithms in
/// [`Options::spacing`](crate::Options::spacing)).
pub trait Domain: Sync {
    /// Number of nodes; valid node indices are `0..len()`.
    fn len(&self) -> usize;

    /// `true` when the domain has no nodes.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The neighbour of `node` one step along `axis` (0 = x, 1 = y, 2 = z),
    /// towards `+axis` when `positive` and towards `-axis` otherwise, or
    /// `None` when that position is outside the domain.
    fn neighbor(&self, node: usize, axis: usize, positive: bool) -> Option<usize>;

    /// All six axis neighbours of `node`, in the order
    /// `[-x, +x, -y, +y, -z, +z]`.
    ///
    /// The provided implementation calls [`neighbor`](Domain::neighbor) six
    /// times; override it when the six can be found faster together (the
    /// marcher calls it once per node update).
    fn neighbors(&self, node: usize) -> [Option<usize>; 6] {
        [
            self.neighbor(node, 0, false),
            self.neighbor(node, 0, true),
            self.neighbor(node, 1, false),
            self.neighbor(node, 1, true),
            self.neighbor(node, 2, false),
            self.neighbor(node, 2, true),
        ]
    }
}

impl<D: Domain + ?Sized> Domain for &D {
    fn len(&self) -> usize {
        (**self).len()
    }
    fn neighbor(&self, node: usize, axis: usize, positive: bool) -> Option<usize> {
        (**self).neighbor(node, axis, positive)
    }
    fn neighbors(&self, node: usize) -> [Option<usize>; 6] {
        (**self).neighbors(node)
    }
}

/// A dense box of `nx × ny × nz` nodes in C (row-major, "standard") order:
/// node `(i, j, k)` has index `(i * ny + j) * nz + k`, which is the order of
/// an `ndarray::Array3` in standard layout, so `array.as_slice()` can be
/// passed straight to the algorithms. Axis 0 (x) is the first array index.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct DenseGrid {
    shape: [usize; 3],
}

impl DenseGrid {
    /// A grid of the given shape `[nx, ny, nz]`.
    ///
    /// # Panics
    /// If the number of nodes overflows `usize`.
    pub fn new(shape: [usize; 3]) -> Self {
        shape[0]
            .checked_mul(shape[1])
            .and_then(|n| n.checked_mul(shape[2]))
            .expect("DenseGrid: node count overflows usize");
        Self { shape }
    }

    /// The grid matching the shape of an array.
    pub fn of<S: ndarray::Data>(array: &ndarray::ArrayBase<S, ndarray::Ix3>) -> Self {
        let (nx, ny, nz) = array.dim();
        Self::new([nx, ny, nz])
    }

    /// The shape `[nx, ny, nz]`.
    pub fn shape(&self) -> [usize; 3] {
        self.shape
    }

    /// The linear index of node `(i, j, k)`.
    ///
    /// # Panics
    /// In debug builds, if a coordinate is out of range.
    #[inline]
    pub fn index(&self, [i, j, k]: [usize; 3]) -> usize {
        debug_assert!(i < self.shape[0] && j < self.shape[1] && k < self.shape[2]);
        (i * self.shape[1] + j) * self.shape[2] + k
    }

    /// The coordinates `(i, j, k)` of a linear index.
    #[inline]
    pub fn coords(&self, node: usize) -> [usize; 3] {
        let [_, ny, nz] = self.shape;
        let k = node % nz;
        let r = node / nz;
        [r / ny, r % ny, k]
    }
}

impl Domain for DenseGrid {
    #[inline]
    fn len(&self) -> usize {
        self.shape[0] * self.shape[1] * self.shape[2]
    }

    #[inline]
    fn neighbor(&self, node: usize, axis: usize, positive: bool) -> Option<usize> {
        let [_, ny, nz] = self.shape;
        let stride = match axis {
            0 => ny * nz,
            1 => nz,
            _ => 1,
        };
        let c = (node / stride) % self.shape[axis];
        if positive {
            (c + 1 < self.shape[axis]).then(|| node + stride)
        } else {
            (c > 0).then(|| node - stride)
        }
    }

    #[inline]
    fn neighbors(&self, node: usize) -> [Option<usize>; 6] {
        let [nx, ny, nz] = self.shape;
        let [i, j, k] = self.coords(node);
        let sx = ny * nz;
        [
            (i > 0).then(|| node - sx),
            (i + 1 < nx).then(|| node + sx),
            (j > 0).then(|| node - nz),
            (j + 1 < ny).then(|| node + nz),
            (k > 0).then(|| node - 1),
            (k + 1 < nz).then(|| node + 1),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_neighbors_agree_with_neighbor_and_coords() {
        let g = DenseGrid::new([3, 4, 5]);
        assert_eq!(g.len(), 60);
        for n in 0..g.len() {
            let c = g.coords(n);
            assert_eq!(g.index(c), n);
            let all = g.neighbors(n);
            for axis in 0..3 {
                for (s, positive) in [false, true].into_iter().enumerate() {
                    let nb = g.neighbor(n, axis, positive);
                    assert_eq!(nb, all[2 * axis + s]);
                    let mut expect = c.map(|x| x as isize);
                    expect[axis] += if positive { 1 } else { -1 };
                    let inside =
                        (0..3).all(|a| expect[a] >= 0 && expect[a] < g.shape()[a] as isize);
                    assert_eq!(nb.is_some(), inside);
                    if let Some(nb) = nb {
                        assert_eq!(g.coords(nb), expect.map(|x| x as usize));
                        assert_eq!(g.neighbor(nb, axis, !positive), Some(n));
                    }
                }
            }
        }
    }
}
