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
    /// A states CSV (`casx policy`'s input) has no readable header, or its answers could not
    /// be written.
    #[error("{doing} {file}: {reason}")]
    StatesCsv {
        /// What was being done (`reading the header of`, ...).
        doing: &'static str,
        /// The file, as named by the caller.
        file: String,
        /// What went wrong (the CSV reader's or writer's message).
        reason: String,
    },
    /// A states CSV lacks one of the table's query columns.
    #[error("{file}: missing column `{column}`; a {dimension:?} table needs the columns {columns}")]
    MissingStatesColumn {
        /// The file, as named by the caller.
        file: String,
        /// The first missing column.
        column: &'static str,
        /// The table's dimension.
        dimension: crate::online::Dimension,
        /// Every column the table needs, comma separated.
        columns: String,
    },
    /// Rows of a states CSV are invalid (nothing is returned for any row).
    #[error(
        "{file}: {} invalid row(s), nothing written:\n  {}",
        rows.len(),
        crate::states_csv::invalid_rows_text(rows)
    )]
    InvalidStates {
        /// The file, as named by the caller.
        file: String,
        /// Every invalid row, in file order.
        rows: Vec<crate::states_csv::InvalidRow>,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = LogicsError> = std::result::Result<T, E>;
