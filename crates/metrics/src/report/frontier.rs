//! A logic's safety-versus-alerting trade-off: the risk ratio (log scale) of every point of a
//! settings sweep against its alert rate, the non-dominated points joined, and the paper's point
//! drawn and labelled.

use serde::{Deserialize, Serialize};

use super::svg::{
    Anchor, Panel, Svg, SvgWriter, draw_x_ticks, nice_ceiling, nice_step, tick_label,
};
use super::{LegendMark, finite, legend};
use crate::error::{MetricsError, Result};

const FIGURE: &str = "safety/alerting frontier";

/// One point of a sweep: a logic at one setting of its configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrontierPoint {
    /// Short label drawn next to a non-dominated point (`p03`).
    pub label: String,
    /// Alert rate (OpSuit), in [0, 1].
    pub alert_rate: f64,
    /// P(NMAC) risk ratio (LLCEM), >= 0.
    pub risk_ratio: f64,
    /// Lower end of the risk ratio's confidence interval, if known.
    pub ci_low: Option<f64>,
    /// Upper end of the risk ratio's confidence interval, if known.
    pub ci_high: Option<f64>,
}

/// The points of one equipage case, drawn in one color.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrontierSeries {
    /// Legend label (`equipped-unequipped`).
    pub label: String,
    /// CSS color of its markers and frontier line.
    pub color: String,
    /// The sweep's points.
    pub points: Vec<FrontierPoint>,
    /// The paper's point for this logic and equipage, drawn as a labelled star.
    pub reference: Option<FrontierPoint>,
}

/// The frontier figure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrontierFigure {
    /// Title above the plot.
    pub title: String,
    /// One series per equipage case.
    pub series: Vec<FrontierSeries>,
}

/// For each point (alert rate, risk ratio), whether no other point is at least as good in both
/// and strictly better in one (lower alert rate and lower risk ratio are better). Two identical
/// points are both non-dominated.
pub fn non_dominated(points: &[(f64, f64)]) -> Vec<bool> {
    points
        .iter()
        .map(|&(a, r)| {
            !points
                .iter()
                .any(|&(b, s)| b <= a && s <= r && (b < a || s < r))
        })
        .collect()
}

fn check(series: &str, p: &FrontierPoint) -> Result<()> {
    let what = |field: &str| format!("{series} {} {field}", p.label);
    finite(FIGURE, &what("alert rate"), p.alert_rate)?;
    finite(FIGURE, &what("risk ratio"), p.risk_ratio)?;
    for bound in [p.ci_low, p.ci_high].into_iter().flatten() {
        finite(FIGURE, &what("CI bound"), bound)?;
    }
    if p.risk_ratio < 0.0 || p.ci_low.is_some_and(|l| l < 0.0) {
        return Err(MetricsError::InvalidFigureData {
            figure: FIGURE,
            reason: format!(
                "{}: risk ratio {} (expected >= 0)",
                what("risk ratio"),
                p.risk_ratio
            ),
        });
    }
    if let (Some(low), Some(high)) = (p.ci_low, p.ci_high)
        && low > high
    {
        return Err(MetricsError::InvalidFigureData {
            figure: FIGURE,
            reason: format!("{}: CI [{low}, {high}] is reversed", what("risk ratio")),
        });
    }
    Ok(())
}

