//! Test helpers shared by the casx crates (dev-dependency only).
//!
//! The project's shared data (`../shared` next to the repository root) is present on developer
//! machines and in CI but not in a user's fresh clone. Tests that need it call [`shared_dir`]:
//! when the directory is absent they print why they skip and return `None`, unless the
//! environment variable `CASX_REQUIRE_SHARED=1` is set (as `.ci/run` does), in which case the
//! absence is a test failure.
#![forbid(unsafe_code)]

use std::path::PathBuf;

/// The repository root (the directory holding the workspace `Cargo.toml`).
pub fn repo_root() -> PathBuf {
    // crates/testutil -> repository root
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .and_then(|p| p.parent())
        .map(PathBuf::from)
        .expect("crates/testutil lives two levels below the repository root")
}

/// `../shared` relative to the repository root, or `None` (with a printed reason) when absent.
///
/// The location can be overridden with `CASX_SHARED_DIR`.
///
/// # Panics
/// When the directory is absent and `CASX_REQUIRE_SHARED=1`.
pub fn shared_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("CASX_SHARED_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join("..").join("shared"));
    if dir.join("data").is_dir() {
        return Some(dir);
    }
    let required = std::env::var("CASX_REQUIRE_SHARED").is_ok_and(|v| v == "1");
    assert!(
        !required,
        "CASX_REQUIRE_SHARED=1 but the shared data directory {} is absent",
        dir.display()
    );
    eprintln!(
        "skipping: shared data directory {} is absent (set CASX_SHARED_DIR or CASX_REQUIRE_SHARED=1)",
        dir.display()
    );
    None
}

/// A path inside `../shared`, or `None` (with a printed reason) when the shared directory is absent.
pub fn shared_path(relative: &str) -> Option<PathBuf> {
    shared_dir().map(|d| d.join(relative))
}

/// The encounter-model directory inside `../shared`.
pub fn encounter_model_dir() -> Option<PathBuf> {
    shared_path("data/encounter-models/mitll-em-model-manned-bayes")
}

pub mod chromium;
pub mod fuzz;
