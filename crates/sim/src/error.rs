//! The one error type of the sim crate.

use std::path::PathBuf;

/// Everything that can go wrong while setting up or running a simulation, or writing and
/// merging its outputs.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A logic-set text (`S+H`, `none`, ...) could not be parsed.
    #[error("invalid logic set `{text}`: {reason}")]
    InvalidLogicSet {
        /// The text given.
        text: String,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// Two logics of one aircraft share a dimension.
    #[error("two {dimension} logics given for one aircraft; expected at most one per dimension")]
    DuplicateDimension {
        /// The dimension.
        dimension: &'static str,
    },
    /// A logic's advisory list is unusable.
    #[error("the {dimension} logic's advisories are unusable: {reason}")]
    BadAdvisories {
        /// The dimension.
        dimension: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A logic rejected a query.
    #[error("the {dimension} logic rejected a query: {message}")]
    Query {
        /// The dimension.
        dimension: &'static str,
        /// The logic's error, rendered.
        message: String,
    },
    /// A `--shard I/N` text could not be parsed or is out of range.
    #[error("invalid shard `{text}`: {reason}")]
    InvalidShard {
        /// The text given.
        text: String,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// A configuration value is out of range.
    #[error("invalid simulation setting `{field}` = {value}: expected {expected}")]
    InvalidConfig {
        /// The setting's name.
        field: &'static str,
        /// The value given, rendered.
        value: String,
        /// What was expected.
        expected: &'static str,
    },
    /// Tables in a directory do not fit the requested logic sets.
    #[error("tables in {dir}: {reason}")]
    Tables {
        /// The table directory.
        dir: PathBuf,
        /// What is wrong (missing or duplicated dimension, wrong kind of table, ...).
        reason: String,
    },
    /// A table or logic could not be loaded.
    #[error("cannot load table {path}: {message}")]
    TableLoad {
        /// The table file.
        path: PathBuf,
        /// The underlying error, rendered.
        message: String,
    },
    /// An encounter is unusable for simulation.
    #[error("encounter {id}: {reason}")]
    BadEncounter {
        /// The encounter's id.
        id: u64,
        /// What is wrong.
        reason: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying I/O error.
        source: std::io::Error,
    },
    /// A per-encounter CSV file is malformed or does not fit the others being merged.
    #[error("{path}: line {line}: {reason}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// The 1-based line number (1 = header).
        line: u64,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// A per-encounter CSV file of an older casx, without the per-dimension advisory columns.
    #[error(
        "{path}: line 1: a simulation CSV of an older casx, without the per-dimension advisory \
columns (`speed_changes` ... `vertical_alert_span_s`); fly the run again (delete the file)"
    )]
    OldRecordLayout {
        /// The file.
        path: PathBuf,
    },
    /// Shard files do not add up to one whole run.
    #[error("cannot merge: {reason}")]
    Merge {
        /// What is wrong.
        reason: String,
    },
}
