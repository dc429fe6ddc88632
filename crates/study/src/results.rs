//! The study's numbers: one row per (set, equipage, logic set), the hovering heading histograms,
//! the pilot-response model from the study's own P(NMAC) values, and their CSV / JSON files.

use std::fmt::Write as _;

use crate::error::Context;
use casx_metrics::{
    EncounterOutcome, HeadingHistogram, PAPER_HEADING_BINS, ResponseModel, SweepPoint,
    SystemResponse, heading_histogram,
};
use casx_sim::EncounterRecord;
use serde::Serialize;

use super::{Layout, RunRecords, StudyPlan, write_atomic};
use crate::spec::Role;
use casx_sim::Dimension;

/// One row of `results.csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResultRow {
    /// `llcem`, `opsuit` or `hovering`.
    pub set: String,
    /// `eu` or `ee`.
    pub equipage: String,
    /// `none`, `V`, `H`, `S`, `V+H`, `S+H`, `S+V`, `S+V+H`.
    pub logics: String,
    /// Number of encounters.
    pub encounters: u64,
    /// Weighted P(NMAC | CAS, altimetry model).
    pub p_nmac: f64,
    /// Weighted P(NMAC | no CAS, altimetry model) of the same encounters.
    pub p_nmac_nominal: f64,
    /// The risk ratio (paper eq. 2); `None` when the set has no nominal risk.
    pub risk_ratio: Option<f64>,
    /// Bootstrap 95% CI, low end.
    pub ci_low: Option<f64>,
    /// Bootstrap 95% CI, high end.
    pub ci_high: Option<f64>,
    /// Induced risk (DEGAS definition).
    pub induced_risk: Option<f64>,
    /// Weighted fraction of encounters in which the ownship alerted.
    pub alert_rate: f64,
    /// Number of encounters whose flight had an NMAC.
    pub nmac_count: u64,
    /// Weighted median time from first alert to CPA (s).
    pub alert_lead_median_s: Option<f64>,
    /// Weighted mean of the largest cross-track deviation over alerted encounters (ft).
    pub cross_track_dev_mean_ft: Option<f64>,
    /// Weighted mean of the largest vertical deviation over alerted encounters (ft).
    pub vertical_dev_mean_ft: Option<f64>,
    /// Weighted mean of the largest along-track deviation over alerted encounters (ft).
    pub along_track_dev_mean_ft: Option<f64>,
    /// Mean number of advisory changes per alerted encounter.
    pub changes_per_alert: Option<f64>,
    /// Mean number of reversals per alerted encounter.
    pub reversals_per_alert: Option<f64>,
    /// Weighted fraction of the alerted encounters whose first alert is in the first 5 s of
    /// surveillance (the encounter began inside the alerting region); `None` without alerts.
    pub alerts_at_start: Option<f64>,
    /// The same, unweighted.
    pub alerts_at_start_unweighted: Option<f64>,
    /// The ownship's advisory behaviour per dimension that alerted (S, H, V order), over its
    /// alerted encounters: the `<dimension>_*` columns (per alerted encounter).
    pub advisory_behaviour: Vec<casx_sweep::RunBehaviour>,
}

impl ResultRow {
    /// The advisory behaviour of one dimension, when it alerted.
    pub fn behaviour(&self, dimension: casx_sim::Dimension) -> Option<&casx_sweep::RunBehaviour> {
        self.advisory_behaviour
            .iter()
            .find(|b| b.dimension == dimension)
    }
}

impl ResultRow {
    /// Whether the run has more than 1% of its alerted encounters alerting at the start
    /// (weighted or unweighted).
    pub fn alerts_at_start_exceeded(&self) -> bool {
        [self.alerts_at_start, self.alerts_at_start_unweighted]
            .iter()
            .flatten()
            .any(|&f| f > casx_metrics::ALERTS_AT_START_LIMIT)
    }
}

/// The column names of `results.csv`, in order.
pub const RESULT_COLUMNS: &str = "set,equipage,logics,encounters,p_nmac,risk_ratio,ci_low,ci_high,alert_rate,\
p_nmac_nominal,induced_risk,nmac_count,alert_lead_median_s,cross_track_dev_mean_ft,vertical_dev_mean_ft,\
along_track_dev_mean_ft,changes_per_alert,reversals_per_alert,alerts_at_start,alerts_at_start_unweighted,\
speed_alerted,speed_changes_median,speed_changes_mean,speed_strengthened,speed_reversed,speed_realerted,\
speed_changed_early,speed_alert_s_mean,\
horizontal_alerted,horizontal_changes_median,horizontal_changes_mean,horizontal_strengthened,\
horizontal_reversed,horizontal_realerted,horizontal_changed_early,horizontal_alert_s_mean,\
vertical_alerted,vertical_changes_median,vertical_changes_mean,vertical_strengthened,vertical_reversed,\
vertical_realerted,vertical_changed_early,vertical_alert_s_mean";

