//! Finding the MIT LL model files on a user's machine, and downloading them (pinned commit,
//! SHA-256 verified) into the per-user cache when they are nowhere else.

use std::io::Read;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use crate::error::{EncounterError, Result};

/// One published model file: name and pinned SHA-256 (from `encounter-models/SOURCE.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelFileSpec {
    /// File name (under `model/` in the MIT LL repository).
    pub name: &'static str,
    /// SHA-256 of the file at the pinned commit (lowercase hex).
    pub sha256: &'static str,
    /// Size in bytes.
    pub bytes: u64,
}

/// The model files casx knows, with their pinned hashes.
pub const MODEL_FILES: [ModelFileSpec; 5] = [
    ModelFileSpec {
        name: "cor_v1.txt",
        sha256: "6a91bdf20bc73cc28d875dc2f709236c8fc712dfad3f9b1a426062c5a8df1e09",
        bytes: 72_780,
    },
    ModelFileSpec {
        name: "uncor_1200code_v1.txt",
        sha256: "660805a47d15100869d28428f20f86222f563585e591148feaa71ff4274cdf29",
        bytes: 167_420,
    },
    ModelFileSpec {
        name: "uncor_1200code_v2p1.txt",
        sha256: "24704dd14e5ff5df0291fa3ded567322d4ec5aa1c7ad4ca64392bfe69e80c4ee",
        bytes: 539_472,
    },
    ModelFileSpec {
        name: "uncor_1200only_rotorcraft_v1p2.txt",
        sha256: "8556f14eab7117592439d4ed8c6e9551def98ef57aa62f1155772a447b75b34c",
        bytes: 554_804,
    },
    ModelFileSpec {
        name: "uncor_1200exclude_rotorcraft_v1p2.txt",
        sha256: "020d34e9361b1dcb35b4926234f2e9bd9c5f31c9d5e6de6c6de227aff156e376",
        bytes: 575_286,
    },
];

/// MIT LL's repository at the pinned commit; files are under `<base>/<name>`.
pub const DEFAULT_MODEL_BASE_URL: &str = "https://raw.githubusercontent.com/Airspace-Encounter-Models/em-model-manned-bayes/55bcfd688e5abe7c0288db6fa5cda91edb308cb2/model";

/// The shared-data layout of this repository, relative to a directory above the checkout.
const SHARED_MODEL_SUBDIR: &str = "shared/data/encounter-models/mitll-em-model-manned-bayes";

/// Where a model file was found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ModelSource {
    /// Found at this path.
    Found(PathBuf),
    /// Downloaded from `url`, verified and stored at `path`.
    Downloaded {
        /// Where it was stored (in the cache).
        path: PathBuf,
        /// Where it came from.
        url: String,
    },
}

impl ModelSource {
    /// The file's path.
    pub fn path(&self) -> &Path {
        match self {
            ModelSource::Found(p) => p,
            ModelSource::Downloaded { path, .. } => path,
        }
    }
}

/// The search order for model files: an explicit directory, `$CASX_MODEL_DIR`, this
/// repository's `../shared` layout (from the current directory and from the executable), the
/// per-user cache; then a download into the cache.
#[derive(Debug, Clone)]
pub struct ModelLocator {
    /// Directories searched in order (each may hold the file directly or under
    /// `mitll-em-model-manned-bayes/`).
    pub search_dirs: Vec<PathBuf>,
    /// The per-user cache (searched last, and where downloads go).
    pub cache_dir: PathBuf,
    /// Base URL of the pinned repository (`CASX_MODEL_BASE_URL` overrides the default).
    pub base_url: String,
    /// Whether a missing file may be downloaded.
    pub allow_download: bool,
}

