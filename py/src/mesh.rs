//! `whorl.Mesh`: a triangle mesh with its arrays, and writing it.

use std::path::PathBuf;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;

use whorl::mesh::MeshError;

use crate::errors;

/// A closed, consistently oriented triangle mesh (from `LevelSet.mesh`).
#[pyclass(frozen, name = "Mesh", module = "whorl")]
pub struct PyMesh {
    mesh: whorl::mesh::Mesh,
}

impl PyMesh {
    /// Wraps a mesh.
    pub fn new(mesh: whorl::mesh::Mesh) -> PyMesh {
        PyMesh { mesh }
    }
}

fn rows<'py, T: numpy::Element + Copy>(
    py: Python<'py>,
    v: &[[T; 3]],
) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<T> = v.iter().flatten().copied().collect();
    Ok(PyArray1::from_vec(py, flat)
        .reshape([v.len(), 3])?
        .into_any())
}

#[pymethods]
impl PyMesh {
    /// Vertex positions, (V, 3) float32, world units.
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        rows(py, &self.mesh.positions)
    }

    /// Triangles as vertex indices, (F, 3) uint32, counter-clockwise seen from outside.
    #[getter]
    fn faces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        rows(py, &self.mesh.triangles)
    }

    /// Unit vertex normals pointing out of the solid, (V, 3) float32.
    #[getter]
    fn normals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        rows(py, &self.mesh.normals)
    }

    /// Linear RGB vertex colours, (V, 3) float32 ((0, 3) when the level set has none).
    #[getter]
    fn colors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        rows(py, &self.mesh.colors)
    }

    /// Part id per vertex, (V,) int32 (empty when the level set has none).
    #[getter]
    fn parts<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i32>> {
        PyArray1::from_slice(py, &self.mesh.parts)
    }

    /// Writes the mesh to `path` as `.ply` (binary), `.obj` or `.glb` by its extension,
    /// atomically.
    fn write(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let m = &self.mesh;
        whorl::pipeline::ensure_parent(&path).map_err(|e| errors::pipeline(&e))?;
        py.detach(|| whorl::mesh::write(m, &path))
            .map_err(|e| match &e {
                MeshError::Io { path, source } => errors::io(errors::chain(&e), source, path),
                _ => errors::argument(errors::chain(&e)),
            })
    }

    fn __len__(&self) -> usize {
        self.mesh.triangle_count()
    }

    fn __repr__(&self) -> String {
        format!(
            "whorl.Mesh({} vertices, {} triangles)",
            self.mesh.vertex_count(),
            self.mesh.triangle_count()
        )
    }
}
