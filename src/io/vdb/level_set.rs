//! The grids of an exported level set (docs/vdb-format.md, "The grids of a Whorl level set"): `surface`
//! (level set), `color` (vec3s), `part` (int32) and optionally `density` (fog volume).

use std::path::Path;

use super::{
    GridClass, GridData, GridDataRef, VdbError, VdbGrid, VdbGridRef, VdbTransform, WriteOptions,
    write_refs,
};
use crate::grid::Grid;
use crate::grid::{LevelSet, LevelSetError, LevelSetParts};

/// The name of the fog volume grid.
pub const FOG_NAME: &str = "density";

/// What goes into a level set's `.vdb` file besides its `surface`, `color` and `part`
/// grids, and how it is written.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VdbOptions {
    /// Also write the `density` fog volume.
    pub fog: bool,
    /// The writer's options (half floats, compression).
    pub write: WriteOptions,
}

/// The fog density of a level set (the conversion lives with the level-set operations:
/// `ops::sdf_to_fog`).
pub use crate::grid::ops::fog::density_from_level_set;

/// The grids of a level set, all with the transform `UniformScaleMap(h)` (voxel `(i, j, k)`
/// at `(i, j, k)·h`): `surface` (level set, float), `color` (vec3s, `vector_type`
/// `invariant`), `part` (int32) and, with [`VdbOptions::fog`], `density` (fog volume, float;
/// see [`density_from_level_set`]). The grids are copied; [`write_level_set`] writes without
/// copying.
pub fn level_set_grids(ls: &LevelSet, opts: &VdbOptions) -> Vec<VdbGrid> {
    let t = VdbTransform::Uniform(ls.transform());
    let mut grids = vec![
        VdbGrid::new(
            "surface",
            GridClass::LevelSet,
            t,
            GridData::Float(ls.surface().clone()),
        ),
        VdbGrid::new(
            "color",
            GridClass::Unknown,
            t,
            GridData::Vec3(ls.color().clone()),
        ),
        VdbGrid::new(
            "part",
            GridClass::Unknown,
            t,
            GridData::Int(ls.part().clone()),
        ),
    ];
    if opts.fog {
        grids.push(VdbGrid::new(
            FOG_NAME,
            GridClass::FogVolume,
            t,
            GridData::Float(density_from_level_set(ls.surface())),
        ));
    }
    grids
}

/// The grids Whorl writes for a level set, borrowed: `surface`, `color`, `part`, and
/// `density` when given, all with the level set's uniform transform.
fn level_set_refs<'a>(ls: &'a LevelSet, density: Option<&'a Grid<f32>>) -> Vec<VdbGridRef<'a>> {
    let t = VdbTransform::Uniform(ls.transform());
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
            GridDataRef::Float(ls.surface()),
        ),
        mk("color", GridClass::Unknown, GridDataRef::Vec3(ls.color())),
        mk("part", GridClass::Unknown, GridDataRef::Int(ls.part())),
    ];
    if let Some(d) = density {
        grids.push(mk(FOG_NAME, GridClass::FogVolume, GridDataRef::Float(d)));
    }
    grids
}

/// Writes the grids of [`level_set_grids`] to `path` (atomically) without copying the
/// level set's grids.
pub fn write_level_set(path: &Path, ls: &LevelSet, opts: &VdbOptions) -> Result<(), VdbError> {
    write_level_set_with(path, ls, opts, &crate::progress::NoProgress)
}

