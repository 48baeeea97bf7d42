//! Wall thickness from Python: `whorl.thickness(ls)` and the `Thickness` it returns (the
//! report of `whorl thickness --report` as a dict, and the per-voxel map as arrays).

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use whorl::grid::Transform;
use whorl::level_set::thickness::{ReportOptions, Thickness, ThicknessOptions};

use crate::errors;
use crate::level_set::{PyLevelSet, V3, dense_array, in_pool, leaves_dict};

/// A wall-thickness measurement: the local thickness (diameter of the largest inside ball
/// containing the point) of every interior voxel and surface point, world units.
#[pyclass(frozen, name = "Thickness", module = "whorl")]
pub struct PyThickness {
    th: Thickness,
    transform: Transform,
    report: String,
}

/// Measures the local wall thickness of `ls`. With `max_thickness` (world units) the inward
/// march stops at half of it and thicker places are saturated (reported as at least that,
/// never as values). `min_thickness` adds the thin regions (surface below it) to the report;
/// `bins` is about how many histogram bins the report has.
#[pyfunction]
#[pyo3(signature = (ls, max_thickness=None, *, min_thickness=None, bins=40, threads=None))]
pub fn thickness(
    py: Python<'_>,
    ls: &PyLevelSet,
    max_thickness: Option<f64>,
    min_thickness: Option<f64>,
    bins: usize,
    threads: Option<usize>,
) -> PyResult<PyThickness> {
    if !(1..=100_000).contains(&bins) {
        return Err(errors::argument(format!(
            "bins must be within [1, 100000], got {bins}"
        )));
    }
    if let Some(m) = min_thickness
        && !(m.is_finite() && m > 0.0)
    {
        return Err(errors::argument(format!(
            "min_thickness must be > 0, got {m}"
        )));
    }
    let opts = ThicknessOptions {
        max_thickness,
        ..ThicknessOptions::default()
    };
    let t = ls.transform();
    let rep_opts = ReportOptions {
        min_thickness,
        bins,
    };
    let level_set = ls.level_set();
    let (th, report) = py
        .detach(|| {
            in_pool(threads, || {
                let th = whorl::thickness(level_set, &opts)?;
                let rep = whorl::level_set::thickness::report(&th, &rep_opts);
                Ok::<_, whorl::level_set::thickness::ThicknessError>((th, rep))
            })
        })?
        .map_err(|e| errors::argument(errors::chain(&e)))?;
    let report = serde_json::to_string(&report)
        .map_err(|e| errors::build(format!("cannot encode the report: {e}")))?;
    Ok(PyThickness {
        th,
        transform: t,
        report,
    })
}

#[pymethods]
impl PyThickness {
    /// The statistics of `whorl thickness --report` as a dict: min, mean, std, max,
    /// percentiles, histogram, saturation, surface summary, thin regions and counts.
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let r = py
            .import("json")?
            .call_method1("loads", (self.report.as_str(),))?;
        r.set_item("origin", self.transform.origin.to_array().to_vec())?;
        Ok(r)
    }

    /// The voxel size of the measured level set.
    #[getter]
    fn voxel_size(&self) -> f64 {
        self.th.voxel_size
    }

    /// The saturation bound (`max_thickness`), or None when nothing saturates.
    #[getter]
    fn saturation(&self) -> Option<f32> {
        self.th.saturation
    }

    /// The measured interior voxels: `(ijk, values)`, ijk (N, 3) int32 indices and values
    /// (N,) float32 thicknesses, in file order. Saturated voxels are not among them.
    fn voxels<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let g = &self.th.grid;
        let (ijk, vals) = py.detach(|| {
            let mut ijk = Vec::new();
            let mut vals = Vec::new();
            for (c, v) in g.active_voxels() {
                ijk.extend(c.to_array());
                vals.push(v);
            }
            (ijk, vals)
        });
        let n = vals.len();
        Ok((
            PyArray1::from_vec(py, ijk).reshape([n, 3])?.into_any(),
            PyArray1::from_vec(py, vals).into_any(),
        ))
    }

    /// The measured thickness values of the interior voxels, (N,) float32 (as `voxels()[1]`).
    #[getter]
    fn values<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        let g = &self.th.grid;
        let v: Vec<f32> = py.detach(|| g.active_voxels().map(|(_, v)| v).collect());
        PyArray1::from_vec(py, v)
    }

    /// The surface points (interior voxels with an exterior axis neighbour): a dict of
    /// `ijk` (S, 3) int32, `position` (S, 3) float64 world, `thickness` (S,) float32 (the
    /// lower bound where saturated), `saturated` (S,) bool and `area` (S,) float32, the
    /// surface area each stands for.
    #[getter]
    fn surface<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &self.th.surface;
        let t = self.transform;
        let n = s.len();
        let ijk: Vec<i32> = s.iter().flat_map(|p| p.ijk).collect();
        let pos: Vec<f64> = s
            .iter()
            .flat_map(|p| {
                (t.origin + glam::IVec3::from_array(p.ijk).as_dvec3() * t.voxel_size).to_array()
            })
            .collect();
        let d = PyDict::new(py);
        d.set_item("ijk", PyArray1::from_vec(py, ijk).reshape([n, 3])?)?;
        d.set_item("position", PyArray1::from_vec(py, pos).reshape([n, 3])?)?;
        d.set_item(
            "thickness",
            PyArray1::from_vec(py, s.iter().map(|p| p.thickness).collect()),
        )?;
        d.set_item(
            "saturated",
            PyArray1::from_vec(py, s.iter().map(|p| p.saturated).collect()),
        )?;
        d.set_item(
            "area",
            PyArray1::from_vec(py, s.iter().map(|p| p.area).collect()),
        )?;
        Ok(d)
    }

    /// The thickness grid's leaves (as `LevelSet.leaves`): active voxels are measured,
    /// inactive interior ones saturated (holding the bound), exterior ones 0.
    fn leaves<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        leaves_dict(py, &self.th.grid, |v| [v])
    }

    /// A dense float32 array of the thickness over the inclusive index box `bbox` (default:
    /// the measured voxels' box): `(values, origin)`; 0 outside the solid.
    #[pyo3(signature = (bbox=None))]
    fn to_numpy<'py>(
        &self,
        py: Python<'py>,
        bbox: Option<([i32; 3], [i32; 3])>,
    ) -> PyResult<(Bound<'py, PyAny>, V3)> {
        dense_array(py, &self.th.grid, self.transform, bbox, |v| [v])
    }

    /// The report as a dict (as `report`), for `dict(th)`-like use.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.report(py)
    }

    fn __repr__(&self) -> String {
        format!(
            "whorl.Thickness({} measured voxels, {} surface points)",
            self.th.stats.measured_voxels,
            self.th.surface.len()
        )
    }
}
