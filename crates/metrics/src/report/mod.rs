//! The study's figures as standalone SVG strings, and the self-contained `report.html`.
//!
//! Nothing here touches files: every function returns a string ([`Svg`] or HTML) that the CLI
//! writes. Inputs are plain structs the study fills from its results; numbers are validated (a
//! non-finite value is an error naming the figure and the item, not a broken drawing).
//!
//! Figures:
//! - [`risk_alert_scatter`]: risk ratio (LLCEM) against alert rate (OpSuit) for the logic sets, a
//!   full panel and a zoomed panel without speed-only, CI error bars, the paper's points faint.
//! - [`risk_ratio_bars`]: risk ratios as bars (the hovering table), with CIs and paper values.
//! - [`heading_histogram_overlay`]: NMACs by relative heading at CPA, several logics overlaid.
//! - [`alerting_profile`]: top view of which logic sets alert at each relative position.
//! - [`frontier_figure`]: a logic's risk ratio (log scale) against its alert rate over a settings
//!   sweep, the non-dominated points joined, the paper's point labelled.
//! - [`pilot_response_curve`]: system P(NMAC) over P(NMAC | no response) against P_none.
//! - [`advisory_changes_figure`]: the share of alerted encounters by number of advisory
//!   changes, one line per logic set (or per dimension of a blend).
//! - [`encounter_figure`]: one flown encounter: top view of both tracks, altitude profiles and
//!   the advisory timelines, CPA and NMAC marked; [`encounter_page`] adds its outcome table.
//!
//! [`render_html`] assembles figures, tables and text into one HTML page with inline SVG.

mod alerting;
mod bars;
mod changes;
mod encounter;
mod frontier;
mod html;
mod pilot;
mod scatter;
mod svg;

pub use alerting::{ALERT_H, ALERT_S, ALERT_V, AlertingProfile, alert_category, alerting_profile};
pub use bars::{
    HistogramQuantity, HistogramSeries, RiskBar, heading_histogram_overlay, risk_ratio_bars,
};
pub use changes::{CHANGES_FIGURE_LAST_BIN, ChangesSeries, advisory_changes_figure};
pub use encounter::{
    AdvisoryTimeline, EncounterTrace, INTRUDER_COLOR, OWN_COLOR, TracePosition, TraceSecond,
    encounter_figure, encounter_page,
};
pub use frontier::{
    EE_COLOR, EU_COLOR, FrontierFigure, FrontierPoint, FrontierSeries, frontier_figure,
    non_dominated,
};
pub use html::{Block, Report, ReportFigure, ReportLink, ReportSection, ReportTable, render_html};
pub use pilot::{PilotResponseCurve, pilot_response_curve, pilot_response_table};
pub use scatter::{ScatterFigure, ScatterPoint, paper_scatter_points, risk_alert_scatter};
pub use svg::{Svg, escape};

use crate::error::{MetricsError, Result};

/// The set of logics named by a logic-set label, as a bitmask (`H` = 1, `V` = 2, `S` = 4), in any
/// order and case (`S+V+H`, `v+h`); `None` for labels with other parts (`none` gives 0).
pub(crate) fn logic_mask(logics: &str) -> Option<u8> {
    if logics.trim().eq_ignore_ascii_case("none") || logics.trim().eq_ignore_ascii_case("coc") {
        return Some(0);
    }
    let mut mask = 0u8;
    for part in logics.split('+').map(str::trim) {
        mask |= match part.to_ascii_uppercase().as_str() {
            "H" => ALERT_H,
            "V" => ALERT_V,
            "S" => ALERT_S,
            _ => return None,
        };
    }
    Some(mask)
}

/// The color of a logic set, the same in every figure (after the paper's palette where it has one).
pub(crate) fn logic_color(logics: &str) -> &'static str {
    match logic_mask(logics) {
        Some(m) if m == ALERT_V => "#6f9fd8",
        Some(m) if m == ALERT_H => "#e07a7a",
        Some(m) if m == ALERT_S => "#edb120",
        Some(m) if m == ALERT_V | ALERT_H => "#a77fc4",
        Some(m) if m == ALERT_S | ALERT_H => "#f28e2b",
        Some(m) if m == ALERT_S | ALERT_V => "#6fbf73",
        Some(m) if m == ALERT_S | ALERT_V | ALERT_H => "#222222",
        Some(0) => "#9a9a9a",
        _ => "#8c564b",
    }
}

/// Fails with a figure-data error unless `value` is finite.
pub(crate) fn finite(figure: &'static str, what: &str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(MetricsError::InvalidFigureData {
            figure,
            reason: format!("{what} = {value} (expected a finite number)"),
        })
    }
}

/// Draws a legend: one row per (swatch style, label) at (x, y), rows `dy` apart.
pub(crate) fn legend(svg: &mut svg::SvgWriter, x: f64, y: f64, entries: &[(LegendMark, String)]) {
    let dy = 18.0;
    for (i, (mark, label)) in entries.iter().enumerate() {
        let row = y + i as f64 * dy;
        match mark {
            LegendMark::Dot(color) => svg.circle(
                x + 6.0,
                row - 4.0,
                5.0,
                &format!(r#"fill="{color}" stroke="black" stroke-width="0.6""#),
            ),
            LegendMark::FaintDot(color) => svg.circle(
                x + 6.0,
                row - 4.0,
                6.0,
                &format!(
                    r#"fill="{color}" fill-opacity="0.18" stroke="{color}" stroke-opacity="0.6" stroke-dasharray="2 2""#
                ),
            ),
            LegendMark::Swatch(color, opacity) => svg.rect(
                x,
                row - 10.0,
                12.0,
                12.0,
                &format!(r#"fill="{color}" fill-opacity="{opacity}" stroke="black" stroke-width="0.5""#),
            ),
            LegendMark::Line(color, dashed) => svg.line(
                x - 2.0,
                row - 4.0,
                x + 16.0,
                row - 4.0,
                &format!(
                    r#"stroke="{color}" stroke-width="2.5"{}"#,
                    if *dashed {
                        r#" stroke-dasharray="5 3" stroke-opacity="0.55""#
                    } else {
                        ""
                    }
                ),
            ),
        }
        svg.text(x + 22.0, row, label, 12.0, svg::Anchor::Start);
    }
}

/// The mark drawn before a legend label.
#[derive(Debug, Clone)]
pub(crate) enum LegendMark {
    Dot(&'static str),
    FaintDot(&'static str),
    Swatch(&'static str, f64),
    Line(&'static str, bool),
}