/// [`write_level_set`], reporting the stage `"write"` (a unit per leaf of every grid) to
/// `progress`.
pub fn write_level_set_with(
    path: &Path,
    ls: &LevelSet,
    opts: &VdbOptions,
    progress: &dyn crate::progress::Progress,
) -> Result<(), VdbError> {
    let density = opts.fog.then(|| density_from_level_set(ls.surface()));
    let grids = level_set_refs(ls, density.as_ref());
    super::write_refs_with(path, &grids, &opts.write, progress)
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
    /// A writer of `path` (with [`VdbOptions::fog`], a `density` grid too).
    pub fn new(path: &Path, vdb: &VdbOptions) -> std::io::Result<TiledWriter> {
        let (fog, opts) = (vdb.fog, &vdb.write);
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
            let (p, f) = spill_file(&dir, name, grid)?;
            w.spill_paths.push(p);
            w.spilled.push(super::write::Spilled::new(f, opts, is_real));
        }
        Ok(w)
    }

    /// A writer of `path` whose parts were encoded elsewhere (the part files of a
    /// distributed build): one [`super::write::Spilled`] per grid (`surface`, `color`,
    /// `part`, and `density` with `fog`), with their spill files (removed with the writer).
    pub(crate) fn from_spilled(
        path: &Path,
        fog: bool,
        opts: &WriteOptions,
        spill_paths: Vec<std::path::PathBuf>,
        spilled: Vec<super::write::Spilled>,
        leaves: usize,
    ) -> TiledWriter {
        TiledWriter {
            path: path.to_path_buf(),
            fog,
            opts: opts.clone(),
            spill_paths,
            spilled,
            leaves,
        }
    }

    /// Adds a part: a level set holding only whole internal-16³ nodes (no tile above that
    /// level), all after those of the previous parts in file order.
    pub fn add(&mut self, part: &LevelSet) -> std::io::Result<()> {
        self.spilled[0].add(part.surface())?;
        self.spilled[1].add(part.color())?;
        self.spilled[2].add(part.part())?;
        if self.fog {
            self.spilled[3].add(&density_from_level_set(part.surface()))?;
        }
        self.leaves += part.surface().leaf_count();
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
        let (surface, color, part) = coarse.grids_mut();
        for o in self.spilled[0].node16_origins() {
            surface.touch_internal16(o);
        }
        for o in self.spilled[1].node16_origins() {
            color.touch_internal16(o);
        }
        for o in self.spilled[2].node16_origins() {
            part.touch_internal16(o);
        }
        let density = self.fog.then(|| density_from_level_set(coarse.surface()));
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

/// Writes named grids, all with the uniform transform `t`, atomically.
pub fn write_grids(
    path: &Path,
    t: crate::grid::Transform,
    grids: &[(&str, GridClass, GridDataRef<'_>)],
    opts: &WriteOptions,
) -> Result<(), VdbError> {
    let refs: Vec<VdbGridRef<'_>> = grids
        .iter()
        .map(|&(name, class, data)| VdbGridRef {
            name,
            class,
            transform: VdbTransform::Uniform(t),
            data,
            metadata: &[],
        })
        .collect();
    write_refs(path, &refs, opts)
}

/// Which grid of a file is the surface, and whether to read its attributes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Select {
    /// The float grid to read as the surface. `None`: the float grid named `surface`, else
    /// the first float grid of class level set, else the file's only float grid.
    pub grid: Option<String>,
    /// Read the `color` (vec3s) and `part` (int32) grids of the surface's transform when the
    /// file has them (default on).
    pub attributes: bool,
}

impl Default for Select {
    fn default() -> Select {
        Select {
            grid: None,
            attributes: true,
        }
    }
}

impl Select {
    /// The grid named `name` (an error when the file has none of that name).
    pub fn grid(name: &str) -> Select {
        Select {
            grid: Some(name.to_string()),
            ..Select::default()
        }
    }
}

/// A level set read from a file.
#[derive(Debug)]
pub struct LevelSetFile {
    /// The level set. Attribute grids the file does not have (or that were not asked for)
    /// are zero on the surface's topology.
    pub level_set: LevelSet,
    /// The surface grid's index-to-world map (the level set's own, `level_set.transform()`).
    pub transform: crate::grid::Transform,
    /// The surface grid's name.
    pub grid: String,
    /// Whether `color` was read from the file.
    pub has_color: bool,
    /// Whether `part` was read from the file.
    pub has_part: bool,
    /// The file's other grids (moved out, not copied), in file order.
    pub others: Vec<VdbGrid>,
}

impl LevelSetFile {
    /// The float grid `name` among the other grids, on the surface's lattice.
    pub fn other_float(&self, name: &str) -> Option<&Grid<f32>> {
        self.others.iter().find_map(|g| match &g.data {
            GridData::Float(x)
                if g.name == name && g.transform.as_uniform() == Some(self.transform) =>
            {
                Some(x)
            }
            _ => None,
        })
    }
}

/// Why a file holds no usable level set.
#[derive(Debug, thiserror::Error)]
pub enum LevelSetReadError {
    /// The file could not be read.
    #[error("cannot read {path}")]
    Read {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        #[source]
        source: VdbError,
    },
    /// No grid is the surface.
    #[error(
        "{path} has no level set (a float grid named 'surface' or of class 'level set'); its grids: {grids}"
    )]
    NoLevelSet {
        /// The file.
        path: std::path::PathBuf,
        /// Its grids, with value types and classes.
        grids: String,
    },
    /// The grid asked for is not there.
    #[error("{path} has no grid named \"{name}\" (its grids: {grids})")]
    NoSuchGrid {
        /// The file.
        path: std::path::PathBuf,
        /// The name asked for.
        name: String,
        /// Its grids.
        grids: String,
    },
    /// The grid asked for does not hold floats.
    #[error("the grid \"{name}\" of {path} holds {value_type} values, not float distances")]
    NotFloat {
        /// The file.
        path: std::path::PathBuf,
        /// The grid.
        name: String,
        /// Its value type.
        value_type: String,
    },
    /// The transform is not a uniform scale and translation.
    #[error(
        "the grid \"{name}\" of {path} has a non-uniform transform ({map}); a level set needs cubic voxels"
    )]
    NonUniform {
        /// The file.
        path: std::path::PathBuf,
        /// The grid.
        name: String,
        /// The map type.
        map: String,
    },
    /// The background is not a positive band half width.
    #[error(
        "the grid \"{name}\" of {path} is not a level set: its background is {background} (expected the band's half width, > 0)"
    )]
    Background {
        /// The file.
        path: std::path::PathBuf,
        /// The grid.
        name: String,
        /// The background found.
        background: f32,
    },
    /// The transform's voxel size or origin is not finite and positive.
    #[error("the grid \"{name}\" of {path} is not a usable level set: {source}")]
    Invalid {
        /// The file.
        path: std::path::PathBuf,
        /// The grid.
        name: String,
        /// What is wrong.
        #[source]
        source: crate::grid::LevelSetError,
    },
}

