//! `report.html` and `figures/*.svg`: the study's figures and tables, next to the paper's.

use std::path::PathBuf;

use casx_metrics::reference::{PAPER_EE, PAPER_EU, PAPER_HOVERING, PAPER_TABLE4_PNMAC};
use casx_metrics::report::{
    AlertingProfile, Block, ChangesSeries, HistogramQuantity, HistogramSeries, PilotResponseCurve,
    Report, ReportFigure, ReportSection, ReportTable, RiskBar, ScatterFigure, ScatterPoint, Svg,
    advisory_changes_figure, alerting_profile, heading_histogram_overlay, paper_scatter_points,
    pilot_response_curve, pilot_response_table, render_html, risk_alert_scatter, risk_ratio_bars,
};
use casx_metrics::{HeadingHistogram, ResponseModel};

use super::results::{PilotResponse, ResultRow, TABLE4_P_NONE, find};
use super::{EQUIPAGES, LOGIC_SETS, Layout, StudyPlan, write_atomic};

fn figure(layout: &Layout, id: &str, svg: Svg, caption: &str) -> crate::Result<Block> {
    write_atomic(
        &layout.file(&format!("figures/{id}.svg")),
        svg.markup.as_bytes(),
    )?;
    Ok(Block::Figure(ReportFigure {
        id: id.to_string(),
        svg,
        caption: caption.to_string(),
    }))
}

fn fmt(v: Option<f64>) -> String {
    v.map_or_else(|| "-".to_string(), |x| format!("{x:.4}"))
}

/// The scatter points of one equipage: risk ratio on LLCEM, alert rate on OpSuit.
fn scatter_points(rows: &[ResultRow], equipage: &str) -> Vec<ScatterPoint> {
    LOGIC_SETS
        .iter()
        .filter(|l| **l != "none")
        .filter_map(|logics| {
            let llcem = find(rows, "llcem", equipage, logics)?;
            let opsuit = find(rows, "opsuit", equipage, logics)?;
            Some(ScatterPoint {
                logics: logics.to_string(),
                alert_rate: opsuit.alert_rate,
                risk_ratio: llcem.risk_ratio?,
                ci_low: llcem.ci_low,
                ci_high: llcem.ci_high,
            })
        })
        .collect()
}

fn results_table(rows: &[ResultRow], set: &str) -> ReportTable {
    ReportTable {
        caption: format!("{set}: every logic set, both equipage cases"),
        header: [
            "equipage",
            "logics",
            "encounters",
            "P(NMAC)",
            "risk ratio",
            "95% CI",
            "alert rate",
            "NMACs",
            "median alert lead (s)",
            "mean cross-track dev (ft)",
            "mean vertical dev (ft)",
            "mean along-track dev (ft)",
            "alerts at start",
        ]
        .map(String::from)
        .to_vec(),
        rows: EQUIPAGES
            .iter()
            .flat_map(|eq| {
                LOGIC_SETS
                    .iter()
                    .filter_map(move |l| find(rows, set, eq, l))
            })
            .map(|r| {
                vec![
                    r.equipage.clone(),
                    r.logics.clone(),
                    r.encounters.to_string(),
                    format!("{:.3e}", r.p_nmac),
                    fmt(r.risk_ratio),
                    match (r.ci_low, r.ci_high) {
                        (Some(a), Some(b)) => format!("[{a:.4}, {b:.4}]"),
                        _ => "-".into(),
                    },
                    format!("{:.4}", r.alert_rate),
                    r.nmac_count.to_string(),
                    r.alert_lead_median_s
                        .map_or("-".into(), |v| format!("{v:.1}")),
                    r.cross_track_dev_mean_ft
                        .map_or("-".into(), |v| format!("{v:.0}")),
                    r.vertical_dev_mean_ft
                        .map_or("-".into(), |v| format!("{v:.0}")),
                    r.along_track_dev_mean_ft
                        .map_or("-".into(), |v| format!("{v:.0}")),
                    r.alerts_at_start_unweighted
                        .map_or("-".into(), |v| format!("{:.1}%", 100.0 * v)),
                ]
            })
            .collect(),
    }
}

