//! `sweep.csv`, `frontier.svg`, `sweep.html` and `operating_points.json`.

use std::fmt::Write as _;
use std::path::Path;

use casx_logics::LogicKind;
use casx_metrics::reference::{PAPER_EE, PAPER_EU, PaperPoint};
use casx_metrics::report::{
    Block, EE_COLOR, EU_COLOR, FrontierFigure, FrontierPoint, FrontierSeries, Report, ReportFigure,
    ReportSection, ReportTable, frontier_figure, non_dominated, render_html,
};

use crate::error::{Result, SweepError};
use crate::operating_points::{OperatingPoint, OperatingPoints};
use crate::plan::SweepPlan;
use crate::settings::describe;
use crate::store::write_atomic;
use crate::{PointResult, SweepFiles};

/// The paper's point of a logic alone (`V`, `H`, `S`) in an equipage case (`eu`, `ee`).
pub fn paper_point(kind: LogicKind, equipage: &str) -> Option<PaperPoint> {
    let logics = match kind {
        LogicKind::Speed => "S",
        LogicKind::Horizontal => "H",
        LogicKind::Vertical => "V",
    };
    let table: &[PaperPoint] = match equipage {
        "eu" => &PAPER_EU,
        "ee" => &PAPER_EE,
        _ => return None,
    };
    table.iter().find(|p| p.logics == logics).copied()
}

/// Marks each result non-dominated within its equipage case (points without a risk ratio are
/// left out: their set had no nominal risk).
pub(crate) fn mark_non_dominated(results: &mut [PointResult]) {
    let cases: Vec<String> = results.iter().map(|r| r.equipage.clone()).collect();
    for case in &cases {
        let idx: Vec<usize> = (0..results.len())
            .filter(|&i| &results[i].equipage == case && results[i].llcem.risk_ratio.is_some())
            .collect();
        let coords: Vec<(f64, f64)> = idx
            .iter()
            .map(|&i| {
                (
                    results[i].opsuit.alert_rate,
                    results[i].llcem.risk_ratio.unwrap_or(0.0),
                )
            })
            .collect();
        for (&i, front) in idx.iter().zip(non_dominated(&coords)) {
            results[i].non_dominated = front;
        }
    }
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(String::new, |x| format!("{x}"))
}

fn fmt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".to_string(), |x| format!("{x:.digits$}"))
}

/// A CSV cell: quoted when it holds a comma or a quote.
fn cell(text: &str) -> String {
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

fn csv(plan: &SweepPlan, results: &[PointResult]) -> String {
    let mut text = String::from("point");
    for vary in &plan.vary {
        let _ = write!(text, ",{}", cell(&vary.key));
    }
    text.push_str(
        ",equipage,llcem_risk_ratio,llcem_ci_low,llcem_ci_high,opsuit_alert_rate,llcem_induced_risk,\
llcem_p_nmac,llcem_p_nmac_nominal,llcem_alert_rate,opsuit_cross_track_dev_mean_ft,opsuit_vertical_dev_mean_ft,\
opsuit_along_track_dev_mean_ft,llcem_alerts_at_start,opsuit_alerts_at_start,non_dominated,table_hash,full_hash\n",
    );
    for r in results {
        text.push_str(&r.point.id);
        for (_, value) in &r.point.settings {
            let _ = write!(text, ",{}", cell(&value.to_string()));
        }
        let _ = writeln!(
            text,
            ",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.equipage,
            opt(r.llcem.risk_ratio),
            opt(r.llcem.ci_low),
            opt(r.llcem.ci_high),
            r.opsuit.alert_rate,
            opt(r.llcem.induced_risk),
            r.llcem.p_nmac,
            r.llcem.p_nmac_nominal,
            r.llcem.alert_rate,
            opt(r.opsuit.cross_track_dev_mean_ft),
            opt(r.opsuit.vertical_dev_mean_ft),
            opt(r.opsuit.along_track_dev_mean_ft),
            opt(r.llcem.alerts_at_start),
            opt(r.opsuit.alerts_at_start),
            r.non_dominated,
            r.point.table_hash,
            r.point.full_hash
        );
    }
    text
}

fn equipage_label(equipage: &str) -> &'static str {
    if equipage == "ee" {
        "equipped-equipped"
    } else {
        "equipped-unequipped"
    }
}

