//! casx metrics: the numbers and figures of the study.
//!
//! - Safety over per-encounter [`EncounterOutcome`] records: [`weighted_p_nmac`], the P(NMAC)
//!   [`risk_ratio`] of paper eq. 2 with a seeded percentile-bootstrap confidence interval
//!   ([`bootstrap_risk_ratio`]), the [`induced_risk`] (MIT LL DEGAS).
//! - Operations: the weighted [`alert_rate`], [`alert_timing`] (first alert before CPA),
//!   [`path_deviation`] summaries, and the [`heading_histogram`] of NMACs by relative heading at CPA.
//! - Advisory behaviour per dimension over the alerted encounters ([`advisory_behaviour`]:
//!   changes, strengthenings, reversals, re-alerts after COC, early changes, alert duration).
//! - The probabilistic pilot-response system model ([`ResponseModel`], FORMULATION section 7).
//! - The report: SVG figures and the self-contained HTML page ([`report`]).
//!
//! Weights are the encounter model's; every weighted statistic divides by the total weight of the
//! records it covers. Random resampling derives each resample's stream from (seed, resample index,
//! stream tag), so results do not depend on the thread count.
//!
//! ```
//! use casx_metrics::{BootstrapConfig, EncounterOutcome, bootstrap_risk_ratio, risk_ratio};
//!
//! let outcomes = [
//!     EncounterOutcome::with_risk(0, 1.0, 0.1, 0.5),
//!     EncounterOutcome::with_risk(1, 1.0, 0.0, 0.5),
//! ];
//! // (0.1 + 0) / (0.5 + 0.5)
//! assert!((risk_ratio(&outcomes)? - 0.1).abs() < 1e-12);
//! let estimate = bootstrap_risk_ratio(&outcomes, &BootstrapConfig::with_seed(7))?;
//! assert!(estimate.ci_low <= estimate.risk_ratio && estimate.risk_ratio <= estimate.ci_high);
//! # Ok::<(), casx_metrics::MetricsError>(())
//! ```
#![forbid(unsafe_code)]

mod behaviour;
mod error;
mod histogram;
mod operational;
mod outcome;
pub mod pilot_response;
pub mod reference;
pub mod report;
pub mod response_tables;
mod risk;
mod seed;
mod summary;

pub use behaviour::{
    AdvisoryBehaviour, BehaviourWeighting, DimensionActivity, EARLY_CHANGE_WINDOW_S,
    advisory_behaviour, changes_counts,
};
pub use error::{MetricsError, Result};
pub use histogram::{HeadingHistogram, PAPER_HEADING_BINS, heading_bin, heading_histogram};
pub use operational::{
    ALERT_AT_START_WINDOW_S, ALERTS_AT_START_LIMIT, AlertsAtStart, AlertsAtStartCounter,
    DeviationScope, PathDeviationSummary, alert_rate, alert_timing, alerts_at_start,
    path_deviation,
};
pub use outcome::EncounterOutcome;
pub use pilot_response::{ResponseModel, SubsetResponse, SweepPoint, SystemResponse};
pub use risk::{
    BootstrapConfig, RiskRatioEstimate, bootstrap_risk_ratio, induced_risk, risk_ratio,
    weighted_nmac_rate, weighted_p_nmac, weighted_p_nmac_nominal,
};
pub use seed::{BOOTSTRAP_STREAM, stream_rng, stream_seed};
pub use summary::{WeightedSummary, quantile_sorted, weighted_summary};
