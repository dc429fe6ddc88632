//! Bar charts: risk ratios per logic (the hovering table) and NMACs by relative heading.

use serde::{Deserialize, Serialize};

use super::svg::{Anchor, AxisSpec, Panel, Svg, SvgWriter, draw_axes, nice_ceiling, nice_step};
use super::{LegendMark, finite, legend, logic_color};
use crate::error::{MetricsError, Result};
use crate::histogram::HeadingHistogram;

/// One bar of a risk-ratio bar chart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RiskBar {
    /// Label under the bar (e.g. "Speed").
    pub label: String,
    /// Logic set (picks the color: `S`, `V`, `H`, ...).
    pub logics: String,
    /// The risk ratio.
    pub risk_ratio: f64,
    /// Lower end of its confidence interval, if known.
    pub ci_low: Option<f64>,
    /// Upper end of its confidence interval, if known.
    pub ci_high: Option<f64>,
    /// The paper's value, drawn as a dashed marker, if any.
    pub reference: Option<f64>,
}

/// Renders risk ratios as bars with CI whiskers and dashed paper markers.
///
/// # Errors
/// No bars or non-finite values.
pub fn risk_ratio_bars(title: &str, bars: &[RiskBar]) -> Result<Svg> {
    const FIGURE: &str = "risk-ratio bars";
    if bars.is_empty() {
        return Err(MetricsError::InvalidFigureData {
            figure: FIGURE,
            reason: "no bars (expected at least one logic)".into(),
        });
    }
    let mut top: f64 = 0.0;
    for b in bars {
        top = top.max(finite(
            FIGURE,
            &format!("{} risk ratio", b.label),
            b.risk_ratio,
        )?);
        for v in [b.ci_low, b.ci_high, b.reference].into_iter().flatten() {
            top = top.max(finite(FIGURE, &format!("{} CI/reference", b.label), v)?);
        }
    }
    let (width, height) = (560u32, 380u32);
    let mut svg = SvgWriter::new(width, height, title);
    let y_max = nice_ceiling(top * 1.08, 5);
    let panel = Panel::new(
        80.0,
        50.0,
        330.0,
        260.0,
        (0.0, bars.len() as f64),
        (0.0, y_max),
    );
    draw_axes(
        &mut svg,
        &panel,
        &AxisSpec {
            title,
            x_label: "Logic",
            y_label: "P(NMAC) risk ratio",
            // No x ticks: categories get their own labels below.
            x_step: f64::INFINITY,
            y_step: nice_step(y_max, 5),
            grid: true,
        },
    );
    let slot = panel.width / bars.len() as f64;
    for (i, b) in bars.iter().enumerate() {
        let color = logic_color(&b.logics);
        let center = panel.left + (i as f64 + 0.5) * slot;
        let bar_w = slot * 0.55;
        let y = panel.py(b.risk_ratio);
        svg.rect(
            center - bar_w / 2.0,
            y,
            bar_w,
            panel.bottom() - y,
            &format!(r#"fill="{color}" stroke="black" stroke-width="0.6""#),
        );
        if let (Some(low), Some(high)) = (b.ci_low, b.ci_high) {
            let (yl, yh) = (panel.py(low), panel.py(high));
            let style = r#"stroke="black" stroke-width="1.3""#;
            svg.line(center, yl, center, yh, style);
            svg.line(center - 6.0, yl, center + 6.0, yl, style);
            svg.line(center - 6.0, yh, center + 6.0, yh, style);
        }
        if let Some(r) = b.reference {
            let yr = panel.py(r);
            svg.line(
                center - bar_w / 2.0 - 6.0,
                yr,
                center + bar_w / 2.0 + 6.0,
                yr,
                r##"stroke="#444" stroke-width="2" stroke-dasharray="4 3" stroke-opacity="0.6""##,
            );
        }
        // The value goes into the label, clear of the whiskers and paper markers.
        svg.text(
            center,
            panel.bottom() + 16.0,
            &format!("{} ({:.3})", b.label, b.risk_ratio),
            12.0,
            Anchor::Middle,
        );
    }
    let mut entries = vec![(LegendMark::Line("#444444", false), "95% CI".to_string())];
    if bars.iter().any(|b| b.reference.is_some()) {
        entries.push((LegendMark::Line("#444444", true), "paper".to_string()));
    }
    legend(&mut svg, 430.0, 70.0, &entries);
    Ok(svg.finish())
}

/// Which histogram quantity to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum HistogramQuantity {
    /// Number of encounters whose flown trajectory had an NMAC (the paper's figure).
    NmacCount,
    /// Sum of weight times P(NMAC).
    WeightedPNmac,
}

