//! `--out` refuses anything that is not a regular file or a new path (issue 23), in every
//! command that writes a file, before any work: a directory, a FIFO and a device are left as
//! they are (as root, the rename that completes a write would have replaced them).

use std::process::Command;

const CASX: &str = env!("CARGO_BIN_EXE_casx");

#[test]
fn special_files_and_directories_are_refused_as_outputs() {
    let dir = tempfile::TempDir::new().unwrap();
    let fifo = dir.path().join("fifo");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let sub = dir.path().join("sub");
    std::fs::create_dir(&sub).unwrap();
    let (fifo, sub) = (fifo.to_str().unwrap(), sub.to_str().unwrap());
    let table = dir.path().join("t.casxq");
    let table = table.to_str().unwrap();
    let solved = Command::new(CASX)
        .args(["solve", "--logic", "speed-tiny", "--out", table])
        .output()
        .unwrap();
    assert!(solved.status.success(), "{solved:?}");
    let states = dir.path().join("states.csv");
    std::fs::write(&states, "r_ft\n1000\n").unwrap();
    let states = states.to_str().unwrap();
    for (target, what) in [
        (fifo, "is a FIFO"),
        (sub, "is a directory"),
        ("/dev/null", "is a device"),
    ] {
        for args in [
            vec!["solve", "--logic", "speed-tiny", "--out", target],
            vec!["table", "export", table, "--npy", target],
            vec![
                "policy", "--table", table, "--states", states, "--out", target,
            ],
            vec!["merge", "--out", target, table],
        ] {
            let out = Command::new(CASX).args(&args).output().unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
            assert!(
                stderr.contains(&format!(
                    "{target} {what} (expected a new path or a regular file"
                )),
                "{args:?}: {stderr}"
            );
        }
    }
    assert!(
        std::fs::symlink_metadata(fifo)
            .unwrap()
            .file_type()
            .is_fifo_like()
    );
    assert!(std::path::Path::new(sub).is_dir());
}

trait FifoLike {
    fn is_fifo_like(&self) -> bool;
}

impl FifoLike for std::fs::FileType {
    fn is_fifo_like(&self) -> bool {
        std::os::unix::fs::FileTypeExt::is_fifo(self)
    }
}
