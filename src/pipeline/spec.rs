//! What to build: [`ModelSpec`] (a built-in name with its parameters and seed, a scene file,
//! or a tree) and its one resolution into a tree or a contact pair ([`ModelSpec::resolve`]).

use std::path::{Path, PathBuf};

use super::Error;
use crate::blobtree::Node;
use crate::blobtree::scene::Scene;
use crate::models::ContactPair;
use crate::models::murex::MurexParams;

/// The built-in models whose tree depends on parameters (and the seed).
pub const PARAMETRIC: &[&str] = &["murex"];

/// Model parameters: a RON file of any subset of the fields, then `KEY=VALUE` assignments
/// (RON values) in order. Only the models of [`PARAMETRIC`] take them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModelParams {
    /// A RON file of parameters (e.g. `(w_count: 5)`), applied first.
    pub file: Option<PathBuf>,
    /// `KEY=VALUE` assignments, applied after the file.
    pub assignments: Vec<String>,
}

impl ModelParams {
    /// No parameters: the model's defaults.
    pub fn is_empty(&self) -> bool {
        self.file.is_none() && self.assignments.is_empty()
    }

    /// The murex parameters: the defaults, or the file's, then each assignment in order; the
    /// first bad file, key or value is the error.
    pub fn murex(&self) -> Result<MurexParams, Error> {
        let mut p = match &self.file {
            Some(f) => MurexParams::from_ron_file(f)?,
            None => MurexParams::default(),
        };
        for kv in &self.assignments {
            p.set_assignment(kv)?;
        }
        Ok(p)
    }
}

/// What to build.
#[derive(Clone, Debug)]
pub enum ModelSpec {
    /// A built-in model (see [`crate::models::BUILTINS`]) with its seed and parameters.
    Builtin {
        /// The name, e.g. `murex`, `anemone`, `helix-1000`.
        name: String,
        /// Seed of the model's random choices (models without any ignore it).
        seed: u64,
        /// Parameters (only for [`PARAMETRIC`] models).
        params: ModelParams,
    },
    /// A `.ron` scene file.
    Scene(PathBuf),
    /// A tree built in code, with a name for reports.
    Node {
        /// The name for reports.
        name: String,
        /// The tree.
        root: Node,
    },
}

/// A resolved model: one tree, or two trees joined by contact on the grid.
#[derive(Clone, Debug)]
pub enum Resolved {
    /// One tree.
    Tree(Node),
    /// A contact pair (`anemone`): both trees are sampled on one lattice, then fitted by
    /// [`crate::ops::contact()`].
    Pair(Box<ContactPair>),
}

impl ModelSpec {
    /// A built-in model with seed 1 and default parameters.
    pub fn builtin(name: &str) -> ModelSpec {
        ModelSpec::Builtin {
            name: name.to_string(),
            seed: 1,
            params: ModelParams::default(),
        }
    }

    /// A tree built in code.
    pub fn node(name: &str, root: Node) -> ModelSpec {
        ModelSpec::Node {
            name: name.to_string(),
            root,
        }
    }

    /// MODEL as the command line names it: an existing file or a name ending in `.ron` is a
    /// scene file (which takes no parameters); anything else is a built-in name.
    pub fn from_arg(model: &str, seed: u64, params: ModelParams) -> Result<ModelSpec, Error> {
        let path = Path::new(model);
        if model.ends_with(".ron") || path.is_file() {
            if !params.is_empty() {
                return Err(Error::NoParameters(model.to_string()));
            }
            return Ok(ModelSpec::Scene(path.to_path_buf()));
        }
        Ok(ModelSpec::Builtin {
            name: model.to_string(),
            seed,
            params,
        })
    }

    /// The seed (1 for scenes and trees, which have no random choices of their own).
    pub fn seed(&self) -> u64 {
        match self {
            ModelSpec::Builtin { seed, .. } => *seed,
            _ => 1,
        }
    }

    /// The name for reports and its tree (or pair): the one rule every command uses.
    ///
    /// A scene's name is its `name` field, else its file stem. A built-in contact pair
    /// (`anemone`) resolves to its [`ContactPair`] for the seed, so that every stage shows
    /// the fitted pair, never the two trees merely overlapping.
    pub fn resolve(&self) -> Result<(String, Resolved), Error> {
        match self {
            ModelSpec::Builtin { name, seed, params } => {
                if name == "murex" {
                    let p = params.murex()?;
                    return Ok((
                        name.clone(),
                        Resolved::Tree(crate::models::murex::murex(&p, *seed)?),
                    ));
                }
                if !params.is_empty() {
                    return Err(Error::NoParameters(name.clone()));
                }
                if let Some(pair) = crate::models::contact_pair(name, *seed) {
                    return Ok((name.clone(), Resolved::Pair(Box::new(pair))));
                }
                Ok((name.clone(), Resolved::Tree(crate::models::builtin(name)?)))
            }
            ModelSpec::Scene(path) => {
                let (name, root) = load_scene(path)?;
                Ok((name, Resolved::Tree(root)))
            }
            ModelSpec::Node { name, root } => Ok((name.clone(), Resolved::Tree(root.clone()))),
        }
    }

    /// The model as one tree (for `whorl scene`): a contact pair as the union of its two
    /// trees before contact.
    pub fn tree(&self) -> Result<(String, Node), Error> {
        let (name, r) = self.resolve()?;
        Ok(match r {
            Resolved::Tree(n) => (name, n),
            Resolved::Pair(p) => (name, Node::union(vec![p.a, p.b])),
        })
    }
}

/// A scene file's name (its `name`, else the file stem) and tree.
fn load_scene(path: &Path) -> Result<(String, Node), Error> {
    let scene = Scene::load(path)?;
    let name = if scene.name.is_empty() {
        path.file_stem().map_or_else(
            || path.display().to_string(),
            |s| s.to_string_lossy().into_owned(),
        )
    } else {
        scene.name.clone()
    };
    Ok((name, scene.root))
}
