//! `report.html` and `figures/*.svg`: the study's figures and tables, next to the paper's.

use std::path::PathBuf;

use casx_metrics::reference::{PAPER_EE, PAPER_EU, PAPER_HOVERING, PAPER_TABLE4_PNMAC};
use casx_metrics::report::{
    AlertingProfile, Block, ChangesSeries, HistogramQuantity, HistogramSeries, PilotResponseCurve,
    Report, ReportFigure, ReportLink, ReportSection, ReportTable, RiskBar, ScatterFigure,
    ScatterPoint, Svg, advisory_changes_figure, alerting_profile, heading_histogram_overlay,
    paper_scatter_points, pilot_response_curve, pilot_response_table, render_html,
    risk_alert_scatter, risk_ratio_bars,
};
use casx_metrics::{HeadingHistogram, ResponseModel};

use super::highest_risk::{Basis, HighestRisk};
use super::results::{PilotResponse, ResultRow, TABLE4_P_NONE, find};
use super::{Layout, StudyPlan, write_atomic};
use crate::spec::{LogicSource, Role, SetEntry};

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

/// The tags of the logics the paper has: a built-in preset of the paper's logics (or their held
/// variants, which the held study compares with the paper) under its dimension's letter.
fn paper_tags(plan: &StudyPlan) -> Vec<&str> {
    plan.spec
        .logics
        .iter()
        .filter(|l| match &l.source {
            LogicSource::Preset(p) => {
                let base = p.trim_end_matches("-quick").trim_end_matches("-tiny");
                let base = base.trim_end_matches("-hold");
                base == l.dimension.name() && l.tag == l.dimension.letter().to_string()
            }
            _ => false,
        })
        .map(|l| l.tag.as_str())
        .collect()
}

/// Whether a combination is one the paper flew (all its logics are the paper's).
fn is_paper_combination(paper: &[&str], logics: &str) -> bool {
    logics != "none" && logics.split('+').all(|t| paper.contains(&t))
}

/// Whether a set is the paper's set of a model (its model, with the default parameters).
fn is_paper_set(set: &SetEntry, model: &str) -> bool {
    set.model == model && set.params.is_empty()
}

/// `llcem (llcem-close, 10000 encounters)`.
fn set_label(set: &SetEntry) -> String {
    format!("{} ({}, {} encounters)", set.name, set.model, set.count)
}

