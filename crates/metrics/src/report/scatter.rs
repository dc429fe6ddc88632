//! Risk ratio against alert rate, full and zoomed (the paper's `eu` / `ee` figures).

use serde::{Deserialize, Serialize};

use super::svg::{Anchor, AxisSpec, Panel, Svg, SvgWriter, draw_axes, nice_ceiling, nice_step};
use super::{LegendMark, finite, legend, logic_color, logic_mask};
use crate::error::{MetricsError, Result};
use crate::reference::PaperPoint;

const FIGURE: &str = "risk-ratio/alert-rate scatter";

/// One logic set's operating point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScatterPoint {
    /// Logic set label (`V`, `S+H`, ...), which also picks its color.
    pub logics: String,
    /// Alert rate (OpSuit), in [0, 1].
    pub alert_rate: f64,
    /// P(NMAC) risk ratio (LLCEM).
    pub risk_ratio: f64,
    /// Lower end of the risk ratio's confidence interval, if known.
    pub ci_low: Option<f64>,
    /// Upper end of the risk ratio's confidence interval, if known.
    pub ci_high: Option<f64>,
}

impl ScatterPoint {
    /// A logic set's point from its alert rate and its bootstrapped risk ratio.
    pub fn from_estimate(
        logics: &str,
        alert_rate: f64,
        estimate: &crate::risk::RiskRatioEstimate,
    ) -> Self {
        Self {
            logics: logics.to_string(),
            alert_rate,
            risk_ratio: estimate.risk_ratio,
            ci_low: Some(estimate.ci_low),
            ci_high: Some(estimate.ci_high),
        }
    }
}

/// A scatter figure: the study's points and the paper's as faint reference markers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScatterFigure {
    /// Title above the figure (e.g. "Equipped-unequipped").
    pub title: String,
    /// The study's points.
    pub points: Vec<ScatterPoint>,
    /// Reference points, drawn faint (see [`paper_scatter_points`]).
    pub reference: Vec<ScatterPoint>,
}

/// The paper's points (`reference::PAPER_EU` or `PAPER_EE`) as reference scatter points.
pub fn paper_scatter_points(points: &[PaperPoint]) -> Vec<ScatterPoint> {
    points
        .iter()
        .map(|p| ScatterPoint {
            logics: p.logics.to_string(),
            alert_rate: p.alert_rate,
            risk_ratio: p.risk_ratio,
            ci_low: None,
            ci_high: None,
        })
        .collect()
}

fn check(point: &ScatterPoint) -> Result<()> {
    let what = |field: &str| format!("{} {field}", point.logics);
    finite(FIGURE, &what("alert rate"), point.alert_rate)?;
    finite(FIGURE, &what("risk ratio"), point.risk_ratio)?;
    for bound in [point.ci_low, point.ci_high].into_iter().flatten() {
        finite(FIGURE, &what("CI bound"), bound)?;
    }
    if let (Some(low), Some(high)) = (point.ci_low, point.ci_high)
        && low > high
    {
        return Err(MetricsError::InvalidFigureData {
            figure: FIGURE,
            reason: format!(
                "{}: CI [{low}, {high}] is reversed (expected low <= high)",
                point.logics
            ),
        });
    }
    Ok(())
}

fn is_speed_only(point: &ScatterPoint) -> bool {
    logic_mask(&point.logics) == Some(super::ALERT_S)
}

/// The largest value a panel must show.
fn extent(points: &[&ScatterPoint], value: impl Fn(&ScatterPoint) -> f64) -> f64 {
    points.iter().map(|p| value(p)).fold(0.0, f64::max)
}

/// Renders the two-panel scatter (full; zoomed without speed-only) with a legend.
///
/// # Errors
/// No points at all, non-finite values or reversed CIs.
pub fn risk_alert_scatter(figure: &ScatterFigure) -> Result<Svg> {
    if figure.points.is_empty() && figure.reference.is_empty() {
        return Err(MetricsError::InvalidFigureData {
            figure: FIGURE,
            reason: "no points (expected at least one logic set)".into(),
        });
    }
    for p in figure.points.iter().chain(&figure.reference) {
        check(p)?;
    }
    let (width, height) = (1010u32, 470u32);
    let mut svg = SvgWriter::new(width, height, &figure.title);
    svg.text_styled(
        f64::from(width) / 2.0,
        22.0,
        &figure.title,
        15.0,
        Anchor::Middle,
        r#"font-weight="bold""#,
    );
    let all: Vec<&ScatterPoint> = figure.points.iter().chain(&figure.reference).collect();
    let without_speed: Vec<&ScatterPoint> =
        all.iter().copied().filter(|p| !is_speed_only(p)).collect();
    let x_max = nice_ceiling(extent(&all, |p| p.alert_rate).max(0.45) * 1.02, 5);
    let top_of = |p: &ScatterPoint| p.risk_ratio.max(p.ci_high.unwrap_or(0.0));
    let panels = [
        ("All logic sets", false, &all, 70.0),
        ("Zoomed: without speed-only", true, &without_speed, 520.0),
    ];
    for (title, zoomed, shown, left) in panels {
        let in_panel = |p: &&ScatterPoint| !(zoomed && is_speed_only(p));
        let y_max = nice_ceiling(extent(shown, top_of) * 1.05, 5);
        let panel = Panel::new(left, 60.0, 340.0, 340.0, (0.0, x_max), (0.0, y_max));
        draw_axes(
            &mut svg,
            &panel,
            &AxisSpec {
                title,
                x_label: "Alert rate (OpSuit)",
                y_label: "P(NMAC) risk ratio (LLCEM)",
                x_step: nice_step(x_max, 5),
                y_step: nice_step(y_max, 5),
                grid: true,
            },
        );
        for p in figure.reference.iter().filter(in_panel) {
            let color = logic_color(&p.logics);
            svg.circle(
                panel.px(p.alert_rate),
                panel.py(p.risk_ratio),
                6.0,
                &format!(
                    r#"fill="{color}" fill-opacity="0.18" stroke="{color}" stroke-opacity="0.6" stroke-dasharray="2 2""#
                ),
            );
        }
        for p in figure.points.iter().filter(in_panel) {
            let color = logic_color(&p.logics);
            let (px, py) = (panel.px(p.alert_rate), panel.py(p.risk_ratio));
            if let (Some(low), Some(high)) = (p.ci_low, p.ci_high) {
                let (y_low, y_high) = (panel.py(low), panel.py(high));
                let style = format!(r#"stroke="{color}" stroke-width="1.5""#);
                svg.line(px, y_low, px, y_high, &style);
                svg.line(px - 4.0, y_low, px + 4.0, y_low, &style);
                svg.line(px - 4.0, y_high, px + 4.0, y_high, &style);
            }
            svg.circle(
                px,
                py,
                5.0,
                &format!(r#"fill="{color}" stroke="black" stroke-width="0.6""#),
            );
        }
    }
    // Legend: the logic sets in the order they were given, then the reference marker.
    let mut labels: Vec<&str> = Vec::new();
    for p in figure.points.iter().chain(&figure.reference) {
        if !labels.contains(&p.logics.as_str()) {
            labels.push(&p.logics);
        }
    }
    let mut entries: Vec<(LegendMark, String)> = labels
        .iter()
        .map(|l| (LegendMark::Dot(logic_color(l)), l.to_string()))
        .collect();
    if !figure.reference.is_empty() {
        entries.push((LegendMark::FaintDot("#555555"), "paper".into()));
    }
    legend(&mut svg, 900.0, 80.0, &entries);
    Ok(svg.finish())
}
