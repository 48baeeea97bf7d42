//! `whorl.LevelSet`: a narrow-band level set built from a model or read from a `.vdb`, with
//! its arrays (dense and per leaf), file writing, meshing, rendering, CSG and contact; and
//! the calls that make one (`build`, `build_vdb`, `read_vdb`, `csg`, `contact`).

use std::path::PathBuf;

use glam::{DVec3, IVec3};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use rayon::prelude::*;

use whorl::grid::{Grid, GridValue, LEAF_SIZE, Transform};
use whorl::io::vdb::{FOG_NAME, GridClass, GridDataRef, Select, WriteOptions, write_grids};
use whorl::ops::{ContactOptions, CsgOp};
use whorl::pipeline::{BuildOptions, BuildStats, Built, Resolution, VdbOptions};
use whorl::render::RenderGrids;

use crate::errors;
use crate::model::spec_of;

/// A point or vector as a Python tuple.
pub type V3 = (f64, f64, f64);

/// A world point as a Python tuple.
pub fn v3(p: DVec3) -> V3 {
    (p.x, p.y, p.z)
}

/// An index as a Python tuple.
pub type I3 = (i32, i32, i32);

fn i3(p: IVec3) -> I3 {
    (p.x, p.y, p.z)
}

/// The most voxels `LevelSet.to_numpy` makes into one dense array (2^28: 1 GiB of float32).
pub const MAX_DENSE_VOXELS: u64 = 1 << 28;

/// What a `LevelSet` holds: a build (kept whole, so that writing it gives the command
/// line's bytes, a contact pair's extra grids included) or a plain level set (read from a
/// file, or the result of an operation).
enum Held {
    Built(Box<Built>),
    Plain(Box<whorl::LevelSet>),
}

/// A narrow-band level set: signed distance in world units (negative inside) on a sparse
/// grid, with `color` and `part` attribute grids on the same voxels.
#[pyclass(frozen, name = "LevelSet", module = "whorl")]
pub struct PyLevelSet {
    held: Held,
    name: String,
    has_color: bool,
    has_part: bool,
}

impl PyLevelSet {
    /// The level set.
    pub fn level_set(&self) -> &whorl::LevelSet {
        match &self.held {
            Held::Built(b) => b.level_set(),
            Held::Plain(ls) => ls,
        }
    }

    /// Its index-to-world map: voxel (i, j, k) is centred at `origin + (i, j, k)·h`.
    pub fn transform(&self) -> Transform {
        self.level_set().transform()
    }

    /// A plain level set (placed by its own transform).
    pub fn plain(ls: whorl::LevelSet, name: String) -> PyLevelSet {
        PyLevelSet {
            held: Held::Plain(Box::new(ls)),
            name,
            has_color: true,
            has_part: true,
        }
    }

    /// The grids to render (attributes only where the level set has them).
    pub fn render_grids(&self) -> RenderGrids<'_> {
        let ls = self.level_set();
        RenderGrids {
            surface: ls.surface(),
            transform: ls.transform(),
            color: self.has_color.then(|| ls.color()),
            part: self.has_part.then(|| ls.part()),
            thickness: None,
        }
    }

    fn active_index_box(&self) -> Option<([i32; 3], [i32; 3])> {
        self.level_set()
            .surface()
            .active_bbox()
            .map(|(lo, hi)| (lo.to_array(), hi.to_array()))
    }

    fn build_stats(&self) -> Option<&BuildStats> {
        match &self.held {
            Held::Built(b) => Some(&b.stats),
            Held::Plain(_) => None,
        }
    }
}

/// The resolution from `res` and `voxel_size` (at most one given; default 256 voxels).
pub fn resolution(res: Option<u32>, voxel_size: Option<f64>) -> PyResult<Resolution> {
    match (res, voxel_size) {
        (Some(_), Some(_)) => Err(errors::argument("give either res or voxel_size, not both")),
        (_, Some(h)) => Ok(Resolution::VoxelSize(h)),
        (r, None) => Ok(Resolution::Voxels(r.unwrap_or(256))),
    }
}

/// Runs `f` on a pool of `threads` workers (the global pool when `None`).
pub fn in_pool<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> PyResult<T> {
    match threads {
        None => Ok(f()),
        Some(t) => {
            if t == 0 || t > 4096 {
                return Err(errors::argument(format!(
                    "threads must be within [1, 4096], got {t}"
                )));
            }
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .map_err(|e| errors::build(format!("cannot start the worker threads: {e}")))?;
            Ok(pool.install(f))
        }
    }
}