/// Renders the frontier: x the alert rate (linear), y the risk ratio (log, whole decades); each
/// series' points with their CIs, its non-dominated points joined by a line in order of alert
/// rate and labelled, and its paper point as a star. A risk ratio of 0 (no NMAC in the set) has
/// no place on a log axis: it is drawn as a hollow marker on the bottom edge.
///
/// # Errors
/// No points at all, non-finite or negative values, or reversed CIs.
pub fn frontier_figure(figure: &FrontierFigure) -> Result<Svg> {
    let all: Vec<&FrontierPoint> = figure
        .series
        .iter()
        .flat_map(|s| s.points.iter().chain(&s.reference))
        .collect();
    if figure.series.iter().all(|s| s.points.is_empty()) {
        return Err(MetricsError::InvalidFigureData {
            figure: FIGURE,
            reason: "no points (expected at least one sweep point)".into(),
        });
    }
    for s in &figure.series {
        for p in s.points.iter().chain(&s.reference) {
            check(&s.label, p)?;
        }
    }
    let positive = all
        .iter()
        .flat_map(|p| [Some(p.risk_ratio), p.ci_low, p.ci_high])
        .flatten()
        .filter(|v| *v > 0.0);
    let (lo, hi) = positive.fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    let (mut d0, mut d1) = if lo.is_finite() {
        (lo.log10().floor(), hi.log10().ceil())
    } else {
        (-2.0, 0.0)
    };
    if d1 <= d0 {
        d1 = d0 + 1.0;
    }
    d0 = d0.min(d1 - 1.0);
    let x_max = nice_ceiling(
        all.iter().map(|p| p.alert_rate).fold(0.0, f64::max) * 1.05,
        5,
    )
    .min(1.0);
    let (width, height) = (860u32, 520u32);
    let mut svg = SvgWriter::new(width, height, &figure.title);
    svg.text_styled(
        f64::from(width) / 2.0,
        24.0,
        &figure.title,
        15.0,
        Anchor::Middle,
        r#"font-weight="bold""#,
    );
    let panel = Panel::new(80.0, 50.0, 560.0, 400.0, (0.0, x_max), (d0, d1));
    let y_of = |rr: f64| panel.py(if rr > 0.0 { rr.log10().max(d0) } else { d0 });
    // Frame, grid and ticks (the y axis in decades, with 2 and 5 as minor lines).
    draw_x_ticks(&mut svg, &panel, (0.0, x_max), nice_step(x_max, 5), true);
    let mut decade = d0;
    while decade <= d1 + 1e-9 {
        let py = panel.py(decade);
        svg.line(
            panel.left,
            py,
            panel.right(),
            py,
            r##"stroke="#d0d0d0" stroke-width="1""##,
        );
        svg.line(panel.left - 4.0, py, panel.left, py, r#"stroke="black""#);
        let value = 10f64.powf(decade);
        let label = tick_label(value, value.min(1.0));
        svg.text(panel.left - 7.0, py + 4.0, &label, 11.0, Anchor::End);
        if decade < d1 - 1e-9 {
            for minor in [2.0f64, 5.0] {
                let py = panel.py(decade + minor.log10());
                svg.line(
                    panel.left,
                    py,
                    panel.right(),
                    py,
                    r##"stroke="#f0f0f0" stroke-width="1""##,
                );
            }
        }
        decade += 1.0;
    }
    svg.rect(
        panel.left,
        panel.top,
        panel.width,
        panel.height,
        r#"fill="none" stroke="black" stroke-width="1""#,
    );
    svg.text(
        panel.left + panel.width / 2.0,
        panel.bottom() + 38.0,
        "Alert rate (OpSuit)",
        12.0,
        Anchor::Middle,
    );
    svg.vertical_text(
        panel.left - 55.0,
        panel.top + panel.height / 2.0,
        "P(NMAC) risk ratio (LLCEM, log scale)",
        12.0,
    );

    let mut series_legend: Vec<(&str, &str)> = Vec::new();
    for series in &figure.series {
        let color = series.color.as_str();
        let coords: Vec<(f64, f64)> = series
            .points
            .iter()
            .map(|p| (p.alert_rate, p.risk_ratio))
            .collect();
        let front = non_dominated(&coords);
        let mut line: Vec<&FrontierPoint> = series
            .points
            .iter()
            .zip(&front)
            .filter(|(_, f)| **f)
            .map(|(p, _)| p)
            .collect();
        line.sort_by(|a, b| a.alert_rate.total_cmp(&b.alert_rate));
        let polyline: Vec<(f64, f64)> = line
            .iter()
            .map(|p| (panel.px(p.alert_rate), y_of(p.risk_ratio)))
            .collect();
        if polyline.len() > 1 {
            svg.polyline(&polyline, &format!(r#"stroke="{color}" stroke-width="2""#));
        }
        for (p, on_front) in series.points.iter().zip(&front) {
            let (px, py) = (panel.px(p.alert_rate), y_of(p.risk_ratio));
            if let (Some(low), Some(high)) = (p.ci_low, p.ci_high) {
                let style = format!(r#"stroke="{color}" stroke-width="1" stroke-opacity="0.6""#);
                svg.line(px, y_of(low), px, y_of(high), &style);
            }
            let fill = if p.risk_ratio > 0.0 { color } else { "white" };
            let r = if *on_front { 5.0 } else { 3.5 };
            svg.circle(
                px,
                py,
                r,
                &format!(r#"fill="{fill}" stroke="black" stroke-width="0.6""#),
            );
            if *on_front {
                svg.text(px + 7.0, py - 6.0, &p.label, 10.0, Anchor::Start);
            }
        }
        series_legend.push((color, series.label.as_str()));
        if let Some(reference) = &series.reference {
            let (px, py) = (panel.px(reference.alert_rate), y_of(reference.risk_ratio));
            let star: Vec<(f64, f64)> = (0..10)
                .map(|k| {
                    let angle =
                        std::f64::consts::PI * (k as f64) / 5.0 - std::f64::consts::FRAC_PI_2;
                    let radius = if k % 2 == 0 { 9.0 } else { 4.0 };
                    (px + radius * angle.cos(), py + radius * angle.sin())
                })
                .collect();
            svg.polygon(
                &star,
                &format!(r#"fill="{color}" fill-opacity="0.35" stroke="black" stroke-width="1""#),
            );
            svg.text_styled(
                px + 11.0,
                py + 14.0,
                &reference.label,
                11.0,
                Anchor::Start,
                r#"font-style="italic""#,
            );
        }
    }
    // Legend: one line per series (its non-dominated points), then the marker kinds.
    let (x, mut y) = (660.0, 70.0);
    for (color, label) in &series_legend {
        svg.line(
            x - 2.0,
            y - 4.0,
            x + 16.0,
            y - 4.0,
            &format!(r#"stroke="{color}" stroke-width="2.5""#),
        );
        svg.text(x + 22.0, y, label, 12.0, Anchor::Start);
        y += 18.0;
    }
    let entries = [
        (LegendMark::Dot("#bbbbbb"), "sweep point".to_string()),
        (
            LegendMark::Swatch("#bbbbbb", 0.35),
            "paper's point (star)".to_string(),
        ),
    ];
    legend(&mut svg, x, y, &entries);
    y += 18.0 * entries.len() as f64 + 4.0;
    svg.text(x, y, "line: non-dominated points", 11.0, Anchor::Start);
    svg.text(
        x,
        y + 16.0,
        "hollow on the axis: risk ratio 0",
        11.0,
        Anchor::Start,
    );
    Ok(svg.finish())
}

/// The color of the equipped-unequipped series.
pub const EU_COLOR: &str = "#1f77b4";
/// The color of the equipped-equipped series.
pub const EE_COLOR: &str = "#d62728";

#[cfg(test)]
mod tests {
    use super::*;

    fn point(label: &str, a: f64, r: f64) -> FrontierPoint {
        FrontierPoint {
            label: label.into(),
            alert_rate: a,
            risk_ratio: r,
            ci_low: Some(r * 0.8),
            ci_high: Some(r * 1.2),
        }
    }

    #[test]
    fn non_dominated_points() {
        let front = non_dominated(&[(0.1, 0.5), (0.2, 0.2), (0.2, 0.3), (0.3, 0.2), (0.05, 0.9)]);
        assert_eq!(front, [true, true, false, false, true]);
        assert_eq!(non_dominated(&[(0.1, 0.1), (0.1, 0.1)]), [true, true]);
    }

    #[test]
    fn draws_front_reference_and_zero_risk() {
        let figure = FrontierFigure {
            title: "vertical".into(),
            series: vec![FrontierSeries {
                label: "equipped-unequipped".into(),
                color: EU_COLOR.into(),
                points: vec![
                    point("p0", 0.2, 0.01),
                    point("p1", 0.1, 0.05),
                    point("p2", 0.15, 0.08),
                    point("p3", 0.3, 0.0),
                ],
                reference: Some(point("paper V (0.079, 0.047)", 0.079, 0.047)),
            }],
        };
        let svg = frontier_figure(&figure).unwrap();
        // p2 is dominated by p1 and gets no label; the others do.
        assert!(svg.markup.contains(">p1</text>"));
        assert!(!svg.markup.contains(">p2</text>"));
        assert!(svg.markup.contains(">p3</text>"));
        assert!(svg.markup.contains("paper V (0.079, 0.047)"));
        // The frontier joins p1 -> p0 -> p3 (three points in one polyline).
        let polyline = svg.markup.split("<polyline").nth(1).unwrap();
        let points = polyline.split('"').nth(1).unwrap();
        assert_eq!(points.split(' ').count(), 3, "{points}");
        // Decade ticks of a log axis.
        assert!(svg.markup.contains(">0.01</text>") && svg.markup.contains(">0.1</text>"));
    }

    #[test]
    fn refuses_bad_values() {
        let mut figure = FrontierFigure {
            title: "t".into(),
            series: vec![FrontierSeries {
                label: "eu".into(),
                color: EU_COLOR.into(),
                points: vec![point("p0", 0.1, f64::NAN)],
                reference: None,
            }],
        };
        let err = frontier_figure(&figure).unwrap_err().to_string();
        assert!(err.contains("eu p0 risk ratio"), "{err}");
        figure.series[0].points.clear();
        assert!(frontier_figure(&figure).is_err());
    }
}