/// Reads the level set of the `.vdb` file `path`: the inverse of [`write_level_set`] (see
/// [`level_set_from_file`] for the rule).
pub fn read_level_set(path: &Path, select: &Select) -> Result<LevelSetFile, LevelSetReadError> {
    let file = super::read(path).map_err(|source| LevelSetReadError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    level_set_from_file(file, path, select)
}

/// The level set of a file already read (`path` names it in errors), its grids moved out.
///
/// The one rule: the surface is the float grid [`Select::grid`] names, or by default the
/// float grid named `surface`, else the first float grid of class level set, else the only
/// float grid. Its transform must be a uniform scale and translation and its background
/// positive (the band half width, band = background / h). The attributes are the grids named
/// `color` (vec3s) and `part` (int32) with the surface's transform.
pub fn level_set_from_file(
    mut file: super::VdbFile,
    path: &Path,
    select: &Select,
) -> Result<LevelSetFile, LevelSetReadError> {
    let list = |with_class: bool| {
        let names: Vec<String> = file
            .grids
            .iter()
            .map(|g| {
                if with_class {
                    format!("'{}' ({}, {})", g.name, g.data.value_type(), g.class)
                } else {
                    g.name.clone()
                }
            })
            .collect();
        if names.is_empty() {
            "none".to_string()
        } else {
            names.join(", ")
        }
    };
    let is_float = |g: &VdbGrid| matches!(g.data, GridData::Float(_));
    let index = match &select.grid {
        Some(name) => {
            let i = file
                .grids
                .iter()
                .position(|g| &g.name == name)
                .ok_or_else(|| LevelSetReadError::NoSuchGrid {
                    path: path.to_path_buf(),
                    name: name.clone(),
                    grids: list(false),
                })?;
            if !is_float(&file.grids[i]) {
                return Err(LevelSetReadError::NotFloat {
                    path: path.to_path_buf(),
                    name: name.clone(),
                    value_type: file.grids[i].data.value_type().to_string(),
                });
            }
            i
        }
        None => {
            let floats: Vec<usize> = (0..file.grids.len())
                .filter(|&i| is_float(&file.grids[i]))
                .collect();
            floats
                .iter()
                .copied()
                .find(|&i| file.grids[i].name == "surface")
                .or_else(|| {
                    floats
                        .iter()
                        .copied()
                        .find(|&i| file.grids[i].class == GridClass::LevelSet)
                })
                .or_else(|| (floats.len() == 1).then(|| floats[0]))
                .ok_or_else(|| LevelSetReadError::NoLevelSet {
                    path: path.to_path_buf(),
                    grids: list(true),
                })?
        }
    };
    let g = file.grids.remove(index);
    let name = g.name.clone();
    let t = g
        .transform
        .as_uniform()
        .ok_or_else(|| LevelSetReadError::NonUniform {
            path: path.to_path_buf(),
            name: name.clone(),
            map: g.transform.map_type().to_string(),
        })?;
    let GridData::Float(surface) = g.data else {
        unreachable!("the surface is a float grid")
    };
    let bg = surface.background();
    if !(bg.is_finite() && bg > 0.0) {
        return Err(LevelSetReadError::Background {
            path: path.to_path_buf(),
            name,
            background: bg,
        });
    }
    let take = |grids: &mut Vec<VdbGrid>, want: &str| -> Option<GridData> {
        if !select.attributes {
            return None;
        }
        let i = grids.iter().position(|g| {
            g.name == want
                && g.transform.as_uniform() == Some(t)
                && matches!(
                    (&g.data, want),
                    (GridData::Vec3(_), "color") | (GridData::Int(_), "part")
                )
        })?;
        Some(grids.remove(i).data)
    };
    let color = match take(&mut file.grids, "color") {
        Some(GridData::Vec3(c)) => Some(c),
        _ => None,
    };
    let part = match take(&mut file.grids, "part") {
        Some(GridData::Int(p)) => Some(p),
        _ => None,
    };
    let invalid = |name: &str, source| LevelSetReadError::Invalid {
        path: path.to_path_buf(),
        name: name.to_string(),
        source,
    };
    if !t.is_valid() {
        let source = LevelSetError::Transform {
            voxel_size: t.voxel_size,
            origin: t.origin.to_array(),
        };
        return Err(invalid(&name, source));
    }
    // Attribute grids written by other tools need not share the surface's leaves and masks:
    // they are read at the surface's voxels (their tiles and background elsewhere).
    let color = color.map(|c| on_layout_of(&surface, c));
    let part = part.map(|p| on_layout_of(&surface, p));
    let (has_color, has_part) = (color.is_some(), part.is_some());
    let h = t.voxel_size;
    let level_set = LevelSet::new_unchecked(LevelSetParts {
        color: color.unwrap_or_else(|| surface.topology_copy([0.0f32; 3])),
        part: part.unwrap_or_else(|| surface.topology_copy(0i32)),
        surface,
        transform: t,
        band: bg as f64 / h,
    });
    Ok(LevelSetFile {
        level_set,
        transform: t,
        grid: name,
        has_color,
        has_part,
        others: file.grids,
    })
}

/// `attr` on the leaf layout of `surface` (same leaves, same active masks): itself when it
/// already is, else its values read at each of the surface's leaf voxels.
fn on_layout_of<T: crate::grid::GridValue>(surface: &Grid<f32>, attr: Grid<T>) -> Grid<T> {
    if surface.same_leaf_layout(&attr) {
        return attr;
    }
    let mut out = surface.topology_copy(attr.background());
    for (li, mut leaf) in out.leaves_mut().enumerate() {
        let values = crate::grid::ops::band::block_values(&attr, surface.leaf(li).origin());
        leaf.values_mut().copy_from_slice(&values);
    }
    out
}

/// Creates (or truncates) the spill file of one grid of the output `name` in `dir`:
/// `.NAME.tmp<pid>.<grid>`, the name `remove_stale_temporaries` recognises.
pub(super) fn spill_file(
    dir: &Path,
    name: &std::ffi::OsStr,
    grid: &str,
) -> std::io::Result<(std::path::PathBuf, std::fs::File)> {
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
    Ok((p, f))
}
