//! Whorl turns BlobTree models (skeletal implicit surfaces joined by blends, CSG, warps and
//! contact) into sparse narrow-band volumes, and from them into OpenVDB files, meshes,
//! pictures and wall-thickness measurements.
//!
//! The whole path, model → level set → `.vdb` + mesh, then `.vdb` → thickness:
//!
//! ```
//! use whorl::{BuildOptions, ModelSpec, Select, VdbOptions};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let dir = std::env::temp_dir();
//! let built = whorl::build(&ModelSpec::builtin("torus"), &BuildOptions::at_resolution(48))?;
//! built.write_vdb(&dir.join("torus.vdb"), &VdbOptions::default())?;
//! let mesh = whorl::mesh::extract_level_set(built.level_set(), &Default::default());
//! whorl::mesh::write(&mesh, &dir.join("torus.ply"))?;
//! let file = whorl::read_level_set(&dir.join("torus.vdb"), &Select::default())?;
//! let th = whorl::thickness(&file.level_set, &Default::default())?;
//! let rep = whorl::level_set::thickness::report(&th, &Default::default());
//! assert!((rep.max.unwrap() - 0.5).abs() < 0.05); // the tube's diameter, 2 × 0.25
//! # Ok(()) }
//! ```
//!
//! The layers (see ARCHITECTURE.md): [`blobtree`] (model, bounds) → [`sample`] (adaptive
//! octree sampling) → [`grid`] (sparse 5-4-3 tree, a data structure) → [`level_set`] (the
//! narrow band, thickness) and the stages ([`ops`], [`mesh`], [`render`]) → [`io`] (file
//! formats) → [`pipeline`] (what to build and how: the one path every command takes) →
//! [`figures`] (the chapter's figures, drawn from pipeline builds).
//! Stages depend downward only. The command line is a thin binary over [`pipeline`].
#![warn(missing_docs)]

pub mod blobtree;
pub mod color;
pub mod figures;
mod file;
pub mod grid;
pub mod io;
pub mod level_set;
pub mod mesh;
pub mod models;
pub mod ops;
pub mod pipeline;
pub mod progress;
pub mod render;
pub mod sample;
pub mod tiled;

pub use blobtree::{Model, Node};
pub use grid::{Grid, LevelSet, Transform};
pub use io::vdb::{LevelSetFile, Select, read_level_set, write_level_set};
pub use level_set::thickness::{Thickness, ThicknessOptions, thickness};
pub use pipeline::{
    BuildOptions, BuildStats, Built, ModelParams, ModelSpec, Resolution, VdbOptions, build,
    build_vdb, mesh_model,
};