/// The behaviour columns of one dimension (8, empty when it never alerted), each preceded by a
/// comma.
fn behaviour_columns(row: &ResultRow, dimension: casx_sim::Dimension) -> String {
    match row.behaviour(dimension) {
        None => ",".repeat(8),
        Some(b) => {
            let p = &b.per_encounter;
            format!(
                ",{},{},{},{},{},{},{},{}",
                p.alerted,
                p.changes_median,
                p.changes_mean,
                p.strengthened,
                p.reversed,
                p.realerted,
                p.changed_early,
                p.alert_s_mean
            )
        }
    }
}

/// The metrics crate's view of a simulation record (one definition, shared with the sweep).
pub use casx_sweep::outcome;

fn row(
    plan: &StudyPlan,
    set: &str,
    equipage: &str,
    logics: &str,
    records: &[EncounterRecord],
) -> crate::Result<ResultRow> {
    let m = casx_sweep::run_metrics(records, plan.spec.seed, plan.spec.bootstrap_resamples)
        .with_context(|| format!("the metrics of {set} {equipage} {logics}"))?;
    Ok(ResultRow {
        set: set.into(),
        equipage: equipage.into(),
        logics: logics.into(),
        encounters: m.encounters,
        p_nmac: m.p_nmac,
        p_nmac_nominal: m.p_nmac_nominal,
        risk_ratio: m.risk_ratio,
        ci_low: m.ci_low,
        ci_high: m.ci_high,
        induced_risk: m.induced_risk,
        alert_rate: m.alert_rate,
        nmac_count: m.nmac_count,
        alert_lead_median_s: m.alert_lead_median_s,
        cross_track_dev_mean_ft: m.cross_track_dev_mean_ft,
        vertical_dev_mean_ft: m.vertical_dev_mean_ft,
        along_track_dev_mean_ft: m.along_track_dev_mean_ft,
        changes_per_alert: m.changes_per_alert,
        reversals_per_alert: m.reversals_per_alert,
        alerts_at_start: m.alerts_at_start,
        alerts_at_start_unweighted: m.alerts_at_start_unweighted,
        advisory_behaviour: casx_sweep::run_behaviour(records)
            .with_context(|| format!("the advisory behaviour of {set} {equipage} {logics}"))?,
    })
}

/// Every row of `results.csv`: the unequipped baseline appears under every equipage case.
pub fn result_rows(plan: &StudyPlan, runs: &RunRecords) -> crate::Result<Vec<ResultRow>> {
    let mut rows = Vec::new();
    for set in &plan.spec.sets {
        let set = set.name.as_str();
        for equipage in &plan.spec.equipages {
            for logics in &plan.spec.combinations {
                let flown = if logics == "none" {
                    plan.baseline_equipage()
                } else {
                    equipage
                };
                let records = runs
                    .get(set, flown, logics)
                    .with_context(|| format!("missing run {set} {flown} {logics}"))?;
                rows.push(row(plan, set, equipage, logics, records)?);
            }
        }
    }
    Ok(rows)
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(String::new, |x| format!("{x}"))
}

/// Writes `results.csv`.
pub fn write_results(layout: &Layout, rows: &[ResultRow]) -> crate::Result<()> {
    let mut text = String::from(RESULT_COLUMNS);
    text.push('\n');
    for r in rows {
        let _ = writeln!(
            text,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.set,
            r.equipage,
            r.logics,
            r.encounters,
            r.p_nmac,
            opt(r.risk_ratio),
            opt(r.ci_low),
            opt(r.ci_high),
            r.alert_rate,
            r.p_nmac_nominal,
            opt(r.induced_risk),
            r.nmac_count,
            opt(r.alert_lead_median_s),
            opt(r.cross_track_dev_mean_ft),
            opt(r.vertical_dev_mean_ft),
            opt(r.along_track_dev_mean_ft),
            opt(r.changes_per_alert),
            opt(r.reversals_per_alert),
            opt(r.alerts_at_start),
            opt(r.alerts_at_start_unweighted),
        );
        text.pop();
        for dimension in casx_sim::Dimension::ALL {
            text.push_str(&behaviour_columns(r, dimension));
        }
        text.push('\n');
    }
    write_atomic(&layout.file("results.csv"), text.as_bytes())
}

