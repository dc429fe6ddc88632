//! The one error type of the sweep crate.

use std::path::PathBuf;

/// Everything that can go wrong planning, running or writing a sweep.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A vary specification (`KEY=VALUES`) is malformed (syntax, empty list, bad range).
    #[error("vary `{spec}`: {reason}")]
    VarySpec {
        /// The specification as given.
        spec: String,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// A setting cannot be applied to the logic: an unknown key, a value of the wrong type, or a
    /// value the configuration's own validation refuses.
    #[error("setting `{key}` = {value}: {reason}")]
    Setting {
        /// The dotted key path (`reward.alert_cost`).
        key: String,
        /// The value, as written.
        value: String,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// The sweep's options are inconsistent (no key varied, a zero-sized set, ...).
    #[error("{0}")]
    Options(String),
    /// The output directory holds another sweep, or a file in it is not what the plan expects.
    #[error("{path}: {reason}")]
    Directory {
        /// The offending directory or file.
        path: PathBuf,
        /// What is wrong and what to do.
        reason: String,
    },
    /// An operating-points file is malformed.
    #[error("operating points {source_name}: {reason}")]
    OperatingPoints {
        /// The file name (or `built-in paper`).
        source_name: String,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// Reading or writing a file failed.
    #[error("{what} {path}: {source}")]
    Io {
        /// What was being done (`writing`, `reading`, ...).
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// JSON (de)serialisation failed.
    #[error("{context}: {source}")]
    Json {
        /// What was being read or written.
        context: String,
        /// serde_json's error (line and column for a parse).
        source: serde_json::Error,
    },
    /// A logic configuration or table error.
    #[error(transparent)]
    Logics(#[from] casx_logics::LogicsError),
    /// An online setting for one run (`DIM.KEY=VALUE`) is malformed or cannot be set.
    #[error("`{text}`: {reason}")]
    OnlineSetting {
        /// The setting as given.
        text: String,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// A table file error.
    #[error(transparent)]
    Table(#[from] casx_mdp::error::MdpError),
    /// An encounter model or set error.
    #[error(transparent)]
    Encounters(#[from] casx_encounters::EncounterError),
    /// A simulation error.
    #[error(transparent)]
    Sim(#[from] casx_sim::SimError),
    /// A metrics or figure error.
    #[error(transparent)]
    Metrics(#[from] casx_metrics::MetricsError),
}

/// Shorthand for results of this crate.
pub type Result<T, E = SweepError> = std::result::Result<T, E>;

impl SweepError {
    pub(crate) fn io(what: &'static str, path: &std::path::Path, source: std::io::Error) -> Self {
        SweepError::Io {
            what,
            path: path.to_path_buf(),
            source,
        }
    }
}
