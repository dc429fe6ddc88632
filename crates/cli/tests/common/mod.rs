//! The set-up the flight commands' tests share (`casx simulate`, `casx trace`, `casx stress`):
//! the real binary run for its output or its error, and solved tiny tables beside a generated
//! encounter set. Each test crate uses what it needs.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

/// The `casx` binary under test.
pub fn casx() -> Command {
    Command::new(env!("CARGO_BIN_EXE_casx"))
}

/// Runs `casx args`, which must succeed; returns its stdout.
pub fn run_ok(args: &[&str]) -> String {
    let out = casx().args(args).output().expect("run casx");
    assert!(
        out.status.success(),
        "casx {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Runs `casx args`, which must fail with exit code 2 (an error); returns its stderr.
pub fn run_err(args: &[&str]) -> String {
    let out = casx().args(args).output().expect("run casx");
    assert_eq!(
        out.status.code(),
        Some(2),
        "casx {args:?} should fail with exit code 2: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A temporary directory with the presets `tables` (preset, file name) solved into `tables/`
/// and the set `casx encounters generate GENERATE` writes to `headon.casxe`; returns the
/// directory, the tables' directory and the set.
pub fn tables_and_set(
    tables: &[(&str, &str)],
    generate: &[&str],
) -> (tempfile::TempDir, PathBuf, PathBuf) {
    let dir = tempfile::tempdir().expect("tempdir");
    let table_dir = dir.path().join("tables");
    std::fs::create_dir(&table_dir).expect("mkdir");
    for (preset, file) in tables {
        let out = table_dir.join(file);
        run_ok(&["solve", "--logic", preset, "--out", out.to_str().unwrap()]);
    }
    let set = dir.path().join("headon.casxe");
    let mut args = vec!["encounters", "generate"];
    args.extend_from_slice(generate);
    args.extend_from_slice(&["--out", set.to_str().unwrap()]);
    run_ok(&args);
    (dir, table_dir, set)
}
