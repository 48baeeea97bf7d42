//! `whorl.Model`: what to build (a built-in model with its seed and parameters, a scene file,
//! or a tree of nodes), resolved and compiled once, with its field, bounds and preview.

use std::path::{Path, PathBuf};

use glam::Vec3A;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use rayon::prelude::*;

use whorl::blobtree::Scene;
use whorl::blobtree::{Batch, Evaluator, Model, Node, Want};
use whorl::pipeline::{ModelParams, ModelSpec, Resolved};

use crate::errors;
use crate::level_set::{V3, v3};
use crate::nodes::PyNode;

/// A model: what `whorl.build` builds. Make one with `Model(node)`, `Model.builtin(name)`
/// or `Model.load(path)`.
#[pyclass(frozen, name = "Model", module = "whorl")]
pub struct PyModel {
    pub spec: ModelSpec,
    name: String,
    /// The tree (for a contact pair: the union of its two trees before contact).
    tree: Node,
    pair: bool,
    compiled: Model,
}

impl PyModel {
    /// Resolves and compiles `spec` (with the GIL released).
    pub fn new(py: Python<'_>, spec: ModelSpec) -> PyResult<PyModel> {
        let r = py.detach(|| -> Result<_, whorl::pipeline::Error> {
            let (name, resolved) = spec.resolve()?;
            let (tree, pair) = match resolved {
                Resolved::Tree(t) => (t, false),
                Resolved::Pair(p) => (Node::union(vec![p.a, p.b]), true),
            };
            let compiled =
                Model::compile(&tree).map_err(|source| whorl::pipeline::Error::Compile {
                    what: format!("the model {name}"),
                    source,
                })?;
            Ok((name, tree, pair, compiled))
        });
        let (name, tree, pair, compiled) = r.map_err(|e| errors::pipeline(&e))?;
        Ok(PyModel {
            spec,
            name,
            tree,
            pair,
            compiled,
        })
    }
}

/// A Python value as RON text: bool, int and float as numbers, tuples as `( … )`, lists as
/// `[ … ]`, and a string as RON text itself (e.g. `"(1.0, 2.0)"`).
fn ron_text(v: &Bound<'_, PyAny>) -> PyResult<String> {
    if v.is_instance_of::<PyBool>() {
        return Ok(if v.extract::<bool>()? {
            "true"
        } else {
            "false"
        }
        .into());
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(v.extract::<i128>()?.to_string());
    }
    if v.is_instance_of::<PyFloat>() {
        let x: f64 = v.extract()?;
        if !x.is_finite() {
            return Err(errors::argument(format!(
                "a parameter value must be finite, got {x}"
            )));
        }
        return Ok(format!("{x:?}"));
    }
    if v.is_instance_of::<PyString>() {
        return v.extract::<String>();
    }
    let (open, close) = if v.is_instance_of::<PyTuple>() {
        ("(", ")")
    } else if v.is_instance_of::<PyList>() {
        ("[", "]")
    } else {
        return Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "a parameter value is a bool, number, string (RON text), tuple or list, not {}",
            v.get_type().name()?
        )));
    };
    let parts: Vec<String> = v
        .try_iter()?
        .map(|x| ron_text(&x?))
        .collect::<PyResult<_>>()?;
    Ok(format!("{open}{}{close}", parts.join(", ")))
}

/// The `KEY=VALUE` assignments of a parameter dict, in its order.
pub fn assignments(params: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<String>> {
    let Some(d) = params else {
        return Ok(Vec::new());
    };
    d.iter()
        .map(|(k, v)| {
            let key: String = k.extract().map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err("parameter names are strings")
            })?;
            Ok(format!("{key}={}", ron_text(&v)?))
        })
        .collect()
}

/// Points from any (N, 3) array-like, as f32 vectors.
fn points(py: Python<'_>, pts: &Bound<'_, PyAny>) -> PyResult<Vec<Vec3A>> {
    let np = py.import("numpy")?;
    let arr = np.call_method1("ascontiguousarray", (pts, "float64"))?;
    let arr: PyReadonlyArray2<'_, f64> = arr.extract().map_err(|_| {
        errors::argument("the points must be an (N, 3) array of numbers (got another shape)")
    })?;
    let shape = arr.shape();
    if shape[1] != 3 {
        return Err(errors::argument(format!(
            "the points must be an (N, 3) array, got shape ({}, {})",
            shape[0], shape[1]
        )));
    }
    let s = arr
        .as_slice()
        .map_err(|e| errors::argument(format!("the points: {e}")))?;
    Ok(s.chunks_exact(3)
        .map(|p| Vec3A::new(p[0] as f32, p[1] as f32, p[2] as f32))
        .collect())
}

