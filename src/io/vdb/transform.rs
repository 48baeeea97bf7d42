//! Grid transforms (OpenVDB maps): a map type name, then the map's fields, all `f64`.
//!
//! - `UniformScaleMap`, `ScaleMap`: five `Vec3d` (scale, voxel size, 1/scale, 1/scale²,
//!   1/(2·scale)).
//! - `UniformScaleTranslateMap`, `ScaleTranslateMap`: the translation, then the same five.
//! - `TranslationMap`: the translation.
//! - `AffineMap`, `UnitaryMap`: a 4×4 matrix, row-major, acting on row vectors
//!   (`world = [i j k 1]·M`, translation in elements 12–14).

use std::io::{self, Write};

use glam::DVec3;

use super::VdbError;
use super::cursor::Cursor;
use super::meta::write_string;
use crate::grid::Transform;

/// Why a transform cannot be written or used ([`VdbTransform::validate`]).
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum TransformError {
    /// An entry of the matrix is not finite.
    #[error("the transform has a non-finite entry")]
    NonFinite,
    /// A uniform transform's voxel size is not positive.
    #[error("the voxel size {0} is not positive")]
    VoxelSize(f64),
    /// The linear part has no inverse.
    #[error("the transform is singular")]
    Singular,
    /// An affine matrix whose last column is not (0, 0, 0, 1).
    #[error("the affine matrix's last column is not (0, 0, 0, 1)")]
    LastColumn,
}

/// The index-to-world map of a grid in a `.vdb` file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum VdbTransform {
    /// Uniform scale `h` and a translation: voxel `(i, j, k)` at `origin + (i, j, k)·h`.
    /// Written as `UniformScaleMap` when the translation is zero, else
    /// `UniformScaleTranslateMap`.
    Uniform(Transform),
    /// Scale per axis (any non-zero values) and a translation: voxel `(i, j, k)` at
    /// `translation + (i·sx, j·sy, k·sz)`. Written as `ScaleMap` or `ScaleTranslateMap`.
    Scale {
        /// Scale per axis.
        scale: DVec3,
        /// World position of voxel (0, 0, 0).
        translation: DVec3,
    },
    /// A general affine map, row-major 4×4 acting on row vectors (`AffineMap`).
    Affine {
        /// The matrix; elements 12–14 are the translation.
        matrix: [f64; 16],
    },
}

impl Default for VdbTransform {
    fn default() -> Self {
        VdbTransform::Uniform(Transform::default())
    }
}

impl From<Transform> for VdbTransform {
    fn from(t: Transform) -> Self {
        VdbTransform::Uniform(t)
    }
}

impl VdbTransform {
    /// The uniform transform with voxel size `h` and no translation.
    pub fn uniform(h: f64) -> VdbTransform {
        VdbTransform::Uniform(Transform::new(h, DVec3::ZERO))
    }