/// The scatter points of one equipage: risk ratio on the risk set, alert rate on the alert set.
fn scatter_points(
    plan: &StudyPlan,
    rows: &[ResultRow],
    risk: &str,
    alert: &str,
    equipage: &str,
) -> Vec<ScatterPoint> {
    plan.spec
        .combinations
        .iter()
        .filter(|l| *l != "none")
        .filter_map(|logics| {
            let llcem = find(rows, risk, equipage, logics)?;
            let opsuit = find(rows, alert, equipage, logics)?;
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

/// The rows of one set, in results order.
fn set_rows<'a>(rows: &'a [ResultRow], set: &'a str) -> impl Iterator<Item = &'a ResultRow> {
    rows.iter().filter(move |r| r.set == set)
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
        rows: set_rows(rows, set)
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
        rows: set_rows(rows, set)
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
    set_rows(rows, set)
        .filter(|r| r.equipage == equipage)
        .filter(|r| {
            r.logics != "none" && (!r.logics.contains('+') || r.logics.matches('+').count() == 2)
        })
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

/// One link and one table row per logic set to its highest-risk encounter's page (none: no
/// section).
fn highest_risk_section(highest: &[HighestRisk]) -> Option<ReportSection> {
    let first = highest.first()?;
    let basis = |h: &HighestRisk| match h.basis {
        Basis::NmacContribution => "largest weight x P(NMAC)",
        Basis::SmallestMiss => "no NMAC: smallest miss",
    };
    let table = ReportTable {
        caption: format!(
            "{} (eu): the encounter of each logic set with the largest weighted NMAC contribution, or without an \
             NMAC the smallest miss (the larger of HMD / 500 ft and VMD / 100 ft)",
            first.set
        ),
        header: [
            "logics",
            "picked by",
            "encounter index",
            "weight",
            "P(NMAC)",
            "HMD (ft)",
            "VMD (ft)",
            "alerted",
            "advisory changes",
        ]
        .map(String::from)
        .to_vec(),
        rows: highest
            .iter()
            .map(|h| {
                let r = &h.record;
                vec![
                    h.logics.clone(),
                    basis(h).to_string(),
                    r.index.to_string(),
                    format!("{}", r.weight),
                    format!("{:.6}", r.p_nmac),
                    format!("{:.1}", r.hmd_ft),
                    format!("{:.1}", r.vmd_ft),
                    if r.alerted { "yes" } else { "no" }.to_string(),
                    r.advisory_changes.to_string(),
                ]
            })
            .collect(),
    };
    let links = highest
        .iter()
        .map(|h| ReportLink {
            href: format!("figures/{}.html", h.stem),
            text: format!(
                "{}: encounter {} of set {} against an unequipped intruder ({})",
                h.logics,
                h.record.index,
                h.set,
                basis(h)
            ),
        })
        .collect();
    Some(ReportSection {
        heading: "Highest-risk encounters".into(),
        blocks: vec![
            Block::Paragraph(format!(
                "For each logic set, its riskiest encounter of set {} equipped against unequipped, flown again \
                 (the run's flight, bit for bit) and drawn: top view, altitudes and advisory timelines.",
                first.set
            )),
            Block::Table(table),
            Block::Links(links),
        ],
    })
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

/// Renders every figure, writes them and `report.html`; returns the report's path. Each
/// figure names its sets; the paper's markers appear only for the logics and sets the paper has.
#[allow(clippy::too_many_arguments)]
pub fn write_report(
    layout: &Layout,
    plan: &StudyPlan,
    rows: &[ResultRow],
    histograms: &[(String, HeadingHistogram)],
    profile: Option<&AlertingProfile>,
    pilot: Option<&PilotResponse>,
    highest: &[HighestRisk],
    warnings: &[String],
    wall_s: f64,
) -> crate::Result<PathBuf> {
    let mut sections = Vec::new();
    let paper = paper_tags(plan);
    let spec = &plan.spec;

    // Risk ratio against alert rate.
    let mut blocks = Vec::new();
    match (spec.set_for(Role::RiskRatio), spec.set_for(Role::AlertRate)) {
        (Some(risk), Some(alert)) => {
            let with_paper = is_paper_set(risk, "llcem-close") && is_paper_set(alert, "opsuit");
            blocks.push(Block::Paragraph(format!(
                "P(NMAC) risk ratio (paper eq. 2) on set {} against the alert rate on set {}, for every logic \
                 combination of the study. Error bars: 95% percentile-bootstrap confidence intervals over encounters. {}\
                 Right panels zoom in without speed-only.",
                set_label(risk),
                set_label(alert),
                if with_paper {
                    "Faint markers: the paper's values (LLCEM and OpSuit), for the paper's logics. "
                } else {
                    ""
                }
            )));
            blocks.push(Block::Paragraph(pilot_sentence(plan.pilot_delay)));
            for (equipage, title, reference) in [
                ("eu", "Equipped against unequipped intruders", &PAPER_EU[..]),
                (
                    "ee",
                    "Equipped against equipped intruders (coordinated)",
                    &PAPER_EE[..],
                ),
            ] {
                if !spec.equipages.iter().any(|e| e == equipage) {
                    continue;
                }
                let reference: Vec<_> = if with_paper {
                    paper_scatter_points(reference)
                        .into_iter()
                        .filter(|p| {
                            is_paper_combination(&paper, &p.logics)
                                && spec.combinations.contains(&p.logics)
                        })
                        .collect()
                } else {
                    Vec::new()
                };
                let title = format!("{title}: {} against {}", risk.name, alert.name);
                let svg = risk_alert_scatter(&ScatterFigure {
                    title: title.clone(),
                    points: scatter_points(plan, rows, &risk.name, &alert.name, equipage),
                    reference,
                })?;
                blocks.push(figure(
                    layout,
                    &format!("risk-alert-{equipage}"),
                    svg,
                    &title,
                )?);
            }
        }
        _ => blocks.push(Block::Paragraph(
            "The spec has no pair of risk_ratio and alert_rate sets: no safety-against-alerting figure.".into(),
        )),
    }
    let heading_set = spec
        .set_for(Role::HeadingHistogram)
        .map(|s| s.name.as_str());
    for set in spec
        .sets
        .iter()
        .filter(|s| Some(s.name.as_str()) != heading_set)
    {
        blocks.push(Block::Table(results_table(rows, &set.name)));
    }
    sections.push(ReportSection {
        heading: "Safety and alerting".into(),
        blocks,
    });
    if let Some(section) = highest_risk_section(highest) {
        sections.push(section);
    }

    // The heading-histogram set (the paper's hovering set).
    if let Some(set) = spec.set_for(Role::HeadingHistogram) {
        let equipage = super::results::figure_equipage(plan);
        let with_paper = is_paper_set(set, "hovering") && equipage == "eu";
        let bars: Vec<RiskBar> = spec
            .logics
            .iter()
            .filter_map(|l| {
                let r = find(rows, &set.name, equipage, &l.tag)?;
                Some(RiskBar {
                    label: format!("{} ({})", l.tag, l.dimension.name()),
                    logics: l.tag.clone(),
                    risk_ratio: r.risk_ratio?,
                    ci_low: r.ci_low,
                    ci_high: r.ci_high,
                    reference: if with_paper && paper.contains(&l.tag.as_str()) {
                        PAPER_HOVERING
                            .iter()
                            .find(|(t, _)| *t == l.tag)
                            .map(|(_, v)| *v)
                    } else {
                        None
                    },
                })
            })
            .collect();
        let mut blocks = vec![Block::Paragraph(if set.model == "hovering" {
            format!(
                "Set {}: a hovering rotorcraft ownship (heading north) against fixed-wing intruders that loiter, transit, \
                 land or take off, each passing within 500 ft horizontally and 100 ft vertically (an NMAC without \
                 avoidance); equipped against unequipped. A horizontal advisory first needs the rotorcraft to reach \
                 30 kt at 0.0625 g.",
                set_label(set)
            )
        } else {
            format!(
                "Set {}: risk ratios of each logic alone and its NMACs by relative heading at CPA ({equipage}).",
                set_label(set)
            )
        })];
        if !bars.is_empty() {
            blocks.push(figure(
                layout,
                "hovering-risk",
                risk_ratio_bars(&format!("Set {}: risk ratio", set.name), &bars)?,
                &format!(
                    "Risk ratios on set {}{}",
                    set.name,
                    if with_paper {
                        "; dashed: the paper"
                    } else {
                        ""
                    }
                ),
            )?);
        }
        let series: Vec<HistogramSeries> = histograms
            .iter()
            .filter(|(tag, _)| {
                // The paper's figure shows the speed and horizontal logics (vertical NMACs are
                // few); other logics are all shown.
                !(paper.contains(&tag.as_str()) && tag == "V")
            })
            .map(|(tag, h)| HistogramSeries {
                label: spec.logic(tag).map_or(tag.clone(), |l| {
                    format!("{} ({} logic)", l.tag, l.dimension.name())
                }),
                logics: tag.clone(),
                histogram: h.clone(),
            })
            .collect();
        if !series.is_empty() {
            blocks.push(figure(
                layout,
                "hovering-heading",
                heading_histogram_overlay(
                    &format!("Set {}: NMACs by relative heading at CPA", set.name),
                    &series,
                    HistogramQuantity::NmacCount,
                )?,
                &format!(
                    "Encounters of set {} with an NMAC by the intruder's heading relative to the ownship's at CPA (7.2 deg bins)",
                    set.name
                ),
            )?);
        }
        blocks.push(Block::Table(results_table(rows, &set.name)));
        sections.push(ReportSection {
            heading: format!("Set {}: by heading", set.name),
            blocks,
        });
    }

    // Advisory behaviour.
    let mut blocks = vec![Block::Paragraph(
        "How the ownship's advisories evolve once it alerts, per advisory dimension, over the alerted encounters \
         (each counted once; docs/decisions/metrics.md): advisory changes after the first alert (a return to COC \
         included), the share with a strengthening, a reversal, a new alert after a return to COC, and a change \
         within 5 s of the first alert (before the classic pilot has flown the first advisory), and the mean \
         seconds with an advisory in force. Fielded ACAS X logics hold one advisory per encounter."
            .into(),
    )];
    let changes_set = spec.set_for(Role::RiskRatio).unwrap_or(&spec.sets[0]);
    let equipage = super::results::figure_equipage(plan);
    let series = changes_series(rows, &changes_set.name, equipage);
    if !series.is_empty() {
        blocks.push(figure(
            layout,
            "advisory-changes-llcem-eu",
            advisory_changes_figure(
                &format!(
                    "Set {} ({equipage}): advisory changes per alerted encounter",
                    changes_set.name
                ),
                &series,
            )?,
            &format!(
                "Share of the alerted encounters of set {} ({equipage}) by number of advisory changes, each logic \
                 alone and each dimension of the three-logic blends (dashed); every combination is in the tables below",
                set_label(changes_set)
            ),
        )?);
    }
    for set in &spec.sets {
        let table = behaviour_table(rows, &set.name);
        if !table.rows.is_empty() {
            blocks.push(Block::Table(table));
        }
    }
    sections.push(ReportSection {
        heading: "Advisory behaviour".into(),
        blocks,
    });

    // Alerting profile.
    if let Some(profile) = profile {
        sections.push(ReportSection {
            heading: "Alerting profile".into(),
            blocks: vec![
                Block::Paragraph(format!(
                    "Where the logics {} alert against a co-altitude intruder at each position around an unresponsive \
                     ownship (at the origin, flying up the page at {} ft/s; intruder at {} ft/s, {} headings per cell, \
                     surveillance noise on, {} belief samples; no encounter set). A cell is colored by every \
                     dimension whose logic alerts there for at least one intruder heading.",
                    spec.profile.join(", "),
                    super::profile::OWN_SPEED_FPS,
                    super::profile::INTRUDER_SPEED_FPS,
                    super::profile::HEADINGS,
                    super::profile::BELIEF_SAMPLES
                )),
                figure(
                    layout,
                    "alerting-profile",
                    alerting_profile("Alerting profile (top view)", profile)?,
                    "Alerting regions, NM",
                )?,
            ],
        });
    }

    // Pilot response.
    if let (Some(pilot), Some(set)) = (pilot, spec.set_for(Role::PilotResponse)) {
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
        let with_paper = is_paper_set(set, "llcem-close") && paper.len() == 3;
        let reference = if with_paper {
            let table4 = ResponseModel::parse(PAPER_TABLE4_PNMAC)?;
            let table4_without = table4.without("S")?;
            vec![
                PilotResponseCurve {
                    label: "Without speed (paper)".into(),
                    points: table4_without.sweep(200)?,
                },
                PilotResponseCurve {
                    label: "With speed (paper)".into(),
                    points: table4.sweep(200)?,
                },
            ]
        } else {
            Vec::new()
        };
        sections.push(ReportSection {
            heading: "Pilot response".into(),
            blocks: vec![
                Block::Paragraph(format!(
                    "The probabilistic pilot-response model: with N advisory dimensions the pilot responds to each \
                     independently with p = 1 - P_none^(1/N). P(NMAC | subset responded) is the study's \
                     equipped-equipped P(NMAC) of that logic combination on set {}. Table at P_none = {TABLE4_P_NONE}.",
                    set_label(set)
                )),
                Block::Table(pilot_response_table(
                    "System P(NMAC) by responded subset",
                    &[pilot.with_speed.clone(), pilot.without_speed.clone()],
                )),
                figure(
                    layout,
                    "pilot-response",
                    pilot_response_curve(
                        "Total system P(NMAC) / P(NMAC | no response)",
                        &curves,
                        &reference,
                    )?,
                    if with_paper {
                        "Against the probability of no response; dashed: from the paper's Table 4"
                    } else {
                        "Against the probability of no response"
                    },
                )?,
            ],
        });
    }

    if let Some(section) = super::operating::report_section(&plan.operating_points, plan, rows) {
        sections.insert(0, section);
    }
    let logics: Vec<String> = spec
        .logics
        .iter()
        .map(|l| {
            let source = match &l.source {
                LogicSource::Preset(p) => format!("preset {p}"),
                LogicSource::File(f) => format!("file {}", f.display()),
                LogicSource::Code(c) => format!("{c}, from code"),
            };
            format!("{} ({}, {source})", l.tag, l.dimension.name())
        })
        .collect();
    let report = Report {
        title: "casx study: speed-change advisories against horizontal and vertical logics".into(),
        intro: vec![
            format!(
                "Spec {}, seed {}, {:.0} s wall time. Logics: {}. Sets: {}.",
                spec.name,
                spec.seed,
                wall_s,
                logics.join(", "),
                spec.sets
                    .iter()
                    .map(set_label)
                    .collect::<Vec<_>>()
                    .join(", ")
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
