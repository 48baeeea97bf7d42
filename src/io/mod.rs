//! Output and input formats. Every writer goes through [`write_atomic`]: the file appears
//! complete under its name or not at all.

pub mod vdb;

use std::io::{self, BufWriter, Write};
use std::path::Path;

/// Writes a file through a temporary name in the same folder, then renames it into place.
/// On any error the temporary file is removed and `path` is left as it was.
pub fn write_atomic<F>(path: &Path, write: F) -> io::Result<()>
where
    F: FnOnce(&mut BufWriter<std::fs::File>) -> io::Result<()>,
{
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
        let f = std::fs::File::create(&tmp)?;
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

/// Removes the temporaries (`.NAME.tmp<pid>`, and a tiled build's `.NAME.tmp<pid>.<grid>`
/// spill files, grid one of `surface`, `color`, `part`, `density`) that an interrupted write
/// of `path` left behind: only names of exactly that form whose process is no longer running.
/// Without `/proc` (where liveness cannot be checked) nothing is removed.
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
        if ours && !Path::new("/proc").join(pid).exists() {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
