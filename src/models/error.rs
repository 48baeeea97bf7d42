//! [`ParamsError`]: why the parameters of a built-in model were refused, or why a model built
//! from them could not be made.
//!
//! The messages are written for people (the command line prints them as they are); the
//! variants say which kind of problem it was and carry the parameter's name where there is
//! one. No variant has a `source`: each message already holds the whole reason, so a printer
//! that walks the source chain does not repeat it.

use std::path::PathBuf;

use crate::blobtree::{CompileError, Invalid};

/// A refused parameter file, assignment or value, or a model its parameters cannot make.
#[derive(Debug, thiserror::Error)]
pub enum ParamsError {
    /// The parameter file could not be read.
    #[error("cannot read murex parameters {}: {reason}", .path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why not.
        reason: std::io::Error,
    },
    /// A parameter file's content was refused (`reason` says how).
    #[error("{}: {reason}", .path.display())]
    InFile {
        /// The file.
        path: PathBuf,
        /// What was wrong with it.
        reason: Box<ParamsError>,
    },
    /// The text is not RON of the parameter struct (RON's message, with its line:col).
    #[error("{0}")]
    Syntax(Box<ron::error::SpannedError>),
    /// An assignment names no parameter.
    #[error(
        "unknown murex parameter '{0}'; the parameters are: {names}",
        names = crate::models::murex::PARAM_NAMES.join(", ")
    )]
    UnknownKey(String),
    /// A value is not RON of the parameter's type.
    #[error("bad value for murex parameter '{key}': '{value}': {reason}")]
    BadValue {
        /// The parameter.
        key: String,
        /// The value as given.
        value: String,
        /// RON's reason.
        reason: Box<ron::error::SpannedError>,
    },
    /// An assignment without `=`.
    #[error("expected key=value for a murex parameter, got '{0}'")]
    NotAssignment(String),
    /// An assignment whose value breaks a rule (`reason`, an [`ParamsError::OutOfRange`]).
    #[error("murex parameter '{key}' = '{value}': {reason}")]
    Refused {
        /// The parameter.
        key: String,
        /// The value as given.
        value: String,
        /// The rule it breaks.
        reason: Box<ParamsError>,
    },
    /// A value outside its range, or values that do not fit together.
    #[error("{message}")]
    OutOfRange {
        /// The parameter (the first one named when several do not fit together).
        name: String,
        /// The rule and the value, in words.
        message: String,
    },
    /// Every value is in range, but together they give a node a number its checked
    /// constructor refuses (e.g. a spiral grown past the coordinates a scene may hold).
    #[error("the parameters together give a number out of range: {0}")]
    Node(Invalid),
    /// A tree the model measures could not be compiled.
    #[error("cannot compile the {what}: {reason}")]
    Compile {
        /// Which tree ("rock", "anemone").
        what: &'static str,
        /// Why not.
        reason: Box<CompileError>,
    },
    /// A vertical line through the anemone's foot misses the rock.
    #[error("the rock does not lie under the anemone's foot at ({x:.3}, {z:.3})")]
    NoRock {
        /// The line's x.
        x: f64,
        /// The line's z.
        z: f64,
    },
    /// A vertical line through the anemone's foot misses the anemone.
    #[error("the anemone has no sole at ({x:.3}, {z:.3})")]
    NoSole {
        /// The line's x.
        x: f64,
        /// The line's z.
        z: f64,
    },
}

// By hand, not `#[from]`: that would make the node's reason a `source` too, and printers of
// the chain would say it twice.
impl From<Invalid> for ParamsError {
    fn from(e: Invalid) -> ParamsError {
        ParamsError::Node(e)
    }
}

impl ParamsError {
    /// A value outside its range: `message` names `name` and the value.
    pub(crate) fn range(name: impl Into<String>, message: String) -> ParamsError {
        ParamsError::OutOfRange {
            name: name.into(),
            message,
        }
    }
}