fn figure(plan: &SweepPlan, results: &[PointResult], kind: LogicKind) -> FrontierFigure {
    FrontierFigure {
        title: format!(
            "{}: risk ratio against alert rate over the sweep",
            plan.logic
        ),
        series: plan
            .equipages
            .iter()
            .map(|eq| FrontierSeries {
                label: equipage_label(eq).to_string(),
                color: if eq == "ee" { EE_COLOR } else { EU_COLOR }.to_string(),
                points: results
                    .iter()
                    .filter(|r| &r.equipage == eq)
                    .filter_map(|r| {
                        Some(FrontierPoint {
                            label: r.point.id.clone(),
                            alert_rate: r.opsuit.alert_rate,
                            risk_ratio: r.llcem.risk_ratio?,
                            ci_low: r.llcem.ci_low,
                            ci_high: r.llcem.ci_high,
                        })
                    })
                    .collect(),
                reference: paper_point(kind, eq).map(|p| FrontierPoint {
                    label: format!(
                        "paper {} {eq} ({:.3}, {:.3})",
                        p.logics, p.alert_rate, p.risk_ratio
                    ),
                    alert_rate: p.alert_rate,
                    risk_ratio: p.risk_ratio,
                    ci_low: None,
                    ci_high: None,
                }),
            })
            .collect(),
    }
}

/// How the sweep's points of one equipage case stand against the paper's point: reached (a point
/// at or below it in both), or by how much they miss it.
pub(crate) fn paper_comparison(
    results: &[PointResult],
    equipage: &str,
    paper: &PaperPoint,
) -> String {
    let points: Vec<(&PointResult, f64)> = results
        .iter()
        .filter(|r| r.equipage == equipage)
        .filter_map(|r| Some((r, r.llcem.risk_ratio?)))
        .collect();
    let name = |r: &PointResult| format!("{} ({})", r.point.id, describe(&r.point.settings));
    let head = format!(
        "{}: the paper's {} point is alert rate {:.4}, risk ratio {:.4}.",
        equipage_label(equipage),
        paper.logics,
        paper.alert_rate,
        paper.risk_ratio
    );
    if points.is_empty() {
        return format!("{head} No point has a risk ratio (no nominal risk in the LLCEM set).");
    }
    let dominating = points
        .iter()
        .filter(|(r, rr)| r.opsuit.alert_rate <= paper.alert_rate && *rr <= paper.risk_ratio)
        .min_by(|a, b| a.1.total_cmp(&b.1));
    let nearest = points
        .iter()
        .min_by(|a, b| {
            (a.0.opsuit.alert_rate - paper.alert_rate)
                .abs()
                .total_cmp(&(b.0.opsuit.alert_rate - paper.alert_rate).abs())
        })
        .expect("points is not empty");
    let nearest_text = format!(
        "Nearest in alert rate: {} at alert rate {:.4}, risk ratio {:.4} ({:.2} times the paper's).",
        name(nearest.0),
        nearest.0.opsuit.alert_rate,
        nearest.1,
        nearest.1 / paper.risk_ratio
    );
    if let Some((r, rr)) = dominating {
        return format!(
            "{head} Reached: {} has alert rate {:.4} and risk ratio {:.4}, both at or below the paper's. {nearest_text}",
            name(r),
            r.opsuit.alert_rate,
            rr
        );
    }
    let mut text =
        format!("{head} Not reached: no point is at or below the paper's point in both.");
    match points
        .iter()
        .filter(|(r, _)| r.opsuit.alert_rate <= paper.alert_rate)
        .min_by(|a, b| a.1.total_cmp(&b.1))
    {
        Some((r, rr)) => {
            let _ = write!(
                text,
                " At alert rates up to the paper's the lowest risk ratio is {rr:.4} ({}), {:.2} times the paper's ({:+.4}).",
                name(r),
                rr / paper.risk_ratio,
                rr - paper.risk_ratio
            );
        }
        None => {
            let _ = write!(text, " No point alerts as rarely as the paper's logic.");
        }
    }
    match points
        .iter()
        .filter(|(_, rr)| *rr <= paper.risk_ratio)
        .min_by(|a, b| a.0.opsuit.alert_rate.total_cmp(&b.0.opsuit.alert_rate))
    {
        Some((r, _)) => {
            let _ = write!(
                text,
                " At risk ratios up to the paper's the lowest alert rate is {:.4} ({}), {:+.4} from the paper's.",
                r.opsuit.alert_rate,
                name(r),
                r.opsuit.alert_rate - paper.alert_rate
            );
        }
        None => {
            let _ = write!(text, " No point is as safe as the paper's logic.");
        }
    }
    format!("{text} {nearest_text}")
}

