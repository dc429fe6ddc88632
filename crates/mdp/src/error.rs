//! The one error type of `casx-mdp`.

use std::path::PathBuf;

/// Everything that can go wrong in `casx-mdp`: invalid grids, solver refusals, bad table files.
#[derive(Debug, thiserror::Error)]
pub enum MdpError {
    /// An axis was given no cut points.
    #[error("axis `{axis}`: no cut points (expected at least one)")]
    EmptyAxis {
        /// Axis name.
        axis: String,
    },
    /// A cut point is NaN or infinite.
    #[error("axis `{axis}`: cut point {index} is {value} (expected a finite number)")]
    NonFiniteCut {
        /// Axis name.
        axis: String,
        /// Position of the offending cut point.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// Cut points are not strictly increasing.
    #[error(
        "axis `{axis}`: cut point {index} ({value}) is not greater than cut point {} ({previous}); \
         cut points must be strictly increasing",
        index - 1
    )]
    NotIncreasing {
        /// Axis name.
        axis: String,
        /// Position of the offending cut point.
        index: usize,
        /// The offending value.
        value: f64,
        /// The value just before it.
        previous: f64,
    },
    /// A grid was given no axes or more than [`crate::model::MAX_AXES`].
    #[error("a grid needs between 1 and {max} axes, got {got}")]
    AxisCount {
        /// Number of axes given.
        got: usize,
        /// The limit.
        max: usize,
    },
    /// The number of grid points overflows the index type.
    #[error("grid has too many points ({axes}): the product overflows {limit}")]
    GridTooLarge {
        /// Axis sizes, for the message.
        axes: String,
        /// The limit that was exceeded.
        limit: u64,
    },
    /// A multi-index or coordinate vector has the wrong number of entries.
    #[error("{what}: expected {expected} entries, got {got}")]
    DimensionMismatch {
        /// What was being passed.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A per-axis index is out of range.
    #[error("axis `{axis}`: index {index} out of range (axis has {len} points)")]
    IndexOutOfRange {
        /// Axis name.
        axis: String,
        /// The offending index.
        index: usize,
        /// Axis length.
        len: usize,
    },
    /// A solver option is invalid.
    #[error("invalid solver option `{option}`: {reason}")]
    InvalidOption {
        /// Option name.
        option: &'static str,
        /// What is wrong and what is expected.
        reason: String,
    },
    /// The MDP is inconsistent (wrong action count, bad successor samples, ...).
    #[error("invalid MDP: {reason}")]
    InvalidMdp {
        /// What is wrong.
        reason: String,
    },
    /// The solve would need more memory than allowed.
    #[error(
        "the solve needs an estimated {estimate_bytes} bytes ({estimate_gib:.2} GiB: {breakdown}), \
         more than the limit of {limit_bytes} bytes ({limit_gib:.2} GiB)"
    )]
    MemoryLimit {
        /// Estimated bytes.
        estimate_bytes: u64,
        /// Estimated GiB (for the message).
        estimate_gib: f64,
        /// The limit in bytes.
        limit_bytes: u64,
        /// The limit in GiB (for the message).
        limit_gib: f64,
        /// Human-readable breakdown of the estimate.
        breakdown: String,
    },
    /// A Q table was built from inconsistent parts.
    #[error("invalid Q table: {reason}")]
    InvalidTable {
        /// What is wrong.
        reason: String,
    },
    /// An I/O error on a table or export file.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error (part of the message, so not repeated as a source).
        error: std::io::Error,
    },
    /// The file does not start with the Q-table magic.
    #[error("{}: not a casx Q table (magic {found:?}, expected {expected:?})", path.display())]
    WrongMagic {
        /// The file.
        path: PathBuf,
        /// The bytes found.
        found: Vec<u8>,
        /// The expected magic.
        expected: &'static [u8],
    },
    /// The file has a format version this build cannot read.
    #[error(
        "{}: Q-table format version {found} is not supported (this build reads version {supported})",
        path.display()
    )]
    UnsupportedVersion {
        /// The file.
        path: PathBuf,
        /// Version in the file.
        found: u32,
        /// Version this build reads.
        supported: u32,
    },
    /// The file is shorter than its header says.
    #[error("{}: truncated: {what} needs {expected} bytes, the file has {actual}", path.display())]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Which part is cut off.
        what: &'static str,
        /// Bytes needed.
        expected: u64,
        /// Bytes present.
        actual: u64,
    },
    /// A stored checksum does not match the data.
    #[error(
        "{}: {part} checksum mismatch (stored {stored:#010x}, computed {computed:#010x}): the file is corrupted",
        path.display()
    )]
    ChecksumMismatch {
        /// The file.
        path: PathBuf,
        /// `header` or `payload`.
        part: &'static str,
        /// Stored checksum.
        stored: u32,
        /// Computed checksum.
        computed: u32,
    },
    /// The header is malformed (bad field value).
    #[error("{}: malformed header at byte {offset}: field `{field}`: {reason}", path.display())]
    MalformedHeader {
        /// The file.
        path: PathBuf,
        /// Byte offset of the field.
        offset: usize,
        /// Field name.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The table was solved for another logic configuration.
    #[error(
        "{}: the table was solved for logic configuration hash {found:#018x}, expected {expected:#018x} \
         (re-solve the table for this configuration)",
        path.display()
    )]
    LogicMismatch {
        /// The file.
        path: PathBuf,
        /// Hash in the file.
        found: u64,
        /// Hash requested.
        expected: u64,
    },
    /// A file of a sharded solve's work directory is missing, corrupted, or from another solve.
    #[error("{}: {reason}", path.display())]
    WorkFile {
        /// The file (or directory).
        path: PathBuf,
        /// What is wrong and what to do.
        reason: String,
    },
    /// A sharded worker's rows cache, at the file name of this worker's key, records another
    /// key (solve, shard count, chunk size, casx-mdp or format version): a file copied or
    /// renamed by hand, or a collision of the key's 64-bit hash.
    #[error(
        "{}: a rows cache of another solve under this worker's file name (copied or renamed by \
         hand, or a collision of the key's hash): its {field} is {found}, this worker expects \
         {expected} (remove the file: the next worker rebuilds it)",
        path.display()
    )]
    RowsCacheMismatch {
        /// The cache file.
        path: PathBuf,
        /// The key field that differs.
        field: &'static str,
        /// What this worker expects.
        expected: String,
        /// What the file records.
        found: String,
    },
    /// A sharded worker's rows cache is cut off or fails a checksum.
    #[error(
        "{}: corrupted rows cache: {reason} (remove the file: the next worker rebuilds it)",
        path.display()
    )]
    RowsCacheCorrupt {
        /// The cache file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}
