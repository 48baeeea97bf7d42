//! What every file writer shares, below the stages and the formats alike: the atomic write
//! (the file appears complete under its name or not at all) and the creator string the
//! formats record. The stages (mesh, pictures, charts) encode into any `impl Write`; their
//! path-level writers and `io` both write through here, so no stage depends on `io`.

/// The creator Whorl records in its files (`.vdb` metadata, EXR software name):
/// `whorl <version>`.
pub const CREATOR: &str = concat!("whorl ", env!("CARGO_PKG_VERSION"));

use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Writes a file through a temporary name in the same folder, then renames it into place.
/// On any error the temporary file is removed and `path` is left as it was.
///
/// Only regular files and new names are replaced atomically. A path naming a character
/// device or a FIFO (`-o /dev/null`, a named pipe) is written straight into, never replaced;
/// a symbolic link to a regular file keeps being a link and its target is replaced; any
/// other kind of file (a folder, a block device, a socket) is refused with an error.
pub fn write_atomic<F>(path: &Path, write: F) -> io::Result<()>
where
    F: FnOnce(&mut BufWriter<std::fs::File>) -> io::Result<()>,
{
    let target = match OutputKind::of(path)? {
        OutputKind::Stream => return write_stream(path, write),
        OutputKind::Regular(t) => t,
    };
    let path = target.as_path();
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path.file_name().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            "the output path has no file name",
        )
    })?;
    let tmp = dir.join(format!(
        ".{}.tmp{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        // A leftover of this pid (or anything planted under the name) is removed first, and
        // the temporary is created new: never written through someone else's link.
        let _ = std::fs::remove_file(&tmp);
        let f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)?;
        let mut w = BufWriter::new(f);
        write(&mut w)?;
        w.flush()?;
        w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// The folder for the temporaries of a write of `path`: the folder of the file that will be
/// replaced (a symbolic link's target), or the system's temporary folder when `path` names a
/// device or a FIFO (never `/dev`).
pub fn temporary_folder(path: &Path) -> PathBuf {
    let base = match OutputKind::of(path) {
        Ok(OutputKind::Stream) => return std::env::temp_dir(),
        Ok(OutputKind::Regular(t)) => t,
        Err(_) => path.to_path_buf(),
    };
    match base.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// What an output path names, as far as writing it goes.
enum OutputKind {
    /// A character device or a FIFO: written into as it is.
    Stream,
    /// A regular file or a new name: replaced atomically under this path (a symbolic link's
    /// final target, so the link stays a link).
    Regular(PathBuf),
}

impl OutputKind {
    fn of(path: &Path) -> io::Result<OutputKind> {
        use std::os::unix::fs::FileTypeExt;
        let link = match std::fs::symlink_metadata(path) {
            Ok(m) => m,
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                return Ok(OutputKind::Regular(path.to_path_buf()));
            }
            Err(e) => return Err(e),
        };
        let meta = if link.file_type().is_symlink() {
            match std::fs::metadata(path) {
                Ok(m) => m,
                // A dangling link: its target would be a new file, but writing through a
                // dangling link is how files get planted elsewhere; refuse.
                Err(e) if e.kind() == io::ErrorKind::NotFound => {
                    return Err(io::Error::new(
                        io::ErrorKind::InvalidInput,
                        format!("{} is a symbolic link to nothing", path.display()),
                    ));
                }
                Err(e) => return Err(e),
            }
        } else {
            link.clone()
        };
        let t = meta.file_type();
        if t.is_file() {
            let target = if link.file_type().is_symlink() {
                std::fs::canonicalize(path)?
            } else {
                path.to_path_buf()
            };
            return Ok(OutputKind::Regular(target));
        }
        if t.is_char_device() || t.is_fifo() {
            return Ok(OutputKind::Stream);
        }
        let what = if t.is_dir() {
            "a folder"
        } else if t.is_block_device() {
            "a block device"
        } else if t.is_socket() {
            "a socket"
        } else {
            "not a regular file"
        };
        Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{} is {what}: refusing to write over it", path.display()),
        ))
    }
}

/// Writes into an existing character device or FIFO, without creating, truncating or
/// renaming anything there (and without `fsync`, which such files do not support). Writers
/// may seek (the `.vdb` writer does), which a pipe cannot: the bytes go to an unnamed
/// temporary file in the system's temporary folder first, then are copied into `path`, so
/// a failed write sends nothing.
fn write_stream<F>(path: &Path, write: F) -> io::Result<()>
where
    F: FnOnce(&mut BufWriter<std::fs::File>) -> io::Result<()>,
{
    use std::io::{Seek, SeekFrom};
    let tmp = std::env::temp_dir().join(format!(".whorl-stream{}", std::process::id()));
    let _ = std::fs::remove_file(&tmp);
    let f = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create_new(true)
        .open(&tmp)?;
    // Unnamed from now on: the open handle keeps it until it is closed.
    let _ = std::fs::remove_file(&tmp);
    let mut w = BufWriter::new(f);
    write(&mut w)?;
    let mut f = w.into_inner().map_err(|e| e.into_error())?;
    f.seek(SeekFrom::Start(0))?;
    let mut out = std::fs::OpenOptions::new().write(true).open(path)?;
    io::copy(&mut f, &mut out)?;
    out.flush()
}

