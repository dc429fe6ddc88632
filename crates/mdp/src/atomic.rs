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

/// Refuses a destination that is neither a new path nor a regular file (a directory, a FIFO, a
/// device, a socket or a symbolic link): the rename would replace it, or fail after the work.
/// Every writer of an output file calls it, the command line before any work (issue 23). Also
/// refuses a path whose directory does not exist.
///
/// # Errors
/// [`std::io::ErrorKind::InvalidInput`] (or `NotFound` for the directory) naming the path and
/// what was expected.
pub fn check_destination(path: &Path) -> std::io::Result<()> {
    if let Ok(meta) = std::fs::symlink_metadata(path) {
        let kind = meta.file_type();
        if !kind.is_file() {
            use std::os::unix::fs::FileTypeExt;
            let what = if kind.is_dir() {
                "a directory"
            } else if kind.is_fifo() {
                "a FIFO"
            } else if kind.is_char_device() || kind.is_block_device() {
                "a device"
            } else if kind.is_symlink() {
                "a symbolic link"
            } else {
                "not a regular file"
            };
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!(
                    "{} is {what} (expected a new path or a regular file to replace)",
                    path.display()
                ),
            ));
        }
    }
    let dir = destination_dir(path);
    if !dir.is_dir() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            format!(
                "{}: the directory {} does not exist",
                path.display(),
                dir.display()
            ),
        ));
    }
    Ok(())
}

/// Writes `bytes` to `path` through a temporary sibling and a rename (replacing a file there).
pub fn write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    check_destination(path)?;
    let temp = finished_temp(path, bytes)?;
    temp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// [`write()`], unless `path` exists: then nothing is written and `false` is returned (another
/// writer got there first; the rename itself is the test, so two writers cannot both win).
pub fn write_new(path: &Path, bytes: &[u8]) -> std::io::Result<bool> {
    check_destination(path)?;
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

    #[test]
    fn a_destination_that_is_not_a_regular_file_or_a_new_path_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let sub = dir.path().join("sub");
        std::fs::create_dir(&sub).unwrap();
        let err = write(&sub, b"x").unwrap_err().to_string();
        assert!(
            err.contains("sub is a directory (expected a new path"),
            "{err}"
        );
        assert!(sub.is_dir());
        let fifo = dir.path().join("fifo");
        assert!(
            std::process::Command::new("mkfifo")
                .arg(&fifo)
                .status()
                .unwrap()
                .success()
        );
        let err = write(&fifo, b"x").unwrap_err().to_string();
        assert!(err.contains("fifo is a FIFO"), "{err}");
        let err = check_destination(Path::new("/dev/null"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("/dev/null is a device"), "{err}");
        let err = write(&dir.path().join("no/such/file"), b"x")
            .unwrap_err()
            .to_string();
        assert!(err.contains("the directory"), "{err}");
        check_destination(&dir.path().join("new")).unwrap();
        std::fs::write(dir.path().join("file"), b"old").unwrap();
        check_destination(&dir.path().join("file")).unwrap();
    }
}
