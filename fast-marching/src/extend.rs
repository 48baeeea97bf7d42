//! Attribute extension (docs/math.md §6.7, after Adalsteinsson & Sethian 1999):
//! carrying values such as colour or a part label off the interface along
//! the characteristics of the distance field, in the same march.

/// One axis crossing of the interface next to an interface node.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    /// The axis neighbour across the sign change.
    pub neighbor: usize,
    /// Where the interface crosses the edge, as a fraction `δ ∈ [0, 1]` of
    /// the way from the interface node to `neighbor` (linear interpolation
    /// of φ₀).
    pub fraction: f32,
}

/// An interface node found by [`init_interface`](crate::init_interface):
/// a node with a sign change of φ₀ to an axis neighbour, or with φ₀ = 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InterfaceNode {
    /// The node index.
    pub node: usize,
    /// The signed distance the node is frozen at.
    pub distance: f32,
    crossings: [Crossing; 3],
    count: u8,
}

impl InterfaceNode {
    pub(crate) fn new(node: usize, distance: f32, crossings: [Crossing; 3], count: u8) -> Self {
        debug_assert!(count <= 3);
        Self {
            node,
            distance,
            crossings,
            count,
        }
    }

    /// The crossings used, at most one per axis (the nearer one when both
    /// sides of an axis cross). Empty for a node with φ₀ = 0 and no sign
    /// change.
    pub fn crossings(&self) -> &[Crossing] {
        &self.crossings[..self.count as usize]
    }

    /// `true` when the interface passes through the node itself (φ₀ = 0).
    pub fn on_surface(&self) -> bool {
        self.count == 0 || self.crossings().iter().any(|c| c.fraction == 0.0)
    }

    /// The attribute at the interface for this node: the weighted average,
    /// with weights `1/δ_d²`, of the attribute at each crossing point, the
    /// crossing attribute being interpolated between the node and its
    /// neighbour at fraction `δ_d`. A node on the surface keeps its own
    /// value.
    pub fn interface_value<A: Attribute>(&self, attribute: &[A]) -> A {
        let own = attribute[self.node];
        if self.on_surface() {
            return own;
        }
        let cs = self.crossings();
        // Weights 1/δ² scaled by δ_min² so that they lie in (0, 1].
        let dmin = cs.iter().map(|c| c.fraction).fold(f32::INFINITY, f32::min);
        let mut items = [(own, 0.0f32); 3];
        for (item, c) in items.iter_mut().zip(cs) {
            let r = dmin / c.fraction;
            *item = (
                A::interpolate(own, attribute[c.neighbor], c.fraction),
                r * r,
            );
        }
        A::combine(&items[..cs.len()])
    }
}

/// A value that can be extended off the interface.
///
/// Floating-point types average; integer types (labels) take the nearest
/// neighbour, i.e. the value with the largest weight.
pub trait Attribute: Copy + Send + Sync {
    /// The value at fraction `t ∈ [0, 1]` of the way from `a` to `b`.
    fn interpolate(a: Self, b: Self, t: f32) -> Self;

    /// The combination of 1 to 3 values with non-negative weights.
    ///
    /// When every weight is zero, implementations treat them as equal.
    fn combine(items: &[(Self, f32)]) -> Self;
}

macro_rules! float_attribute {
    ($t:ty) => {
        impl Attribute for $t {
            #[inline]
            fn interpolate(a: Self, b: Self, t: f32) -> Self {
                a + (b - a) * (t as $t)
            }
            #[inline]
            fn combine(items: &[(Self, f32)]) -> Self {
                let sw: f32 = items.iter().map(|&(_, w)| w).sum();
                if sw > 0.0 {
                    items.iter().map(|&(v, w)| v * (w as $t)).sum::<$t>() / (sw as $t)
                } else {
                    items.iter().map(|&(v, _)| v).sum::<$t>() / (items.len() as $t)
                }
            }
        }
    };
}
float_attribute!(f32);
float_attribute!(f64);

impl<const N: usize> Attribute for [f32; N] {
    #[inline]
    fn interpolate(a: Self, b: Self, t: f32) -> Self {
        std::array::from_fn(|i| a[i] + (b[i] - a[i]) * t)
    }
    #[inline]
    fn combine(items: &[(Self, f32)]) -> Self {
        let sw: f32 = items.iter().map(|&(_, w)| w).sum();
        let (ws, sw): ([f32; 3], f32) = if sw > 0.0 {
            (
                std::array::from_fn(|i| items.get(i).map_or(0.0, |x| x.1)),
                sw,
            )
        } else {
            ([1.0; 3], items.len() as f32)
        };
        std::array::from_fn(|c| {
            items
                .iter()
                .zip(ws)
                .map(|(&(v, _), w)| v[c] * w)
                .sum::<f32>()
                / sw
        })
    }
}

/// The item with the largest weight; ties go to the first.
#[inline]
fn nearest<T: Copy>(items: &[(T, f32)]) -> T {
    let mut best = items[0];
    for &it in &items[1..] {
        if it.1 > best.1 {
            best = it;
        }
    }
    best.0
}

macro_rules! label_attribute {
    ($($t:ty),*) => {$(
        impl Attribute for $t {
            /// Nearest: `a` for `t <= 0.5`, `b` otherwise.
            #[inline]
            fn interpolate(a: Self, b: Self, t: f32) -> Self {
                if t <= 0.5 { a } else { b }
            }
            /// Nearest neighbour: the value with the largest weight.
            #[inline]
            fn combine(items: &[(Self, f32)]) -> Self {
                nearest(items)
            }
        }
    )*};
}
label_attribute!(i8, i16, i32, i64, u8, u16, u32, u64, bool);

