//! `whorl info FILE.vdb [--json]`: what a `.vdb` file holds, per grid.

use std::path::PathBuf;

use anyhow::{Context, Result};
use serde_json::{Value, json};

use whorl::io::vdb::{self, GridStorage, MetaValue, VdbFile, VdbGrid, compression_to_string};

/// Options of `whorl info`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The .vdb file.
    pub file: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `whorl info`.
pub fn run(a: Args) -> Result<()> {
    let file = vdb::read(&a.file).with_context(|| format!("cannot read {}", a.file.display()))?;
    if a.json {
        let text = serde_json::to_string_pretty(&to_json(&a.file, &file))
            .context("cannot encode the JSON")?;
        println!("{text}");
    } else {
        print!("{}", to_text(&a.file, &file));
    }
    not_read_whole(&file).with_context(|| format!("{} was not read whole", a.file.display()))
}

/// The grid value types OpenVDB registers by default (its tree type names are
/// `Tree_<type>_5_4_3`, with `_HalfFloat` for half-float storage).
const OPENVDB_TREE_TYPES: &[&str] = &[
    "bool",
    "float",
    "double",
    "int32",
    "int64",
    "vec3i",
    "vec3s",
    "vec3d",
    "string",
    "mask",
    "ValueMask",
    "ptdataidx32",
    "ptdataidx64",
    "ptidx32",
    "ptidx64",
];

/// Whether `type_name` is a grid type OpenVDB itself would read.
fn is_openvdb_type(type_name: &str) -> bool {
    let base = type_name.strip_suffix("_HalfFloat").unwrap_or(type_name);
    base.strip_prefix("Tree_")
        .and_then(|t| t.strip_suffix("_5_4_3"))
        .is_some_and(|t| OPENVDB_TREE_TYPES.contains(&t))
}

/// An error when some grid was not loaded: one OpenVDB would reject (an unknown type name)
/// or one of a value type Whorl does not read. The facts of the others are printed first.
fn not_read_whole(file: &VdbFile) -> Result<()> {
    if file.skipped.is_empty() {
        return Ok(());
    }
    let list: Vec<String> = file
        .skipped
        .iter()
        .map(|s| {
            let why = if is_openvdb_type(&s.type_name) {
                "a type Whorl does not load"
            } else {
                "no OpenVDB grid type"
            };
            format!(
                "{} ({}: {why})",
                escape(&s.unique_name),
                escape(&s.type_name)
            )
        })
        .collect();
    anyhow::bail!("{} grid(s) not loaded: {}", list.len(), list.join(", "))
}

/// `s` with control characters (NUL, escapes, line breaks, the grid name separator 0x1e)
/// and the replacement character of undecodable bytes written as escapes, so that a corrupt
/// name or metadata string prints as one readable line.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if c.is_control() || c == char::REPLACEMENT_CHARACTER {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

/// A metadata value for the text form: strings escaped (see [`escape`]).
fn meta_text(v: &MetaValue) -> String {
    match v {
        MetaValue::String(s) => escape(s),
        MetaValue::Other { type_name, bytes } => {
            format!("<{} bytes of {}>", bytes.len(), escape(type_name))
        }
        v => v.to_string(),
    }
}

/// A metadata value as JSON.
fn meta_json(v: &MetaValue) -> Value {
    match v {
        MetaValue::String(s) => json!(s),
        MetaValue::Bool(b) => json!(b),
        MetaValue::Int32(i) => json!(i),
        MetaValue::Int64(i) => json!(i),
        MetaValue::Float(f) => json!(f),
        MetaValue::Double(f) => json!(f),
        MetaValue::Vec3i(a) => json!(a),
        MetaValue::Vec3s(a) => json!(a),
        MetaValue::Vec3d(a) => json!(a),
        MetaValue::Mat4s(a) => json!(a.to_vec()),
        MetaValue::Mat4d(a) => json!(a.to_vec()),
        MetaValue::Other { type_name, bytes } => json!({"type": type_name, "bytes": bytes.len()}),
    }
}

/// One grid's facts, shared by the text and JSON forms.
struct Facts {
    type_name: String,
    active: u64,
    leaves: usize,
    bbox: Option<([i32; 3], [i32; 3])>,
    voxel_size: [f64; 3],
    compression: String,
}

