//! [`Outputs`]: the files a command reads and writes, checked once before any work starts.
//!
//! A command fills one set with its inputs and its outputs (each with the formats its
//! extension may name), then calls [`Outputs::check`]. The check refuses, before anything is
//! built or written:
//! - an output whose extension names no format the command writes;
//! - an output in a folder that is not a folder, or that cannot be created or written to
//!   (the nearest existing ancestor is probed with a file created and removed at once);
//! - an output that is a folder or another file kind [`super::write_atomic`] refuses;
//! - an output that is also an input, or two outputs that are one file: paths are compared
//!   canonically (links and `..` resolved) and existing files also by device and inode, so
//!   two names of one file (a hard link) are caught too.
//!
//! Devices and FIFOs (`-o /dev/null`) are written into, never replaced, so they may be named
//! more than once and are never an overlap.

use std::path::{Component, Path, PathBuf};

/// Why a set of inputs and outputs was refused.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct OutputError(pub String);

/// One output of a command.
struct Output {
    role: String,
    path: PathBuf,
    formats: Vec<String>,
}

/// The inputs and outputs of one command (see the module doc).
#[derive(Default)]
pub struct Outputs {
    inputs: Vec<(String, PathBuf)>,
    outputs: Vec<Output>,
}

/// What identifies a file: its canonical path, and device and inode when it exists.
#[derive(Clone, Debug, PartialEq)]
struct Identity {
    canonical: PathBuf,
    inode: Option<(u64, u64)>,
    stream: bool,
}

impl Identity {
    fn same(&self, other: &Identity) -> bool {
        if self.stream || other.stream {
            return false;
        }
        self.canonical == other.canonical
            || matches!((self.inode, other.inode), (Some(a), Some(b)) if a == b)
    }
}

impl Outputs {
    /// An empty set.
    pub fn new() -> Outputs {
        Outputs::default()
    }

    /// Adds an input file (`role` names it in errors, e.g. "the scene"). A path that does
    /// not exist is kept too: an output of that name would still overwrite what the
    /// command is about to read.
    pub fn input(&mut self, role: &str, path: impl AsRef<Path>) -> &mut Outputs {
        self.inputs
            .push((role.to_string(), path.as_ref().to_path_buf()));
        self
    }

    /// Adds an input when there is one.
    pub fn maybe_input(&mut self, role: &str, path: Option<impl AsRef<Path>>) -> &mut Outputs {
        if let Some(p) = path {
            self.input(role, p);
        }
        self
    }

    /// Adds an output file whose extension must be one of `formats` (lower case, without
    /// the dot; empty: any name).
    pub fn output(&mut self, role: &str, path: impl AsRef<Path>, formats: &[&str]) -> &mut Outputs {
        self.outputs.push(Output {
            role: role.to_string(),
            path: path.as_ref().to_path_buf(),
            formats: formats.iter().map(|f| f.to_string()).collect(),
        });
        self
    }

    /// Adds an output when there is one.
    pub fn maybe_output(
        &mut self,
        role: &str,
        path: Option<impl AsRef<Path>>,
        formats: &[&str],
    ) -> &mut Outputs {
        if let Some(p) = path {
            self.output(role, p, formats);
        }
        self
    }

    /// Checks the whole set (see the module doc); on failure nothing was created.
    pub fn check(&self) -> Result<(), OutputError> {
        let mut seen: Vec<(String, &Path, Identity)> = Vec::new();
        for (role, path) in &self.inputs {
            seen.push((role.clone(), path, identity(path)));
        }
        let first_output = seen.len();
        for o in &self.outputs {
            check_format(o)?;
            check_place(o)?;
            let id = identity(&o.path);
            for (k, (role, path, other)) in seen.iter().enumerate() {
                if id.same(other) {
                    let what = if k < first_output {
                        "would overwrite"
                    } else {
                        "is the same file as"
                    };
                    return Err(OutputError(format!(
                        "{} {} {what} {role} {}",
                        o.role,
                        o.path.display(),
                        path.display()
                    )));
                }
            }
            seen.push((o.role.clone(), &o.path, id));
        }
        Ok(())
    }
}

/// The extension of `o` is one of its formats.
fn check_format(o: &Output) -> Result<(), OutputError> {
    if o.formats.is_empty() {
        return Ok(());
    }
    let ext = o
        .path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    if ext.as_ref().is_some_and(|e| o.formats.contains(e)) {
        return Ok(());
    }
    let list: Vec<String> = o.formats.iter().map(|f| format!(".{f}")).collect();
    Err(OutputError(format!(
        "{} {}: unknown format {} (expected {})",
        o.role,
        o.path.display(),
        ext.map_or_else(|| "(no extension)".to_string(), |e| format!("'.{e}'")),
        list.join(", ")
    )))
}

