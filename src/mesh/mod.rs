//! Iso-surface extraction from a sparse level set, and mesh writers (PLY, OBJ, binary glTF).
//!
//! # Entry points
//! - [`extract`]`(&Grid<f32>, voxel_size, &MeshOptions) -> Mesh`: positions and normals.
//! - [`extract_level_set`]`(&LevelSet, &MeshOptions) -> Mesh`: in world coordinates (the
//!   level set's transform), with vertex colours from the `color` grid and part ids from the
//!   `part` grid; [`extract_level_set_with`] chooses the attributes.
//! - [`write()`]`(&Mesh, path)`: `.ply` (binary), `.obj` or `.glb` by extension, atomically.
//! - [`check()`]: closedness, manifoldness, orientation, Euler characteristic, volume.
//!
//! # Method: marching cubes with a generated, face-consistent table
//! Cells are the cubes whose 8 corners are voxels; a vertex sits on each crossed edge at the
//! zero of the linear interpolant of φ, and the triangles of a cell come from a case table
//! (`tables`) that is *generated* from one rule: on every face, the contour segments depend
//! only on that face's four values (the asymptotic decider on ambiguous faces), and each
//! cycle of segments is triangulated without a diagonal that another cell could also use.
//! That is what makes the output a closed, consistently oriented 2-manifold for every input
//! (the argument is in `tables`), not just for the test shapes.
//!
//! Why this and not the alternatives:
//! - **Dual contouring / surface nets with a QEF** (one vertex per cell, one quad per crossed
//!   edge) give nicer triangles and are what OpenVDB's mesher does, but a cell whose crossed
//!   edges belong to two sheets gets one vertex for both, which makes non-manifold vertices
//!   and edges; fixing that means splitting vertices per sheet (dual marching cubes), which
//!   needs the same face-consistent case analysis as here plus a QEF solve per vertex.
//! - **Vertices on edges are exact where the data is**: a level set stores distances at
//!   voxels, and the linear zero of φ along an edge is within (edge²·κ)/8 of the surface, so
//!   vertex accuracy is that of the distance values themselves — no solve, no clamping of a
//!   QEF minimiser back into its cell.
//! - **Lorensen's original table** has holes on ambiguous faces; MC33 resolves interior
//!   ambiguities too but is a large hand-written table. Topology inside a cell (tunnels)
//!   does not affect closedness, so the face rule is all that is needed.
//! - Vertex ids come from counting crossed edges per leaf (a popcount prefix), so shared
//!   vertices are shared by construction, across leaves and internal nodes, without a hash
//!   map; the result is identical at every thread count.
//!
//! Adaptivity (`MeshOptions::adaptivity` > 0) simplifies the result afterwards by edge
//! collapses that keep it a closed manifold (`adapt`).
//!
//! # Input assumptions and output guarantees
//! Assumes a level set in the sense of [`crate::level_set`]: inside where φ < iso, and the
//! surface lies in leaves (no two neighbouring voxels outside every leaf differ in sign — true
//! of every narrow band of half width ≥ 1 voxel). Guarantees: every edge in exactly two
//! triangles with opposite directions, every vertex a single fan, no repeated vertex in a
//! triangle and no two vertices of a triangle at the same point, normals outward (towards
//! increasing φ), triangles wound counter-clockwise seen from outside.

#![warn(missing_docs)]

mod adapt;
mod check;
mod extract;
mod gltf;
#[allow(clippy::module_inception)]
mod mesh;
mod obj;
mod ply;
mod tables;

use std::path::{Path, PathBuf};

pub use adapt::simplify;
pub use check::{MeshReport, check};
pub use gltf::GlbError;
pub use mesh::Mesh;

use crate::grid::Grid;
use crate::level_set::LevelSet;
use crate::progress::{NoProgress, Progress};

/// Options of [`extract`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshOptions {
    /// The iso-value of φ (world units; 0 for the surface of a level set).
    pub iso: f32,
    /// 0 keeps every triangle; in (0, 1] collapses edges where the surface is flat, the
    /// larger the flatter it needs to be less (see `adapt`).
    pub adaptivity: f32,
}

impl Default for MeshOptions {
    fn default() -> Self {
        MeshOptions {
            iso: 0.0,
            adaptivity: 0.0,
        }
    }
}

/// The iso-surface of `grid` (φ in world units, voxel `(i, j, k)` at `(i, j, k) · voxel_size`)
/// with outward normals; see the module doc for what it assumes and guarantees.
pub fn extract(grid: &Grid<f32>, voxel_size: f64, opts: &MeshOptions) -> Mesh {
    let attrs = extract::Attributes {
        color: None,
        part: None,
    };
    finish(
        extract::marching_cubes(grid, voxel_size, opts, attrs, &NoProgress),
        voxel_size,
        opts,
    )
}

/// The surface of a level set with vertex colours (interpolated along the vertex's edge from
/// the `color` grid) and part ids (of the nearer end of the edge, from the `part` grid), in
/// world coordinates (placed by the level set's transform).
pub fn extract_level_set(ls: &LevelSet, opts: &MeshOptions) -> Mesh {
    extract_level_set_with(ls, opts, MeshAttributes::ALL)
}