fn table(plan: &SweepPlan, results: &[PointResult]) -> ReportTable {
    let mut header: Vec<String> = vec!["point".into()];
    header.extend(plan.vary.iter().map(|v| v.key.clone()));
    header.extend(
        [
            "equipage",
            "risk ratio (LLCEM)",
            "95% CI",
            "alert rate (OpSuit)",
            "induced risk",
            "mean cross-track dev (ft)",
            "mean vertical dev (ft)",
            "mean along-track dev (ft)",
            "non-dominated",
            "table",
        ]
        .map(String::from),
    );
    ReportTable {
        caption: "Every point: risk ratio and induced risk on LLCEM, alert rate and mean path deviations (alerted encounters) on OpSuit".into(),
        header,
        rows: results
            .iter()
            .map(|r| {
                let mut row = vec![r.point.id.clone()];
                row.extend(r.point.settings.iter().map(|(_, v)| v.to_string()));
                row.extend([
                    r.equipage.clone(),
                    fmt(r.llcem.risk_ratio, 4),
                    match (r.llcem.ci_low, r.llcem.ci_high) {
                        (Some(a), Some(b)) => format!("[{a:.4}, {b:.4}]"),
                        _ => "-".into(),
                    },
                    format!("{:.4}", r.opsuit.alert_rate),
                    fmt(r.llcem.induced_risk, 4),
                    fmt(r.opsuit.cross_track_dev_mean_ft, 0),
                    fmt(r.opsuit.vertical_dev_mean_ft, 0),
                    fmt(r.opsuit.along_track_dev_mean_ft, 0),
                    if r.non_dominated { "yes" } else { "" }.into(),
                    r.point.table_hash.clone(),
                ]);
                row
            })
            .collect(),
    }
}

/// Writes every output but `sweep.json`; returns their paths.
pub(crate) fn write_outputs(
    root: &Path,
    plan: &SweepPlan,
    results: &[PointResult],
    kind: LogicKind,
    made_by: &str,
) -> Result<SweepFiles> {
    let csv_path = root.join("sweep.csv");
    write_atomic(&csv_path, csv(plan, results).as_bytes())?;

    let svg = frontier_figure(&figure(plan, results, kind))?;
    let frontier = root.join("frontier.svg");
    write_atomic(&frontier, svg.markup.as_bytes())?;

    let comparisons: Vec<String> = plan
        .equipages
        .iter()
        .filter_map(|eq| Some(paper_comparison(results, eq, &paper_point(kind, eq)?)))
        .collect();
    let mut blocks = vec![
        Block::Paragraph(
            "Each point is the logic with the settings in its row, its table solved from them (points that differ only \
             in online settings share one), flown on the same LLCEM (importance-sampled llcem-close) and OpSuit \
             encounters with the same seed: the comparisons between points are paired. Risk ratio (paper eq. 2) on \
             LLCEM with its 95% percentile-bootstrap interval (vertical bars), alert rate on OpSuit. The line joins \
             the non-dominated points (no other point has both a lower alert rate and a lower risk ratio); the star is \
             the paper's point for this logic alone."
                .into(),
        ),
        Block::Figure(ReportFigure {
            id: "frontier".into(),
            svg,
            caption: "Risk ratio (log scale) against alert rate".into(),
        }),
    ];
    blocks.extend(comparisons.iter().cloned().map(Block::Paragraph));
    blocks.push(Block::Table(table(plan, results)));
    let report = Report {
        title: format!("casx sweep: {}", plan.logic),
        intro: vec![
            format!(
                "{} logic {}, {} points ({} sample) on {} distinct tables; sets {}; seed {}; equipage {}.",
                plan.kind,
                plan.logic,
                plan.points.len(),
                plan.sample,
                plan.distinct_tables(),
                plan.sets
                    .iter()
                    .map(|s| format!("{} ({}, {} encounters)", s.name, s.model, s.encounters))
                    .collect::<Vec<_>>()
                    .join(", "),
                plan.seed,
                plan.equipages.join(", ")
            ),
            format!("Made by: {made_by}"),
            "Every number is also in sweep.csv; the plan is in sweep.json.".into(),
        ],
        warnings: Vec::new(),
        sections: vec![ReportSection {
            heading: "Safety against alerting".into(),
            blocks,
        }],
    };
    let html = root.join("sweep.html");
    write_atomic(&html, render_html(&report)?.as_bytes())?;

    let points = OperatingPoints {
        format: crate::operating_points::FORMAT.into(),
        logic: plan.logic.clone(),
        kind: plan.kind.clone(),
        command: made_by.to_string(),
        sets: plan.sets.clone(),
        seed: plan.seed,
        pilot_delay: plan.pilot_delay,
        points: results
            .iter()
            .filter(|r| r.equipage == "eu")
            .map(|r| OperatingPoint {
                id: r.point.id.clone(),
                settings: r.point.settings.clone(),
                opsuit_alert_rate: r.opsuit.alert_rate,
                llcem_risk_ratio: r.llcem.risk_ratio,
                llcem_ci: r.llcem.ci_low.zip(r.llcem.ci_high),
            })
            .collect(),
    };
    let operating_points = root.join("operating_points.json");
    let text = serde_json::to_string_pretty(&points).map_err(|source| SweepError::Json {
        context: "the operating points".into(),
        source,
    })?;
    write_atomic(&operating_points, format!("{text}\n").as_bytes())?;
    Ok(SweepFiles {
        csv: csv_path,
        frontier,
        html,
        plan: root.join("sweep.json"),
        operating_points,
    })
}