/// One warning per run with more than 1% of its alerted encounters alerting in the first 5 s
/// of surveillance (weighted or unweighted): its encounters begin inside the alerting region.
pub fn alerts_at_start_warnings(rows: &[ResultRow]) -> Vec<String> {
    rows.iter()
        // The baseline row appears under both equipage cases; `none` never alerts anyway.
        .filter(|r| r.alerts_at_start_exceeded())
        .map(|r| {
            format!(
                "{} {} {}: {:.1}% of the alerted encounters ({:.1}% by weight) alert within {} s of the first surveillance report (limit {}%); these encounters begin inside the alerting region, so the run's risk ratio and alert rate partly measure the set's start, not the logic",
                r.set,
                r.equipage,
                r.logics,
                100.0 * r.alerts_at_start_unweighted.unwrap_or(0.0),
                100.0 * r.alerts_at_start.unwrap_or(0.0),
                casx_metrics::ALERT_AT_START_WINDOW_S,
                100.0 * casx_metrics::ALERTS_AT_START_LIMIT
            )
        })
        .collect()
}

/// A row by its key.
pub fn find<'a>(
    rows: &'a [ResultRow],
    set: &str,
    equipage: &str,
    logics: &str,
) -> Option<&'a ResultRow> {
    rows.iter()
        .find(|r| r.set == set && r.equipage == equipage && r.logics == logics)
}

/// The equipage of the single-set figures: equipped against unequipped when flown.
pub fn figure_equipage(plan: &StudyPlan) -> &str {
    if plan.spec.equipages.iter().any(|e| e == "eu") {
        "eu"
    } else {
        &plan.spec.equipages[0]
    }
}

/// The NMACs by relative heading at CPA of the heading-histogram set (the paper's hovering
/// set) for every logic flown alone, in the spec's logic order, the paper's 50 bins of 7.2 deg;
/// empty when no set has the role.
pub fn heading_histograms(
    plan: &StudyPlan,
    runs: &RunRecords,
) -> crate::Result<Vec<(String, HeadingHistogram)>> {
    let Some(set) = plan.spec.set_for(Role::HeadingHistogram) else {
        return Ok(Vec::new());
    };
    let equipage = figure_equipage(plan);
    plan.spec
        .logics
        .iter()
        .filter(|l| plan.spec.combinations.contains(&l.tag))
        .map(|l| {
            let records = runs
                .get(&set.name, equipage, &l.tag)
                .with_context(|| format!("missing {} run of {}", set.name, l.tag))?;
            let outcomes: Vec<EncounterOutcome> = records.iter().map(outcome).collect();
            Ok((
                l.tag.clone(),
                heading_histogram(&outcomes, PAPER_HEADING_BINS)?,
            ))
        })
        .collect()
}

/// Writes `heading_histograms.csv`.
pub fn write_histograms(
    layout: &Layout,
    histograms: &[(String, HeadingHistogram)],
) -> crate::Result<()> {
    let mut text = String::from("logics,bin_start_deg,bin_end_deg,nmac_count,weighted_p_nmac\n");
    for (logics, h) in histograms {
        for i in 0..h.bins() {
            let _ = writeln!(
                text,
                "{logics},{},{},{},{}",
                h.bin_start_deg(i),
                h.bin_start_deg(i + 1),
                h.nmac_counts[i],
                h.weighted_p_nmac[i]
            );
        }
    }
    write_atomic(&layout.file("heading_histograms.csv"), text.as_bytes())
}

/// The pilot-response model computed from the study's LLCEM equipped-equipped P(NMAC) values
/// (the paper's Table 4 uses those: its H, V and H+V rows over None are its EE risk ratios).
#[derive(Debug, Clone, Serialize)]
pub struct PilotResponse {
    /// P(NMAC | subset responded) per subset, paper names (`None`, `H`, `H+V+S`, ...).
    pub entries: Vec<(String, f64)>,
    /// The system with speed (S, H, V) at P_none = 0.1.
    pub with_speed: SystemResponse,
    /// The system without speed (H, V) at P_none = 0.1.
    pub without_speed: SystemResponse,
    /// Sweep of P_none from 0 to 1 (with speed).
    pub sweep_with_speed: Vec<SweepPoint>,
    /// Sweep of P_none from 0 to 1 (without speed).
    pub sweep_without_speed: Vec<SweepPoint>,
}

/// The paper's P_none of Table 4.
pub const TABLE4_P_NONE: f64 = 0.1;

/// The combination of the spec flying exactly these logics, if any.
fn combination_of<'a>(plan: &'a StudyPlan, tags: &[&str]) -> Option<&'a str> {
    plan.spec
        .combinations
        .iter()
        .find(|c| {
            let parts: Vec<&str> = if c.as_str() == "none" {
                Vec::new()
            } else {
                c.split('+').collect()
            };
            parts.len() == tags.len() && tags.iter().all(|t| parts.contains(t))
        })
        .map(String::as_str)
}

