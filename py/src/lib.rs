//! `whorl._whorl`, the extension module of the `whorl` Python package: Whorl's library API
//! (models, builds, level sets, thickness, meshes, pictures) for Python and numpy. The
//! package's `__init__.py` re-exports it; `_whorl.pyi` holds the typed signatures.
//!
//! Every call that can take long releases the GIL; errors become the exceptions of
//! `whorl/_errors.py` ([`errors`]). Arrays are made from Vecs and slices: no ndarray type
//! crosses the API.

mod errors;
mod level_set;
mod measure;
mod mesh;
mod model;
mod nodes;
mod render;
mod tiles;

use pyo3::prelude::*;

#[pymodule]
fn _whorl(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("WHORL_VERSION", whorl::io::vdb::CREATOR)?;
    m.add_class::<nodes::PyNode>()?;
    m.add_class::<nodes::PyTexture>()?;
    m.add_class::<nodes::PySupport>()?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<level_set::PyLevelSet>()?;
    m.add_class::<mesh::PyMesh>()?;
    m.add_class::<measure::PyThickness>()?;
    m.add_class::<tiles::PyTilePlan>()?;
    m.add_function(wrap_pyfunction!(nodes::point, m)?)?;
    m.add_function(wrap_pyfunction!(nodes::segment, m)?)?;
    m.add_function(wrap_pyfunction!(nodes::tapered_segment, m)?)?;
    m.add_function(wrap_pyfunction!(nodes::cone, m)?)?;
    m.add_function(wrap_pyfunction!(nodes::circle, m)?)?;
    m.add_function(wrap_pyfunction!(nodes::disc, m)?)?;
    m.add_function(wrap_pyfunction!(nodes::blend, m)?)?;
    m.add_function(wrap_pyfunction!(nodes::union, m)?)?;
    m.add_function(wrap_pyfunction!(nodes::intersection, m)?)?;
    m.add_function(wrap_pyfunction!(nodes::difference, m)?)?;
    m.add_function(wrap_pyfunction!(nodes::super_blend, m)?)?;
    m.add_function(wrap_pyfunction!(nodes::controlled, m)?)?;
    m.add_function(wrap_pyfunction!(model::builtin_models, m)?)?;
    m.add_function(wrap_pyfunction!(level_set::build, m)?)?;
    m.add_function(wrap_pyfunction!(level_set::build_vdb, m)?)?;
    m.add_function(wrap_pyfunction!(level_set::read_vdb, m)?)?;
    m.add_function(wrap_pyfunction!(level_set::csg, m)?)?;
    m.add_function(wrap_pyfunction!(level_set::contact, m)?)?;
    m.add_function(wrap_pyfunction!(measure::thickness, m)?)?;
    Ok(())
}