fn memory(max_memory: Option<f64>) -> PyResult<Option<u64>> {
    match max_memory {
        None => Ok(None),
        Some(m) if m.is_finite() && m >= 1.0 && m < u64::MAX as f64 => Ok(Some(m as u64)),
        Some(m) => Err(errors::argument(format!(
            "max_memory is a number of bytes >= 1, got {m}"
        ))),
    }
}

/// Builds `model` into a level set in memory: `res` voxels along the longest side of the
/// surface's box (or the voxel size `voxel_size`), a band of `band` voxels each side, on
/// `threads` worker threads (default all cores). A build estimated over `max_memory` bytes
/// (default half the machine's memory) must go in tiles into a file: use `build_vdb` then.
#[pyfunction]
#[pyo3(signature = (model, res=None, *, voxel_size=None, band=3.0, threads=None, max_memory=None))]
pub fn build(
    py: Python<'_>,
    model: &Bound<'_, PyAny>,
    res: Option<u32>,
    voxel_size: Option<f64>,
    band: f64,
    threads: Option<usize>,
    max_memory: Option<f64>,
) -> PyResult<PyLevelSet> {
    let spec = spec_of(model)?;
    let opts = BuildOptions {
        resolution: resolution(res, voxel_size)?,
        band,
        max_memory: memory(max_memory)?,
        ..BuildOptions::default()
    };
    let built = py
        .detach(|| in_pool(threads, || whorl::build(&spec, &opts)))?
        .map_err(|e| errors::pipeline(&e))?;
    Ok(PyLevelSet {
        name: built.name.clone(),
        held: Held::Built(Box::new(built)),
        has_color: true,
        has_part: true,
    })
}

/// Builds `model` straight into the `.vdb` file `path`, in tiles of 128³ blocks when the
/// untiled build is estimated over `max_memory` bytes or when `tile_blocks` is given (the
/// same bytes either way); returns the build's statistics as a dict.
#[pyfunction]
#[pyo3(signature = (model, path, res=None, *, voxel_size=None, band=3.0, fog=false, half=false, compression="blosc", threads=None, max_memory=None, tile_blocks=None))]
#[allow(clippy::too_many_arguments)]
pub fn build_vdb<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyAny>,
    path: PathBuf,
    res: Option<u32>,
    voxel_size: Option<f64>,
    band: f64,
    fog: bool,
    half: bool,
    compression: &str,
    threads: Option<usize>,
    max_memory: Option<f64>,
    tile_blocks: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let spec = spec_of(model)?;
    if tile_blocks == Some(0) {
        return Err(errors::argument("tile_blocks must be >= 1"));
    }
    let opts = BuildOptions {
        resolution: resolution(res, voxel_size)?,
        band,
        max_memory: memory(max_memory)?,
        tile_blocks,
        ..BuildOptions::default()
    };
    let out = vdb_options(fog, half, compression)?;
    let stats = py
        .detach(|| in_pool(threads, || whorl::build_vdb(&spec, &opts, &path, &out)))?
        .map_err(|e| errors::pipeline(&e))?;
    stats_dict(py, &stats)
}

/// The file options of `fog`, `half` and a compression name (`blosc`, `zip`,
/// `active-mask`, `none`; another name is a `ValueError`).
fn vdb_options(fog: bool, half: bool, compression: &str) -> PyResult<VdbOptions> {
    let compression = compression
        .parse()
        .map_err(|e: whorl::io::vdb::UnknownCompression| errors::argument(e.to_string()))?;
    Ok(VdbOptions {
        fog,
        write: WriteOptions {
            half,
            compression,
            ..WriteOptions::default()
        },
    })
}

