//! The crate's one error type.

/// Everything that can go wrong computing metrics, the pilot-response model or the report.
///
/// Variants name the offending record (index in the input slice and encounter id), field, entry or
/// parameter, and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MetricsError {
    /// A statistic was asked of an empty set of encounters.
    #[error("{what}: no encounters (expected at least one)")]
    NoEncounters {
        /// The statistic that was asked for.
        what: &'static str,
    },
    /// An encounter weight is negative, NaN or infinite.
    #[error(
        "encounter {id} (record {index}): weight {value} is invalid (expected a finite value >= 0)"
    )]
    InvalidWeight {
        /// Position of the record in the input slice.
        index: usize,
        /// The encounter's id.
        id: u64,
        /// The offending weight.
        value: f64,
    },
    /// A probability field is outside [0, 1] or NaN.
    #[error(
        "encounter {id} (record {index}): {field} = {value} is invalid (expected a probability in [0, 1])"
    )]
    InvalidProbability {
        /// Position of the record in the input slice.
        index: usize,
        /// The encounter's id.
        id: u64,
        /// The field name (`p_nmac`, `p_nmac_nominal`).
        field: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A numeric field that must be finite is NaN or infinite.
    #[error(
        "encounter {id} (record {index}): {field} = {value} is invalid (expected a finite value)"
    )]
    NonFiniteValue {
        /// Position of the record in the input slice.
        index: usize,
        /// The encounter's id.
        id: u64,
        /// The field name.
        field: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A dimension's advisory activity contradicts itself (changes without a first alert, a
    /// negative duration, ...).
    #[error("encounter {id} (record {index}): inconsistent advisory activity: {reason}")]
    InconsistentActivity {
        /// Position of the record in the input slice.
        index: usize,
        /// The encounter's id.
        id: u64,
        /// What is inconsistent.
        reason: String,
    },
    /// The weights of the encounters sum to zero, so no weighted mean exists.
    #[error("{what}: the {encounters} encounters have total weight 0 (expected a positive total)")]
    ZeroTotalWeight {
        /// The statistic that was asked for.
        what: &'static str,
        /// Number of encounters.
        encounters: usize,
    },
    /// The weighted nominal (no-CAS) P(NMAC) is zero, so the risk ratio is undefined.
    #[error(
        "{what}: the weighted no-CAS P(NMAC) of the {encounters} encounters is 0 (expected a positive \
         nominal risk; the set needs encounters that end in an NMAC without CAS)"
    )]
    ZeroNominalRisk {
        /// The statistic that was asked for.
        what: &'static str,
        /// Number of encounters.
        encounters: usize,
    },
    /// Every bootstrap resample had zero nominal risk, so no interval exists.
    #[error(
        "bootstrap: all {resamples} resamples have zero no-CAS P(NMAC) (expected at least one with a \
         positive nominal risk)"
    )]
    DegenerateBootstrap {
        /// Number of resamples drawn.
        resamples: usize,
    },
    /// A configuration parameter is out of range.
    #[error("{parameter} = {value} is invalid (expected {expected})")]
    InvalidParameter {
        /// The parameter's name.
        parameter: &'static str,
        /// The offending value, as text.
        value: String,
        /// What was expected.
        expected: &'static str,
    },
    /// An entry of a pilot-response P(NMAC) list (`NAME=VALUE`) is malformed.
    #[error("pilot-response entry {index} `{entry}`: {reason}")]
    MalformedSubsetEntry {
        /// Position of the entry in the list (0-based).
        index: usize,
        /// The entry as written.
        entry: String,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// Two entries of a pilot-response list name the same subset (`H+S` and `S+H`).
    #[error("pilot-response entries `{first}` and `{second}` name the same subset {subset}")]
    DuplicateSubset {
        /// The subset's canonical name.
        subset: String,
        /// The first entry naming it.
        first: String,
        /// The second entry naming it.
        second: String,
    },
    /// A subset of the dimensions has no P(NMAC) value.
    #[error(
        "pilot-response: no P(NMAC) for the subset {subset} (expected one value for every subset of the \
         dimensions {dimensions}, `None` for the empty subset)"
    )]
    MissingSubset {
        /// The missing subset's canonical name.
        subset: String,
        /// The dimensions, joined with `+`.
        dimensions: String,
    },
    /// A dimension named in a query is not one of the model's dimensions.
    #[error(
        "pilot-response: unknown dimension `{dimension}` (the model's dimensions are {dimensions})"
    )]
    UnknownDimension {
        /// The unknown dimension.
        dimension: String,
        /// The model's dimensions, joined with `+`.
        dimensions: String,
    },
    /// Report input data are inconsistent.
    #[error("report {figure}: {reason}")]
    InvalidFigureData {
        /// The figure being rendered.
        figure: &'static str,
        /// What is wrong and what was expected.
        reason: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, MetricsError>;