/// Removes the temporaries (`.NAME.tmp<pid>`, and a tiled build's `.NAME.tmp<pid>.<grid>`
/// spill files, grid one of `surface`, `color`, `part`, `density`) that an interrupted write
/// of `path` left behind: only names of exactly that form whose process is no longer running
/// (gone, or a zombie: a killed writer that no parent has reaped yet never writes again; a
/// container's first process need not reap orphans at all). Without `/proc` (where liveness
/// cannot be checked) nothing is removed.
pub fn remove_stale_temporaries(path: &Path) {
    let (Some(dir), Some(name)) = (path.parent(), path.file_name()) else {
        return;
    };
    if !Path::new("/proc/self").exists() {
        return;
    }
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let prefix = format!(".{}.tmp", name.to_string_lossy());
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let file = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = file.strip_prefix(&prefix) else {
            continue;
        };
        let (pid, grid) = match rest.split_once('.') {
            Some((p, g)) => (p, Some(g)),
            None => (rest, None),
        };
        let ours = !pid.is_empty()
            && pid.bytes().all(|b| b.is_ascii_digit())
            && grid.is_none_or(|g| ["surface", "color", "part", "density"].contains(&g));
        if ours && !process_alive(pid) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Whether the process `pid` (decimal digits) exists and is not a zombie: its
/// `/proc/PID/stat` can be read and its state (the field after the parenthesised command
/// name, which may itself hold spaces and parentheses) is not `Z` or `X`.
fn process_alive(pid: &str) -> bool {
    let Ok(stat) = std::fs::read_to_string(Path::new("/proc").join(pid).join("stat")) else {
        return false;
    };
    let state = stat
        .rfind(')')
        .and_then(|i| stat[i + 1..].split_whitespace().next());
    !matches!(state, Some("Z" | "X" | "x"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A killed writer that is not yet reaped (a zombie) counts as gone: its temporary is
    /// removed. The child here stays a zombie until `wait`, since this process is its parent.
    #[test]
    fn temporaries_of_zombies_are_stale() {
        let dir = tempfile::tempdir().unwrap();
        let mut child = std::process::Command::new("sleep")
            .arg("30")
            .spawn()
            .unwrap();
        let pid = child.id().to_string();
        let tmp = dir.path().join(format!(".z.vdb.tmp{pid}"));
        std::fs::write(&tmp, b"x").unwrap();
        remove_stale_temporaries(&dir.path().join("z.vdb"));
        assert!(tmp.exists(), "removed while its writer runs");
        child.kill().unwrap();
        // The state turns to Z once the kill is delivered (bounded wait: 10 s).
        let t0 = std::time::Instant::now();
        while process_alive(&pid) {
            assert!(
                t0.elapsed().as_secs() < 10,
                "pid {pid} never became a zombie"
            );
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        assert!(Path::new("/proc").join(&pid).exists(), "still a zombie");
        remove_stale_temporaries(&dir.path().join("z.vdb"));
        assert!(!tmp.exists(), "a zombie's temporary is stale");
        child.wait().unwrap();
    }

    #[test]
    fn stale_temporaries_of_dead_processes_only() {
        let dir = tempfile::tempdir().unwrap();
        // 9999999 is above Linux's largest pid (2^22), so never a running process.
        let dead = [".a.vdb.tmp9999999", ".a.vdb.tmp9999999.surface"];
        let own = format!(".a.vdb.tmp{}.color", std::process::id());
        let keep = [
            "a.vdb",
            ".a.vdb.tmp~",
            ".a.vdb.tmp9999999.bak",
            ".a.vdb.tmp.swp",
            ".b.vdb.tmp9999999",
            own.as_str(),
        ];
        for f in dead.iter().chain(&keep) {
            std::fs::write(dir.path().join(f), b"x").unwrap();
        }
        remove_stale_temporaries(&dir.path().join("a.vdb"));
        let mut left: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        let mut want: Vec<String> = keep.iter().map(|s| s.to_string()).collect();
        want.sort();
        assert_eq!(left, want);
    }

    #[test]
    fn failed_writes_leave_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.txt");
        write_atomic(&p, |w| w.write_all(b"hello")).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"hello");
        let r = write_atomic(&p, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("boom"))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"hello", "old file untouched");
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            1,
            "no temporary left"
        );
    }
}
