//! The one error type of the study crate.

/// Everything that can go wrong planning, running or assembling a study.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The options, the plan or a step's request are inconsistent, or an input a step needs
    /// is not there (the message says which and what was expected).
    #[error("{0}")]
    Options(String),
    /// A step failed; `step` says which (its cause is the error's source, so `{:#}` prints
    /// `step: cause`).
    #[error("{step}")]
    Step {
        /// What was being done (`solving preset speed`, `reading runs/llcem-eu-s.csv`).
        step: String,
        /// Why it failed.
        #[source]
        source: Box<StudyError>,
    },
    /// A logic from code failed ([`crate::StudyLogic`] of another crate).
    #[error("logic {tag}: {source}")]
    Logic {
        /// The logic's tag.
        tag: String,
        /// Why it failed.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// An encounter figure's time window is not `auto`, `full` or `T0,T1` (T0 < T1).
    #[error("`{text}`: expected auto, full, or T0,T1 in seconds with T0 < T1")]
    Window {
        /// The window as given.
        text: String,
    },
    /// An I/O error (wrapped in [`StudyError::Step`] naming the file).
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// JSON (de)serialisation failed (wrapped in [`StudyError::Step`] naming the file).
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// The shared store, settings or operating points.
    #[error(transparent)]
    Sweep(#[from] casx_sweep::SweepError),
    /// A logic configuration or table error.
    #[error(transparent)]
    Logics(#[from] casx_logics::LogicsError),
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
pub type Result<T, E = StudyError> = std::result::Result<T, E>;

/// Names the step an error happened in (`anyhow`'s `with_context`, with a typed error).
pub(crate) trait Context<T> {
    /// Wraps the error in [`StudyError::Step`] (a `None` becomes [`StudyError::Options`]).
    fn with_context<F: FnOnce() -> String>(self, step: F) -> Result<T>;
}

impl<T, E: Into<StudyError>> Context<T> for std::result::Result<T, E> {
    fn with_context<F: FnOnce() -> String>(self, step: F) -> Result<T> {
        self.map_err(|e| StudyError::Step {
            step: step(),
            source: Box::new(e.into()),
        })
    }
}

impl<T> Context<T> for Option<T> {
    fn with_context<F: FnOnce() -> String>(self, step: F) -> Result<T> {
        self.ok_or_else(|| StudyError::Options(step()))
    }
}

/// Returns a [`StudyError::Options`] from the function.
macro_rules! bail {
    ($($arg:tt)*) => {
        return Err($crate::StudyError::Options(format!($($arg)*)))
    };
}

/// Returns a [`StudyError::Options`] unless the condition holds.
macro_rules! ensure {
    ($cond:expr, $($arg:tt)*) => {
        if !$cond {
            $crate::error::bail!($($arg)*);
        }
    };
}

pub(crate) use {bail, ensure};