    /// The OpenVDB map type this transform is written as.
    pub fn map_type(&self) -> &'static str {
        match self {
            VdbTransform::Uniform(t) if t.origin == DVec3::ZERO => "UniformScaleMap",
            VdbTransform::Uniform(_) => "UniformScaleTranslateMap",
            VdbTransform::Scale { translation, .. } if *translation == DVec3::ZERO => "ScaleMap",
            VdbTransform::Scale { .. } => "ScaleTranslateMap",
            VdbTransform::Affine { .. } => "AffineMap",
        }
    }

    /// The Whorl transform, if this map is a uniform scale plus translation (also a
    /// `Scale` or `Affine` map with equal positive scales and no rotation).
    pub fn as_uniform(&self) -> Option<Transform> {
        match *self {
            VdbTransform::Uniform(t) => Some(t),
            VdbTransform::Scale { scale, translation } => {
                (scale.x > 0.0 && scale.x == scale.y && scale.x == scale.z)
                    .then(|| Transform::new(scale.x, translation))
            }
            VdbTransform::Affine { matrix: m } => {
                let diag = m[0] > 0.0 && m[0] == m[5] && m[0] == m[10];
                let off = [1, 2, 3, 4, 6, 7, 8, 9, 11].iter().all(|&i| m[i] == 0.0);
                (diag && off && m[15] == 1.0)
                    .then(|| Transform::new(m[0], DVec3::new(m[12], m[13], m[14])))
            }
        }
    }

    /// The 4×4 row-major matrix (`world = [i j k 1]·M`).
    pub fn matrix(&self) -> [f64; 16] {
        let (s, t) = match *self {
            VdbTransform::Uniform(t) => (DVec3::splat(t.voxel_size), t.origin),
            VdbTransform::Scale { scale, translation } => (scale, translation),
            VdbTransform::Affine { matrix } => return matrix,
        };
        [
            s.x, 0.0, 0.0, 0.0, //
            0.0, s.y, 0.0, 0.0, //
            0.0, 0.0, s.z, 0.0, //
            t.x, t.y, t.z, 1.0,
        ]
    }

    /// World position of the (fractional) index-space point `p`.
    pub fn index_to_world(&self, p: DVec3) -> DVec3 {
        let m = self.matrix();
        DVec3::new(
            p.x * m[0] + p.y * m[4] + p.z * m[8] + m[12],
            p.x * m[1] + p.y * m[5] + p.z * m[9] + m[13],
            p.x * m[2] + p.y * m[6] + p.z * m[10] + m[14],
        )
    }

    /// Voxel size per axis: the lengths of the images of the index axes (OpenVDB's
    /// `voxelSize()`).
    pub fn voxel_size(&self) -> DVec3 {
        let m = self.matrix();
        DVec3::new(
            DVec3::new(m[0], m[1], m[2]).length(),
            DVec3::new(m[4], m[5], m[6]).length(),
            DVec3::new(m[8], m[9], m[10]).length(),
        )
    }

    /// Why this transform cannot be written or used, if it cannot.
    pub fn validate(&self) -> Result<(), TransformError> {
        let m = self.matrix();
        if m.iter().any(|v| !v.is_finite()) {
            return Err(TransformError::NonFinite);
        }
        if let VdbTransform::Uniform(t) = self
            && (t.voxel_size.is_nan() || t.voxel_size <= 0.0)
        {
            return Err(TransformError::VoxelSize(t.voxel_size));
        }
        let det = m[0] * (m[5] * m[10] - m[6] * m[9]) - m[1] * (m[4] * m[10] - m[6] * m[8])
            + m[2] * (m[4] * m[9] - m[5] * m[8]);
        if det == 0.0 || !det.is_finite() {
            return Err(TransformError::Singular);
        }
        if matches!(self, VdbTransform::Affine { .. })
            && (m[3] != 0.0 || m[7] != 0.0 || m[11] != 0.0 || m[15] != 1.0)
        {
            return Err(TransformError::LastColumn);
        }
        Ok(())
    }

    /// Writes the map type name and the map.
    pub(crate) fn write<W: Write>(&self, w: &mut W) -> io::Result<()> {
        write_string(w, self.map_type().as_bytes())?;
        let vec = |w: &mut W, v: DVec3| -> io::Result<()> {
            for c in v.to_array() {
                w.write_all(&c.to_le_bytes())?;
            }
            Ok(())
        };
        match *self {
            VdbTransform::Uniform(_) | VdbTransform::Scale { .. } => {
                let (s, t) = match *self {
                    VdbTransform::Uniform(t) => (DVec3::splat(t.voxel_size), t.origin),
                    VdbTransform::Scale { scale, translation } => (scale, translation),
                    VdbTransform::Affine { .. } => unreachable!("handled below"),
                };
                if t != DVec3::ZERO {
                    vec(w, t)?;
                }
                let inv = DVec3::ONE / s;
                vec(w, s)?;
                vec(w, s.abs())?;
                vec(w, inv)?;
                vec(w, inv * inv)?;
                vec(w, inv / 2.0)?;
            }
            VdbTransform::Affine { matrix } => {
                for v in matrix {
                    w.write_all(&v.to_le_bytes())?;
                }
            }
        }
        Ok(())
    }

    /// Reads a map type name and the map.
    pub(crate) fn read(c: &mut Cursor<'_>) -> Result<VdbTransform, VdbError> {
        let at = c.pos();
        let kind = c.string("the transform's map type")?;
        let fields = c.pos();
        let scale_fields = |c: &mut Cursor<'_>| -> Result<DVec3, VdbError> {
            let s = c.vec3d("a scale map")?;
            // Voxel size, inverse scale, inverse square, inverse twice: derived, not used.
            for _ in 0..4 {
                c.vec3d("a scale map")?;
            }
            Ok(DVec3::from_array(s))
        };
        let t = match kind.as_str() {
            "UniformScaleMap" | "ScaleMap" => {
                let s = scale_fields(c)?;
                scale_transform(&kind, s, DVec3::ZERO)
            }
            "UniformScaleTranslateMap" | "ScaleTranslateMap" => {
                let t = DVec3::from_array(c.vec3d("a translation")?);
                let s = scale_fields(c)?;
                scale_transform(&kind, s, t)
            }
            "TranslationMap" => {
                let t = DVec3::from_array(c.vec3d("a translation")?);
                VdbTransform::Scale {
                    scale: DVec3::ONE,
                    translation: t,
                }
            }
            "AffineMap" | "UnitaryMap" => {
                let mut matrix = [0.0; 16];
                for v in &mut matrix {
                    *v = c.f64("an affine matrix")?;
                }
                VdbTransform::Affine { matrix }
            }
            _ => {
                return Err(c.unsupported_at(
                    at,
                    format!("the transform type \"{}\"", kind.escape_debug()),
                ));
            }
        };
        t.validate()
            .map_err(|e| c.malformed_at(fields, format!("{kind}: {e}")))?;
        Ok(t)
    }
}

