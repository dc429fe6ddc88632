//! Synthetic study results for the report tests (and the `sample_report` example), and a small
//! XML well-formedness checker.
#![allow(dead_code)] // each test binary uses a part

use casx_metrics::report::{
    ALERT_H, ALERT_S, ALERT_V, AlertingProfile, Block, HistogramQuantity, HistogramSeries,
    PilotResponseCurve, Report, ReportFigure, ReportSection, ReportTable, RiskBar, ScatterFigure,
    ScatterPoint, alerting_profile, heading_histogram_overlay, paper_scatter_points,
    pilot_response_curve, pilot_response_table, risk_alert_scatter, risk_ratio_bars,
};
use casx_metrics::{
    EncounterOutcome, PAPER_HEADING_BINS, ResponseModel, heading_histogram, reference,
};

/// Study-like points: the paper's, moved a little, with a +-15% interval.
pub fn scatter(title: &str, paper: &[reference::PaperPoint]) -> ScatterFigure {
    let points = paper
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let rr = p.risk_ratio * (1.0 + 0.05 * (i as f64 - 3.0));
            ScatterPoint {
                logics: p.logics.to_string(),
                alert_rate: p.alert_rate * 1.03,
                risk_ratio: rr,
                ci_low: Some(rr * 0.85),
                ci_high: Some(rr * 1.15),
            }
        })
        .collect();
    ScatterFigure {
        title: title.to_string(),
        points,
        reference: paper_scatter_points(paper),
    }
}

/// Hovering NMACs: speed concentrated near 0, 180 and 360 deg, horizontal nearly uniform.
pub fn hovering_series() -> Vec<HistogramSeries> {
    let outcomes = |peaked: bool| -> Vec<EncounterOutcome> {
        let mut out = Vec::new();
        for i in 0..3600u64 {
            let heading = i as f64 * 0.1;
            let distance_to_axis = (heading % 180.0).min(180.0 - heading % 180.0);
            // Keep every k-th heading: more often near the head-on / overtake axis when peaked.
            let keep = if peaked {
                i % (1 + (distance_to_axis / 6.0) as u64) == 0
            } else {
                i % 12 == 0
            };
            if keep {
                out.push(EncounterOutcome {
                    id: i,
                    weight: 1.0,
                    p_nmac: 1.0,
                    p_nmac_nominal: 1.0,
                    nmac: true,
                    rel_heading_deg: heading,
                    ..EncounterOutcome::default()
                });
            }
        }
        out
    };
    vec![
        HistogramSeries {
            label: "Horizontal logic".into(),
            logics: "H".into(),
            histogram: heading_histogram(&outcomes(false), PAPER_HEADING_BINS).unwrap(),
        },
        HistogramSeries {
            label: "Speed logic".into(),
            logics: "S".into(),
            histogram: heading_histogram(&outcomes(true), PAPER_HEADING_BINS).unwrap(),
        },
    ]
}

/// Hovering risk ratios with intervals and the paper's values.
pub fn hovering_bars() -> Vec<RiskBar> {
    [
        ("Speed", "S", 0.22),
        ("Vertical", "V", 0.03),
        ("Horizontal", "H", 0.16),
    ]
    .into_iter()
    .zip(reference::PAPER_HOVERING)
    .map(|((label, logics, rr), (_, paper))| RiskBar {
        label: label.into(),
        logics: logics.into(),
        risk_ratio: rr,
        ci_low: Some(rr * 0.8),
        ci_high: Some(rr * 1.2),
        reference: Some(paper),
    })
    .collect()
}

/// A profile where the speed logic alerts farthest out, then horizontal, then vertical.
pub fn profile() -> AlertingProfile {
    let cross: Vec<f64> = (0..45).map(|i| -5.5 + 0.25 * i as f64).collect();
    let along: Vec<f64> = (0..79).map(|j| -7.75 + 0.25 * j as f64).collect();
    let mut cells = Vec::with_capacity(cross.len() * along.len());
    for &y in &along {
        for &x in &cross {
            // Ellipses stretched ahead of the ownship.
            let r = |a: f64, b: f64| (x / a).powi(2) + ((y - b / 3.0) / b).powi(2);
            let mut mask = 0;
            if r(4.5, 9.0) < 1.0 {
                mask |= ALERT_S;
            }
            if r(2.5, 5.0) < 1.0 {
                mask |= ALERT_H;
            }
            if r(1.5, 3.5) < 1.0 {
                mask |= ALERT_V;
            }
            cells.push(mask);
        }
    }
    AlertingProfile {
        cross_track_nm: cross,
        along_track_nm: along,
        cells,
    }
}

/// Pilot-response curves from the paper's Table 4.
pub fn curves() -> Vec<PilotResponseCurve> {
    let model = ResponseModel::parse(reference::PAPER_TABLE4_PNMAC).unwrap();
    vec![
        PilotResponseCurve {
            label: "Without speed".into(),
            points: model.without("S").unwrap().sweep(200).unwrap(),
        },
        PilotResponseCurve {
            label: "With speed".into(),
            points: model.sweep(200).unwrap(),
        },
    ]
}

