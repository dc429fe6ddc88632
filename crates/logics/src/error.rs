//! The one error type of the logics crate.

use std::path::PathBuf;

/// Everything that can go wrong while reading a logic configuration, building its MDP, or
/// querying a solved table online.
#[derive(Debug, thiserror::Error)]
pub enum LogicsError {
    /// The configuration file could not be read.
    #[error("cannot read logic configuration {path}: {source}")]
    Io {
        /// The file that could not be read.
        path: PathBuf,
        /// The underlying I/O error.
        source: std::io::Error,
    },
    /// The TOML text is malformed, has an unknown key, or a value of the wrong type. The message
    /// is toml's, which names the line, the column and the key.
    #[error("{source_name}: {message}")]
    Toml {
        /// The file name (or `preset NAME`) the text came from.
        source_name: String,
        /// toml's description of the problem (line, column, key, expected type).
        message: String,
    },
    /// A value parses but is inconsistent (unsorted cut points, probabilities not summing to 1, ...).
    #[error("{source_name}: key `{key}`: {reason}")]
    Invalid {
        /// The file name (or `preset NAME`) the configuration came from.
        source_name: String,
        /// The dotted key path of the offending value, e.g. `grid.r_ft.values[3]`.
        key: String,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// No built-in preset has this name.
    #[error("unknown logic preset `{name}` (known presets: {known})")]
    UnknownPreset {
        /// The requested name.
        name: String,
        /// The comma-separated list of built-in presets.
        known: String,
    },
    /// A grid or table operation of the mdp crate failed.
    #[error("{context}: {message}")]
    Mdp {
        /// What the logics crate was doing.
        context: String,
        /// The mdp crate's error, rendered.
        message: String,
    },
    /// The table does not carry a casx logic configuration, or it does not match the table.
    #[error("table {table}: {reason}")]
    NotALogicTable {
        /// The table (file name or `in-memory table`).
        table: String,
        /// What is missing or inconsistent.
        reason: String,
    },
    /// An online query was malformed (empty belief, wrong mask length, bad previous advisory).
    #[error("invalid query: {reason}")]
    Query {
        /// What is wrong with the query.
        reason: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = LogicsError> = std::result::Result<T, E>;
