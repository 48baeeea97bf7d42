//! `whorl csg union|intersection|difference A.vdb B.vdb -o OUT.vdb`: CSG of two level sets on
//! one lattice (library: [`whorl::ops::csg`]). Also the `.vdb` reading and
//! writing that `whorl contact` shares.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use whorl::grid::Transform;
use whorl::io::vdb::{self, GridClass, GridDataRef, LevelSetFile, Select};
use whorl::ops::{CsgOp, csg, volume};

use super::args::WriteArgs;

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
    /// How the .vdb's values are stored.
    #[command(flatten)]
    pub write: WriteArgs,
}

/// Runs `whorl csg`.
pub fn run(a: Args) -> Result<()> {
    super::check_outputs(|o| {
        o.input("the first input", &a.a)
            .input("the second input", &a.b)
            .output("-o", &a.output, &[]);
    })?;
    let fa = read(&a.a)?;
    let fb = read(&a.b)?;
    let op = CsgOp::from(a.op);
    let out = csg(op, &fa.level_set, &fb.level_set).with_context(|| {
        format!(
            "cannot compute the {} of {} and {}",
            op.name(),
            a.a.display(),
            a.b.display()
        )
    })?;
    write_grids(
        &a.output,
        out.transform(),
        &[
            (
                "surface",
                GridClass::LevelSet,
                GridDataRef::Float(out.surface()),
            ),
            ("color", GridClass::Unknown, GridDataRef::Vec3(out.color())),
            ("part", GridClass::Unknown, GridDataRef::Int(out.part())),
        ],
        &a.write,
    )?;
    eprintln!(
        "{}: {} active voxels in {} leaves, volume {:.6} -> {}",
        op.name(),
        out.surface().active_voxel_count(),
        out.surface().leaf_count(),
        volume(&out),
        a.output.display()
    );
    Ok(())
}

/// Reads an input of `whorl csg` / `whorl contact` (a missing file is named as such).
pub(super) fn read(path: &Path) -> Result<LevelSetFile> {
    if !path.is_file() {
        bail!("cannot read {}: no such file", path.display());
    }
    super::read_level_set(path, &Select::default())
}

/// Writes named grids, all with transform `t`, atomically.
pub(super) fn write_grids(
    path: &Path,
    t: Transform,
    grids: &[(&str, GridClass, GridDataRef<'_>)],
    write: &WriteArgs,
) -> Result<()> {
    super::ensure_parent(path)?;
    vdb::write_grids(path, t, grids, &write.options())
        .with_context(|| format!("cannot write {}", path.display()))
}