/// A report with every figure, the way the study assembles it.
pub fn report() -> Report {
    let figure = |id: &str, svg, caption: &str| {
        Block::Figure(ReportFigure {
            id: id.into(),
            svg,
            caption: caption.into(),
        })
    };
    let model = ResponseModel::parse(reference::PAPER_TABLE4_PNMAC).unwrap();
    let systems = vec![
        model.evaluate(0.1).unwrap(),
        model.without("S").unwrap().evaluate(0.1).unwrap(),
    ];
    let mut paper_curves = curves();
    for c in &mut paper_curves {
        c.label = format!("{} (paper)", c.label);
    }
    Report {
        title: "casx study: synthetic data".into(),
        intro: vec!["Synthetic values for a rendering test <not a study> & more.".into()],
        warnings: vec!["2 runs alert at the start <synthetic>.".into()],
        sections: vec![
            ReportSection {
                heading: "Risk ratio against alert rate".into(),
                blocks: vec![
                    figure(
                        "fig-eu",
                        risk_alert_scatter(&scatter("Equipped-unequipped", &reference::PAPER_EU))
                            .unwrap(),
                        "Equipped-unequipped.",
                    ),
                    figure(
                        "fig-ee",
                        risk_alert_scatter(&scatter("Equipped-equipped", &reference::PAPER_EE))
                            .unwrap(),
                        "Equipped-equipped.",
                    ),
                    Block::Table(ReportTable {
                        caption: "Results".into(),
                        header: vec!["logics".into(), "risk ratio".into()],
                        rows: vec![vec!["S+V+H".into(), "0.0144".into()]],
                    }),
                ],
            },
            ReportSection {
                heading: "Hovering".into(),
                blocks: vec![
                    figure(
                        "fig-hovering-rr",
                        risk_ratio_bars("Hovering risk ratios", &hovering_bars()).unwrap(),
                        "Hovering risk ratios.",
                    ),
                    figure(
                        "fig-hovering-heading",
                        heading_histogram_overlay(
                            "NMACs by relative heading at CPA",
                            &hovering_series(),
                            HistogramQuantity::NmacCount,
                        )
                        .unwrap(),
                        "NMACs by relative heading.",
                    ),
                ],
            },
            ReportSection {
                heading: "Alerting profile".into(),
                blocks: vec![figure(
                    "fig-profile",
                    alerting_profile("Alerting profile", &profile()).unwrap(),
                    "Which logics alert.",
                )],
            },
            ReportSection {
                heading: "Pilot response".into(),
                blocks: vec![
                    figure(
                        "fig-pilot",
                        pilot_response_curve("Pilot response", &curves(), &paper_curves).unwrap(),
                        "Total system P(NMAC) over P(NMAC | none).",
                    ),
                    Block::Table(pilot_response_table("Table 4", &systems)),
                ],
            },
        ],
    }
}

/// Checks that `text` is well-formed XML as far as this renderer's output goes: balanced and
/// properly nested tags, quoted attributes, no raw `<` or unknown `&` in text. Returns the number
/// of elements. Skips `<!DOCTYPE ...>` and treats HTML void elements (`meta`) as self-closing.
pub fn check_well_formed(text: &str) -> Result<usize, String> {
    let mut stack: Vec<String> = Vec::new();
    let mut elements = 0;
    let mut rest = text;
    let mut offset = 0;
    while let Some(lt) = rest.find('<') {
        check_text(&rest[..lt], offset)?;
        let after = &rest[lt..];
        let gt = after
            .find('>')
            .ok_or_else(|| format!("unclosed tag at byte {}", offset + lt))?;
        let tag = &after[1..gt];
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack.pop().ok_or_else(|| {
                format!("`</{name}>` without an open tag at byte {}", offset + lt)
            })?;
            if open != name.trim() {
                return Err(format!(
                    "`</{name}>` closes `<{open}>` at byte {}",
                    offset + lt
                ));
            }
        } else if tag.starts_with('!') {
            // DOCTYPE
        } else {
            let self_closing = tag.ends_with('/');
            let body = tag.trim_end_matches('/');
            let name = body
                .split_whitespace()
                .next()
                .ok_or("empty tag")?
                .to_string();
            if name.contains('<') || name.is_empty() {
                return Err(format!("bad tag name `{name}`"));
            }
            let attributes = &body[name.len()..];
            if !attributes.matches('"').count().is_multiple_of(2) {
                return Err(format!("unbalanced quotes in `<{tag}>`"));
            }
            elements += 1;
            if !self_closing && name != "meta" {
                stack.push(name);
            }
        }
        offset += lt + gt + 1;
        rest = &after[gt + 1..];
    }
    check_text(rest, offset)?;
    if let Some(open) = stack.pop() {
        return Err(format!("`<{open}>` never closed"));
    }
    Ok(elements)
}

fn check_text(text: &str, offset: usize) -> Result<(), String> {
    for (i, _) in text.match_indices('&') {
        let entity = &text[i..text.len().min(i + 6)];
        if !["&amp;", "&lt;", "&gt;", "&quot;", "&#39;"]
            .iter()
            .any(|e| entity.starts_with(e))
        {
            return Err(format!("raw `&` at byte {}", offset + i));
        }
    }
    if text.contains('>') {
        return Err(format!("raw `>` in text near byte {offset}"));
    }
    Ok(())
}
