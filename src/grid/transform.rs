//! The index-to-world map of a grid, kept apart from the tree: voxel `(i, j, k)` has its
//! centre at `origin + (i, j, k) * voxel_size` (OpenVDB's `UniformScaleTranslateMap`).

use glam::{DVec3, IVec3};
use serde::{Deserialize, Serialize};

/// Uniform scale and translation from index space to world space.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Edge of a voxel in world units, `h` (positive and finite).
    pub voxel_size: f64,
    /// World position of the centre of voxel (0, 0, 0).
    pub origin: DVec3,
}

impl Default for Transform {
    fn default() -> Self {
        Self {
            voxel_size: 1.0,
            origin: DVec3::ZERO,
        }
    }
}

impl Transform {
    /// A transform with voxel size `voxel_size` and voxel (0, 0, 0) centred at `origin`.
    pub const fn new(voxel_size: f64, origin: DVec3) -> Self {
        Self { voxel_size, origin }
    }

    /// Whether the voxel size is positive and finite and the origin finite.
    pub fn is_valid(&self) -> bool {
        self.voxel_size.is_finite() && self.voxel_size > 0.0 && self.origin.is_finite()
    }

    /// World position of the centre of voxel `ijk`.
    #[inline]
    pub fn index_to_world(&self, ijk: IVec3) -> DVec3 {
        self.origin + ijk.as_dvec3() * self.voxel_size
    }

    /// World position of a fractional index-space point.
    #[inline]
    pub fn index_to_world_f(&self, p: DVec3) -> DVec3 {
        self.origin + p * self.voxel_size
    }

    /// Fractional index-space position of world point `p`.
    #[inline]
    pub fn world_to_index(&self, p: DVec3) -> DVec3 {
        (p - self.origin) / self.voxel_size
    }

    /// The voxel whose centre is nearest to world point `p`.
    #[inline]
    pub fn world_to_nearest_voxel(&self, p: DVec3) -> IVec3 {
        self.world_to_index(p).round().as_ivec3()
    }

    /// Inclusive index box of the voxels whose centres lie in the world box `[min, max]`.
    pub fn world_box_to_index(&self, min: DVec3, max: DVec3) -> (IVec3, IVec3) {
        (
            self.world_to_index(min).ceil().as_ivec3(),
            self.world_to_index(max).floor().as_ivec3(),
        )
    }
}
