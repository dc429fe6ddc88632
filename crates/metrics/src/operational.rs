//! Operational metrics: alert rate, alert timing and path deviations.

use serde::{Deserialize, Serialize};

use crate::error::{MetricsError, Result};
use crate::outcome::{EncounterOutcome, check_weights};
use crate::summary::{WeightedSummary, weighted_summary};

/// Weighted fraction of encounters in which the equipped aircraft issued any advisory (the paper
/// measures it on OpSuit).
pub fn alert_rate(outcomes: &[EncounterOutcome]) -> Result<f64> {
    let total = check_weights(outcomes, "alert rate")?;
    // Folded from +0.0: Rust's empty f64 sum is -0.0, which would print as "-0" for a set
    // without alerts.
    Ok(outcomes
        .iter()
        .filter(|o| o.alerted)
        .fold(0.0, |sum, o| sum + o.weight)
        / total)
}

/// Weighted summary of the time from first alert to CPA (s) over the alerted encounters, or `None`
/// when no encounter alerted.
///
/// # Errors
/// Invalid weights, an alerted record without `alert_lead_s`, or a non-finite lead time.
pub fn alert_timing(outcomes: &[EncounterOutcome]) -> Result<Option<WeightedSummary>> {
    check_weights(outcomes, "alert timing")?;
    let mut pairs = Vec::new();
    for (index, o) in outcomes.iter().enumerate().filter(|(_, o)| o.alerted) {
        let lead = o
            .alert_lead_s
            .ok_or_else(|| MetricsError::InvalidParameter {
                parameter: "alert_lead_s",
                value: format!("none for alerted encounter {} (record {index})", o.id),
                expected: "a lead time for every alerted encounter",
            })?;
        if !lead.is_finite() {
            return Err(MetricsError::NonFiniteValue {
                index,
                id: o.id,
                field: "alert_lead_s",
                value: lead,
            });
        }
        pairs.push((lead, o.weight));
    }
    if pairs.iter().all(|&(_, w)| w == 0.0) {
        return Ok(None);
    }
    weighted_summary("alert timing", pairs).map(Some)
}

/// An alert within this many seconds of the start of surveillance is an *alert at the start*:
/// the encounter began inside the logic's alerting region, so its first seconds, not the logic,
/// decide the result.
pub const ALERT_AT_START_WINDOW_S: f64 = 5.0;

/// A run with more than this fraction of its alerted encounters alerting at the start (weighted
/// or unweighted) has encounters that begin too late for its logics.
pub const ALERTS_AT_START_LIMIT: f64 = 0.01;

/// How many of a run's alerted encounters alert at the start
/// (first alert before [`ALERT_AT_START_WINDOW_S`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AlertsAtStart {
    /// Encounters with an alert.
    pub alerted: u64,
    /// Of those, the encounters whose first alert is at the start.
    pub at_start: u64,
    /// `at_start / alerted`.
    pub fraction: f64,
    /// The same by weight: weight of `at_start` over weight of `alerted`.
    pub weighted_fraction: f64,
}

impl AlertsAtStart {
    /// Whether the weighted or the unweighted fraction is over `limit`.
    pub fn exceeds(&self, limit: f64) -> bool {
        self.fraction > limit || self.weighted_fraction > limit
    }
}

/// Counts alerts at the start one encounter at a time (a run's records need not be kept).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AlertsAtStartCounter {
    alerted: u64,
    at_start: u64,
    alerted_weight: f64,
    at_start_weight: f64,
}

impl AlertsAtStartCounter {
    /// Adds one encounter: its first alert (`None` without one) and its weight.
    pub fn add(&mut self, first_alert_s: Option<f64>, weight: f64) {
        let Some(t) = first_alert_s else { return };
        self.alerted += 1;
        self.alerted_weight += weight;
        if t < ALERT_AT_START_WINDOW_S {
            self.at_start += 1;
            self.at_start_weight += weight;
        }
    }

    /// The counts, or `None` when no encounter alerted.
    pub fn finish(&self) -> Option<AlertsAtStart> {
        (self.alerted > 0).then(|| AlertsAtStart {
            alerted: self.alerted,
            at_start: self.at_start,
            fraction: self.at_start as f64 / self.alerted as f64,
            weighted_fraction: if self.alerted_weight > 0.0 {
                self.at_start_weight / self.alerted_weight
            } else {
                0.0
            },
        })
    }
}