/// Builds the pilot-response model from the rows of the pilot-response set, equipped against
/// equipped, over the first logic of each dimension in the spec; `None` when the spec has no
/// such set, no `ee` case, not all three dimensions or not every subset of them flown.
pub fn pilot_response(
    plan: &StudyPlan,
    rows: &[ResultRow],
) -> crate::Result<Option<PilotResponse>> {
    let Some(set) = plan.spec.set_for(Role::PilotResponse) else {
        return Ok(None);
    };
    if !plan.spec.equipages.iter().any(|e| e == "ee") {
        return Ok(None);
    }
    let mut tags = Vec::new();
    for d in Dimension::ALL {
        match plan.spec.logics.iter().find(|l| l.dimension == d) {
            Some(l) => tags.push(l.tag.as_str()),
            None => return Ok(None),
        }
    }
    let [s, h, v] = [tags[0], tags[1], tags[2]];
    // The response model's subsets, by dimension letters (its `without("S")` drops speed).
    let subsets: [(&str, Vec<&str>); 8] = [
        ("None", vec![]),
        ("H", vec![h]),
        ("V", vec![v]),
        ("S", vec![s]),
        ("H+S", vec![s, h]),
        ("V+S", vec![s, v]),
        ("H+V", vec![v, h]),
        ("H+V+S", vec![s, v, h]),
    ];
    let mut entries = Vec::new();
    for (name, subset) in subsets {
        let Some(logics) = combination_of(plan, &subset) else {
            return Ok(None);
        };
        let p = find(rows, &set.name, "ee", logics)
            .with_context(|| format!("no {} ee {logics} row", set.name))?
            .p_nmac;
        entries.push((name.to_string(), p));
    }
    let model = ResponseModel::new(entries.iter().map(|(k, v)| (k.as_str(), *v)))?;
    let without = model.without("S")?;
    Ok(Some(PilotResponse {
        with_speed: model.evaluate(TABLE4_P_NONE)?,
        without_speed: without.evaluate(TABLE4_P_NONE)?,
        sweep_with_speed: model.sweep(200)?,
        sweep_without_speed: without.sweep(200)?,
        entries,
    }))
}

/// Writes `pilot_response.csv` (the sweep of both systems).
pub fn write_pilot_response(layout: &Layout, pilot: &PilotResponse) -> crate::Result<()> {
    let mut text = String::from("system,p_none,total_p_nmac,ratio_to_none\n");
    for (system, sweep) in [
        ("with_speed", &pilot.sweep_with_speed),
        ("without_speed", &pilot.sweep_without_speed),
    ] {
        for point in sweep {
            let _ = writeln!(
                text,
                "{system},{},{},{}",
                point.p_none,
                point.total_p_nmac,
                opt(point.ratio_to_none)
            );
        }
    }
    write_atomic(&layout.file("pilot_response.csv"), text.as_bytes())
}

/// Writes `summary.json`.
pub fn write_summary(
    layout: &Layout,
    plan: &StudyPlan,
    rows: &[ResultRow],
    pilot: Option<&PilotResponse>,
    wall_s: f64,
) -> crate::Result<()> {
    let value = serde_json::json!({
        "plan": plan,
        "wall_s": wall_s,
        "results": rows,
        "pilot_response": pilot.map(|pilot| serde_json::json!({
            "p_none": TABLE4_P_NONE,
            "entries": pilot.entries,
            "with_speed": pilot.with_speed,
            "without_speed": pilot.without_speed,
        })),
    });
    write_atomic(
        &layout.file("summary.json"),
        serde_json::to_string_pretty(&value)?.as_bytes(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(logics: &str, weighted: Option<f64>, unweighted: Option<f64>) -> ResultRow {
        ResultRow {
            set: "llcem".into(),
            equipage: "eu".into(),
            logics: logics.into(),
            encounters: 10,
            p_nmac: 0.0,
            p_nmac_nominal: 0.0,
            risk_ratio: None,
            ci_low: None,
            ci_high: None,
            induced_risk: None,
            alert_rate: 0.0,
            nmac_count: 0,
            alert_lead_median_s: None,
            cross_track_dev_mean_ft: None,
            vertical_dev_mean_ft: None,
            along_track_dev_mean_ft: None,
            changes_per_alert: None,
            reversals_per_alert: None,
            alerts_at_start: weighted,
            alerts_at_start_unweighted: unweighted,
            advisory_behaviour: Vec::new(),
        }
    }

    #[test]
    fn runs_over_one_percent_at_the_start_are_warned_about_weighted_or_not() {
        let rows = [
            row("none", None, None),
            row("V", Some(0.01), Some(0.0)),
            row("H", Some(0.002), Some(0.011)),
            row("S", Some(0.25), Some(0.3)),
        ];
        let warnings = alerts_at_start_warnings(&rows);
        assert_eq!(warnings.len(), 2, "{warnings:?}");
        assert!(
            warnings[0].starts_with("llcem eu H: 1.1% of the alerted encounters (0.2% by weight)")
        );
        assert!(
            warnings[1].starts_with("llcem eu S: 30.0%"),
            "{}",
            warnings[1]
        );
    }
}
