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
    /// An encounter selection is not `I`, `I..J` (I < J) or a comma list of them.
    #[error(
        "`{text}`: expected I, I..J (I < J) or a comma list of them, with non-negative integers"
    )]
    BadSelection {
        /// The selection as given.
        text: String,
    },
    /// An encounter selection names an index past the set's end.
    #[error("{text}: {index} is not in the set (it has {count} encounters, indices 0..{count})")]
    IndexOutOfRange {
        /// The selection as given.
        text: String,
        /// The first index past the end.
        index: u64,
        /// The set's encounter count.
        count: u64,
    },
    /// The set holds failures (encounters that carry their disturbance sequences): a search
    /// starts from the set they came from.
    #[error(
        "{}: its encounters carry fixed disturbance sequences (a `casx stress` failure set); search the set they came from",
        file.display()
    )]
    FailureSet {
        /// The set file.
        file: std::path::PathBuf,
    },
    /// An encounter of the set has a track without per-second commands.
    #[error(
        "{} encounter {index}: a track has no per-second commands; the likelihood of the command perturbations needs one per second",
        file.display()
    )]
    NoCommands {
        /// The set file.
        file: std::path::PathBuf,
        /// The encounter's index.
        index: u64,
    },
    /// The output directory could not be created.
    #[error("creating {}: {source}", path.display())]
    CreateDir {
        /// The directory.
        path: std::path::PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// An output file could not be written.
    #[error("writing {}: {source}", path.display())]
    Write {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A result could not be rendered as JSON.
    #[error("rendering {what} as JSON: {source}")]
    Json {
        /// What was rendered.
        what: &'static str,
        /// Why.
        source: serde_json::Error,
    },
    /// The failure set could not be written.
    #[error(transparent)]
    Set(#[from] casx_encounters::EncounterError),
    /// The most likely failure's figure could not be drawn.
    #[error("drawing the most likely failure")]
    Figure(#[source] Box<casx_study::StudyError>),
    /// The simulator failed.
    #[error(transparent)]
    Sim(#[from] casx_sim::SimError),
}