fn facts(g: &VdbGrid, s: &GridStorage) -> Facts {
    Facts {
        type_name: s.type_name.clone(),
        active: g.data.active_voxel_count(),
        leaves: g.data.leaf_count(),
        bbox: g.data.active_bbox(),
        voxel_size: g.transform.voxel_size().to_array(),
        compression: compression_to_string(s.compression),
    }
}

fn to_json(path: &std::path::Path, file: &VdbFile) -> Value {
    let grids: Vec<Value> = file
        .grids
        .iter()
        .zip(&file.storage)
        .map(|(g, s)| {
            let f = facts(g, s);
            let meta: serde_json::Map<String, Value> = g
                .metadata
                .iter()
                .map(|(k, v)| (k.clone(), meta_json(v)))
                .collect();
            json!({
                "name": g.name,
                "type": f.type_name,
                "value_type": g.data.value_type(),
                "class": g.class.as_str(),
                "voxel_size": f.voxel_size,
                "transform": {
                    "map": g.transform.map_type(),
                    "matrix": g.transform.matrix().to_vec(),
                },
                "active_voxels": f.active,
                "leaf_count": f.leaves,
                "bbox_min": f.bbox.map(|b| b.0),
                "bbox_max": f.bbox.map(|b| b.1),
                "compression": f.compression,
                "half": s.half,
                "metadata": meta,
            })
        })
        .collect();
    let meta: serde_json::Map<String, Value> = file
        .metadata
        .iter()
        .map(|(k, v)| (k.clone(), meta_json(v)))
        .collect();
    json!({
        "file": path.display().to_string(),
        "version": file.version,
        "library_version": [file.library_version.0, file.library_version.1],
        "uuid": file.uuid,
        "metadata": meta,
        "grids": grids,
        "skipped": file.skipped.iter().map(|s| json!({"name": s.unique_name, "type": s.type_name})).collect::<Vec<_>>(),
    })
}

fn to_text(path: &std::path::Path, file: &VdbFile) -> String {
    use std::fmt::Write;
    let mut t = String::new();
    let _ = writeln!(
        t,
        "{}: VDB {}.{}/{}, {} grid(s)",
        path.display(),
        file.library_version.0,
        file.library_version.1,
        file.version,
        file.grids.len()
    );
    for (k, v) in &file.metadata {
        let _ = writeln!(t, "  {}: {}", escape(k), meta_text(v));
    }
    for (g, s) in file.grids.iter().zip(&file.storage) {
        let f = facts(g, s);
        let _ = writeln!(
            t,
            "\n{} ({}, {})",
            escape(&g.name),
            escape(&f.type_name),
            g.class
        );
        let vs = f.voxel_size;
        if vs[0] == vs[1] && vs[0] == vs[2] {
            let _ = writeln!(t, "  voxel size:    {}", vs[0]);
        } else {
            let _ = writeln!(t, "  voxel size:    {} x {} x {}", vs[0], vs[1], vs[2]);
        }
        let m = g.transform.matrix();
        let _ = writeln!(
            t,
            "  transform:     {} [{} {} {} | {} {} {} | {} {} {} | t {} {} {}]",
            g.transform.map_type(),
            m[0],
            m[1],
            m[2],
            m[4],
            m[5],
            m[6],
            m[8],
            m[9],
            m[10],
            m[12],
            m[13],
            m[14]
        );
        let _ = writeln!(t, "  active voxels: {}", f.active);
        let _ = writeln!(t, "  leaves:        {}", f.leaves);
        match f.bbox {
            Some((lo, hi)) => {
                let _ = writeln!(t, "  bounding box:  {lo:?} -> {hi:?}");
            }
            None => {
                let _ = writeln!(t, "  bounding box:  (empty)");
            }
        }
        let _ = writeln!(
            t,
            "  compression:   {}{}",
            f.compression,
            if s.half { ", half float" } else { "" }
        );
        for (k, v) in &g.metadata {
            let _ = writeln!(t, "  {}: {}", escape(k), meta_text(v));
        }
    }
    for s in &file.skipped {
        let _ = writeln!(
            t,
            "\n{} ({}): not loaded (unsupported type)",
            escape(&s.unique_name),
            escape(&s.type_name)
        );
    }
    t
}
