//! The narrow-band level set as data: a signed-distance grid with its attribute grids and the
//! transform that places it in the world.

use glam::DVec3;

use super::{Grid, TileLevel, Transform};

/// A narrow-band level set with its attribute grids, placed in the world by its transform.
///
/// A valid narrow band: signed distance in world units, negative inside; active voxels
/// exactly those with |φ| < band·h; inactive leaf voxels ±background by side; inside tiles
/// −background; background = band·h. The colour and part grids share the surface's
/// topology (same leaves at the same leaf indices, same active masks). Voxel `(i, j, k)` is
/// centred at `transform.origin + (i, j, k)·h`.
///
/// The fields are private so that the invariant holds: [`LevelSet::new`] checks it; the
/// algorithms of the crate that build one (`crate::level_set`, `crate::ops`) guarantee it.
#[derive(Debug, Clone)]
pub struct LevelSet {
    surface: Grid<f32>,
    color: Grid<[f32; 3]>,
    part: Grid<i32>,
    transform: Transform,
    band: f64,
}

/// The pieces of a [`LevelSet`], as [`LevelSet::into_parts`] gives them and
/// [`LevelSet::new`] takes them.
#[derive(Debug, Clone)]
pub struct LevelSetParts {
    /// Signed distance (world units, negative inside).
    pub surface: Grid<f32>,
    /// Linear RGB colour, on the surface's topology.
    pub color: Grid<[f32; 3]>,
    /// Part id, on the surface's topology.
    pub part: Grid<i32>,
    /// Index to world; its voxel size is h.
    pub transform: Transform,
    /// Half width of the band in voxels.
    pub band: f64,
}

/// Why grids are not a valid [`LevelSet`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LevelSetError {
    /// The voxel size is not positive and finite, or the origin is not finite.
    #[error("the transform is not usable: voxel size {voxel_size}, origin {origin:?}")]
    Transform {
        /// The voxel size.
        voxel_size: f64,
        /// The origin.
        origin: [f64; 3],
    },
    /// The band's half width is not positive and finite.
    #[error("the band's half width is {0} voxels; it must be positive and finite")]
    Band(f64),
    /// An attribute grid does not have the surface's leaves and active masks.
    #[error("the {0} grid is not on the surface's topology (leaves and active masks)")]
    Topology(&'static str),
    /// A voxel or tile breaks the narrow-band invariant (see [`LevelSet`]).
    #[error("not a narrow band of half width {band} voxels: {what} at voxel {ijk:?}")]
    NotNarrowBand {
        /// The band's half width in voxels.
        band: f64,
        /// What is wrong there.
        what: String,
        /// The voxel (or the first voxel of the tile).
        ijk: [i32; 3],
    },
    /// A new transform does not keep the voxel size (φ is in world units).
    #[error("the new voxel size {new} is not the level set's {old}")]
    VoxelSize {
        /// The level set's voxel size.
        old: f64,
        /// The new transform's.
        new: f64,
    },
}

