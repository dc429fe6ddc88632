//! The pilot-response curve and table (the paper's last figure and Table 4).

use serde::{Deserialize, Serialize};

use super::html::ReportTable;
use super::svg::{AxisSpec, Panel, Svg, SvgWriter, draw_axes};
use super::{LegendMark, finite, legend};
use crate::error::{MetricsError, Result};
use crate::pilot_response::{SweepPoint, SystemResponse};

const FIGURE: &str = "pilot-response curve";

/// Line colors by curve index (the paper draws "without speed" red and "with speed" blue).
const PALETTE: [&str; 4] = ["#d9534f", "#3f7fcf", "#4daf4a", "#984ea3"];

/// One system's sweep of P_none.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PilotResponseCurve {
    /// Legend label (e.g. "Without speed").
    pub label: String,
    /// The sweep; points without a ratio are skipped.
    pub points: Vec<SweepPoint>,
}

/// Renders total system P(NMAC) / P(NMAC | no response) against P_none in [0, 1]. `reference`
/// curves (e.g. computed from the paper's Table 4) are drawn dashed and faint, colored like the
/// `curves` entry of the same index.
///
/// # Errors
/// No curves, or non-finite points.
pub fn pilot_response_curve(
    title: &str,
    curves: &[PilotResponseCurve],
    reference: &[PilotResponseCurve],
) -> Result<Svg> {
    if curves.is_empty() {
        return Err(MetricsError::InvalidFigureData {
            figure: FIGURE,
            reason: "no curves (expected at least one system)".into(),
        });
    }
    let mut y_top: f64 = 1.0;
    for c in curves.iter().chain(reference) {
        for p in &c.points {
            finite(FIGURE, &format!("{} P_none", c.label), p.p_none)?;
            if let Some(r) = p.ratio_to_none {
                y_top = y_top.max(finite(FIGURE, &format!("{} ratio", c.label), r)?);
            }
        }
    }
    let (width, height) = (700u32, 420u32);
    let mut svg = SvgWriter::new(width, height, title);
    let y_max = if y_top > 1.0 {
        super::svg::nice_ceiling(y_top, 5)
    } else {
        1.0
    };
    let panel = Panel::new(80.0, 50.0, 400.0, 300.0, (0.0, 1.0), (0.0, y_max));
    draw_axes(
        &mut svg,
        &panel,
        &AxisSpec {
            title,
            x_label: "Probability of no response",
            y_label: "Total system P(NMAC) / P(NMAC | none)",
            x_step: 0.2,
            y_step: super::svg::nice_step(y_max, 5),
            grid: true,
        },
    );
    let points = |c: &PilotResponseCurve| -> Vec<(f64, f64)> {
        c.points
            .iter()
            .filter_map(|p| p.ratio_to_none.map(|r| (panel.px(p.p_none), panel.py(r))))
            .collect()
    };
    let mut entries = Vec::new();
    for (i, c) in reference.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        svg.polyline(
            &points(c),
            &format!(
                r#"stroke="{color}" stroke-width="2" stroke-dasharray="5 3" stroke-opacity="0.55""#
            ),
        );
        entries.push((LegendMark::Line(color, true), c.label.clone()));
    }
    for (i, c) in curves.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        svg.polyline(
            &points(c),
            &format!(r#"stroke="{color}" stroke-width="2.5""#),
        );
        entries.insert(i, (LegendMark::Line(color, false), c.label.clone()));
    }
    legend(&mut svg, 500.0, 70.0, &entries);
    Ok(svg.finish())
}

/// Table 4 of the paper from evaluated systems: one row per subset of the first (largest) system,
/// one probability column per system (`-` where a system lacks the subset), then the totals.
pub fn pilot_response_table(caption: &str, systems: &[SystemResponse]) -> ReportTable {
    let mut header = vec!["Response".to_string(), "P(NMAC)".to_string()];
    header.extend(
        systems
            .iter()
            .map(|s| format!("Probability ({})", s.system)),
    );
    let mut rows = Vec::new();
    if let Some(first) = systems.first() {
        for subset in &first.subsets {
            let mut row = vec![subset.subset.clone(), format!("{:.3e}", subset.p_nmac)];
            for s in systems {
                row.push(
                    s.subsets
                        .iter()
                        .find(|r| r.subset == subset.subset)
                        .map_or_else(|| "-".to_string(), |r| format!("{:.4}", r.probability)),
                );
            }
            rows.push(row);
        }
    }
    let mut total = vec!["Total system P(NMAC)".to_string(), "-".to_string()];
    total.extend(systems.iter().map(|s| format!("{:.3e}", s.total_p_nmac)));
    rows.push(total);
    let mut ratio = vec!["Total / P(NMAC | None)".to_string(), "-".to_string()];
    ratio.extend(systems.iter().map(|s| {
        s.ratio_to_none
            .map_or_else(|| "-".to_string(), |r| format!("{r:.4}"))
    }));
    rows.push(ratio);
    ReportTable {
        caption: caption.to_string(),
        header,
        rows,
    }
}
