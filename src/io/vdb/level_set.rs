//! The grids of an exported level set (docs/vdb-format.md, "The grids of a Whorl level set"): `surface`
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

/// The grids Whorl writes for a level set, borrowed: `surface`, `color`, `part`, and
/// `density` when given, all with the level set's uniform transform.
fn level_set_refs<'a>(ls: &'a LevelSet, density: Option<&'a Grid<f32>>) -> Vec<VdbGridRef<'a>> {
    let t = VdbTransform::uniform(ls.voxel_size);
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
    if let Some(d) = density {
        grids.push(mk(FOG_NAME, GridClass::FogVolume, GridDataRef::Float(d)));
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
    let density = fog.then(|| density_from_level_set(&ls.surface));
    let grids = level_set_refs(ls, density.as_ref());
    write_refs(path, &grids, opts)
}

/// A tiled [`write_level_set`]: the level set arrives in parts, each a set of whole
/// internal-16³ nodes (128³ blocks) following the previous parts in VDB file order; each
/// part's leaf buffers are encoded at once and appended to one spill file per grid next to
/// the output (`.NAME.tmp<pid>.<grid>`), and only its topology (node and leaf masks, tile
/// values) stays in memory. [`TiledWriter::finish`] then writes the file, byte for byte the
/// one [`write_level_set`] writes for the whole level set, and removes the spill files (as
/// does dropping the writer).
pub struct TiledWriter {
    path: std::path::PathBuf,
    fog: bool,
    opts: WriteOptions,
    spill_paths: Vec<std::path::PathBuf>,
    spilled: Vec<super::write::Spilled>,
    leaves: usize,
}

impl TiledWriter {
    /// A writer of `path` (written with `opts`; with `fog`, a `density` grid too).
    pub fn new(path: &Path, fog: bool, opts: &WriteOptions) -> std::io::Result<TiledWriter> {
        let dir = crate::io::temporary_folder(path);
        let name = path.file_name().ok_or_else(|| {
            std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "the output path has no file name",
            )
        })?;
        let mut names = vec![("surface", true), ("color", true), ("part", false)];
        if fog {
            names.push((FOG_NAME, true));
        }
        let mut w = TiledWriter {
            path: path.to_path_buf(),
            fog,
            opts: opts.clone(),
            spill_paths: Vec::new(),
            spilled: Vec::new(),
            leaves: 0,
        };
        for (grid, is_real) in names {
            let p = dir.join(format!(
                ".{}.tmp{}.{grid}",
                name.to_string_lossy(),
                std::process::id()
            ));
            let f = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(true)
                .open(&p)?;
            w.spill_paths.push(p);
            w.spilled.push(super::write::Spilled::new(f, opts, is_real));
        }
        Ok(w)
    }

    /// Adds a part: a level set holding only whole internal-16³ nodes (no tile above that
    /// level), all after those of the previous parts in file order.
    pub fn add(&mut self, part: &LevelSet) -> std::io::Result<()> {
        self.spilled[0].add(&part.surface)?;
        self.spilled[1].add(&part.color)?;
        self.spilled[2].add(&part.part)?;
        if self.fog {
            self.spilled[3].add(&density_from_level_set(&part.surface))?;
        }
        self.leaves += part.surface.leaf_count();
        Ok(())
    }

    /// Leaves added so far (of the surface grid).
    pub fn leaf_count(&self) -> usize {
        self.leaves
    }

    /// Bytes of topology held in memory.
    pub fn topology_bytes(&self) -> usize {
        self.spilled.iter().map(|s| s.topology_bytes()).sum()
    }

    /// Writes the file: `coarse` is the level set of everything above the internal-16³
    /// level (the narrow band of [`crate::sample::Plan::coarse_tiles`]: inside tiles of 128³
    /// and 4096³ voxels, no leaf), with the voxel size and band of the parts.
    pub fn finish(mut self, mut coarse: LevelSet) -> Result<(), VdbError> {
        for o in self.spilled[0].node16_origins() {
            coarse.surface.touch_internal16(o);
        }
        for o in self.spilled[1].node16_origins() {
            coarse.color.touch_internal16(o);
        }
        for o in self.spilled[2].node16_origins() {
            coarse.part.touch_internal16(o);
        }
        let density = self.fog.then(|| density_from_level_set(&coarse.surface));
        let grids = level_set_refs(&coarse, density.as_ref());
        super::write::write_spilled(&self.path, &grids, &mut self.spilled, &self.opts)
    }
}

impl Drop for TiledWriter {
    fn drop(&mut self) {
        for p in &self.spill_paths {
            let _ = std::fs::remove_file(p);
        }
    }
}
