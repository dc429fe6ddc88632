//! Advisory behaviour: how often a logic changes its advisory once it has alerted, per
//! dimension, over the alerted encounters of a run.

use serde::{Deserialize, Serialize};

use crate::error::{MetricsError, Result};
use crate::summary::weighted_summary;

/// A change of advisory at most this many seconds after the first alert is an *early change*:
/// the classic pilot (5 s first delay) first flies the advisory in force 5 s after the first
/// alert, so the first advisory was replaced before the pilot flew it.
pub const EARLY_CHANGE_WINDOW_S: f64 = 5.0;

/// One dimension's advisories in one encounter: the simulator's per-dimension columns
/// (`<dimension>_changes`, ...; see `docs/decisions/sim.md`, "Advisory behaviour").
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DimensionActivity {
    /// The encounter's id (named in errors).
    pub id: u64,
    /// Encounter weight.
    pub weight: f64,
    /// The dimension's first advisory (s); `None` when it did not alert.
    pub first_alert_s: Option<f64>,
    /// Advisory changes after the first alert, returns to COC included.
    pub changes: u32,
    /// Changes to a stronger advisory of the same sense.
    pub strengthenings: u32,
    /// Changes between advisories of opposite senses.
    pub reversals: u32,
    /// Advisories issued from COC after the first alert.
    pub realerts: u32,
    /// The first change after the first alert (s).
    pub first_change_s: Option<f64>,
    /// Seconds with a non-COC advisory in force.
    pub alert_s: f64,
    /// From the first alert to the end of the last second with a non-COC advisory (s).
    pub alert_span_s: f64,
}

/// How the alerted encounters count in [`advisory_behaviour`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BehaviourWeighting {
    /// Every alerted encounter counts once (what a pilot flying the set would see; the issue's
    /// targets are per alerted encounter).
    PerEncounter,
    /// Each alerted encounter counts with its importance weight (the encounter model's
    /// distribution for an importance-sampled set such as `llcem-close`).
    ByWeight,
}

/// A dimension's advisory behaviour over a run's alerted encounters.
///
/// Shares are fractions in [0, 1] of the alerted encounters (or of their weight).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AdvisoryBehaviour {
    /// How the encounters were counted.
    pub weighting: BehaviourWeighting,
    /// Encounters in which the dimension alerted (with positive weight under
    /// [`BehaviourWeighting::ByWeight`]).
    pub alerted: u64,
    /// Advisory changes per alerted encounter: the (lower) median.
    pub changes_median: f64,
    /// Advisory changes per alerted encounter: the mean.
    pub changes_mean: f64,
    /// Share with at least one strengthening.
    pub strengthened: f64,
    /// Share with at least one reversal.
    pub reversed: f64,
    /// Share that alerted again after a return to COC.
    pub realerted: f64,
    /// Share whose advisory changed at most [`EARLY_CHANGE_WINDOW_S`] after the first alert.
    pub changed_early: f64,
    /// Mean seconds with a non-COC advisory in force (the alert duration of the summaries).
    pub alert_s_mean: f64,
    /// Mean time from the first alert to the end of the last second with an advisory (s).
    pub alert_span_s_mean: f64,
}

fn inconsistent(index: usize, a: &DimensionActivity, reason: String) -> MetricsError {
    MetricsError::InconsistentActivity {
        index,
        id: a.id,
        reason,
    }
}

/// Checks one record: finite weight >= 0, durations finite and >= 0, and changes only after the
/// first alert.
fn check(index: usize, a: &DimensionActivity) -> Result<()> {
    if !(a.weight.is_finite() && a.weight >= 0.0) {
        return Err(MetricsError::InvalidWeight {
            index,
            id: a.id,
            value: a.weight,
        });
    }
    for (field, value) in [("alert_s", a.alert_s), ("alert_span_s", a.alert_span_s)] {
        if !value.is_finite() {
            return Err(MetricsError::NonFiniteValue {
                index,
                id: a.id,
                field,
                value,
            });
        }
        if value < 0.0 {
            return Err(inconsistent(index, a, format!("{field} = {value} < 0")));
        }
    }
    match (a.first_alert_s, a.first_change_s) {
        (None, _) if a.changes > 0 || a.alert_s > 0.0 => Err(inconsistent(
            index,
            a,
            format!(
                "{} changes and {} s of alert without a first alert",
                a.changes, a.alert_s
            ),
        )),
        (Some(_), None) if a.changes > 0 => Err(inconsistent(
            index,
            a,
            format!("{} changes without a first change time", a.changes),
        )),
        (Some(first), Some(change))
            if change.partial_cmp(&first) != Some(std::cmp::Ordering::Greater) =>
        {
            Err(inconsistent(
                index,
                a,
                format!("first change at {change} s, not after the first alert at {first} s"),
            ))
        }
        _ => Ok(()),
    }
}