/// Points per batch of the parallel evaluation.
const BATCH: usize = 1024;

/// Evaluates `want` at `pts` in parallel batches (deterministic: each point's value does not
/// depend on the batching).
fn evaluate(model: &Model, pts: &[Vec3A], want: Want) -> Batch {
    let parts: Vec<Batch> = pts
        .par_chunks(BATCH)
        .map_init(Evaluator::new, |ev, chunk| {
            let mut out = Batch::default();
            ev.eval_batch(model, model.program(), chunk, want, &mut out);
            out
        })
        .collect();
    let mut all = Batch::default();
    for p in parts {
        all.field.extend(p.field);
        all.gradient.extend(p.gradient);
        all.color.extend(p.color);
        all.part.extend(p.part);
    }
    all
}

fn flat3(v: &[Vec3A]) -> Vec<f32> {
    v.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

#[pymethods]
impl PyModel {
    /// A model of the tree `node`, named `name` in reports.
    #[new]
    #[pyo3(signature = (node, name="model"))]
    fn py_new(py: Python<'_>, node: &PyNode, name: &str) -> PyResult<PyModel> {
        PyModel::new(py, ModelSpec::node(name, node.node.clone()))
    }

    /// The built-in model `name` (see `whorl.builtin_models()`), with its `seed` and, for the
    /// models that take them (`murex`), `params`: a dict of parameter names to values (a
    /// string value is RON text).
    #[staticmethod]
    #[pyo3(signature = (name, seed=1, params=None))]
    fn builtin(
        py: Python<'_>,
        name: &str,
        seed: u64,
        params: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<PyModel> {
        let spec = ModelSpec::Builtin {
            name: name.to_string(),
            seed,
            params: ModelParams {
                file: None,
                assignments: assignments(params)?,
            },
        };
        PyModel::new(py, spec)
    }

    /// The scene file `path` (`.ron`).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<PyModel> {
        PyModel::new(py, ModelSpec::Scene(path))
    }

    /// Writes the model's tree as a `.ron` scene file (atomically). For a contact pair the
    /// file holds the two trees' union before contact, as `whorl scene` writes it.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let text = Scene {
            name: self.name.clone(),
            root: self.tree.clone(),
        }
        .to_ron();
        write_text(py, &path, &text)
    }

    /// The model's name (for reports).
    #[getter]
    fn name(&self) -> &str {
        &self.name
    }

    /// The seed of the model's random choices.
    #[getter]
    fn seed(&self) -> u64 {
        self.spec.seed()
    }

    /// Whether the model is a contact pair (two objects fitted by contact when built).
    #[getter]
    fn is_pair(&self) -> bool {
        self.pair
    }

    /// The model's tree.
    #[getter]
    fn node(&self) -> PyNode {
        PyNode {
            node: self.tree.clone(),
        }
    }

    /// Primitives of the compiled model.
    #[getter]
    fn primitive_count(&self) -> usize {
        self.compiled.primitive_count()
    }

    /// The box holding the surface (the set where the field reaches the iso-value 0.5), as
    /// `((xmin, ymin, zmin), (xmax, ymax, zmax))`, exceeding it by at most `tolerance` per
    /// side (default: 1/4096 of the surface's size).
    #[pyo3(signature = (tolerance=None))]
    fn bounds(&self, py: Python<'_>, tolerance: Option<f64>) -> PyResult<(V3, V3)> {
        if let Some(t) = tolerance
            && !(t.is_finite() && t > 0.0)
        {
            return Err(errors::argument(format!(
                "the tolerance must be > 0, got {t}"
            )));
        }
        let m = &self.compiled;
        let b = py
            .detach(|| {
                let tol = match tolerance {
                    Some(t) => t as f32,
                    None => {
                        let s = m.support();
                        let coarse =
                            whorl::sample::model_box(m, (s.max - s.min).max_element() / 256.0)?;
                        (coarse.max - coarse.min).max_element() / 4096.0
                    }
                };
                whorl::sample::model_box(m, tol)
            })
            .map_err(|e| errors::build(format!("{}: {}", self.name, errors::chain(&e))))?;
        Ok((v3(b.min.as_dvec3()), v3(b.max.as_dvec3())))
    }

    /// The field at each point of an (N, 3) array (inside where > 0.5): N float32 values.
    fn field<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let pts = self::points(py, points)?;
        let m = &self.compiled;
        let out = py.detach(|| evaluate(m, &pts, Want::FIELD));
        Ok(PyArray1::from_vec(py, out.field))
    }

    /// Field, gradient, colour and part id at each point of an (N, 3) array: a dict of
    /// `field` (N,), `gradient` (N, 3), `color` (N, 3) float32 and `part` (N,) int32.
    fn sample<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let pts = self::points(py, points)?;
        let m = &self.compiled;
        let out = py.detach(|| evaluate(m, &pts, Want::ALL));
        let n = pts.len();
        let d = PyDict::new(py);
        d.set_item("field", PyArray1::from_vec(py, out.field))?;
        d.set_item(
            "gradient",
            PyArray1::from_vec(py, flat3(&out.gradient)).reshape([n, 3])?,
        )?;
        d.set_item(
            "color",
            PyArray1::from_vec(py, flat3(&out.color)).reshape([n, 3])?,
        )?;
        d.set_item("part", PyArray1::from_vec(py, out.part))?;
        Ok(d)
    }

    /// The tree as the text of a `.ron` scene file.
    fn to_ron(&self) -> String {
        Scene {
            name: self.name.clone(),
            root: self.tree.clone(),
        }
        .to_ron()
    }

    /// A small preview picture (PNG bytes) for Jupyter: the model built at a coarse
    /// resolution and rendered.
    fn _repr_png_<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let spec = &self.spec;
        let png = py
            .detach(|| {
                let opts = whorl::BuildOptions::at_resolution(crate::render::PREVIEW_RES);
                let built = whorl::build(spec, &opts).map_err(|e| errors::chain(&e))?;
                let grids = whorl::render::RenderGrids::level_set(built.level_set());
                crate::render::preview_png(&grids)
            })
            .map_err(errors::build)?;
        Ok(PyBytes::new(py, &png))
    }

    fn __repr__(&self) -> String {
        format!(
            "whorl.Model('{}', {} primitives{})",
            self.name,
            self.compiled.primitive_count(),
            if self.pair { ", contact pair" } else { "" }
        )
    }
}

