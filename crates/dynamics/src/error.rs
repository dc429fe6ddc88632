//! The crate's error type.

use thiserror::Error;

/// Everything that can go wrong when building dynamics or pilot parameters.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DynamicsError {
    /// A performance-model parameter is out of its valid range.
    #[error(
        "performance model {model:?}: field `{field}` = {value} is invalid, expected {expected}"
    )]
    InvalidPerformance {
        /// The model's name (preset name or "custom").
        model: String,
        /// The offending field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// A pilot-model parameter is out of its valid range.
    #[error("pilot model: field `{field}` = {value} is invalid, expected {expected}")]
    InvalidPilot {
        /// The offending field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// A pilot delay given as text (`--pilot-delay`) is not `FIRST,SUBSEQUENT` or `markov`.
    #[error("pilot delay `{spec}`: {reason}")]
    InvalidDelaySpec {
        /// The text given.
        spec: String,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// A time step is not a positive finite number of seconds.
    #[error("time step {dt_s} s is invalid, expected a finite value > 0")]
    InvalidTimeStep {
        /// The offending step (s).
        dt_s: f64,
    },
}
