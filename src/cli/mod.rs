//! The command line: argument parsing and one file per subcommand. The work is in the
//! library; this layer turns options into calls and errors into one readable message.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

use crate::blobtree::Node;
use crate::blobtree::scene::Scene;

mod batch;
mod build;
pub mod build_contact;
mod contact;
mod csg;
mod figures;
mod info;
mod mesh;
mod models;
mod render;
mod scene;
mod thickness;

/// Whorl: BlobTree models to sparse narrow-band volumes.
#[derive(Parser, Debug)]
#[command(name = "whorl", version, about, long_about = None)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Sample a model into a narrow-band level set (and write it).
    Build(build::Args),
    /// List the built-in models.
    Models,
    /// Write a built-in model (or re-write a scene) as a RON scene file.
    Scene(scene::Args),
    /// Describe the grids of a .vdb file.
    Info(info::Args),
    /// Render a preview picture (PNG, and EXR layers) of a .vdb level set or a model.
    Render(render::Args),
    /// Measure the local wall thickness of a .vdb level set or a model (report, histogram,
    /// thickness grid, coloured mesh and preview).
    Thickness(thickness::Args),
    /// CSG of two .vdb level sets on one lattice: union, intersection or difference.
    Csg(csg::Args),
    /// Precise contact modelling between two .vdb level sets (deformed objects and union).
    Contact(contact::Args),
    /// Mesh the iso-surface of a .vdb level set (.ply, .obj or .glb).
    Mesh(mesh::Args),
    /// Run the jobs of a TOML batch file (builds, meshes, previews, thickness), with resume.
    Batch(batch::Args),
    /// Render the chapter's figures, one PNG per figure (its stages side by side).
    Figures(figures::Args),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Build(a) => build::run(a),
        Command::Models => models::run(),
        Command::Scene(a) => scene::run(a),
        Command::Info(a) => info::run(a),
        Command::Render(a) => render::run(a),
        Command::Thickness(a) => thickness::run(a),
        Command::Csg(a) => csg::run(a),
        Command::Contact(a) => contact::run(a),
        Command::Mesh(a) => mesh::run(a),
        Command::Batch(a) => batch::run(a),
        Command::Figures(a) => figures::run(a),
    }
}

/// A model named on the command line: a built-in name or a `.ron` scene path.
pub struct ModelSource {
    /// The name for reports (the built-in name, or the scene's name, or its file stem).
    pub name: String,
    /// The tree.
    pub root: Node,
}

/// Resolves MODEL: an existing file or a name ending in `.ron` is a scene file; anything
/// else is a built-in name.
pub fn load_model(model: &str) -> Result<ModelSource> {
    let path = Path::new(model);
    if model.ends_with(".ron") || path.is_file() {
        let scene = Scene::load(path)?;
        let name = if scene.name.is_empty() {
            path.file_stem()
                .map_or_else(|| model.to_string(), |s| s.to_string_lossy().into_owned())
        } else {
            scene.name.clone()
        };
        return Ok(ModelSource {
            name,
            root: scene.root,
        });
    }
    let root = crate::models::builtin(model)?;
    Ok(ModelSource {
        name: model.to_string(),
        root,
    })
}

/// Checks the inputs and outputs a command names before it does any work (formats known
/// from extensions, folders writable, no output overwriting an input or another output):
/// see [`crate::io::outputs`].
pub fn check_outputs(fill: impl FnOnce(&mut crate::io::outputs::Outputs)) -> Result<()> {
    let mut o = crate::io::outputs::Outputs::new();
    fill(&mut o);
    Ok(o.check()?)
}

/// The extensions of the mesh formats.
pub const MESH_FORMATS: &[&str] = &["ply", "obj", "glb"];

/// The file MODEL names, when it is a scene file rather than a built-in name.
pub fn model_file(model: &str) -> Option<&Path> {
    let path = Path::new(model);
    (model.ends_with(".ron") || path.is_file()).then_some(path)
}

/// Creates the parent folder of an output path if needed.
pub fn ensure_parent(path: &Path) -> Result<()> {
    if let Some(d) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(d)
            .with_context(|| format!("cannot create the folder {}", d.display()))?;
    }
    Ok(())
}

/// A rayon pool with `threads` workers (all cores when `None`).
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        if t == 0 || t > 4096 {
            anyhow::bail!("--threads must be within [1, 4096], got {t}");
        }
        b = b.num_threads(t);
    }
    b.build().context("cannot start the worker threads")
}

/// Peak resident memory of this process (Linux `VmHWM`), if known.
pub fn peak_rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Writes pretty JSON atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    use std::io::Write;
    ensure_parent(path)?;
    let text = serde_json::to_string_pretty(value).context("cannot encode the report")?;
    crate::io::write_atomic(path, |w| {
        w.write_all(text.as_bytes())?;
        w.write_all(b"\n")
    })
    .with_context(|| format!("cannot write {}", path.display()))
}

/// An output path argument.
pub type OutPath = PathBuf;

/// The float level-set grid `name` of `file` (read from `path`), or, when the file has no
/// grid of that name, its only level-set grid; one clear error otherwise.
pub fn float_grid<'f>(
    file: &'f crate::io::vdb::VdbFile,
    path: &Path,
    name: &str,
) -> Result<(&'f crate::io::vdb::VdbGrid, &'f crate::grid::Grid<f32>)> {
    use crate::io::vdb::{GridClass, GridData};
    let grid = match file.grid(name) {
        Some(g) => g,
        None => {
            let ls: Vec<_> = file
                .grids
                .iter()
                .filter(|g| g.class == GridClass::LevelSet)
                .collect();
            match ls.as_slice() {
                [g] => *g,
                _ => anyhow::bail!(
                    "{} has no grid named \"{name}\" (its grids: {}); choose one with --grid",
                    path.display(),
                    file.grids
                        .iter()
                        .map(|g| g.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            }
        }
    };
    let GridData::Float(surface) = &grid.data else {
        anyhow::bail!(
            "the grid \"{}\" of {} holds {} values, not float distances",
            grid.name,
            path.display(),
            grid.data.value_type()
        );
    };
    Ok((grid, surface))
}

/// Parses `WIDTHxHEIGHT` with both sides within `min..=16384` (`example` goes in the error).
pub fn parse_size(s: &str, min: u32, example: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT (such as {example}), got '{s}'"))?;
    let p = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|&n| (min..=16384).contains(&n))
            .ok_or_else(|| format!("expected a width and height within {min}..=16384, got '{s}'"))
    };
    Ok((p(w)?, p(h)?))
}
