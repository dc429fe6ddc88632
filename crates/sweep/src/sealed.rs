//! Seals on reused outputs (issue 23): a run file is reused on resume only when its sidecar
//! `<file>.crc32`, written atomically after the file itself, holds the file's length and CRC-32.
//! A file that still parses after a truncation, a duplicated, shuffled or edited row, or a file
//! an interrupted writer left without its seal, is not trusted: the caller flies it again (a
//! local run) or refuses it by name (a step that cannot remake it).

use std::path::{Path, PathBuf};

use crate::error::{Result, SweepError};

/// The seal's file: `<path>.crc32`.
pub fn seal_path(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".crc32");
    PathBuf::from(name)
}

/// The seal's text for `bytes`: one line, `crc32 <8 hex digits> bytes <length>`.
fn seal_text(bytes: &[u8]) -> String {
    format!(
        "crc32 {:08x} bytes {}\n",
        crc32fast::hash(bytes),
        bytes.len()
    )
}

/// Writes the seal of the complete file at `path` (atomically, after the file is in place).
pub fn seal(path: &Path) -> Result<()> {
    let bytes = std::fs::read(path).map_err(|e| SweepError::io("reading", path, e))?;
    crate::store::write_atomic(&seal_path(path), seal_text(&bytes).as_bytes())
}

/// Whether the file at `path` is whole: `Ok(())`, or why it is not trusted (to report, naming
/// the file, and redo or refuse).
pub fn check(path: &Path) -> std::result::Result<(), String> {
    let seal = seal_path(path);
    let expected = match std::fs::read_to_string(&seal) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(format!(
                "has no seal {} (an older casx or an interrupted write)",
                seal.display()
            ));
        }
        Err(e) => return Err(format!("its seal {} cannot be read: {e}", seal.display())),
    };
    let bytes = std::fs::read(path).map_err(|e| format!("cannot be read: {e}"))?;
    if seal_text(&bytes) != expected {
        return Err(format!(
            "does not match its seal {} (a damaged or edited file)",
            seal.display()
        ));
    }
    Ok(())
}

/// [`check`] as an error naming the file, for a step that cannot remake it.
pub fn require(path: &Path) -> Result<()> {
    check(path).map_err(|reason| SweepError::Directory {
        path: path.to_path_buf(),
        reason: format!("{reason}; it is not reused: remove it and run the step that makes it"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sealed_file_checks_and_any_change_or_a_missing_seal_does_not() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.csv");
        std::fs::write(&path, b"index,x\n0,1\n1,2\n").unwrap();
        assert!(check(&path).unwrap_err().contains("has no seal"));
        seal(&path).unwrap();
        check(&path).unwrap();
        for damaged in [
            &b"index,x\n0,1\n"[..],
            b"index,x\n0,1\n1,2\n1,2\n",
            b"index,x\n1,2\n0,1\n",
            b"index,x\n0,1\n1,3\n",
        ] {
            std::fs::write(&path, damaged).unwrap();
            assert!(check(&path).unwrap_err().contains("does not match"));
        }
        std::fs::write(&path, b"index,x\n0,1\n1,2\n").unwrap();
        check(&path).unwrap();
        std::fs::write(seal_path(&path), b"crc32 00000000 bytes 16\n").unwrap();
        assert!(require(&path).unwrap_err().to_string().contains("run.csv"));
    }
}