/// A build's statistics as a dict.
fn stats_dict<'py>(py: Python<'py>, s: &BuildStats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("voxel_size", s.voxel_size)?;
    d.set_item("band", s.band)?;
    d.set_item("active_voxels", s.active_voxels)?;
    d.set_item("leaf_count", s.leaf_count)?;
    d.set_item("primitive_count", s.primitive_count)?;
    d.set_item("node_count", s.node_count)?;
    d.set_item("dense_evaluations", s.dense_evaluations)?;
    d.set_item("surface_mem_bytes", s.surface_mem_bytes)?;
    d.set_item("field_evaluations", s.counters.field_evaluations)?;
    let bbox = s.bbox.map(|b| (v3(b.min.as_dvec3()), v3(b.max.as_dvec3())));
    d.set_item("bbox", bbox)?;
    let t = PyDict::new(py);
    t.set_item("compile", s.timings.compile)?;
    t.set_item("bounds", s.timings.bounds)?;
    t.set_item("sample", s.timings.sample)?;
    t.set_item("level_set", s.timings.level_set)?;
    t.set_item("write", s.timings.write)?;
    d.set_item("seconds", t)?;
    match &s.tiles {
        Some(tiles) => {
            let td = PyDict::new(py);
            td.set_item("tiles", tiles.tiles)?;
            td.set_item("tile_blocks", tiles.tile_blocks)?;
            td.set_item("max_tile_leaves", tiles.max_tile_leaves)?;
            td.set_item("topology_bytes", tiles.topology_bytes)?;
            d.set_item("tiles", td)?;
        }
        None => d.set_item("tiles", py.None())?,
    }
    match &s.memory {
        Some(m) => {
            let md = PyDict::new(py);
            md.set_item("max_memory_bytes", m.max_memory_bytes)?;
            md.set_item(
                "estimated_untiled_peak_bytes",
                m.estimated_untiled_peak_bytes,
            )?;
            md.set_item("tile_blocks", m.tile_blocks)?;
            d.set_item("memory", md)?;
        }
        None => d.set_item("memory", py.None())?,
    }
    match &s.contact {
        Some(c) => d.set_item("contact", json_value(py, c)?)?,
        None => d.set_item("contact", py.None())?,
    }
    Ok(d)
}