/// One logic's heading histogram.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HistogramSeries {
    /// Legend label (e.g. "Speed logic").
    pub label: String,
    /// Logic set (picks the color).
    pub logics: String,
    /// The histogram.
    pub histogram: HeadingHistogram,
}

/// Renders heading histograms overlaid as semi-transparent bars over [0, 360) deg.
///
/// # Errors
/// No series, series with different bins, or non-finite values.
pub fn heading_histogram_overlay(
    title: &str,
    series: &[HistogramSeries],
    quantity: HistogramQuantity,
) -> Result<Svg> {
    const FIGURE: &str = "heading histogram";
    let Some(first) = series.first() else {
        return Err(MetricsError::InvalidFigureData {
            figure: FIGURE,
            reason: "no series (expected at least one histogram)".into(),
        });
    };
    let bins = first.histogram.bins();
    let values = |s: &HistogramSeries| -> Vec<f64> {
        match quantity {
            HistogramQuantity::NmacCount => {
                s.histogram.nmac_counts.iter().map(|&c| c as f64).collect()
            }
            HistogramQuantity::WeightedPNmac => s.histogram.weighted_p_nmac.clone(),
        }
    };
    let mut top: f64 = 0.0;
    for s in series {
        let h = &s.histogram;
        if h.bins() == 0
            || h.bins() != bins
            || h.weighted_p_nmac.len() != bins
            || (h.bin_width_deg * bins as f64 - 360.0).abs() > 1e-6
        {
            return Err(MetricsError::InvalidFigureData {
                figure: FIGURE,
                reason: format!(
                    "series `{}` has {} bins of {} deg (expected {bins} bins covering 360 deg, like `{}`)",
                    s.label,
                    h.bins(),
                    h.bin_width_deg,
                    first.label
                ),
            });
        }
        for v in values(s) {
            top = top.max(finite(FIGURE, &format!("{} bin value", s.label), v)?);
        }
    }
    let (width, height) = (820u32, 400u32);
    let mut svg = SvgWriter::new(width, height, title);
    let y_max = nice_ceiling(top * 1.05, 5);
    let panel = Panel::new(80.0, 50.0, 560.0, 280.0, (0.0, 360.0), (0.0, y_max));
    let y_label = match quantity {
        HistogramQuantity::NmacCount => "Encounters with NMAC",
        HistogramQuantity::WeightedPNmac => "Weighted P(NMAC)",
    };
    draw_axes(
        &mut svg,
        &panel,
        &AxisSpec {
            title,
            x_label: "Relative heading at CPA (deg)",
            y_label,
            x_step: 45.0,
            y_step: nice_step(y_max, 5),
            grid: true,
        },
    );
    let mut entries = Vec::new();
    for s in series {
        let color = logic_color(&s.logics);
        for (i, v) in values(s).into_iter().enumerate() {
            let x0 = panel.px(s.histogram.bin_start_deg(i));
            let x1 = panel.px(s.histogram.bin_start_deg(i + 1));
            let y = panel.py(v);
            svg.rect(
                x0,
                y,
                x1 - x0,
                panel.bottom() - y,
                &format!(
                    r#"fill="{color}" fill-opacity="0.5" stroke="{color}" stroke-width="0.5""#
                ),
            );
        }
        entries.push((LegendMark::Swatch(color, 0.5), s.label.clone()));
    }
    legend(&mut svg, 660.0, 70.0, &entries);
    Ok(svg.finish())
}