/// Writes `text` to `path` atomically, with the GIL released.
pub fn write_text(py: Python<'_>, path: &Path, text: &str) -> PyResult<()> {
    py.detach(|| {
        if let Some(d) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(d)?;
        }
        whorl::io::write_atomic(path, |w| std::io::Write::write_all(w, text.as_bytes()))
    })
    .map_err(|e| errors::io(format!("cannot write {}: {e}", path.display()), &e, path))
}

/// What to build, from a `Model`, a `Node` (named "model"), or a string: a `.ron` scene file
/// (a name ending in `.ron` or an existing file) or a built-in model name; a `pathlib.Path`
/// is a scene file.
pub fn spec_of(obj: &Bound<'_, PyAny>) -> PyResult<ModelSpec> {
    if let Ok(m) = obj.extract::<PyRef<'_, PyModel>>() {
        return Ok(m.spec.clone());
    }
    if let Ok(n) = obj.extract::<PyRef<'_, PyNode>>() {
        return Ok(ModelSpec::node("model", n.node.clone()));
    }
    if let Ok(s) = obj.extract::<String>() {
        return ModelSpec::from_arg(&s, 1, ModelParams::default())
            .map_err(|e| errors::pipeline(&e));
    }
    if let Ok(p) = obj.extract::<PathBuf>() {
        return Ok(ModelSpec::Scene(p));
    }
    Err(pyo3::exceptions::PyTypeError::new_err(format!(
        "a model is a whorl.Model, a whorl.Node, a built-in model name or a scene path, not {}",
        obj.get_type().name()?
    )))
}

/// The built-in models: a list of `(name, description)`.
#[pyfunction]
pub fn builtin_models() -> Vec<(&'static str, &'static str)> {
    whorl::models::BUILTINS
        .iter()
        .map(|b| (b.name, b.description))
        .collect()
}