impl ModelLocator {
    /// The standard locator: `explicit_dir` (`--model-dir`) alone when given (no other place is
    /// searched and nothing is downloaded); otherwise `$CASX_MODEL_DIR`, then `../shared/...`
    /// relative to the current directory and to each ancestor of the executable, then the cache
    /// (`$XDG_CACHE_HOME/casx/models` or `~/.cache/casx/models`), then a download.
    pub fn standard(explicit_dir: Option<&Path>) -> Self {
        let mut search_dirs = Vec::new();
        if let Some(d) = explicit_dir {
            // A directory the user named is authoritative: a missing file there is an error
            // (most likely a wrong path), not a reason to look elsewhere or to download.
            return Self {
                search_dirs: vec![d.to_path_buf()],
                cache_dir: d.to_path_buf(),
                base_url: DEFAULT_MODEL_BASE_URL.to_string(),
                allow_download: false,
            };
        }
        if let Some(d) = std::env::var_os("CASX_MODEL_DIR").filter(|d| !d.is_empty()) {
            search_dirs.push(PathBuf::from(d));
        }
        if let Ok(cwd) = std::env::current_dir() {
            search_dirs.push(cwd.join("..").join(SHARED_MODEL_SUBDIR));
            search_dirs.push(cwd.join(SHARED_MODEL_SUBDIR));
        }
        if let Ok(exe) = std::env::current_exe() {
            // target/<profile>/casx inside a checkout: the checkout's parent holds `shared/`.
            for ancestor in exe.ancestors().skip(1).take(5) {
                if ancestor.join("Cargo.toml").is_file() {
                    search_dirs.push(ancestor.join("..").join(SHARED_MODEL_SUBDIR));
                }
            }
        }
        let cache_dir = std::env::var_os("XDG_CACHE_HOME")
            .filter(|d| !d.is_empty())
            .map(PathBuf::from)
            .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
            .unwrap_or_else(std::env::temp_dir)
            .join("casx")
            .join("models");
        let base_url = std::env::var("CASX_MODEL_BASE_URL")
            .ok()
            .filter(|u| !u.is_empty())
            .unwrap_or_else(|| DEFAULT_MODEL_BASE_URL.to_string());
        Self {
            search_dirs,
            cache_dir,
            base_url,
            allow_download: std::env::var("CASX_OFFLINE").map_or(true, |v| v != "1"),
        }
    }

    /// Finds `file` (one of [`MODEL_FILES`] for downloads; any name is searched), downloading it
    /// into the cache when it is nowhere else.
    pub fn locate(&self, file: &str) -> Result<ModelSource> {
        for dir in self
            .search_dirs
            .iter()
            .chain(std::iter::once(&self.cache_dir))
        {
            for candidate in [
                dir.join(file),
                dir.join("mitll-em-model-manned-bayes").join(file),
            ] {
                if candidate.is_file() {
                    return Ok(ModelSource::Found(candidate));
                }
            }
        }
        let url = format!("{}/{file}", self.base_url.trim_end_matches('/'));
        let not_found = |reason: String| EncounterError::ModelNotFound {
            file: file.to_string(),
            searched: self
                .search_dirs
                .iter()
                .chain(std::iter::once(&self.cache_dir))
                .map(|d| d.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
            reason,
            url: url.clone(),
            cache_path: self.cache_dir.join(file),
        };
        let Some(spec) = MODEL_FILES.iter().find(|s| s.name == file) else {
            return Err(not_found(
                "it is not one of the pinned MIT LL model files, so it is not downloaded".into(),
            ));
        };
        if !self.allow_download {
            return Err(not_found(
                "downloads are disabled (CASX_OFFLINE=1, or --model-dir named the only place to look)".into(),
            ));
        }
        let bytes =
            download(&url).map_err(|reason| not_found(format!("the download failed: {reason}")))?;
        let found = hex(&Sha256::digest(&bytes));
        if found != spec.sha256 {
            return Err(EncounterError::Checksum {
                file: file.to_string(),
                url,
                found,
                expected: spec.sha256.to_string(),
            });
        }
        std::fs::create_dir_all(&self.cache_dir)
            .map_err(|e| EncounterError::io(&self.cache_dir, e))?;
        let mut temp = tempfile::NamedTempFile::new_in(&self.cache_dir)
            .map_err(|e| EncounterError::io(&self.cache_dir, e))?;
        std::io::Write::write_all(&mut temp, &bytes)
            .map_err(|e| EncounterError::io(temp.path(), e))?;
        let path = self.cache_dir.join(file);
        crate::file::make_readable(temp.as_file()).map_err(|e| EncounterError::io(&path, e))?;
        temp.persist(&path)
            .map_err(|e| EncounterError::io(&path, e.error))?;
        Ok(ModelSource::Downloaded { path, url })
    }
}

fn download(url: &str) -> std::result::Result<Vec<u8>, String> {
    let agent: ureq::Agent = ureq::Agent::config_builder()
        .timeout_global(Some(std::time::Duration::from_secs(60)))
        .build()
        .into();
    let response = agent.get(url).call().map_err(|e| e.to_string())?;
    let mut bytes = Vec::new();
    response
        .into_body()
        .into_reader()
        .take(64 << 20)
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    Ok(bytes)
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 (lowercase hex) of a file.
pub fn file_sha256(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| EncounterError::io(path, e))?;
    Ok(hex(&Sha256::digest(&bytes)))
}
