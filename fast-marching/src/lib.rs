//! Fast marching for the eikonal equation `|∇T| = 1` (distance fields) on
//! any grid that implements the small [`Domain`] trait: a dense box
//! ([`DenseGrid`], ndarray order) or a sparse tree of leaves.
//!
//! * [`march`]: unsigned distances outward from a set of known nodes.
//! * [`march_signed`]: signed redistancing of φ (negative inside) from a
//!   set of frozen interface nodes, marching on `|φ|` on each side and
//!   keeping the sign (as scikit-fmm and OpenVDB do).
//! * [`init_interface`]: freezes the nodes next to the zero crossing of a
//!   non-distance field φ₀ = iso − f at their distance to the local plane
//!   through the linear crossings.
//! * [`redistance`]: both of the above.
//! * The `_with` variants extend attributes (colours, labels, …) along the
//!   characteristics in the same march; see [`Extension`] and
//!   [`Attribute`].
//! * [`distance`]: scikit-fmm-style convenience for `ndarray::Array3`.
//!
//! First- and second-order upwind schemes ([`Order`]), narrow bands
//! ([`Options::max_distance`]) and a caller-chosen value for unreached
//! nodes ([`Options::far_value`]). Results are deterministic: heap ties are
//! broken by node index.
//!
//! # Example
//!
//! The signed distance to a sphere of radius 0.5, from a field that is not
//! a distance (`iso − f` with a smooth fall-off `f`):
//!
//! ```
//! use fast_marching::{distance, Order};
//! use ndarray::Array3;
//!
//! let n = 41;
//! let h = 2.0 / (n - 1) as f32; // the box [-1, 1]³
//! let big_r = 1.0f32;
//! let iso = (1.0f32 - 0.25).powi(3); // f = iso on |x| = 0.5
//! let phi0 = Array3::from_shape_fn((n, n, n), |(i, j, k)| {
//!     let p = [i, j, k].map(|c| c as f32 * h - 1.0);
//!     let d2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
//!     let f = (1.0 - d2 / (big_r * big_r)).max(0.0).powi(3);
//!     iso - f
//! });
//! let d = distance(&phi0, h, Order::Second, Some(0.3));
//! // The node at (0.75, 0, 0) is 0.25 outside the sphere.
//! assert!((d[[35, 20, 20]] - 0.25).abs() < 0.01);
//! // The centre is beyond the band: it gets -0.3.
//! assert_eq!(d[[20, 20, 20]], -0.3);
//! ```
//!
//! # Plugging in another grid
//!
//! Implement [`Domain`]: `len()` and `neighbor(node, axis, positive)`
//! (optionally `neighbors(node)` for speed), and keep the per-node values
//! in slices indexed the same way.
//!
//! # References
//!
//! J. A. Sethian, "A fast marching level set method for monotonically
//! advancing fronts", PNAS 93(4), 1996, and *Level Set Methods and Fast
//! Marching Methods*, 1999; the scikit-fmm distance marcher (second-order
//! terms, linear-crossing initialisation); D. Adalsteinsson and
//! J. A. Sethian, "The fast construction of extension velocities in level
//! set methods", J. Comput. Phys. 148, 1999 (extension).

#![warn(missing_docs)]

mod dense;
mod domain;
mod extend;
mod init;
mod march;
mod queue;

pub use dense::{distance, distance_with, redistance_array};
pub use domain::{DenseGrid, Domain};
pub use extend::{Attribute, Crossing, Extension, InterfaceNode};
pub use init::interface_nodes;
pub use march::{InitMethod, MarchStats, Marcher, Options, Order};

/// Unsigned fast marching: distances outward from the `known` nodes.
///
/// Known nodes keep their `values` (distances, normally `>= 0`); every
/// other node reached gets its distance, computed from known neighbours
/// only, and every node not reached (beyond
/// [`max_distance`](Options::max_distance), or disconnected) gets
/// [`far_value`](Options::far_value). Input values of non-known nodes are
/// ignored.
///
/// # Panics
/// If a slice length differs from `domain.len()` or the options are
/// invalid (non-positive spacing).
pub fn march<D: Domain + ?Sized>(
    domain: &D,
    values: &mut [f32],
    known: &[bool],
    options: &Options,
) -> MarchStats {
    Marcher::new().march(domain, values, known, options, ())
}

/// [`march`] extending attributes in the same pass: every accepted node
/// gets the weighted combination of the attributes of the upwind
/// neighbours its distance was computed from (docs/math.md §6.7, weights
/// `T − a_d`; see [`Extension::extend`]); a single upwind neighbour is
/// copied. Known nodes keep their attributes, unreached nodes are left
/// unchanged.
pub fn march_with<D: Domain + ?Sized, E: Extension>(
    domain: &D,
    values: &mut [f32],
    known: &[bool],
    options: &Options,
    extension: E,
) -> MarchStats {
    Marcher::new().march(domain, values, known, options, extension)
}

