//! Convenience functions for dense `ndarray` grids, in the manner of
//! scikit-fmm's `distance`.

use ndarray::Array3;

use crate::domain::DenseGrid;
use crate::extend::Extension;
use crate::march::{MarchStats, Marcher, Options, Order};

/// Signed distance from the zero level set of `phi` (negative inside) on a
/// dense grid of spacing `h`: linear-crossing initialisation of the
/// interface nodes followed by a signed march.
///
/// With `narrow = Some(w)` only nodes within distance `w` are computed and
/// every other node gets `±w` (its sign from `phi`); with `None` every node
/// connected to the interface is computed and unreached nodes get `±∞`.
///
/// # Panics
/// If `h` is not positive and finite.
pub fn distance(phi: &Array3<f32>, h: f32, order: Order, narrow: Option<f32>) -> Array3<f32> {
    let mut options = Options::new(h).with_order(order);
    if let Some(w) = narrow {
        options = options.with_max_distance(w).with_far_value(w);
    }
    distance_with(phi, &options)
}

/// Like [`distance`] with full [`Options`].
pub fn distance_with(phi: &Array3<f32>, options: &Options) -> Array3<f32> {
    let mut out = phi.as_standard_layout().into_owned();
    redistance_array(&mut out, options, ());
    out
}

/// Redistances `phi` in place (initialisation and signed march) and
/// extends attributes with it, on the dense grid of `phi`'s shape.
///
/// `extension` is `()`, or slices (or tuples of slices) of attribute
/// arrays of the same shape in standard layout, e.g.
/// `colour.as_slice_mut().unwrap()`.
///
/// # Panics
/// If `phi` is not in standard layout, or an attribute slice has the wrong
/// length.
pub fn redistance_array<E: Extension>(
    phi: &mut Array3<f32>,
    options: &Options,
    extension: E,
) -> MarchStats {
    let grid = DenseGrid::of(phi);
    let values = phi
        .as_slice_mut()
        .expect("redistance_array: phi must be in standard layout");
    Marcher::new().redistance(&grid, values, options, extension)
}