/// A serialisable value as the Python object `json.loads` makes of its JSON.
pub fn json_value<'py, T: serde::Serialize>(py: Python<'py>, v: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v)
        .map_err(|e| errors::build(format!("cannot encode the report: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// Reads the level set of the `.vdb` file `path`: the float grid `grid` (default `surface`,
/// else the first level-set grid), with the `color` and `part` grids when `attributes` and
/// the file has them.
#[pyfunction]
#[pyo3(signature = (path, grid=None, *, attributes=true))]
pub fn read_vdb(
    py: Python<'_>,
    path: PathBuf,
    grid: Option<String>,
    attributes: bool,
) -> PyResult<PyLevelSet> {
    let select = Select { grid, attributes };
    let f = py
        .detach(|| whorl::read_level_set(&path, &select))
        .map_err(|e| errors::read_level_set(&e))?;
    Ok(PyLevelSet {
        held: Held::Plain(Box::new(f.level_set)),
        name: f.grid,
        has_color: f.has_color,
        has_part: f.has_part,
    })
}

/// The CSG operation named `op`.
fn csg_op(op: &str) -> PyResult<CsgOp> {
    match op {
        "union" => Ok(CsgOp::Union),
        "intersection" => Ok(CsgOp::Intersection),
        "difference" => Ok(CsgOp::Difference),
        _ => Err(errors::argument(format!(
            "unknown CSG operation '{op}' (expected 'union', 'intersection' or 'difference')"
        ))),
    }
}

fn csg_of(py: Python<'_>, op: CsgOp, a: &PyLevelSet, b: &PyLevelSet) -> PyResult<PyLevelSet> {
    let r = py.detach(|| {
        // Each level set carries its transform: the result is on A's lattice.
        whorl::ops::csg(op, a.level_set(), b.level_set())
    });
    let ls = r.map_err(|e| errors::argument(e.to_string()))?;
    Ok(PyLevelSet {
        held: Held::Plain(Box::new(ls)),
        name: format!("{}({}, {})", op.name(), a.name, b.name),
        has_color: a.has_color || b.has_color,
        has_part: a.has_part || b.has_part,
    })
}

/// CSG of two level sets on one lattice: `op` is `"union"`, `"intersection"` or
/// `"difference"` (A minus B). The result is a narrow band on A's lattice.
#[pyfunction]
pub fn csg(py: Python<'_>, op: &str, a: &PyLevelSet, b: &PyLevelSet) -> PyResult<PyLevelSet> {
    csg_of(py, csg_op(op)?, a, b)
}

/// Precise contact modelling between two level sets on one lattice: both deform where they
/// interpenetrate (only A when `rigid`), bulging by `alpha` × the deepest penetration (or
/// keeping their volumes with `preserve_volume`) within a band of `width` world units.
/// Returns a dict: `a` and `b` (the deformed level sets), `union`, and `report` (depths,
/// width, amplitudes and volumes).
#[pyfunction]
#[pyo3(signature = (a, b, *, width=None, alpha=0.5, rigid=false, preserve_volume=false, slope=1.0))]
#[allow(clippy::too_many_arguments)]
pub fn contact<'py>(
    py: Python<'py>,
    a: &PyLevelSet,
    b: &PyLevelSet,
    width: Option<f64>,
    alpha: f64,
    rigid: bool,
    preserve_volume: bool,
    slope: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let opts = ContactOptions {
        width,
        alpha,
        rigid,
        preserve_volume,
        slope,
    };
    let c = py
        .detach(|| whorl::ops::contact(a.level_set(), b.level_set(), &opts))
        .map_err(|e| errors::argument(e.to_string()))?;
    let d = PyDict::new(py);
    d.set_item("report", json_value(py, &c.report)?)?;
    d.set_item(
        "a",
        PyLevelSet::plain(c.a, format!("{} (after contact)", a.name)),
    )?;
    d.set_item(
        "b",
        PyLevelSet::plain(c.b, format!("{} (after contact)", b.name)),
    )?;
    d.set_item(
        "union",
        PyLevelSet::plain(c.union, format!("contact({}, {})", a.name, b.name)),
    )?;
    Ok(d)
}

/// The dense values of `grid` over the inclusive index box `lo..=hi`, x-major (index
/// `[i][j][k]`), each voxel `N` numbers.
fn dense<T: GridValue + Flat, const N: usize>(
    grid: &Grid<T>,
    lo: IVec3,
    hi: IVec3,
    flat: impl Fn(T) -> [<T as Flat>::Item; N] + Sync,
) -> Vec<<T as Flat>::Item> {
    let n = hi - lo + IVec3::ONE;
    let slab = n.y as usize * n.z as usize * N;
    let mut out = vec![<T as Flat>::Item::default(); slab * n.x as usize];
    out.par_chunks_mut(slab.max(1))
        .enumerate()
        .for_each(|(i, chunk)| {
            let mut acc = grid.accessor();
            let x = lo.x + i as i32;
            let mut at = 0;
            for y in lo.y..=hi.y {
                for z in lo.z..=hi.z {
                    let v = flat(acc.get(IVec3::new(x, y, z)));
                    chunk[at..at + N].copy_from_slice(&v);
                    at += N;
                }
            }
        });
    out
}

/// The scalar type of a grid value's components.
pub trait Flat {
    /// The component type.
    type Item: Copy + Default + Send + Sync + numpy::Element;
}
impl Flat for f32 {
    type Item = f32;
}
impl Flat for i32 {
    type Item = i32;
}
impl Flat for [f32; 3] {
    type Item = f32;
}

/// The per-leaf arrays of `grid` as a dict: `origins` (L, 3) int32, `values` (L, 8, 8, 8)
/// (× `N` components), `active` (L, 8, 8, 8) bool, indexed `[leaf][x][y][z]`.
pub fn leaves_dict<'py, T: GridValue + Flat, const N: usize>(
    py: Python<'py>,
    grid: &Grid<T>,
    flat: impl Fn(T) -> [<T as Flat>::Item; N] + Sync + Send,
) -> PyResult<Bound<'py, PyDict>> {
    let (origins, values, active) = py.detach(|| {
        let leaves: Vec<_> = grid.leaves().collect();
        let origins: Vec<i32> = leaves.iter().flat_map(|l| l.origin().to_array()).collect();
        let values: Vec<<T as Flat>::Item> = leaves
            .par_iter()
            .flat_map_iter(|l| l.values().iter().flat_map(|&v| flat(v)))
            .collect();
        let active: Vec<bool> = leaves
            .par_iter()
            .flat_map_iter(|l| (0..LEAF_SIZE).map(|o| l.is_active(o)))
            .collect();
        (origins, values, active)
    });
    let l = origins.len() / 3;
    let d = PyDict::new(py);
    d.set_item("origins", PyArray1::from_vec(py, origins).reshape([l, 3])?)?;
    if N == 1 {
        d.set_item(
            "values",
            PyArray1::from_vec(py, values).reshape([l, 8, 8, 8])?,
        )?;
    } else {
        d.set_item(
            "values",
            PyArray1::from_vec(py, values).reshape(vec![l, 8, 8, 8, N])?,
        )?;
    }
    d.set_item(
        "active",
        PyArray1::from_vec(py, active).reshape([l, 8, 8, 8])?,
    )?;
    Ok(d)
}

