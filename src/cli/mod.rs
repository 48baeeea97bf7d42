//! The command line: argument parsing and one file per subcommand. The work is in the
//! library (mostly [`whorl::pipeline`]); this layer turns options into calls, errors into one
//! readable message, and results into lines and JSON reports.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

use whorl::io::vdb::{LevelSetFile, Select};
use whorl::pipeline::{ModelParams, ModelSpec};

mod args;
mod assemble;
mod batch;
mod build;
mod contact;
mod csg;
mod figures;
mod info;
mod mesh;
mod models;
mod plan;
mod progress;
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
    /// Plan a distributed build: the tiles (runs of 128³ blocks) and the hash that fixes the
    /// bytes (then `whorl build --plan` per tile range and `whorl assemble`).
    Plan(plan::Args),
    /// Check the parts of a distributed build and write the .vdb (the untiled build's bytes).
    Assemble(assemble::Args),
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
        Command::Plan(a) => plan::run(a),
        Command::Assemble(a) => assemble::run(a),
    }
}

/// MODEL (a built-in name or a scene file) with seed 1 and no parameters.
pub fn model_spec(model: &str) -> Result<ModelSpec> {
    Ok(ModelSpec::from_arg(model, 1, ModelParams::default())?)
}

/// Checks the inputs and outputs a command names before it does any work (formats known
/// from extensions, folders writable, no output overwriting an input or another output):
/// see [`whorl::io::Outputs`].
pub fn check_outputs(fill: impl FnOnce(&mut whorl::io::Outputs)) -> Result<()> {
    let mut o = whorl::io::Outputs::new();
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
    Ok(whorl::pipeline::ensure_parent(path)?)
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
    whorl::pipeline::peak_rss_bytes()
}

/// Writes pretty JSON atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    use std::io::Write;
    ensure_parent(path)?;
    let text = serde_json::to_string_pretty(value).context("cannot encode the report")?;
    whorl::io::write_atomic(path, |w| {
        w.write_all(text.as_bytes())?;
        w.write_all(b"\n")
    })
    .with_context(|| format!("cannot write {}", path.display()))
}

/// An output path argument.
pub type OutPath = PathBuf;

/// Reads the level set of a `.vdb` file (the one rule of [`whorl::io::vdb::level_set_from_file`]).
pub fn read_level_set(path: &Path, select: &Select) -> Result<LevelSetFile> {
    Ok(whorl::io::vdb::read_level_set(path, select)?)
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