/// A blend's dimension is labelled `S+V+H: vertical`; a single logic by its tag.
fn behaviour_label(logics: &str, dimension: casx_sim::Dimension, dims: usize) -> String {
    if dims > 1 || logics.contains('+') {
        format!("{logics}: {}", dimension.name())
    } else {
        logics.to_string()
    }
}

/// The ownship's advisory behaviour of one set, every logic set and dimension that alerted.
fn behaviour_table(rows: &[ResultRow], set: &str) -> ReportTable {
    let pct = |v: f64| format!("{:.1}%", 100.0 * v);
    ReportTable {
        caption: format!(
            "{set}: the ownship's advisory behaviour per dimension, over its alerted encounters (each counted once)"
        ),
        header: [
            "equipage",
            "logics: dimension",
            "alerted",
            "changes, median",
            "changes, mean",
            "strengthened",
            "reversed",
            "alerts again after COC",
            "changed within 5 s of the first alert",
            "mean alert duration (s)",
        ]
        .map(String::from)
        .to_vec(),
        rows: EQUIPAGES
            .iter()
            .flat_map(|eq| {
                LOGIC_SETS
                    .iter()
                    .filter_map(move |l| find(rows, set, eq, l))
            })
            .filter(|r| r.logics != "none")
            .flat_map(|r| {
                let dims = r.advisory_behaviour.len();
                r.advisory_behaviour.iter().map(move |b| {
                    let p = &b.per_encounter;
                    vec![
                        r.equipage.clone(),
                        behaviour_label(&r.logics, b.dimension, dims),
                        p.alerted.to_string(),
                        format!("{}", p.changes_median),
                        format!("{:.2}", p.changes_mean),
                        pct(p.strengthened),
                        pct(p.reversed),
                        pct(p.realerted),
                        pct(p.changed_early),
                        format!("{:.1}", p.alert_s_mean),
                    ]
                })
            })
            .collect(),
    }
}

/// The distribution of changes per alerted encounter of one set and equipage: each single logic
/// and each dimension of the full blend (dashed, in its color).
fn changes_series(rows: &[ResultRow], set: &str, equipage: &str) -> Vec<ChangesSeries> {
    // The single logics and the full blend: all seven sets' dimensions are 12 lines (the table
    // has them all).
    LOGIC_SETS
        .iter()
        .filter(|l| **l != "none" && (!l.contains('+') || l.matches('+').count() == 2))
        .filter_map(|l| find(rows, set, equipage, l))
        .flat_map(|r| {
            let dims = r.advisory_behaviour.len();
            r.advisory_behaviour.iter().map(move |b| ChangesSeries {
                label: behaviour_label(&r.logics, b.dimension, dims),
                logics: r.logics.clone(),
                counts: b.changes_counts.clone(),
            })
        })
        .collect()
}

/// How the report names the study's pilot (the paper does not state its pilot model;
/// docs/decisions/study.md).
fn pilot_sentence(delay: casx_dynamics::DelayModel) -> String {
    let which = if delay == casx_dynamics::DelayModel::CLASSIC {
        "the classic ACAS X pilot: a first advisory is followed after 5 s, a later one after 3 s"
            .to_string()
    } else {
        match delay {
            casx_dynamics::DelayModel::Fixed {
                first_s,
                subsequent_s,
            } => format!(
                "a pilot who follows a first advisory after {first_s} s and a later one after {subsequent_s} s (`--pilot-delay {delay}`)"
            ),
            casx_dynamics::DelayModel::Markov { .. } => format!(
                "a pilot whose start is geometric each second (`--pilot-delay {delay}`: means 5 s for a first advisory or a reversal, 3 s for a same-sense change)"
            ),
        }
    };
    format!(
        "Every equipped aircraft flies its advisories with {which}. The paper does not state its pilot model; the \
         horizontal logic is the most sensitive to it (docs/decisions/study.md)."
    )
}

