//! Whorl's errors as Python exceptions (the classes are defined in `whorl/_errors.py`; see
//! there for the hierarchy): each library error maps to one class, with the whole chain of
//! causes in the message.

use std::error::Error as StdError;

use pyo3::prelude::*;

use whorl::io::vdb::{LevelSetReadError, VdbError};
use whorl::pipeline::Error as PipelineError;

/// An error and its causes joined by ": " (as the command line prints them).
pub fn chain(e: &dyn StdError) -> String {
    let mut s = e.to_string();
    let mut cur = e.source();
    while let Some(c) = cur {
        let t = c.to_string();
        if !s.ends_with(&t) {
            s.push_str(": ");
            s.push_str(&t);
        }
        cur = c.source();
    }
    s
}

/// An instance of the class `name` of `whorl._errors`, made from `args`.
fn raise<A>(name: &str, args: A) -> PyErr
where
    A: for<'py> pyo3::call::PyCallArgs<'py>,
{
    Python::attach(|py| {
        let made = py
            .import("whorl._errors")
            .and_then(|m| m.getattr(name))
            .and_then(|cls| cls.call1(args));
        match made {
            Ok(v) => PyErr::from_value(v),
            Err(e) => e,
        }
    })
}

/// `ArgumentError(message)`: a value Whorl refuses.
pub fn argument(message: impl Into<String>) -> PyErr {
    raise("ArgumentError", (message.into(),))
}

/// `BuildError(message)`: a build that cannot be done as asked.
pub fn build(message: impl Into<String>) -> PyErr {
    raise("BuildError", (message.into(),))
}

/// `WhorlOSError` for an I/O error on `path` (with its errno when the system gave one).
pub fn io(message: String, e: &std::io::Error, path: &std::path::Path) -> PyErr {
    let file = path.display().to_string();
    match e.raw_os_error() {
        Some(n) => raise("WhorlOSError", (n, message, file)),
        None => raise("WhorlOSError", (message,)),
    }
}

/// `VdbFormatError(message, filename, offset, grid)`.
pub fn vdb_format(
    message: String,
    path: &std::path::Path,
    offset: Option<u64>,
    grid: Option<&str>,
) -> PyErr {
    raise(
        "VdbFormatError",
        (
            message,
            path.display().to_string(),
            offset,
            grid.map(str::to_string),
        ),
    )
}

/// A write of `path` that failed in the `.vdb` writer.
pub fn vdb_write(e: &VdbError, path: &std::path::Path) -> PyErr {
    let message = format!("cannot write {}: {}", path.display(), chain(e));
    match e {
        VdbError::Io(io_err) => io(message, io_err, path),
        VdbError::InvalidGrid { .. } => argument(message),
        _ => raise("WhorlOSError", (message,)),
    }
}

/// A failed read of a level set from a `.vdb` file.
pub fn read_level_set(e: &LevelSetReadError) -> PyErr {
    let message = chain(e);
    match e {
        LevelSetReadError::Read { path, source } => match source {
            VdbError::Io(io_err) => io(message, io_err, path),
            VdbError::NoSuchGrid(grid) => vdb_format(message, path, None, Some(grid)),
            other => vdb_format(message, path, other.offset(), other.grid()),
        },
        LevelSetReadError::NoLevelSet { path, .. } => vdb_format(message, path, None, None),
        LevelSetReadError::NoSuchGrid { path, name, .. }
        | LevelSetReadError::NotFloat { path, name, .. }
        | LevelSetReadError::NonUniform { path, name, .. }
        | LevelSetReadError::Background { path, name, .. }
        | LevelSetReadError::Invalid { path, name, .. } => {
            vdb_format(message, path, None, Some(name))
        }
    }
}

/// A failed build, resolution or write of the pipeline.
pub fn pipeline(e: &PipelineError) -> PyErr {
    use whorl::sample::SampleError;
    let message = chain(e);
    match e {
        PipelineError::Scene(s) => raise(
            "SceneError",
            (message, s.path.display().to_string(), s.line, s.col),
        ),
        PipelineError::UnknownModel(_)
        | PipelineError::Params(_)
        | PipelineError::NoParameters(_)
        | PipelineError::Compile { .. } => argument(message),
        PipelineError::Options(SampleError::BadOption(_)) => argument(message),
        PipelineError::Write { path, source } => vdb_write(source, path),
        PipelineError::Io { path, source } => io(message, source, path),
        _ => build(message),
    }
}
