//! Files are written whole or not at all: write to a temporary file beside the target,
//! flush and sync it, then rename it over the target (rename is atomic on one file system).

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// The temporary name used while `path` is being written.
fn temp_path(path: &Path) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(format!(".tmp{}", std::process::id()));
    path.with_file_name(name)
}

/// Write a file atomically: `fill` writes the contents; only if it succeeds is the
/// finished file renamed into place. On error the temporary file is removed and any
/// previous file at `path` is left untouched.
pub fn write_atomic<F>(path: &Path, fill: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let tmp = temp_path(path);
    let result = (|| {
        let file = File::create(&tmp)?;
        let mut w = BufWriter::new(file);
        fill(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Write bytes atomically.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// Write `path` whole and keep its previous version as `prev`. The new contents are
/// written aside and synced; only then is the old file renamed to `prev` and the new one
/// renamed into place. At every moment a complete file exists at `path` or at `prev`.
pub fn write_rotating(path: &Path, prev: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp = temp_path(path);
    let result = (|| {
        let mut file = File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        if path.exists() {
            fs::rename(path, prev)?;
        }
        fs::rename(&tmp, path)?;
        sync_dir(path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Sync the directory holding `path`, so its renames survive a crash of the machine.
fn sync_dir(path: &Path) -> io::Result<()> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => File::open(dir)?.sync_all(),
        _ => Ok(()),
    }
}

/// Whether `name` is a temporary name of this module (`NAME.tmpPID`).
fn is_temporary_name(name: &str) -> bool {
    match name.rfind(".tmp") {
        Some(k) => {
            let pid = &name[k + 4..];
            !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit())
        }
        None => false,
    }
}

/// Remove the temporary files that a killed run left in `dir` (never the finished
/// files); returns how many were removed. A missing directory has none.
pub fn remove_stale_temporaries(dir: &Path) -> io::Result<usize> {
    let entries = match fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(0),
        Err(e) => return Err(e),
    };
    let mut removed = 0;
    for entry in entries {
        let entry = entry?;
        let stale =
            entry.file_type()?.is_file() && is_temporary_name(&entry.file_name().to_string_lossy());
        if stale {
            fs::remove_file(entry.path())?;
            removed += 1;
        }
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_write_keeps_previous_file() {
        let dir = std::env::temp_dir().join(format!("dfibsph-atomic-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.txt");
        write_bytes_atomic(&path, b"good").unwrap();
        let err = write_atomic(&path, |w| {
            w.write_all(b"half")?;
            Err(io::Error::other("crash mid-write"))
        });
        assert!(err.is_err());
        assert_eq!(fs::read(&path).unwrap(), b"good");
        assert!(!temp_path(&path).exists());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn rotation_keeps_the_previous_file_and_stale_temporaries_are_removed() {
        let dir = std::env::temp_dir().join(format!("dfibsph-rotate-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let (path, prev) = (dir.join("c.bin"), dir.join("c.prev.bin"));
        write_rotating(&path, &prev, b"one").unwrap();
        assert!(!prev.exists());
        write_rotating(&path, &prev, b"two").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"two");
        assert_eq!(fs::read(&prev).unwrap(), b"one");
        fs::write(dir.join("forces.csv.tmp123"), b"half").unwrap();
        fs::write(dir.join("notes.tmpx"), b"keep").unwrap();
        assert_eq!(remove_stale_temporaries(&dir).unwrap(), 1);
        assert!(dir.join("notes.tmpx").exists() && path.exists() && prev.exists());
        fs::remove_dir_all(&dir).unwrap();
    }
}