/// Renders every figure, writes them and `report.html`; returns the report's path.
pub fn write_report(
    layout: &Layout,
    plan: &StudyPlan,
    rows: &[ResultRow],
    histograms: &[(String, HeadingHistogram)],
    profile: &AlertingProfile,
    pilot: &PilotResponse,
    warnings: &[String],
    wall_s: f64,
) -> crate::Result<PathBuf> {
    let mut sections = Vec::new();

    // Risk ratio against alert rate.
    let mut blocks = vec![
        Block::Paragraph(
            "P(NMAC) risk ratio (paper eq. 2) on the LLCEM set against the alert rate on the OpSuit set, for every \
             logic set alone and blended. Error bars: 95% percentile-bootstrap confidence intervals over encounters. \
             Faint markers: the paper's values. Right panels zoom in without speed-only."
                .into(),
        ),
        Block::Paragraph(pilot_sentence(plan.pilot_delay)),
    ];
    for (equipage, title, paper) in [
        ("eu", "Equipped against unequipped intruders", &PAPER_EU[..]),
        (
            "ee",
            "Equipped against equipped intruders (coordinated)",
            &PAPER_EE[..],
        ),
    ] {
        let svg = risk_alert_scatter(&ScatterFigure {
            title: title.to_string(),
            points: scatter_points(rows, equipage),
            reference: paper_scatter_points(paper),
        })?;
        blocks.push(figure(
            layout,
            &format!("risk-alert-{equipage}"),
            svg,
            title,
        )?);
    }
    blocks.push(Block::Table(results_table(rows, "llcem")));
    blocks.push(Block::Table(results_table(rows, "opsuit")));
    sections.push(ReportSection {
        heading: "Safety and alerting".into(),
        blocks,
    });

    // Hovering.
    let bars: Vec<RiskBar> = [("S", "Speed"), ("V", "Vertical"), ("H", "Horizontal")]
        .iter()
        .filter_map(|(logics, label)| {
            let r = find(rows, "hovering", "eu", logics)?;
            Some(RiskBar {
                label: label.to_string(),
                logics: logics.to_string(),
                risk_ratio: r.risk_ratio?,
                ci_low: r.ci_low,
                ci_high: r.ci_high,
                reference: PAPER_HOVERING
                    .iter()
                    .find(|(l, _)| l == logics)
                    .map(|(_, v)| *v),
            })
        })
        .collect();
    let mut blocks = vec![Block::Paragraph(
        "A hovering rotorcraft ownship (heading north) against fixed-wing intruders that loiter, transit, land or \
         take off, each passing within 500 ft horizontally and 100 ft vertically (an NMAC without avoidance); \
         equipped against unequipped. A horizontal advisory first needs the rotorcraft to reach 30 kt at 0.0625 g."
            .into(),
    )];
    if !bars.is_empty() {
        blocks.push(figure(
            layout,
            "hovering-risk",
            risk_ratio_bars("Hovering set: risk ratio", &bars)?,
            "Hovering risk ratios; dashed: the paper",
        )?);
    }
    let series: Vec<HistogramSeries> = histograms
        .iter()
        .filter(|(l, _)| l != "V")
        .map(|(logics, h)| HistogramSeries {
            label: if logics == "S" {
                "Speed logic".into()
            } else {
                "Horizontal logic".into()
            },
            logics: logics.clone(),
            histogram: h.clone(),
        })
        .collect();
    blocks.push(figure(
        layout,
        "hovering-heading",
        heading_histogram_overlay("Hovering set: NMACs by relative heading at CPA", &series, HistogramQuantity::NmacCount)?,
        "Encounters with an NMAC by the intruder's heading relative to the ownship's at CPA (7.2 deg bins)",
    )?);
    blocks.push(Block::Table(results_table(rows, "hovering")));
    sections.push(ReportSection {
        heading: "Hovering".into(),
        blocks,
    });

    // Advisory behaviour.
    let mut blocks = vec![Block::Paragraph(
        "How the ownship's advisories evolve once it alerts, per advisory dimension, over the alerted encounters \
         (each counted once; docs/decisions/metrics.md): advisory changes after the first alert (a return to COC \
         included), the share with a strengthening, a reversal, a new alert after a return to COC, and a change \
         within 5 s of the first alert (before the classic pilot has flown the first advisory), and the mean \
         seconds with an advisory in force. Fielded ACAS X logics hold one advisory per encounter."
            .into(),
    )];
    let series = changes_series(rows, "llcem", "eu");
    if !series.is_empty() {
        blocks.push(figure(
            layout,
            "advisory-changes-llcem-eu",
            advisory_changes_figure(
                "LLCEM set, equipped against unequipped: advisory changes per alerted encounter",
                &series,
            )?,
            "Share of the alerted LLCEM encounters (equipped against unequipped) by number of advisory changes, \
             each logic alone and each dimension of S+V+H (dashed); every logic set is in the tables below",
        )?);
    }
    for set in ["llcem", "opsuit", "hovering"] {
        let table = behaviour_table(rows, set);
        if !table.rows.is_empty() {
            blocks.push(Block::Table(table));
        }
    }
    sections.push(ReportSection {
        heading: "Advisory behaviour".into(),
        blocks,
    });

    // Alerting profile.
    sections.push(ReportSection {
        heading: "Alerting profile".into(),
        blocks: vec![
            Block::Paragraph(format!(
                "Which logics alert against a co-altitude intruder at each position around an unresponsive ownship \
                 (at the origin, flying up the page at {} ft/s; intruder at {} ft/s, {} headings per cell, \
                 surveillance noise on, {} belief samples). A cell is colored by every logic that alerts there for \
                 at least one intruder heading.",
                super::profile::OWN_SPEED_FPS,
                super::profile::INTRUDER_SPEED_FPS,
                super::profile::HEADINGS,
                super::profile::BELIEF_SAMPLES
            )),
            figure(layout, "alerting-profile", alerting_profile("Alerting profile (top view)", profile)?, "Alerting regions, NM")?,
        ],
    });

    // Pilot response.
    let paper = ResponseModel::parse(PAPER_TABLE4_PNMAC)?;
    let paper_without = paper.without("S")?;
    let curves = [
        PilotResponseCurve {
            label: "Without speed".into(),
            points: pilot.sweep_without_speed.clone(),
        },
        PilotResponseCurve {
            label: "With speed".into(),
            points: pilot.sweep_with_speed.clone(),
        },
    ];
    let reference = [
        PilotResponseCurve {
            label: "Without speed (paper)".into(),
            points: paper_without.sweep(200)?,
        },
        PilotResponseCurve {
            label: "With speed (paper)".into(),
            points: paper.sweep(200)?,
        },
    ];
    sections.push(ReportSection {
        heading: "Pilot response".into(),
        blocks: vec![
            Block::Paragraph(format!(
                "The probabilistic pilot-response model: with N advisory dimensions the pilot responds to each \
                 independently with p = 1 - P_none^(1/N). P(NMAC | subset responded) is the study's LLCEM \
                 equipped-equipped P(NMAC) of that logic set. Table at P_none = {TABLE4_P_NONE}."
            )),
            Block::Table(pilot_response_table("System P(NMAC) by responded subset", &[pilot.with_speed.clone(), pilot.without_speed.clone()])),
            figure(
                layout,
                "pilot-response",
                pilot_response_curve("Total system P(NMAC) / P(NMAC | no response)", &curves, &reference)?,
                "Against the probability of no response; dashed: from the paper's Table 4",
            )?,
        ],
    });

    if let Some(section) =
        super::operating::report_section(&plan.operating_points, &plan.tables, rows)
    {
        sections.insert(0, section);
    }
    let report = Report {
        title: "casx study: speed-change advisories against horizontal and vertical logics".into(),
        intro: vec![
            format!(
                "{} run, seed {}, {:.0} s wall time. Tables: {}. Sets: {}.",
                if plan.tiny {
                    "Tiny"
                } else if plan.quick {
                    "Quick"
                } else {
                    "Default"
                },
                plan.seed,
                wall_s,
                plan.tables.join(", "),
                plan.sets.iter().map(|(n, m, c)| format!("{n} ({m}, {c} encounters)")).collect::<Vec<_>>().join(", ")
            ),
            "The paper's encounter sets are not public: compare the shape of the results, not the digits. Every \
             number in this report is also in results.csv, heading_histograms.csv, alerting_profile.csv, \
             pilot_response.csv and summary.json."
                .into(),
        ],
        warnings: warnings.to_vec(),
        sections,
    };
    let path = layout.file("report.html");
    write_atomic(&path, render_html(&report)?.as_bytes())?;
    Ok(path)
}
