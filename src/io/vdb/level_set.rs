//! The grids of an exported level set (DESIGN.md, "Grids in an exported .vdb"): `surface`
//! (level set), `color` (vec3s), `part` (int32) and optionally `density` (fog volume).

use std::path::Path;

use super::{
    GridClass, GridData, GridDataRef, VdbError, VdbGrid, VdbGridRef, VdbTransform, WriteOptions,
    write_refs,
};
use crate::grid::{Grid, TileLevel};
use crate::level_set::LevelSet;

/// The name of the fog volume grid.
pub const FOG_NAME: &str = "density";

/// The fog density of a level set: 1 where φ ≤ −b, 0 where φ ≥ b and the smoothstep
/// 3t² − 2t³ of t = (b − φ)/(2b) in between (b = the background, band·h), so 0.5 on the
/// surface.
///
/// The grid has the surface's leaves; a voxel is active where its density is above 0
/// (inactive voxels hold the background 0). The inside is filled as OpenVDB's
/// `sdfToFogVolume` does: inside tiles become active tiles of value 1, and inside leaf
/// voxels active voxels of value 1.
pub fn density_from_level_set(surface: &Grid<f32>) -> Grid<f32> {
    let b = surface.background().abs();
    let density = |phi: f32| -> f32 {
        if b.is_nan() || b <= 0.0 {
            return if phi < 0.0 { 1.0 } else { 0.0 };
        }
        let t = ((b - phi) / (2.0 * b)).clamp(0.0, 1.0);
        t * t * (3.0 - 2.0 * t)
    };
    let mut fog = surface.map_values(density);
    fog.set_background(0.0);
    for mut leaf in fog.leaves_mut() {
        let (values, mask) = leaf.parts_mut();
        for (o, v) in values.iter_mut().enumerate() {
            if *v > 0.0 {
                mask.set_on(o);
            } else {
                *v = 0.0;
                mask.set_off(o);
            }
        }
    }
    let inside: Vec<_> = TileLevel::ALL
        .into_iter()
        .flat_map(|level| surface.tiles(level).collect::<Vec<_>>())
        .filter(|t| t.tile.value < 0.0)
        .collect();
    for t in inside {
        fog.set_tile(t.level, t.origin, 1.0, true);
    }
    fog
}

/// The grids of a level set, all with the transform `UniformScaleMap(h)` (voxel `(i, j, k)`
/// at `(i, j, k)·h`): `surface` (level set, float), `color` (vec3s, `vector_type`
/// `invariant`), `part` (int32) and, with `fog`, `density` (fog volume, float; see
/// [`density_from_level_set`]). The grids are copied; [`write_level_set`] writes without
/// copying.
pub fn level_set_grids(ls: &LevelSet, fog: bool) -> Vec<VdbGrid> {
    let t = VdbTransform::uniform(ls.voxel_size);
    let mut grids = vec![
        VdbGrid::new(
            "surface",
            GridClass::LevelSet,
            t,
            GridData::Float(ls.surface.clone()),
        ),
        VdbGrid::new(
            "color",
            GridClass::Unknown,
            t,
            GridData::Vec3(ls.color.clone()),
        ),
        VdbGrid::new(
            "part",
            GridClass::Unknown,
            t,
            GridData::Int(ls.part.clone()),
        ),
    ];
    if fog {
        grids.push(VdbGrid::new(
            FOG_NAME,
            GridClass::FogVolume,
            t,
            GridData::Float(density_from_level_set(&ls.surface)),
        ));
    }
    grids
}

/// Writes the grids of [`level_set_grids`] to `path` (atomically) without copying the
/// level set's grids.
pub fn write_level_set(
    path: &Path,
    ls: &LevelSet,
    fog: bool,
    opts: &WriteOptions,
) -> Result<(), VdbError> {
    let t = VdbTransform::uniform(ls.voxel_size);
    let density = fog.then(|| density_from_level_set(&ls.surface));
    let mk = |name, class, data| VdbGridRef {
        name,
        class,
        transform: t,
        data,
        metadata: &[],
    };
    let mut grids = vec![
        mk(
            "surface",
            GridClass::LevelSet,
            GridDataRef::Float(&ls.surface),
        ),
        mk("color", GridClass::Unknown, GridDataRef::Vec3(&ls.color)),
        mk("part", GridClass::Unknown, GridDataRef::Int(&ls.part)),
    ];
    if let Some(d) = &density {
        grids.push(mk(FOG_NAME, GridClass::FogVolume, GridDataRef::Float(d)));
    }
    write_refs(path, &grids, opts)
}
