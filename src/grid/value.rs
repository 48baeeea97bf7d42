//! The value types a [`Grid`](super::Grid) can hold.

use std::fmt::Debug;

/// A value stored in a [`Grid`](super::Grid): voxel values, tile values and the background.
///
/// Implemented for `f32` (level sets, fog, thickness), `[f32; 3]` (colours, OpenVDB `vec3s`)
/// and `i32` (part ids). The constants are what the VDB writer needs besides the bytes.
pub trait GridValue: Copy + Send + Sync + PartialEq + Debug + 'static {
    /// The zero of the type. OpenVDB writes it in the child slots of internal nodes.
    const ZERO: Self;
    /// The OpenVDB name of the value type, as in the tree type `Tree_{name}_5_4_3`.
    const VDB_TYPE_NAME: &'static str;
}

impl GridValue for f32 {
    const ZERO: Self = 0.0;
    const VDB_TYPE_NAME: &'static str = "float";
}

impl GridValue for [f32; 3] {
    const ZERO: Self = [0.0; 3];
    const VDB_TYPE_NAME: &'static str = "vec3s";
}

impl GridValue for i32 {
    const ZERO: Self = 0;
    const VDB_TYPE_NAME: &'static str = "int32";
}