/// The advisory behaviour of one dimension over the alerted encounters among `activities`
/// (those with a first alert), or `None` when none alerted (or, by weight, none with a positive
/// weight).
///
/// # Errors
/// A negative or non-finite weight or duration, or a record whose changes do not follow its
/// first alert ([`MetricsError::InconsistentActivity`]).
pub fn advisory_behaviour(
    activities: &[DimensionActivity],
    weighting: BehaviourWeighting,
) -> Result<Option<AdvisoryBehaviour>> {
    let mut alerted = Vec::new();
    for (index, a) in activities.iter().enumerate() {
        check(index, a)?;
        let w = match weighting {
            BehaviourWeighting::PerEncounter => 1.0,
            BehaviourWeighting::ByWeight => a.weight,
        };
        if let Some(first) = a.first_alert_s
            && w > 0.0
        {
            alerted.push((a, first, w));
        }
    }
    if alerted.is_empty() {
        return Ok(None);
    }
    let changes = weighted_summary(
        "advisory changes",
        alerted.iter().map(|&(a, _, w)| (f64::from(a.changes), w)),
    )?;
    let total = changes.total_weight;
    // Folded from +0.0 (an empty float sum is -0.0).
    let share = |f: &dyn Fn(&DimensionActivity, f64) -> bool| {
        alerted
            .iter()
            .filter(|&&(a, first, _)| f(a, first))
            .fold(0.0, |sum, &(_, _, w)| sum + w)
            / total
    };
    let mean = |f: fn(&DimensionActivity) -> f64| {
        alerted.iter().fold(0.0, |sum, &(a, _, w)| sum + w * f(a)) / total
    };
    Ok(Some(AdvisoryBehaviour {
        weighting,
        alerted: alerted.len() as u64,
        changes_median: changes.median,
        changes_mean: changes.mean,
        strengthened: share(&|a, _| a.strengthenings > 0),
        reversed: share(&|a, _| a.reversals > 0),
        realerted: share(&|a, _| a.realerts > 0),
        changed_early: share(&|a, first| {
            a.first_change_s
                .is_some_and(|t| t - first <= EARLY_CHANGE_WINDOW_S + 1e-9)
        }),
        alert_s_mean: mean(|a| a.alert_s),
        alert_span_s_mean: mean(|a| a.alert_span_s),
    }))
}

/// How many alerted encounters had each number of advisory changes: element `k` counts the
/// encounters with `k` changes (the input of [`crate::report::advisory_changes_figure`]).
pub fn changes_counts(changes: impl IntoIterator<Item = u32>) -> Vec<u64> {
    let mut counts: Vec<u64> = Vec::new();
    for c in changes {
        let c = c as usize;
        if counts.len() <= c {
            counts.resize(c + 1, 0);
        }
        counts[c] += 1;
    }
    counts
}

#[cfg(test)]
mod tests {
    use super::*;

    fn alerted(id: u64, weight: f64, changes: u32) -> DimensionActivity {
        DimensionActivity {
            id,
            weight,
            first_alert_s: Some(100.0),
            changes,
            first_change_s: (changes > 0).then_some(110.0),
            alert_s: 10.0,
            alert_span_s: 12.0,
            ..DimensionActivity::default()
        }
    }