/// Whether two voxel sizes are equal within 1e-9 relative.
pub(crate) fn same_voxel_size(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

impl LevelSet {
    /// A level set of these grids, after checking everything the type doc promises: the
    /// transform, the band, the attribute grids' topology and the band invariant of every
    /// leaf voxel and tile of the surface (one pass over the leaves).
    pub fn new(parts: LevelSetParts) -> Result<LevelSet, LevelSetError> {
        let ls = LevelSet::new_unchecked(parts);
        ls.check()?;
        Ok(ls)
    }

    /// [`LevelSet::new`] with zero colour and part grids on the surface's topology.
    pub fn from_surface(
        surface: Grid<f32>,
        transform: Transform,
        band: f64,
    ) -> Result<LevelSet, LevelSetError> {
        LevelSet::new(LevelSetParts {
            color: surface.topology_copy([0.0f32; 3]),
            part: surface.topology_copy(0i32),
            surface,
            transform,
            band,
        })
    }

    /// A level set of grids the caller guarantees to be a valid narrow band (the algorithms
    /// of the crate that build one).
    pub(crate) fn new_unchecked(parts: LevelSetParts) -> LevelSet {
        let LevelSetParts {
            surface,
            color,
            part,
            transform,
            band,
        } = parts;
        LevelSet {
            surface,
            color,
            part,
            transform,
            band,
        }
    }

    /// A level set at the world origin with voxel size `voxel_size`, of grids the caller
    /// guarantees to be a valid narrow band.
    pub(crate) fn at_origin_unchecked(
        surface: Grid<f32>,
        color: Grid<[f32; 3]>,
        part: Grid<i32>,
        voxel_size: f64,
        band: f64,
    ) -> LevelSet {
        LevelSet::new_unchecked(LevelSetParts {
            surface,
            color,
            part,
            transform: Transform::new(voxel_size, DVec3::ZERO),
            band,
        })
    }

    /// Checks the invariant of the type doc; see [`LevelSet::new`].
    pub fn check(&self) -> Result<(), LevelSetError> {
        let t = self.transform;
        if !t.is_valid() {
            return Err(LevelSetError::Transform {
                voxel_size: t.voxel_size,
                origin: t.origin.to_array(),
            });
        }
        if !(self.band.is_finite() && self.band > 0.0) {
            return Err(LevelSetError::Band(self.band));
        }
        if !self.surface.same_leaf_layout(&self.color) {
            return Err(LevelSetError::Topology("colour"));
        }
        if !self.surface.same_leaf_layout(&self.part) {
            return Err(LevelSetError::Topology("part"));
        }
        let bg = self.background();
        // A file's background, read back as band·h, may differ from it in the last bit.
        let is_bg = |v: f32| (v.abs() - bg).abs() <= bg * 1e-6;
        let bad = |what: String, ijk: glam::IVec3| LevelSetError::NotNarrowBand {
            band: self.band,
            what,
            ijk: ijk.to_array(),
        };
        if !is_bg(self.surface.background()) || self.surface.background() < 0.0 {
            return Err(bad(
                format!(
                    "the grid's background {} is not +band·h = {bg}",
                    self.surface.background()
                ),
                glam::IVec3::ZERO,
            ));
        }
        for leaf in self.surface.leaves() {
            for (k, &v) in leaf.values().iter().enumerate() {
                let active = leaf.is_active(k);
                let ok = if active {
                    v.is_finite() && v.abs() < bg
                } else {
                    is_bg(v)
                };
                if !ok {
                    let state = if active { "active" } else { "inactive" };
                    return Err(bad(format!("{state} value {v}"), leaf.coord_of(k)));
                }
            }
        }
        for level in TileLevel::ALL {
            for e in self.surface.tiles(level) {
                if e.tile.active || !is_bg(e.tile.value) {
                    return Err(bad(
                        format!(
                            "a tile of value {} ({})",
                            e.tile.value,
                            if e.tile.active { "active" } else { "inactive" }
                        ),
                        e.origin,
                    ));
                }
            }
        }
        Ok(())
    }

    /// The signed-distance grid.
    pub fn surface(&self) -> &Grid<f32> {
        &self.surface
    }

    /// The colour grid (linear RGB), on the surface's topology.
    pub fn color(&self) -> &Grid<[f32; 3]> {
        &self.color
    }

    /// The part-id grid, on the surface's topology.
    pub fn part(&self) -> &Grid<i32> {
        &self.part
    }

    /// The voxel size h in world units.
    pub fn voxel_size(&self) -> f64 {
        self.transform.voxel_size
    }

    /// The index-to-world map: voxel `(i, j, k)` at `origin + (i, j, k)·h`.
    pub fn transform(&self) -> Transform {
        self.transform
    }

    /// The half width of the band in voxels.
    pub fn band(&self) -> f64 {
        self.band
    }

    /// The background value, band·h.
    pub fn background(&self) -> f32 {
        (self.band * self.transform.voxel_size) as f32
    }

    /// The same level set placed by `transform`, which must keep the voxel size (φ is in
    /// world units) and be usable.
    pub fn with_transform(mut self, transform: Transform) -> Result<LevelSet, LevelSetError> {
        if !transform.is_valid() {
            return Err(LevelSetError::Transform {
                voxel_size: transform.voxel_size,
                origin: transform.origin.to_array(),
            });
        }
        if !same_voxel_size(transform.voxel_size, self.voxel_size()) {
            return Err(LevelSetError::VoxelSize {
                old: self.voxel_size(),
                new: transform.voxel_size,
            });
        }
        self.transform = transform;
        Ok(self)
    }

    /// The grids, the transform and the band, moved out.
    pub fn into_parts(self) -> LevelSetParts {
        LevelSetParts {
            surface: self.surface,
            color: self.color,
            part: self.part,
            transform: self.transform,
            band: self.band,
        }
    }

    /// The three grids, mutable, for algorithms of the crate that keep the invariant.
    pub(crate) fn grids_mut(&mut self) -> (&mut Grid<f32>, &mut Grid<[f32; 3]>, &mut Grid<i32>) {
        (&mut self.surface, &mut self.color, &mut self.part)
    }
}