/// The alerts at the start of a run (see [`AlertsAtStart`]), `None` when nothing alerted.
///
/// # Errors
/// Invalid weights, or an alerted record without `first_alert_s`.
pub fn alerts_at_start(outcomes: &[EncounterOutcome]) -> Result<Option<AlertsAtStart>> {
    check_weights(outcomes, "alerts at the start")?;
    let mut counter = AlertsAtStartCounter::default();
    for (index, o) in outcomes.iter().enumerate().filter(|(_, o)| o.alerted) {
        let t = o
            .first_alert_s
            .ok_or_else(|| MetricsError::InvalidParameter {
                parameter: "first_alert_s",
                value: format!("none for alerted encounter {} (record {index})", o.id),
                expected: "a first alert time for every alerted encounter",
            })?;
        counter.add(Some(t), o.weight);
    }
    Ok(counter.finish())
}

/// Which encounters a path-deviation summary covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum DeviationScope {
    /// Every encounter (those without alerts count with zero deviation).
    AllEncounters,
    /// Only encounters with an alert (without one the path is the nominal one).
    AlertedOnly,
}

/// Weighted summaries of the largest absolute path deviations (ft).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PathDeviationSummary {
    /// Cross-track deviation.
    pub cross_track_ft: WeightedSummary,
    /// Vertical deviation.
    pub vertical_ft: WeightedSummary,
    /// Along-track deviation.
    pub along_track_ft: WeightedSummary,
}

