//! The one atomic-write helper of the workspace: a file is written to a temporary sibling
//! (`tempfile`'s `.tmpXXXXXX`), made readable by the other users of a shared directory, synced
//! and renamed, so a file that exists is complete. The sharded solve, the sweep and study store
//! and the command line all write through it.

use std::io::Write;
use std::path::Path;

/// The directory a file is written in (`.` for a bare file name).
pub fn destination_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Writes `bytes` to `path` through a temporary sibling and a rename (replacing a file there).
pub fn write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let temp = finished_temp(path, bytes)?;
    temp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// [`write()`], unless `path` exists: then nothing is written and `false` is returned (another
/// writer got there first; the rename itself is the test, so two writers cannot both win).
pub fn write_new(path: &Path, bytes: &[u8]) -> std::io::Result<bool> {
    let temp = finished_temp(path, bytes)?;
    match temp.persist_noclobber(path) {
        Ok(_) => Ok(true),
        Err(e) if e.error.kind() == std::io::ErrorKind::AlreadyExists => Ok(false),
        Err(e) => Err(e.error),
    }
}

fn finished_temp(path: &Path, bytes: &[u8]) -> std::io::Result<tempfile::NamedTempFile> {
    let mut temp = tempfile::NamedTempFile::new_in(destination_dir(path))?;
    temp.write_all(bytes)?;
    // Readable by the other users of a shared work directory (tempfile creates 0600).
    let mut permissions = temp.as_file().metadata()?.permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut permissions, 0o644);
    temp.as_file().set_permissions(permissions)?;
    temp.as_file().sync_all()?;
    Ok(temp)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_is_replaced_whole_and_write_new_keeps_the_first() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        write(&path, b"one").unwrap();
        write(&path, b"two").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"two");
        assert!(!write_new(&path, b"three").unwrap());
        assert_eq!(std::fs::read(&path).unwrap(), b"two");
        assert!(write_new(&dir.path().join("b.txt"), b"b").unwrap());
        let mode = std::os::unix::fs::PermissionsExt::mode(
            &std::fs::metadata(&path).unwrap().permissions(),
        );
        assert_eq!(mode & 0o777, 0o644);
        // No temporary is left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }
}
