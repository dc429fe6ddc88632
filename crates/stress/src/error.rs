//! The one error type of the stress crate.

/// What can go wrong in a failure search.
#[derive(Debug, thiserror::Error)]
pub enum StressError {
    /// A search setting is out of range.
    #[error("invalid search setting `{field}` = {value}: expected {expected}")]
    InvalidSetting {
        /// The setting's name.
        field: &'static str,
        /// The value given, rendered.
        value: String,
        /// What was expected.
        expected: &'static str,
    },
    /// An encounter lacks what the likelihoods of its disturbances need.
    #[error("encounter {index} (id {id}) cannot be searched: {reason}")]
    Unsearchable {
        /// Its index in the set.
        index: u64,
        /// Its id.
        id: u64,
        /// What is missing.
        reason: String,
    },
    /// A failure did not replay as it was found (a determinism bug, never expected).
    #[error("encounter {index}: the failure of simulation {iteration} did not replay to an NMAC")]
    ReplayMismatch {
        /// The encounter's index.
        index: u64,
        /// The simulation that found it.
        iteration: u64,
    },
    /// The simulator failed.
    #[error(transparent)]
    Sim(#[from] casx_sim::SimError),
}