/// A scale map as Whorl keeps it: uniform when the type says so and the scales agree.
fn scale_transform(kind: &str, s: DVec3, t: DVec3) -> VdbTransform {
    if kind.starts_with("Uniform") && s.x == s.y && s.x == s.z && s.x > 0.0 {
        VdbTransform::Uniform(Transform::new(s.x, t))
    } else {
        VdbTransform::Scale {
            scale: s,
            translation: t,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_round_trip() {
        let ts = [
            VdbTransform::uniform(0.05),
            VdbTransform::Uniform(Transform::new(0.5, DVec3::new(1.0, 2.0, 3.0))),
            VdbTransform::Scale {
                scale: DVec3::new(0.1, -0.2, 0.3),
                translation: DVec3::ZERO,
            },
            VdbTransform::Scale {
                scale: DVec3::new(0.1, 0.2, 0.3),
                translation: DVec3::new(-1.0, 0.0, 4.0),
            },
            VdbTransform::Affine {
                matrix: [
                    0.0, 0.1, 0.0, 0.0, -0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0, 1.0, 2.0, 3.0, 1.0,
                ],
            },
        ];
        for t in ts {
            let mut b = Vec::new();
            t.write(&mut b).unwrap();
            let back = VdbTransform::read(&mut Cursor::new(&b)).unwrap();
            assert_eq!(back, t);
            assert_eq!(back.map_type(), t.map_type());
        }
        let rotated = ts[4];
        let w = rotated.index_to_world(DVec3::new(1.0, 0.0, 0.0));
        assert!((w - DVec3::new(1.0, 2.1, 3.0)).length() < 1e-12);
        assert!((rotated.voxel_size() - DVec3::splat(0.1)).length() < 1e-12);
        assert!(VdbTransform::uniform(0.0).validate().is_err());
        assert!(VdbTransform::uniform(f64::NAN).validate().is_err());
    }
}
