//! The advisory behaviour of a run, per dimension: the one conversion of simulation records into
//! the metrics crate's [`DimensionActivity`], shared by `casx simulate`'s summary and the study's
//! `results.csv`.

use casx_metrics::{
    AdvisoryBehaviour, BehaviourWeighting, DimensionActivity, advisory_behaviour, changes_counts,
};
use casx_sim::{Dimension, EncounterRecord};
use serde::Serialize;

/// The metrics crate's view of one dimension of a record.
pub fn dimension_activity(r: &EncounterRecord, dimension: Dimension) -> DimensionActivity {
    let b = r.behaviour(dimension);
    DimensionActivity {
        id: r.id,
        weight: r.weight,
        first_alert_s: b.first_alert_s,
        changes: b.changes,
        strengthenings: b.strengthenings,
        reversals: b.reversals,
        realerts: b.realerts,
        first_change_s: b.first_change_s,
        alert_s: b.alert_s,
        alert_span_s: b.alert_span_s,
    }
}

/// One dimension's advisory behaviour over a run's alerted encounters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunBehaviour {
    /// The dimension.
    pub dimension: Dimension,
    /// Every alerted encounter counted once (the columns of `results.csv`).
    pub per_encounter: AdvisoryBehaviour,
    /// Each alerted encounter counted with its importance weight.
    pub by_weight: Option<AdvisoryBehaviour>,
    /// Element `k`: alerted encounters with `k` advisory changes (the report's figure).
    pub changes_counts: Vec<u64>,
}

/// The advisory behaviour of each dimension that alerted in `records`, in slot order (S, H, V);
/// a dimension that never alerted (or was not flown) is absent.
///
/// # Errors
/// A record the metrics refuse (a negative weight, changes before the first alert).
pub fn run_behaviour(records: &[EncounterRecord]) -> crate::Result<Vec<RunBehaviour>> {
    let mut out = Vec::new();
    for dimension in Dimension::ALL {
        let alerted: Vec<DimensionActivity> = records
            .iter()
            .map(|r| dimension_activity(r, dimension))
            .filter(|a| a.first_alert_s.is_some())
            .collect();
        let Some(per_encounter) = advisory_behaviour(&alerted, BehaviourWeighting::PerEncounter)?
        else {
            continue;
        };
        out.push(RunBehaviour {
            dimension,
            per_encounter,
            by_weight: advisory_behaviour(&alerted, BehaviourWeighting::ByWeight)?,
            changes_counts: changes_counts(alerted.iter().map(|a| a.changes)),
        });
    }
    Ok(out)
}