/// Which of a level set's attribute grids give vertex attributes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MeshAttributes {
    /// Vertex colours from the `color` grid.
    pub color: bool,
    /// Part ids from the `part` grid.
    pub part: bool,
}

impl MeshAttributes {
    /// Colour and part.
    pub const ALL: MeshAttributes = MeshAttributes {
        color: true,
        part: true,
    };
    /// Positions and normals only.
    pub const NONE: MeshAttributes = MeshAttributes {
        color: false,
        part: false,
    };
}

/// The surface of a level set in world coordinates (placed by its transform) with the
/// attributes `attrs` asks for.
pub fn extract_level_set_with(ls: &LevelSet, opts: &MeshOptions, attrs: MeshAttributes) -> Mesh {
    extract_level_set_progress(ls, opts, attrs, &NoProgress)
}

/// [`extract_level_set_with`], reporting the stage `"mesh"` (a unit per leaf) to `progress`.
pub fn extract_level_set_progress(
    ls: &LevelSet,
    opts: &MeshOptions,
    attrs: MeshAttributes,
    progress: &dyn Progress,
) -> Mesh {
    let mut m = extract_with_progress(
        ls.surface(),
        ls.voxel_size(),
        opts,
        attrs.color.then_some(ls.color()),
        attrs.part.then_some(ls.part()),
        progress,
    );
    m.translate(ls.transform().origin.to_array());
    m
}

/// [`extract`] with optional attribute grids (colour, part), e.g. read from a `.vdb`.
pub fn extract_with(
    grid: &Grid<f32>,
    voxel_size: f64,
    opts: &MeshOptions,
    color: Option<&Grid<[f32; 3]>>,
    part: Option<&Grid<i32>>,
) -> Mesh {
    extract_with_progress(grid, voxel_size, opts, color, part, &NoProgress)
}

/// [`extract_with`], reporting the stage `"mesh"` (a unit per leaf) to `progress`.
pub fn extract_with_progress(
    grid: &Grid<f32>,
    voxel_size: f64,
    opts: &MeshOptions,
    color: Option<&Grid<[f32; 3]>>,
    part: Option<&Grid<i32>>,
    progress: &dyn Progress,
) -> Mesh {
    let attrs = extract::Attributes { color, part };
    finish(
        extract::marching_cubes(grid, voxel_size, opts, attrs, progress),
        voxel_size,
        opts,
    )
}

fn finish(mesh: Mesh, voxel_size: f64, opts: &MeshOptions) -> Mesh {
    if opts.adaptivity > 0.0 {
        adapt::simplify(&mesh, voxel_size, opts.adaptivity)
    } else {
        mesh
    }
}

/// A mesh file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Binary little-endian PLY with normals, colours and part ids.
    Ply,
    /// Wavefront OBJ with normals and vertex colours (`v x y z r g b`).
    Obj,
    /// Binary glTF 2.0 with normals and `COLOR_0`.
    Glb,
}

impl Format {
    /// The format named by a path's extension (case-insensitive).
    pub fn from_path(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "ply" => Some(Format::Ply),
            "obj" => Some(Format::Obj),
            "glb" => Some(Format::Glb),
            _ => None,
        }
    }
}

/// Why a mesh could not be written.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The extension is not `.ply`, `.obj` or `.glb`.
    #[error("{0}: unknown mesh format (expected a .ply, .obj or .glb file name)")]
    UnknownFormat(PathBuf),
    /// The mesh does not fit the format (a glTF buffer over 4 GiB).
    #[error("{path}: {source}")]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// What does not fit.
        source: GlbError,
    },
    /// Writing failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// Why a mesh could not be encoded.
#[derive(Debug, thiserror::Error)]
pub enum EncodeError {
    /// The mesh does not fit the format (binary glTF holds at most 4 GiB).
    #[error("the mesh does not fit the format: {0}")]
    TooLarge(#[from] GlbError),
    /// The writer failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

/// Encodes `mesh` as `format` into any writer: the bytes [`write()`] puts in a file.
pub fn encode(mesh: &Mesh, format: Format, w: &mut impl std::io::Write) -> Result<(), EncodeError> {
    match format {
        Format::Ply => ply::write_ply(mesh, w)?,
        Format::Obj => obj::write_obj(mesh, w)?,
        Format::Glb => w.write_all(&gltf::encode_glb(mesh)?)?,
    }
    Ok(())
}

/// Writes `mesh` to `path` in the format of its extension: [`encode`] through the atomic
/// write (the file appears complete or not at all).
pub fn write(mesh: &Mesh, path: &Path) -> Result<(), MeshError> {
    let format =
        Format::from_path(path).ok_or_else(|| MeshError::UnknownFormat(path.to_path_buf()))?;
    let mut too_large = None;
    let written = crate::file::write_atomic(path, |w| match encode(mesh, format, w) {
        Ok(()) => Ok(()),
        Err(EncodeError::Io(e)) => Err(e),
        Err(EncodeError::TooLarge(e)) => {
            too_large = Some(e);
            Err(std::io::Error::other("the mesh does not fit the format"))
        }
    });
    let path = path.to_path_buf();
    match (written, too_large) {
        (_, Some(source)) => Err(MeshError::TooLarge { path, source }),
        (Err(source), None) => Err(MeshError::Io { path, source }),
        (Ok(()), None) => Ok(()),
    }
}