/// `o` names a file that can be written: not a folder, in a folder that exists or can be
/// created, and whose nearest existing ancestor accepts new files.
fn check_place(o: &Output) -> Result<(), OutputError> {
    use std::os::unix::fs::FileTypeExt;
    let err = |what: String| OutputError(format!("{} {}: {what}", o.role, o.path.display()));
    if o.path.file_name().is_none() {
        return Err(err("the path has no file name".into()));
    }
    if let Ok(m) = std::fs::metadata(&o.path) {
        let t = m.file_type();
        if t.is_char_device() || t.is_fifo() {
            return Ok(());
        }
        if !t.is_file() {
            return Err(err(
                "is not a regular file (a folder or a block device): refusing to replace it".into(),
            ));
        }
    }
    let parent = match o.path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut dir = parent.as_path();
    loop {
        match std::fs::metadata(dir) {
            Ok(m) if m.is_dir() => break,
            Ok(_) => {
                return Err(err(format!(
                    "{} is not a folder, so the folder {} cannot be made",
                    dir.display(),
                    parent.display()
                )));
            }
            Err(_) => match dir.parent() {
                Some(d) if !d.as_os_str().is_empty() => dir = d,
                _ => {
                    dir = Path::new(".");
                    break;
                }
            },
        }
    }
    let probe = dir.join(format!(".whorl-probe{}", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(()),
        Err(e) => Err(err(format!(
            "cannot write in the folder {}: {e}",
            dir.display()
        ))),
    }
}

/// The identity of `path` (see [`Identity`]).
fn identity(path: &Path) -> Identity {
    use std::os::unix::fs::{FileTypeExt, MetadataExt};
    let meta = std::fs::metadata(path).ok();
    let stream = meta
        .as_ref()
        .is_some_and(|m| m.file_type().is_char_device() || m.file_type().is_fifo());
    Identity {
        canonical: canonical(path),
        inode: meta.map(|m| (m.dev(), m.ino())),
        stream,
    }
}

/// `path` made absolute with links resolved as far as it exists, the rest normalised
/// lexically (`.` dropped, `..` popped).
fn canonical(path: &Path) -> PathBuf {
    if let Ok(c) = std::fs::canonicalize(path) {
        return c;
    }
    let abs = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir()
            .unwrap_or_else(|_| PathBuf::from("/"))
            .join(path)
    };
    // The longest existing prefix, canonicalised, then the remaining components.
    let comps: Vec<Component> = abs.components().collect();
    for split in (0..comps.len()).rev() {
        let head: PathBuf = comps[..split].iter().collect();
        if let Ok(mut c) = std::fs::canonicalize(&head) {
            for comp in &comps[split..] {
                match comp {
                    Component::ParentDir => {
                        c.pop();
                    }
                    Component::CurDir => {}
                    other => c.push(other.as_os_str()),
                }
            }
            return c;
        }
    }
    abs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_places_and_overlaps() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::write(d.join("in.vdb"), b"x").unwrap();
        std::fs::hard_link(d.join("in.vdb"), d.join("alias.vdb")).unwrap();
        let ok = Outputs::new()
            .input("the input", d.join("in.vdb"))
            .output("the mesh", d.join("new/deeper/m.PLY"), &["ply", "obj"])
            .check();
        assert!(ok.is_ok(), "{ok:?}");
        assert!(!d.join("new").exists(), "the check creates nothing");
        let cases = [
            (d.join("m.vdb"), "unknown format"),
            (d.join("in.vdb"), "would overwrite"),
            (d.join("sub/../in.vdb"), "would overwrite"),
            (d.join("alias.vdb"), "would overwrite"),
            (d.join("in.vdb/m.ply"), "not a folder"),
        ];
        for (out, want) in cases {
            let fmts: &[&str] = if want == "unknown format" {
                &["ply"]
            } else {
                &[]
            };
            let e = Outputs::new()
                .input("the input", d.join("in.vdb"))
                .output("the output", &out, fmts)
                .check()
                .unwrap_err()
                .to_string();
            assert!(e.contains(want), "{}: {e}", out.display());
        }
        let e = Outputs::new()
            .output("-o", d.join("a.png"), &[])
            .output("--exr", d.join("./a.png"), &[])
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.contains("is the same file as"), "{e}");
        let e = Outputs::new()
            .output("the output", d, &[])
            .check()
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a regular file"), "{e}");
    }
}
