//! Distributed builds in-process: `whorl.TilePlan` (the library's tile plan: the tiles of a
//! build in file order and the hash of everything that fixes its bytes), building a range of
//! its tiles into a part file, and assembling the parts into the `.vdb` file — the calls
//! behind `whorl plan`, `whorl build --plan … --tiles A..B` and `whorl assemble`, with the
//! GIL released. A plan pickles as its JSON, so it travels to Dask workers as a task
//! argument.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use whorl::pipeline::{
    PLAN_FORMAT, PlanModel, PlanOptions, TilePlan, TilesError, assemble, build_part, hash_bytes,
    part_paths,
};

use crate::errors;
use crate::level_set::json_value;

/// The error of a distributed build step as a Python exception.
fn tiles_error(e: &TilesError) -> PyErr {
    let message = errors::chain(e);
    match e {
        TilesError::Build(b) => errors::pipeline(b),
        TilesError::Read { path, source } | TilesError::Io { path, source } => {
            errors::io(message, source, path)
        }
        TilesError::Write { path, source } => errors::vdb_write(source, path),
        TilesError::Range { .. } => errors::argument(message),
        _ => errors::build(message),
    }
}

/// The plan of a distributed build (see `whorl plan`): make one with `TilePlan.make`, read
/// one with `TilePlan.load` or `TilePlan.from_json`.
#[pyclass(frozen, name = "TilePlan", module = "whorl")]
pub struct PyTilePlan {
    plan: TilePlan,
}

#[pymethods]
impl PyTilePlan {
    /// Plans the tiled build of `model` (a built-in name or a `.ron` scene path, which every
    /// step reads again: on a cluster, a path on the shared filesystem) with its `seed` and
    /// `params` (a dict, as for `Model.builtin`; `params_file` a RON file of parameters applied
    /// before them, as `--params` on the command line): the tiles of `tile_blocks` 128³ blocks (or
    /// as many as fit `max_memory` bytes), in file order.
    #[staticmethod]
    #[pyo3(signature = (model, res=None, *, voxel_size=None, band=3.0, seed=1, params=None, params_file=None, fog=false, half=false, compression="blosc", tile_blocks=None, max_memory=None))]
    #[allow(clippy::too_many_arguments)]
    fn make(
        py: Python<'_>,
        model: PathBuf,
        res: Option<u32>,
        voxel_size: Option<f64>,
        band: f64,
        seed: u64,
        params: Option<&Bound<'_, PyDict>>,
        params_file: Option<PathBuf>,
        fog: bool,
        half: bool,
        compression: &str,
        tile_blocks: Option<usize>,
        max_memory: Option<f64>,
    ) -> PyResult<PyTilePlan> {
        let res = match (res, voxel_size) {
            (None, None) => Some(256),
            (r, _) => r,
        };
        if tile_blocks == Some(0) {
            return Err(errors::argument("tile_blocks must be >= 1"));
        }
        let max_memory = match max_memory {
            None => None,
            Some(m) if m.is_finite() && m >= 1.0 => Some(m as u64),
            Some(m) => {
                return Err(errors::argument(format!(
                    "max_memory is a number of bytes >= 1, got {m}"
                )));
            }
        };
        let pm = PlanModel {
            model: model.display().to_string(),
            seed,
            params: crate::model::assignments(params)?,
            params_file,
        };
        let opts = PlanOptions {
            res,
            voxel_size,
            band,
            fog,
            half,
            compression: compression.parse().map_err(
                |e: whorl::io::vdb::UnknownCompression| errors::argument(e.to_string()),
            )?,
            tile_blocks,
            max_memory,
            ..PlanOptions::default()
        };
        let plan = py
            .detach(|| whorl::pipeline::plan(&pm, &opts))
            .map_err(|e| tiles_error(&e))?;
        Ok(PyTilePlan { plan })
    }