    #[test]
    fn per_encounter_known_answer() {
        // Four alerted encounters, changes 1, 2, 7, 9; one quiet encounter (ignored).
        // Median (lower): 2; mean 19 / 4 = 4.75. Strengthened: #1 and #2 (2/4); reversed #2
        // (1/4); re-alerted #3 (1/4); early change: #2 at +5 s counts, #3 at +6 s does not, #1
        // at +1 s counts: 2/4. Alert seconds 10, 10, 10, 30 -> 15; spans 12, 12, 12, 40 -> 19.
        let set = [
            DimensionActivity {
                strengthenings: 1,
                first_change_s: Some(101.0),
                ..alerted(0, 1.0, 1)
            },
            DimensionActivity {
                strengthenings: 3,
                reversals: 1,
                first_change_s: Some(105.0),
                ..alerted(1, 2.0, 2)
            },
            DimensionActivity {
                realerts: 2,
                first_change_s: Some(106.0),
                ..alerted(2, 3.0, 7)
            },
            DimensionActivity {
                alert_s: 30.0,
                alert_span_s: 40.0,
                ..alerted(3, 4.0, 9)
            },
            DimensionActivity {
                id: 4,
                weight: 10.0,
                ..DimensionActivity::default()
            },
        ];
        let b = advisory_behaviour(&set, BehaviourWeighting::PerEncounter)
            .unwrap()
            .unwrap();
        assert_eq!(
            b,
            AdvisoryBehaviour {
                weighting: BehaviourWeighting::PerEncounter,
                alerted: 4,
                changes_median: 2.0,
                changes_mean: 4.75,
                strengthened: 0.5,
                reversed: 0.25,
                realerted: 0.25,
                changed_early: 0.5,
                alert_s_mean: 15.0,
                alert_span_s_mean: 19.0,
            }
        );
        // By weight 1, 2, 3, 4 (total 10): changes median needs 5 -> 7; mean (1 + 4 + 21 + 36)
        // / 10 = 6.2; strengthened 3/10, reversed 2/10, re-alerted 3/10, early 3/10; alert
        // seconds (10 + 20 + 30 + 120) / 10 = 18.
        let w = advisory_behaviour(&set, BehaviourWeighting::ByWeight)
            .unwrap()
            .unwrap();
        assert_eq!((w.alerted, w.changes_median), (4, 7.0));
        assert!((w.changes_mean - 6.2).abs() < 1e-12);
        assert_eq!(
            (w.strengthened, w.reversed, w.realerted, w.changed_early),
            (0.3, 0.2, 0.3, 0.3)
        );
        assert_eq!(w.alert_s_mean, 18.0);
    }

    #[test]
    fn nothing_alerted_is_none() {
        let quiet = DimensionActivity {
            weight: 1.0,
            ..DimensionActivity::default()
        };
        assert_eq!(
            advisory_behaviour(&[quiet], BehaviourWeighting::PerEncounter).unwrap(),
            None
        );
        assert_eq!(
            advisory_behaviour(&[], BehaviourWeighting::PerEncounter).unwrap(),
            None
        );
        // By weight, an alerted encounter of weight 0 does not count.
        assert_eq!(
            advisory_behaviour(&[alerted(0, 0.0, 3)], BehaviourWeighting::ByWeight).unwrap(),
            None
        );
    }

    #[test]
    fn bad_records_are_refused_by_name() {
        let err = |a: DimensionActivity| {
            advisory_behaviour(&[alerted(0, 1.0, 0), a], BehaviourWeighting::PerEncounter)
                .unwrap_err()
                .to_string()
        };
        assert_eq!(
            err(alerted(7, -1.0, 1)),
            "encounter 7 (record 1): weight -1 is invalid (expected a finite value >= 0)"
        );
        assert!(
            err(DimensionActivity {
                alert_s: f64::NAN,
                ..alerted(7, 1.0, 1)
            })
            .contains("alert_s")
        );
        assert_eq!(
            err(DimensionActivity {
                first_change_s: None,
                ..alerted(7, 1.0, 2)
            }),
            "encounter 7 (record 1): inconsistent advisory activity: 2 changes without a first \
change time"
        );
        assert!(
            err(DimensionActivity {
                first_change_s: Some(100.0),
                ..alerted(7, 1.0, 2)
            })
            .contains("not after the first alert")
        );
        assert!(
            err(DimensionActivity {
                first_alert_s: None,
                ..alerted(7, 1.0, 2)
            })
            .contains("without a first alert")
        );
    }

    #[test]
    fn changes_counts_by_number() {
        assert_eq!(changes_counts([2, 0, 2, 5]), vec![1, 0, 2, 0, 0, 1]);
        assert!(changes_counts([]).is_empty());
    }
}