/// Signed redistancing from frozen interface nodes.
///
/// `phi` must have the correct sign at every node (negative inside; `0`
/// and `-0` count as outside) and the correct signed distance at the
/// `frozen` nodes. Every node that has an axis neighbour of the other sign
/// must be frozen. Each side is marched on `|φ|` separately (in one heap):
/// a node only takes values from known nodes of its own side and from
/// frozen nodes of either side (which serve as second-order upwind values
/// across the interface). Non-frozen nodes get `±distance`, unreached ones
/// `±far_value`, with the sign of the input.
///
/// # Panics
/// As [`march`].
pub fn march_signed<D: Domain + ?Sized>(
    domain: &D,
    phi: &mut [f32],
    frozen: &[bool],
    options: &Options,
) -> MarchStats {
    Marcher::new().march_signed(domain, phi, frozen, options, ())
}

/// [`march_signed`] extending attributes in the same pass, as
/// [`march_with`].
pub fn march_signed_with<D: Domain + ?Sized, E: Extension>(
    domain: &D,
    phi: &mut [f32],
    frozen: &[bool],
    options: &Options,
    extension: E,
) -> MarchStats {
    Marcher::new().march_signed(domain, phi, frozen, options, extension)
}

/// Interface initialisation from a non-distance field (docs/math.md §6.6).
///
/// `phi` holds φ₀ = iso − f (negative inside). Every node with a sign
/// change to an axis neighbour is set, with its sign kept, to
/// `h / sqrt(Σ_d 1/δ_d²)`, where `δ_d = |φᵢ/(φᵢ − φ_nb)|` is the crossing
/// fraction along axis `d` (the nearer crossing when both sides cross);
/// that is its distance to the plane through the crossings. A node with
/// φ₀ = 0 gets 0. These nodes are returned as frozen (`true`); the others
/// are left unchanged. This is [`InitMethod::Crossings`], the default;
/// [`InitMethod::CrossingsAndSlopes`] also uses the slope of φ₀ along the
/// axes without a crossing. Only [`Options::spacing`] and
/// [`Options::init`] are used.
///
/// # Panics
/// If `phi.len() != domain.len()` or the spacing is not positive and
/// finite.
pub fn init_interface<D: Domain + ?Sized>(
    domain: &D,
    phi: &mut [f32],
    options: &Options,
) -> Vec<bool> {
    init::init_interface_impl(domain, phi, options, &mut ())
}

/// [`init_interface`] that also sets the attribute of every interface node
/// to the `1/δ_d²`-weighted average of the attribute at its crossing points
/// (each interpolated between the node and its neighbour). Other nodes'
/// attributes are left unchanged.
pub fn init_interface_with<D: Domain + ?Sized, E: Extension>(
    domain: &D,
    phi: &mut [f32],
    options: &Options,
    mut extension: E,
) -> Vec<bool> {
    init::init_interface_impl(domain, phi, options, &mut extension)
}

/// Redistancing of a non-distance field: [`init_interface`] then
/// [`march_signed`].
pub fn redistance<D: Domain + ?Sized>(
    domain: &D,
    phi: &mut [f32],
    options: &Options,
) -> MarchStats {
    Marcher::new().redistance(domain, phi, options, ())
}

/// [`redistance`] with attribute extension: [`init_interface_with`] then
/// [`march_signed_with`], with one extension value.
///
/// ```
/// use fast_marching::{redistance_with, DenseGrid, Options};
///
/// // A plane x = 2.5 across a 6x3x3 grid, φ₀ = 2(x - 2.5) (not a distance).
/// let grid = DenseGrid::new([6, 3, 3]);
/// let mut phi: Vec<f32> = (0..18 * 3).map(|n| 2.0 * (grid.coords(n)[0] as f32 - 2.5)).collect();
/// // A label per node: 1 left of the plane at y = 0, 2 elsewhere (only the
/// // interface nodes' labels are read).
/// let mut part: Vec<i32> = (0..54).map(|n| if grid.coords(n)[1] == 0 { 1 } else { 2 }).collect();
/// let mut colour = vec![[0.0f32; 3]; 54];
/// redistance_with(&grid, &mut phi, &Options::new(1.0), (&mut part[..], &mut colour[..]));
/// assert_eq!(phi[grid.index([5, 1, 1])], 2.5);
/// assert_eq!(part[grid.index([0, 0, 2])], 1);
/// ```
pub fn redistance_with<D: Domain + ?Sized, E: Extension>(
    domain: &D,
    phi: &mut [f32],
    options: &Options,
    extension: E,
) -> MarchStats {
    Marcher::new().redistance(domain, phi, options, extension)
}
