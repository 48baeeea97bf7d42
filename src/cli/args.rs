//! The model arguments, declared once and flattened into every command that builds a model
//! (`build`, `plan`, `render`, `thickness`): which model (`--seed`, `--param`, `--params`,
//! also flattened alone into `figures`) and how finely (`--res` or `--voxel-size`, `--band`); and the write arguments (`--half`,
//! `--compression`) of every command that writes a `.vdb`.

use std::path::{Path, PathBuf};

use anyhow::Result;
use whorl::io::vdb::{Compression, WriteOptions};
use whorl::pipeline::{BuildOptions, ModelParams, ModelSpec, Resolution};
use whorl::sample::DEFAULT_BAND;

/// `--res`/`--voxel-size`, `--band`, and the model's [`ParamArgs`].
#[derive(clap::Args, Clone, Debug)]
pub struct ModelArgs {
    /// Voxels along the longest side of the model's surface bounding box.
    #[arg(long, default_value_t = 256, conflicts_with = "voxel_size")]
    pub res: u32,
    /// The voxel size in world units (instead of --res).
    #[arg(long)]
    pub voxel_size: Option<f64>,
    /// Half width of the narrow band, in voxels.
    #[arg(long, default_value_t = DEFAULT_BAND)]
    pub band: f64,
    /// The model's seed and parameters.
    #[command(flatten)]
    pub param: ParamArgs,
}

/// `--seed`, `--param`, `--params`: which variant of a model (also `whorl figures`, which
/// takes no MODEL or resolution of this kind).
#[derive(clap::Args, Clone, Debug)]
pub struct ParamArgs {
    /// Seed of the model's random choices (models without any ignore it; `murex` draws its
    /// bump jitter and axial spine bends from it).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Override one model parameter, KEY=VALUE with a RON value (repeatable; applied after
    /// --params). Only models with parameters (`murex`) take them.
    #[arg(long = "param", value_name = "KEY=VALUE")]
    pub params: Vec<String>,
    /// A RON file of model parameters (any subset of the fields, e.g. `(w_count: 5)`).
    #[arg(long = "params", value_name = "FILE.ron")]
    pub param_file: Option<PathBuf>,
}

impl ModelArgs {
    /// `--res` or `--voxel-size`.
    pub fn resolution(&self) -> Resolution {
        match self.voxel_size {
            Some(h) => Resolution::VoxelSize(h),
            None => Resolution::Voxels(self.res),
        }
    }

    /// `--res` when the resolution is given in voxels (for reports).
    pub fn res_given(&self) -> Option<u32> {
        self.voxel_size.is_none().then_some(self.res)
    }

    /// The library's build options: the resolution and band, the defaults otherwise.
    pub fn build_options(&self) -> BuildOptions {
        BuildOptions {
            resolution: self.resolution(),
            band: self.band,
            ..BuildOptions::default()
        }
    }

    /// MODEL with the seed and parameters (`--params FILE`, then each `--param KEY=VALUE`),
    /// as the library resolves it ([`ModelSpec::from_arg`]).
    pub fn spec(&self, model: &str) -> Result<ModelSpec> {
        Ok(ModelSpec::from_arg(
            model,
            self.param.seed,
            self.param.model_params(),
        )?)
    }

    /// The parameter file, if given (an input every command checks before its work).
    pub fn param_file(&self) -> Option<&Path> {
        self.param.param_file.as_deref()
    }
}

impl ParamArgs {
    /// The parameters as the library takes them (the file first, then each assignment).
    pub fn model_params(&self) -> ModelParams {
        ModelParams {
            file: self.param_file.clone(),
            assignments: self.params.clone(),
        }
    }
}

/// `--half` and `--compression`: how a command stores the values of the `.vdb` it writes.
#[derive(clap::Args, Clone, Debug)]
pub struct WriteArgs {
    /// Store float and vec3 values as 16-bit halves in the .vdb file.
    #[arg(long, requires = "output")]
    pub half: bool,
    /// How the .vdb's value blocks are compressed: blosc (OpenVDB's default: fast, small),
    /// zip (zlib: about 3x slower to write, read by every OpenVDB build, also those without
    /// blosc), active-mask (inactive values dropped, no codec) or none (every value raw).
    #[arg(long, value_name = "CODEC", default_value = "blosc", requires = "output", value_parser = parse_compression)]
    pub compression: Compression,
}

impl WriteArgs {
    /// The writer's options.
    pub fn options(&self) -> WriteOptions {
        WriteOptions {
            half: self.half,
            compression: self.compression,
            ..WriteOptions::default()
        }
    }
}

/// Parses `--compression` (the names of [`Compression`]).
fn parse_compression(s: &str) -> std::result::Result<Compression, String> {
    s.parse()
        .map_err(|e: whorl::io::vdb::UnknownCompression| e.to_string())
}