/// Something updated alongside the distance: zero, one or several attribute
/// channels.
///
/// Implemented by `()` (no extension; compiled away), by `&mut [A]` for any
/// [`Attribute`] `A` (one value per node, indexed like the domain), and by
/// tuples of up to four extensions, so that for example a colour channel
/// and a label channel travel together in one march:
/// `(&mut colour[..], &mut part[..])`.
///
/// The marcher calls [`init_interface`](Extension::init_interface) once
/// with every interface node (when it initialises the interface itself)
/// and [`extend`](Extension::extend) once for every node it accepts, with
/// the upwind neighbours that determined the node's distance.
pub trait Extension {
    /// `false` only for the no-op extension; lets the marcher skip the
    /// bookkeeping entirely.
    const ACTIVE: bool = true;

    /// Checks that the extension fits a domain of `len` nodes; called
    /// before anything else. The provided implementation accepts any
    /// length.
    ///
    /// # Panics
    /// When it does not fit (the slice implementation checks its length).
    fn check_len(&self, len: usize) {
        let _ = len;
    }

    /// Sets the attribute of every interface node from its crossings (see
    /// [`InterfaceNode::interface_value`]). All values must be computed from
    /// the attribute as it was before the call.
    fn init_interface(&mut self, nodes: &[InterfaceNode]);

    /// Sets the attribute of `node` from upwind neighbours `(neighbour,
    /// weight)`: 1 to 3 of them (one per axis used by the distance
    /// update, already accepted), weights `≥ 0`.
    ///
    /// The weight of an axis is proportional to the one-sided derivative of
    /// the distance along it: `T − a_d` for a first-order term (docs/math.md
    /// §6.7) and `(3/2)(T − t̃_d)`, `t̃_d = (4T₁ − T₂)/3`, for a second-order
    /// term.
    fn extend(&mut self, node: usize, upwind: &[(usize, f32)]);
}

impl Extension for () {
    const ACTIVE: bool = false;
    #[inline]
    fn init_interface(&mut self, _nodes: &[InterfaceNode]) {}
    #[inline]
    fn extend(&mut self, _node: usize, _upwind: &[(usize, f32)]) {}
}

impl<A: Attribute> Extension for &mut [A] {
    fn check_len(&self, len: usize) {
        assert_eq!(
            self.len(),
            len,
            "attribute slice length does not match the domain"
        );
    }

    fn init_interface(&mut self, nodes: &[InterfaceNode]) {
        let staged: Vec<A> = nodes.iter().map(|n| n.interface_value(self)).collect();
        for (n, v) in nodes.iter().zip(staged) {
            self[n.node] = v;
        }
    }

    #[inline]
    fn extend(&mut self, node: usize, upwind: &[(usize, f32)]) {
        let mut items = [(self[upwind[0].0], 0.0f32); 3];
        for (item, &(nb, w)) in items.iter_mut().zip(upwind) {
            *item = (self[nb], w);
        }
        self[node] = A::combine(&items[..upwind.len()]);
    }
}

macro_rules! tuple_extension {
    ($($name:ident . $idx:tt),+) => {
        impl<$($name: Extension),+> Extension for ($($name,)+) {
            const ACTIVE: bool = false $(|| $name::ACTIVE)+;
            fn check_len(&self, len: usize) {
                $(self.$idx.check_len(len);)+
            }
            fn init_interface(&mut self, nodes: &[InterfaceNode]) {
                $(if $name::ACTIVE { self.$idx.init_interface(nodes); })+
            }
            #[inline]
            fn extend(&mut self, node: usize, upwind: &[(usize, f32)]) {
                $(if $name::ACTIVE { self.$idx.extend(node, upwind); })+
            }
        }
    };
}
tuple_extension!(A.0);
tuple_extension!(A.0, B.1);
tuple_extension!(A.0, B.1, C.2);
tuple_extension!(A.0, B.1, C.2, D.3);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn float_combine_is_weighted_mean() {
        let v = f32::combine(&[(1.0, 1.0), (3.0, 3.0)]);
        assert!((v - 2.5).abs() < 1e-6);
        assert_eq!(f32::combine(&[(1.0, 0.0), (3.0, 0.0)]), 2.0);
        let c = <[f32; 3]>::combine(&[([1.0, 0.0, 2.0], 1.0), ([3.0, 4.0, 2.0], 1.0)]);
        assert_eq!(c, [2.0, 2.0, 2.0]);
        assert_eq!(
            <[f32; 2]>::interpolate([0.0, 1.0], [1.0, 3.0], 0.25),
            [0.25, 1.5]
        );
    }

    #[test]
    fn labels_take_nearest() {
        assert_eq!(i32::combine(&[(1, 0.2), (2, 0.7), (3, 0.7)]), 2);
        assert_eq!(i32::interpolate(1, 2, 0.5), 1);
        assert_eq!(i32::interpolate(1, 2, 0.51), 2);
    }

    #[test]
    fn interface_value_weights_by_inverse_square_fraction() {
        let attr = [0.0f32, 10.0, 20.0];
        let cs = [
            Crossing {
                neighbor: 1,
                fraction: 0.5,
            },
            Crossing {
                neighbor: 2,
                fraction: 0.25,
            },
            Crossing {
                neighbor: 0,
                fraction: 0.0,
            },
        ];
        let n = InterfaceNode::new(0, 0.1, cs, 2);
        // crossing values 5 and 5, weights 4 and 16 -> 5
        assert!((n.interface_value(&attr) - 5.0).abs() < 1e-6);
        let n = InterfaceNode::new(0, 0.0, cs, 3);
        assert_eq!(n.interface_value(&attr), 0.0);
    }
}