    /// Reads a plan file.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<PyTilePlan> {
        let plan = py
            .detach(|| TilePlan::load(&path))
            .map_err(|e| tiles_error(&e))?;
        Ok(PyTilePlan { plan })
    }

    /// A plan from its JSON text (as `to_json` gives and plan files hold).
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<PyTilePlan> {
        let plan: TilePlan = serde_json::from_str(text)
            .map_err(|e| errors::argument(format!("not a tile plan: {e}")))?;
        if plan.format != PLAN_FORMAT {
            return Err(errors::argument(format!(
                "plan format {}, this Whorl reads format {PLAN_FORMAT}",
                plan.format
            )));
        }
        if hash_bytes(&plan.hash).is_none() || plan.tiles.is_empty() {
            return Err(errors::argument("not a tile plan: no hash or no tiles"));
        }
        Ok(PyTilePlan { plan })
    }

    /// The plan as JSON text.
    fn to_json(&self) -> String {
        serde_json::to_string(&self.plan).expect("a plan encodes as JSON")
    }

    /// Writes the plan file (atomically).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| self.plan.save(&path))
            .map_err(|e| tiles_error(&e))
    }

    /// The hash of everything that fixes the output bytes (32 hex digits).
    #[getter]
    fn hash(&self) -> &str {
        &self.plan.hash
    }

    /// The model's name.
    #[getter]
    fn name(&self) -> &str {
        &self.plan.name
    }

    /// The number of tiles.
    #[getter]
    fn tile_count(&self) -> usize {
        self.plan.tiles.len()
    }

    /// 128³ blocks per tile.
    #[getter]
    fn tile_blocks(&self) -> usize {
        self.plan.tile_blocks
    }

    /// The voxel size.
    #[getter]
    fn voxel_size(&self) -> f64 {
        self.plan.voxel_size
    }

    /// The estimated peak memory of building each tile (bytes), in tile order.
    #[getter]
    fn estimated_peak_bytes(&self) -> Vec<u64> {
        self.plan
            .tiles
            .iter()
            .map(|t| t.estimated_peak_bytes)
            .collect()
    }

    /// The whole plan as a dict (the plan file's fields).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_value(py, &self.plan)
    }

    /// Builds the tiles `start..end` (end exclusive) into one part file in `folder`
    /// (written atomically, named `part-AAAAAA-BBBBBB.wpart`), on `threads` worker threads.
    /// Refuses when this Whorl and model do not give the plan's hash. Returns a dict of
    /// `path`, `tiles`, `bytes`, `active_voxels`, `plan_seconds` and `seconds`.
    #[pyo3(signature = (start, end, folder, *, threads=None))]
    fn build_part<'py>(
        &self,
        py: Python<'py>,
        start: usize,
        end: usize,
        folder: PathBuf,
        threads: Option<usize>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let plan = &self.plan;
        let part = py
            .detach(|| {
                crate::level_set::in_pool(threads, || {
                    build_part(plan, start..end, &folder, &mut |_, _| {})
                })
            })?
            .map_err(|e| tiles_error(&e))?;
        let d = PyDict::new(py);
        d.set_item("path", part.path.display().to_string())?;
        d.set_item("tiles", (part.tiles.start, part.tiles.end))?;
        d.set_item("bytes", part.bytes)?;
        d.set_item("active_voxels", part.active_voxels)?;
        d.set_item("plan_seconds", part.plan_seconds)?;
        d.set_item("seconds", part.seconds.to_vec())?;
        d.set_item("max_tile_leaves", part.max_tile_leaves)?;
        Ok(d)
    }

    /// Checks the part files `parts` (files, or folders whose `part-*.wpart` files are
    /// taken) against the plan — hashes, checksums, every tile in exactly one part — and
    /// writes the `.vdb` file `out` atomically: byte for byte the untiled build. Returns a
    /// dict of counts and timings.
    fn assemble<'py>(
        &self,
        py: Python<'py>,
        parts: Vec<PathBuf>,
        out: PathBuf,
    ) -> PyResult<Bound<'py, PyDict>> {
        let plan = &self.plan;
        let s = py
            .detach(|| {
                let files = part_paths(&parts)?;
                assemble(plan, &files, &out)
            })
            .map_err(|e| tiles_error(&e))?;
        let d = PyDict::new(py);
        d.set_item("name", s.name)?;
        d.set_item("voxel_size", s.voxel_size)?;
        d.set_item("active_voxels", s.active_voxels)?;
        d.set_item("leaf_count", s.leaf_count)?;
        d.set_item("tiles", s.tiles)?;
        d.set_item("parts", s.parts)?;
        d.set_item("part_bytes", s.part_bytes)?;
        d.set_item("field_evaluations", s.counters.field_evaluations)?;
        d.set_item("plan_seconds", s.plan_seconds)?;
        d.set_item("check_seconds", s.check_seconds)?;
        d.set_item("write_seconds", s.write_seconds)?;
        d.set_item("tile_seconds", s.tile_seconds.to_vec())?;
        Ok(d)
    }

    /// Pickles as the plan's JSON (for Dask and multiprocessing).
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let from_json = py.get_type::<PyTilePlan>().getattr("from_json")?;
        let args = PyTuple::new(py, [slf.get().to_json()])?;
        Ok((from_json, args))
    }

    fn __repr__(&self) -> String {
        format!(
            "whorl.TilePlan('{}', {} tiles of {} blocks, hash {})",
            self.plan.name,
            self.plan.tiles.len(),
            self.plan.tile_blocks,
            self.plan.hash
        )
    }
}