/// Path-deviation summaries (mean, median, p95, ...) of the encounters in `scope`, or `None` when the
/// scope is empty (no alerted encounter).
pub fn path_deviation(
    outcomes: &[EncounterOutcome],
    scope: DeviationScope,
) -> Result<Option<PathDeviationSummary>> {
    check_weights(outcomes, "path deviation")?;
    let in_scope: Vec<(usize, &EncounterOutcome)> = outcomes
        .iter()
        .enumerate()
        .filter(|(_, o)| scope == DeviationScope::AllEncounters || o.alerted)
        .filter(|(_, o)| o.weight > 0.0)
        .collect();
    if in_scope.is_empty() {
        return Ok(None);
    }
    let summarise = |what: &'static str, field: fn(&EncounterOutcome) -> f64| {
        for &(index, o) in &in_scope {
            let value = field(o);
            if !value.is_finite() {
                return Err(MetricsError::NonFiniteValue {
                    index,
                    id: o.id,
                    field: what,
                    value,
                });
            }
        }
        weighted_summary(
            what,
            in_scope.iter().map(|(_, o)| (field(o).abs(), o.weight)),
        )
    };
    Ok(Some(PathDeviationSummary {
        cross_track_ft: summarise("cross_track_dev_ft", |o| o.cross_track_dev_ft)?,
        vertical_ft: summarise("vertical_dev_ft", |o| o.vertical_dev_ft)?,
        along_track_ft: summarise("along_track_dev_ft", |o| o.along_track_dev_ft)?,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn alerted(id: u64, weight: f64, lead: f64, dev: [f64; 3]) -> EncounterOutcome {
        EncounterOutcome {
            id,
            weight,
            alerted: true,
            alert_lead_s: Some(lead),
            cross_track_dev_ft: dev[0],
            vertical_dev_ft: dev[1],
            along_track_dev_ft: dev[2],
            ..EncounterOutcome::default()
        }
    }

    fn quiet(id: u64, weight: f64) -> EncounterOutcome {
        EncounterOutcome {
            id,
            weight,
            ..EncounterOutcome::default()
        }
    }

    #[test]
    fn alert_rate_known_answer() {
        // Alerted weight 1 + 3 = 4 of total 1 + 3 + 2 + 2 = 8 -> 0.5 (unweighted it would be 2/4 too,
        // so also check an asymmetric case: alerted weight 3 of 3 + 1 = 4 -> 0.75).
        let set = [
            alerted(0, 1.0, 20.0, [0.0; 3]),
            alerted(1, 3.0, 30.0, [0.0; 3]),
            quiet(2, 2.0),
            quiet(3, 2.0),
        ];
        assert_eq!(alert_rate(&set).unwrap(), 0.5);
        // No alert at all is +0, not the -0 of an empty float sum.
        let none = alert_rate(&[quiet(0, 1.0), quiet(1, 2.0)]).unwrap();
        assert!(none == 0.0 && none.is_sign_positive(), "{none}");
        assert_eq!(
            alert_rate(&[alerted(0, 3.0, 1.0, [0.0; 3]), quiet(1, 1.0)]).unwrap(),
            0.75
        );
    }

    #[test]
    fn alerts_at_start_known_answer() {
        let at = |id: u64, weight: f64, t: f64| EncounterOutcome {
            first_alert_s: Some(t),
            ..alerted(id, weight, 30.0, [0.0; 3])
        };
        // Alerted: ids 0..4; at the start (before 5 s): id 0 (t = 2) and id 1 (t = 4.99); t = 5
        // is not. Unweighted 2 / 4; weighted (1 + 3) / (1 + 3 + 2 + 4) = 0.4.
        let set = [
            at(0, 1.0, 2.0),
            at(1, 3.0, 4.99),
            at(2, 2.0, 5.0),
            at(3, 4.0, 60.0),
            quiet(4, 10.0),
        ];
        let a = alerts_at_start(&set).unwrap().unwrap();
        assert_eq!((a.alerted, a.at_start), (4, 2));
        assert_eq!(a.fraction, 0.5);
        assert!((a.weighted_fraction - 0.4).abs() < 1e-15);
        assert!(a.exceeds(ALERTS_AT_START_LIMIT) && !a.exceeds(0.5));
        assert_eq!(alerts_at_start(&[quiet(0, 1.0)]).unwrap(), None);
        // An alerted record without its time is refused.
        assert!(alerts_at_start(&[alerted(0, 1.0, 3.0, [0.0; 3])]).is_err());
    }

    #[test]
    fn alert_timing_known_answer() {
        // Leads 20 s (w 1) and 30 s (w 3): mean (20 + 90) / 4 = 27.5; median needs weight 2 -> 30.
        let set = [
            alerted(0, 1.0, 20.0, [0.0; 3]),
            alerted(1, 3.0, 30.0, [0.0; 3]),
            quiet(2, 5.0),
        ];
        let t = alert_timing(&set).unwrap().unwrap();
        assert_eq!(
            (t.count, t.mean, t.median, t.min, t.max),
            (2, 27.5, 30.0, 20.0, 30.0)
        );
        assert_eq!(alert_timing(&[quiet(0, 1.0)]).unwrap(), None);
        let mut missing = alerted(4, 1.0, 0.0, [0.0; 3]);
        missing.alert_lead_s = None;
        assert!(alert_timing(&[missing]).is_err());
    }

    #[test]
    fn path_deviation_known_answer() {
        // Alerted: cross-track |-100| and 300 (w 1 each) -> mean 200, median 100, p95 300.
        let set = [
            alerted(0, 1.0, 10.0, [-100.0, 50.0, 0.0]),
            alerted(1, 1.0, 10.0, [300.0, 150.0, 20.0]),
            quiet(2, 2.0),
        ];
        let d = path_deviation(&set, DeviationScope::AlertedOnly)
            .unwrap()
            .unwrap();
        assert_eq!(
            (
                d.cross_track_ft.mean,
                d.cross_track_ft.median,
                d.cross_track_ft.p95
            ),
            (200.0, 100.0, 300.0)
        );
        assert_eq!((d.vertical_ft.mean, d.along_track_ft.max), (100.0, 20.0));
        // All encounters: the quiet one (w 2, deviation 0) pulls the mean to 400 / 4 = 100 and the
        // median to 0.
        let d = path_deviation(&set, DeviationScope::AllEncounters)
            .unwrap()
            .unwrap();
        assert_eq!(
            (d.cross_track_ft.mean, d.cross_track_ft.median),
            (100.0, 0.0)
        );
        assert_eq!(
            path_deviation(&[quiet(0, 1.0)], DeviationScope::AlertedOnly).unwrap(),
            None
        );
    }
}