/// An inclusive index box from Python, or the active box of `grid`.
pub fn index_box<T: GridValue>(
    grid: &Grid<T>,
    bbox: Option<([i32; 3], [i32; 3])>,
) -> PyResult<(IVec3, IVec3)> {
    let (lo, hi) = match bbox {
        Some((lo, hi)) => (IVec3::from_array(lo), IVec3::from_array(hi)),
        None => grid
            .active_bbox()
            .ok_or_else(|| errors::argument("the grid has no active voxel: give a bbox"))?,
    };
    if lo.cmpgt(hi).any() {
        return Err(errors::argument(format!(
            "the box's minimum {lo} exceeds its maximum {hi}"
        )));
    }
    let n = (hi.as_i64vec3() - lo.as_i64vec3()) + glam::I64Vec3::ONE;
    let count = n.x as u64 * n.y as u64 * n.z as u64;
    if count > MAX_DENSE_VOXELS {
        return Err(errors::argument(format!(
            "the box {lo}..={hi} has {count} voxels, more than the limit of {MAX_DENSE_VOXELS} for a dense array (use leaves() for sparse work)"
        )));
    }
    Ok((lo, hi))
}

/// A dense array over an index box: `values` shaped (nx, ny, nz[, N]) and the world origin
/// of its voxel [0, 0, 0].
pub fn dense_array<'py, T: GridValue + Flat, const N: usize>(
    py: Python<'py>,
    grid: &Grid<T>,
    transform: Transform,
    bbox: Option<([i32; 3], [i32; 3])>,
    flat: impl Fn(T) -> [<T as Flat>::Item; N] + Sync + Send,
) -> PyResult<(Bound<'py, PyAny>, V3)> {
    let (lo, hi) = index_box(grid, bbox)?;
    let v = py.detach(|| dense(grid, lo, hi, flat));
    let n = hi - lo + IVec3::ONE;
    let mut shape = vec![n.x as usize, n.y as usize, n.z as usize];
    if N > 1 {
        shape.push(N);
    }
    let arr = PyArray1::from_vec(py, v).reshape(shape)?.into_any();
    let o = transform.origin + lo.as_dvec3() * transform.voxel_size;
    Ok((arr, v3(o)))
}

#[pymethods]
impl PyLevelSet {
    /// The voxel size h in world units.
    #[getter]
    fn voxel_size(&self) -> f64 {
        self.level_set().voxel_size()
    }

    /// The band's half width in voxels.
    #[getter]
    fn band(&self) -> f64 {
        self.level_set().band()
    }

    /// The background value (band × h): the distance stored outside the band.
    #[getter]
    fn background(&self) -> f32 {
        self.level_set().surface().background()
    }

    /// World position of the centre of voxel (0, 0, 0).
    #[getter]
    fn origin(&self) -> V3 {
        v3(self.transform().origin)
    }

    /// The name (of the model built, or of the grid read).
    #[getter]
    fn name(&self) -> &str {
        &self.name
    }

    /// Active voxels of the surface grid (the band).
    #[getter]
    fn active_voxels(&self) -> u64 {
        self.level_set().surface().active_voxel_count()
    }

    /// Leaves (8³ blocks) of the surface grid.
    #[getter]
    fn leaf_count(&self) -> usize {
        self.level_set().surface().leaf_count()
    }

    /// The inclusive index box of the active voxels, `((i, j, k), (i, j, k))`, or None.
    #[getter]
    fn index_bbox(&self) -> Option<(I3, I3)> {
        self.level_set()
            .surface()
            .active_bbox()
            .map(|(lo, hi)| (i3(lo), i3(hi)))
    }

    /// The world box of the active voxels' centres, `((x, y, z), (x, y, z))`, or None.
    #[getter]
    fn bbox(&self) -> Option<(V3, V3)> {
        let t = self.transform();
        self.level_set().surface().active_bbox().map(|(lo, hi)| {
            (
                v3(t.origin + lo.as_dvec3() * t.voxel_size),
                v3(t.origin + hi.as_dvec3() * t.voxel_size),
            )
        })
    }

