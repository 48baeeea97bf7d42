//! Whorl turns BlobTree models (skeletal implicit surfaces joined by blends, CSG, warps and
//! contact) into sparse narrow-band volumes, and from them into OpenVDB files, meshes,
//! pictures and wall-thickness measurements.
//!
//! The pipeline (see ARCHITECTURE.md): [`blobtree`] (model, bounds) → `sample` (adaptive
//! octree sampling) → [`grid`] (sparse 5-4-3 tree) → stages → [`io`]. Stages depend
//! downward only.
#![warn(missing_docs)]

pub mod blobtree;
pub mod cli;
pub mod color;
pub mod grid;
pub mod io;
pub mod level_set;
pub mod mesh;
pub mod models;
pub mod render;
pub mod sample;
pub mod tiled;
