//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong reading models, generating encounters or reading/writing sets.
#[derive(Debug, thiserror::Error)]
pub enum EncounterError {
    /// A Bayesian-network model file does not follow the MIT LL format.
    #[error("{}:{line}: section `{section}`: expected {expected}", file.display())]
    ModelParse {
        /// The model file.
        file: PathBuf,
        /// 1-based line number (the section header's line when the section is missing or short).
        line: usize,
        /// The section being read (`labels_initial`, `N_transition`, ...).
        section: String,
        /// What was expected there (and what was found).
        expected: String,
    },
    /// A model file parsed but lacks a variable a construction needs.
    #[error("{}: model has no variable labelled `{label}` (needed for {purpose})", file.display())]
    MissingVariable {
        /// The model file.
        file: PathBuf,
        /// The label looked for.
        label: String,
        /// What it is needed for.
        purpose: String,
    },
    /// An I/O error on a named file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not an encounter-set file.
    #[error("{}: not a casx encounter-set file (first bytes {found:?}, expected {expected:?})", path.display())]
    BadMagic {
        /// The file.
        path: PathBuf,
        /// The bytes found.
        found: Vec<u8>,
        /// The magic expected.
        expected: Vec<u8>,
    },
    /// The file's format version is not supported.
    #[error("{}: encounter-set format version {found}; this build reads version {supported}", path.display())]
    UnsupportedVersion {
        /// The file.
        path: PathBuf,
        /// The version in the file.
        found: u32,
        /// The version this build reads and writes.
        supported: u32,
    },
    /// The file ended early.
    #[error("{}: truncated at byte {offset} while reading {what}", path.display())]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Byte offset where data ran out.
        offset: u64,
        /// What was being read.
        what: String,
    },
    /// The file's content is inconsistent (checksum, header, counts).
    #[error("{}: corrupt {what} at byte {offset}: {detail}", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// Byte offset of the bad item.
        offset: u64,
        /// What was being read.
        what: String,
        /// What is wrong.
        detail: String,
    },
    /// A writer was finished with a different number of encounters than its header announced.
    #[error(
        "encounter-set writer: header announces {announced} encounters but {written} were written"
    )]
    CountMismatch {
        /// Count in the header.
        announced: u64,
        /// Encounters written.
        written: u64,
    },
    /// A parameter of a generator is out of range.
    #[error("parameter `{name}` = {value}: expected {expected}")]
    InvalidParameter {
        /// Parameter name.
        name: String,
        /// The value given.
        value: String,
        /// What is allowed.
        expected: String,
    },
    /// The encounters asked of a set cannot be generated (the caller's `key` names the value:
    /// `first`, `n`).
    #[error("{key} {value}: {expected}")]
    SetRange {
        /// Which value is wrong.
        key: &'static str,
        /// The value given.
        value: u64,
        /// What is wrong and what is allowed.
        expected: String,
    },
    /// A model file is in none of the searched places and could not be downloaded.
    #[error(
        "encounter model file `{file}` not found (searched: {searched}); {reason}. Put the file \
         (from {url}) at {}, or pass --model-dir DIR / set CASX_MODEL_DIR to a directory holding it",
        cache_path.display()
    )]
    ModelNotFound {
        /// The file name.
        file: String,
        /// The directories searched, comma separated.
        searched: String,
        /// Why the download did not happen or failed.
        reason: String,
        /// Where the file can be downloaded.
        url: String,
        /// Where casx would store it (the per-user cache).
        cache_path: PathBuf,
    },
    /// A downloaded file's SHA-256 does not match the pinned value.
    #[error(
        "{file} from {url}: SHA-256 {found} does not match the pinned {expected}; the file was not stored"
    )]
    Checksum {
        /// The file name.
        file: String,
        /// Where it came from.
        url: String,
        /// Hash of the bytes received.
        found: String,
        /// The pinned hash.
        expected: String,
    },
    /// A DAIDALUS scenario file is malformed.
    #[error("{}:{line}: DAIDALUS scenario: expected {expected}", file.display())]
    Daidalus {
        /// The scenario file.
        file: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What was expected (and found).
        expected: String,
    },
    /// A set file would not fit in the free space where it is to be written.
    #[error(
        "{}: the set needs about {:.3} GB (estimated from sampled encounters), but only {:.3} GB are free there; ask for fewer encounters or write elsewhere",
        path.display(),
        *needed_bytes as f64 / 1e9,
        *available_bytes as f64 / 1e9
    )]
    InsufficientDisk {
        /// The set file.
        path: PathBuf,
        /// The estimated file size.
        needed_bytes: u64,
        /// Free bytes on its file system.
        available_bytes: u64,
    },
    /// CSV output failed.
    #[error("CSV output: {0}")]
    Csv(#[from] csv::Error),
}

impl EncounterError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}

/// Result alias of this crate.
pub type Result<T, E = EncounterError> = std::result::Result<T, E>;