    /// Whether the level set has colours (built, or read from a file with a `color` grid).
    #[getter]
    fn has_color(&self) -> bool {
        self.has_color
    }

    /// Whether the level set has part ids.
    #[getter]
    fn has_part(&self) -> bool {
        self.has_part
    }

    /// The build's statistics (counts, timings, memory decision) as a dict, or None for a
    /// level set that was not built here.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.build_stats().map(|s| stats_dict(py, s)).transpose()
    }

    /// The enclosed volume (world units³), from the inside fraction of each voxel.
    fn volume(&self, py: Python<'_>) -> f64 {
        let ls = self.level_set();
        py.detach(|| whorl::ops::volume(ls))
    }

    /// A dense array of `grid` (`"surface"` float32, `"color"` float32 × 3 or `"part"`
    /// int32) over the inclusive index box `bbox` (default: the active voxels' box), indexed
    /// `[i, j, k]`: returns `(values, origin)`, `origin` the world position of
    /// `values[0, 0, 0]`. Voxels outside the band hold the grid's background (for the
    /// surface: +background outside, −background inside).
    #[pyo3(signature = (grid="surface", bbox=None))]
    fn to_numpy<'py>(
        &self,
        py: Python<'py>,
        grid: &str,
        bbox: Option<([i32; 3], [i32; 3])>,
    ) -> PyResult<(Bound<'py, PyAny>, V3)> {
        let ls = self.level_set();
        let t = self.transform();
        match grid {
            "surface" => dense_array(py, ls.surface(), t, bbox, |v| [v]),
            "color" => {
                let bbox = bbox.or_else(|| self.active_index_box());
                dense_array(py, ls.color(), t, bbox, |v| v)
            }
            "part" => {
                let bbox = bbox.or_else(|| self.active_index_box());
                dense_array(py, ls.part(), t, bbox, |v| [v])
            }
            other => Err(grid_name(other)),
        }
    }

    /// The leaves of `grid` (`"surface"`, `"color"` or `"part"`) for sparse work: a dict
    /// of `origins` (L, 3) int32 index origins, `values` (L, 8, 8, 8[, 3]) and `active`
    /// (L, 8, 8, 8) bool, each leaf indexed `[x, y, z]` from its origin, in file order.
    #[pyo3(signature = (grid="surface"))]
    fn leaves<'py>(&self, py: Python<'py>, grid: &str) -> PyResult<Bound<'py, PyDict>> {
        let ls = self.level_set();
        match grid {
            "surface" => leaves_dict(py, ls.surface(), |v| [v]),
            "color" => leaves_dict(py, ls.color(), |v| v),
            "part" => leaves_dict(py, ls.part(), |v| [v]),
            other => Err(grid_name(other)),
        }
    }

    /// Writes the `.vdb` file `path` (atomically): `surface`, `color`, `part` (those the
    /// level set has; with
    /// `fog`, a `density` fog volume; for a built contact pair also `surface_a` and
    /// `surface_b`), values as 16-bit halves with `half`, value blocks compressed by
    /// `compression` (`blosc`, `zip`, `active-mask` or `none`). A built level set gives the
    /// same bytes as `whorl build -o` with the same options.
    #[pyo3(signature = (path, *, fog=false, half=false, compression="blosc"))]
    fn write_vdb(
        &self,
        py: Python<'_>,
        path: PathBuf,
        fog: bool,
        half: bool,
        compression: &str,
    ) -> PyResult<()> {
        let out = vdb_options(fog, half, compression)?;
        match &self.held {
            Held::Built(b) => py
                .detach(|| b.write_vdb(&path, &out))
                .map_err(|e| errors::pipeline(&e)),
            Held::Plain(ls) => {
                let t = self.transform();
                let (has_color, has_part) = (self.has_color, self.has_part);
                py.detach(|| {
                    whorl::pipeline::ensure_parent(&path)
                        .map_err(|e| errors::chain(&e))
                        .map_err(Err)?;
                    let density = fog.then(|| whorl::ops::sdf_to_fog(ls.surface()));
                    let mut grids = vec![(
                        "surface",
                        GridClass::LevelSet,
                        GridDataRef::Float(ls.surface()),
                    )];
                    if has_color {
                        grids.push(("color", GridClass::Unknown, GridDataRef::Vec3(ls.color())));
                    }
                    if has_part {
                        grids.push(("part", GridClass::Unknown, GridDataRef::Int(ls.part())));
                    }
                    if let Some(d) = &density {
                        grids.push((FOG_NAME, GridClass::FogVolume, GridDataRef::Float(d)));
                    }
                    write_grids(&path, t, &grids, &out.write).map_err(Ok)
                })
                .map_err(|e| match e {
                    Ok(v) => errors::vdb_write(&v, &path),
                    Err(m) => errors::build(m),
                })
            }
        }
    }

    /// The iso-surface as a triangle mesh (marching cubes; `adaptivity` in [0, 1]
    /// simplifies flat regions), with normals and, where the level set has them, colours
    /// and part ids.
    #[pyo3(signature = (adaptivity=0.0))]
    fn mesh(&self, py: Python<'_>, adaptivity: f32) -> PyResult<crate::mesh::PyMesh> {
        if !(0.0..=1.0).contains(&adaptivity) {
            return Err(errors::argument(format!(
                "adaptivity must be within [0, 1], got {adaptivity}"
            )));
        }
        let ls = self.level_set();
        let opts = whorl::mesh::MeshOptions {
            adaptivity,
            ..Default::default()
        };
        let attrs = whorl::mesh::MeshAttributes {
            color: self.has_color,
            part: self.has_part,
        };
        // In world coordinates: placed by the level set's transform.
        let m = py.detach(|| whorl::mesh::extract_level_set_with(ls, &opts, attrs));
        Ok(crate::mesh::PyMesh::new(m))
    }

    /// A picture of the surface: an (height, width, 3) uint8 sRGB array, from a camera
    /// orbiting at `azimuth` about y and `elevation` (degrees), with a vertical field of view
    /// `fov`, `samples`² rays on edge pixels, `ao_samples` occlusion rays and shadows.
    #[pyo3(signature = (size=(800, 600), *, azimuth=30.0, elevation=20.0, fov=30.0, samples=2, ao_samples=8, shadows=true))]
    #[allow(clippy::too_many_arguments)]
    fn render<'py>(
        &self,
        py: Python<'py>,
        size: (u32, u32),
        azimuth: f64,
        elevation: f64,
        fov: f64,
        samples: u32,
        ao_samples: u32,
        shadows: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let opts =
            crate::render::options(size, azimuth, elevation, fov, samples, ao_samples, shadows)?;
        let grids = self.render_grids();
        let img = py
            .detach(|| whorl::render::render_grids(&grids, &opts))
            .map_err(|e| errors::argument(e.to_string()))?;
        let rgb = img.to_srgb8();
        Ok(PyArray1::from_vec(py, rgb)
            .reshape([img.height as usize, img.width as usize, 3])?
            .into_any())
    }

    /// CSG union (`a | b`).
    fn __or__(&self, py: Python<'_>, other: &PyLevelSet) -> PyResult<PyLevelSet> {
        csg_of(py, CsgOp::Union, self, other)
    }

    /// CSG intersection (`a & b`).
    fn __and__(&self, py: Python<'_>, other: &PyLevelSet) -> PyResult<PyLevelSet> {
        csg_of(py, CsgOp::Intersection, self, other)
    }

    /// CSG difference (`a - b`).
    fn __sub__(&self, py: Python<'_>, other: &PyLevelSet) -> PyResult<PyLevelSet> {
        csg_of(py, CsgOp::Difference, self, other)
    }

    /// A small preview picture (PNG bytes) for Jupyter.
    fn _repr_png_<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let grids = self.render_grids();
        let png = py
            .detach(|| crate::render::preview_png(&grids))
            .map_err(errors::build)?;
        Ok(PyBytes::new(py, &png))
    }

    fn __repr__(&self) -> String {
        format!(
            "whorl.LevelSet('{}', voxel_size={}, band={}, active_voxels={})",
            self.name,
            self.level_set().voxel_size(),
            self.level_set().band(),
            self.level_set().surface().active_voxel_count()
        )
    }
}

fn grid_name(other: &str) -> PyErr {
    errors::argument(format!(
        "unknown grid '{other}' (expected 'surface', 'color' or 'part')"
    ))
}
