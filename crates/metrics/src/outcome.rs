//! The per-encounter input record of every statistic.

use serde::{Deserialize, Serialize};

use crate::error::{MetricsError, Result};

/// What happened in one encounter flown with one logic set, joined with the same encounter flown
/// without CAS (the nominal run).
///
/// The simulator writes one row per encounter and logic set; the study joins each row with the
/// `none` run of the same encounter to fill [`p_nmac_nominal`](Self::p_nmac_nominal). Statistics that
/// do not need a field ignore it (the alert rate reads only `weight` and `alerted`), so records of
/// an OpSuit run may leave `p_nmac_nominal` at 0.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EncounterOutcome {
    /// The encounter's id in its set.
    pub id: u64,
    /// Encounter weight from the encounter model (1 for unweighted sets).
    pub weight: f64,
    /// P(NMAC | CAS, altimetry model) of this encounter with the logic set under test.
    pub p_nmac: f64,
    /// P(NMAC | no CAS, altimetry model) of the same encounter.
    pub p_nmac_nominal: f64,
    /// Whether the flown (sampled) trajectory with CAS had an NMAC.
    pub nmac: bool,
    /// Whether the equipped aircraft issued any advisory.
    pub alerted: bool,
    /// Time from the first alert to the closest point of approach (s; positive = alert before CPA),
    /// `None` when there was no alert. The caller computes it as `t_cpa - t_first_alert`.
    pub alert_lead_s: Option<f64>,
    /// Time of the first alert from the start of surveillance (s), `None` without an alert.
    #[serde(default)]
    pub first_alert_s: Option<f64>,
    /// Intruder heading relative to ownship heading at CPA (deg, counter-clockwise, any range:
    /// statistics wrap it into [0, 360)).
    pub rel_heading_deg: f64,
    /// Minimum horizontal separation (ft).
    pub min_hsep_ft: f64,
    /// Minimum vertical separation (ft).
    pub min_vsep_ft: f64,
    /// Number of advisory changes after the first alert.
    pub advisory_changes: u32,
    /// Number of sense reversals.
    pub reversals: u32,
    /// Number of strengthenings.
    pub strengthenings: u32,
    /// Largest absolute cross-track deviation from the nominal path (ft).
    pub cross_track_dev_ft: f64,
    /// Largest absolute vertical deviation from the nominal path (ft).
    pub vertical_dev_ft: f64,
    /// Largest absolute along-track deviation from the nominal path (ft).
    pub along_track_dev_ft: f64,
}

impl EncounterOutcome {
    /// A record with the risk fields set and everything else zero / false / `None`.
    pub fn with_risk(id: u64, weight: f64, p_nmac: f64, p_nmac_nominal: f64) -> Self {
        Self {
            id,
            weight,
            p_nmac,
            p_nmac_nominal,
            ..Self::default()
        }
    }
}

/// Checks that the slice is non-empty and every weight is finite and >= 0; returns the total weight.
pub(crate) fn check_weights(outcomes: &[EncounterOutcome], what: &'static str) -> Result<f64> {
    if outcomes.is_empty() {
        return Err(MetricsError::NoEncounters { what });
    }
    let mut total = 0.0;
    for (index, o) in outcomes.iter().enumerate() {
        if !(o.weight.is_finite() && o.weight >= 0.0) {
            return Err(MetricsError::InvalidWeight {
                index,
                id: o.id,
                value: o.weight,
            });
        }
        total += o.weight;
    }
    if total <= 0.0 {
        return Err(MetricsError::ZeroTotalWeight {
            what,
            encounters: outcomes.len(),
        });
    }
    Ok(total)
}

/// Checks both probability fields of every record.
pub(crate) fn check_probabilities(outcomes: &[EncounterOutcome]) -> Result<()> {
    for (index, o) in outcomes.iter().enumerate() {
        for (field, value) in [("p_nmac", o.p_nmac), ("p_nmac_nominal", o.p_nmac_nominal)] {
            if !(0.0..=1.0).contains(&value) {
                return Err(MetricsError::InvalidProbability {
                    index,
                    id: o.id,
                    field,
                    value,
                });
            }
        }
    }
    Ok(())
}
