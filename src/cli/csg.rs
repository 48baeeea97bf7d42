//! `whorl csg union|intersection|difference A.vdb B.vdb -o OUT.vdb`: CSG of two level sets on
//! one lattice (library: [`crate::grid::ops::csg_placed`]). Also the `.vdb` reading and
//! writing that `whorl contact` shares.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use crate::grid::ops::{CsgOp, Placed, csg_placed, volume};
use crate::grid::{Grid, LevelSet, Transform};
use crate::io::vdb::{
    self, GridClass, GridData, GridDataRef, VdbFile, VdbGrid, VdbGridRef, VdbTransform,
    WriteOptions,
};

/// The operation.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    /// Inside A or B.
    Union,
    /// Inside A and B.
    Intersection,
    /// Inside A and not B.
    Difference,
}

impl From<Op> for CsgOp {
    fn from(op: Op) -> CsgOp {
        match op {
            Op::Union => CsgOp::Union,
            Op::Intersection => CsgOp::Intersection,
            Op::Difference => CsgOp::Difference,
        }
    }
}

/// Options of `whorl csg`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The operation.
    #[arg(value_enum)]
    pub op: Op,
    /// The first level set (.vdb: the float grid `surface`, else the first level-set grid).
    pub a: PathBuf,
    /// The second level set, on the same lattice as the first.
    pub b: PathBuf,
    /// Where to write the result (surface, color, part; A's transform).
    #[arg(short = 'o', long)]
    pub output: PathBuf,
    /// Store float and vec3 values as 16-bit halves.
    #[arg(long)]
    pub half: bool,
}

/// Runs `whorl csg`.
pub fn run(a: Args) -> Result<()> {
    super::check_outputs(|o| {
        o.input("the first input", &a.a)
            .input("the second input", &a.b)
            .output("-o", &a.output, &[]);
    })?;
    let (la, ta) = read_level_set(&a.a)?;
    let (lb, tb) = read_level_set(&a.b)?;
    let op = CsgOp::from(a.op);
    let out = csg_placed(op, Placed::new(&la, ta), Placed::new(&lb, tb)).with_context(|| {
        format!(
            "cannot compute the {} of {} and {}",
            op.name(),
            a.a.display(),
            a.b.display()
        )
    })?;
    write_grids(
        &a.output,
        ta,
        &[
            (
                "surface",
                GridClass::LevelSet,
                GridDataRef::Float(&out.surface),
            ),
            ("color", GridClass::Unknown, GridDataRef::Vec3(&out.color)),
            ("part", GridClass::Unknown, GridDataRef::Int(&out.part)),
        ],
        a.half,
    )?;
    eprintln!(
        "{}: {} active voxels in {} leaves, volume {:.6} -> {}",
        op.name(),
        out.surface.active_voxel_count(),
        out.surface.leaf_count(),
        volume(&out),
        a.output.display()
    );
    Ok(())
}

/// Reads a level set from a `.vdb` file: the float grid named `surface`, else the first
/// float grid of class `level set`, else the only float grid; with the `color` (vec3s) and
/// `part` (int32) grids of the same transform when the file has them. Its transform must be
/// a uniform scale and translation; its background (the band) must be positive.
pub(super) fn read_level_set(path: &Path) -> Result<(LevelSet, Transform)> {
    if !path.is_file() {
        bail!("cannot read {}: no such file", path.display());
    }
    let file = vdb::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let surface = pick_surface(&file).with_context(|| {
        let names: Vec<String> = file
            .grids
            .iter()
            .map(|g| format!("'{}' ({}, {})", g.name, g.data.value_type(), g.class))
            .collect();
        format!(
            "{} has no level set (a float grid named 'surface' or of class 'level set'); its grids: {}",
            path.display(),
            if names.is_empty() {
                "none".to_string()
            } else {
                names.join(", ")
            }
        )
    })?;
    let GridData::Float(grid) = &surface.data else {
        unreachable!("pick_surface returns float grids")
    };
    let t = surface.transform.as_uniform().with_context(|| {
        format!(
            "the grid '{}' of {} has a {} transform; CSG and contact need a uniform scale and translation",
            surface.name,
            path.display(),
            surface.transform.map_type()
        )
    })?;
    let h = t.voxel_size;
    let bg = grid.background();
    if !(bg.is_finite() && bg > 0.0) {
        bail!(
            "the grid '{}' of {} has background {bg}; a level set needs a positive one (its band half width)",
            surface.name,
            path.display()
        );
    }
    let same = |g: &&VdbGrid| g.transform.as_uniform() == Some(t);
    let color = file
        .grids
        .iter()
        .filter(same)
        .find(|g| g.name == "color")
        .and_then(|g| match &g.data {
            GridData::Vec3(x) => Some(x.clone()),
            _ => None,
        })
        .unwrap_or_else(|| Grid::new([0.0; 3]));
    let part = file
        .grids
        .iter()
        .filter(same)
        .find(|g| g.name == "part")
        .and_then(|g| match &g.data {
            GridData::Int(x) => Some(x.clone()),
            _ => None,
        })
        .unwrap_or_else(|| Grid::new(0));
    let ls = LevelSet {
        surface: grid.clone(),
        color,
        part,
        voxel_size: h,
        band: bg as f64 / h,
    };
    Ok((ls, t))
}

fn pick_surface(file: &VdbFile) -> Option<&VdbGrid> {
    let float = |g: &&VdbGrid| matches!(g.data, GridData::Float(_));
    let floats: Vec<&VdbGrid> = file.grids.iter().filter(float).collect();
    floats
        .iter()
        .find(|g| g.name == "surface")
        .or_else(|| floats.iter().find(|g| g.class == GridClass::LevelSet))
        .or_else(|| (floats.len() == 1).then(|| &floats[0]))
        .copied()
}

/// Writes named grids, all with transform `t`, atomically.
pub(super) fn write_grids(
    path: &Path,
    t: Transform,
    grids: &[(&str, GridClass, GridDataRef<'_>)],
    half: bool,
) -> Result<()> {
    super::ensure_parent(path)?;
    let refs: Vec<VdbGridRef<'_>> = grids
        .iter()
        .map(|&(name, class, data)| VdbGridRef {
            name,
            class,
            transform: VdbTransform::Uniform(t),
            data,
            metadata: &[],
        })
        .collect();
    let opts = WriteOptions {
        half,
        ..Default::default()
    };
    vdb::write_refs(path, &refs, &opts).with_context(|| format!("cannot write {}", path.display()))
}
