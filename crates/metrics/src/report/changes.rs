//! The distribution of advisory changes per alerted encounter, one line per logic set.

use serde::{Deserialize, Serialize};

use super::svg::{Anchor, AxisSpec, Panel, Svg, SvgWriter, draw_axes, nice_ceiling, nice_step};
use super::{LegendMark, legend, logic_color};
use crate::error::{MetricsError, Result};

/// Changes from this number on share the figure's last bin (`20+`).
pub const CHANGES_FIGURE_LAST_BIN: usize = 20;

/// One logic set's changes per alerted encounter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChangesSeries {
    /// Legend label (e.g. `V` or `S+V+H: vertical`).
    pub label: String,
    /// Logic set (picks the color: `S`, `V`, `S+V+H`, ...).
    pub logics: String,
    /// Element `k`: alerted encounters with `k` changes ([`crate::changes_counts`]).
    pub counts: Vec<u64>,
}

impl ChangesSeries {
    fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// The lower median number of changes (the smallest `k` with half the encounters at or
    /// below it, as [`crate::advisory_behaviour`]'s `changes_median`).
    fn median(&self) -> usize {
        let total = self.total();
        let mut cumulative = 0;
        for (k, &c) in self.counts.iter().enumerate() {
            cumulative += c;
            if 2 * cumulative >= total {
                return k;
            }
        }
        self.counts.len().saturating_sub(1)
    }

    /// Shares of the alerted encounters by number of changes, the last bin holding every
    /// count from `last` on.
    fn shares(&self, last: usize) -> Vec<f64> {
        let total = self.total() as f64;
        let mut shares = vec![0.0; last + 1];
        for (k, &c) in self.counts.iter().enumerate() {
            shares[k.min(last)] += c as f64 / total;
        }
        shares
    }
}

/// Renders the share of alerted encounters by number of advisory changes, one line with dots
/// per series (a second series of the same color is dashed: the dimensions of one blend), the
/// counts from [`CHANGES_FIGURE_LAST_BIN`] on in the last bin. The legend gives each series'
/// alerted encounters and median.
///
/// # Errors
/// No series, or a series without encounters.
pub fn advisory_changes_figure(title: &str, series: &[ChangesSeries]) -> Result<Svg> {
    const FIGURE: &str = "advisory changes";
    if series.is_empty() {
        return Err(MetricsError::InvalidFigureData {
            figure: FIGURE,
            reason: "no series (expected at least one logic set)".into(),
        });
    }
    if let Some(s) = series.iter().find(|s| s.total() == 0) {
        return Err(MetricsError::InvalidFigureData {
            figure: FIGURE,
            reason: format!(
                "series `{}` has no alerted encounters (expected at least one)",
                s.label
            ),
        });
    }
    let last = series
        .iter()
        .map(|s| s.counts.iter().rposition(|&c| c > 0).unwrap_or(0))
        .max()
        .unwrap_or(0)
        .clamp(1, CHANGES_FIGURE_LAST_BIN);
    let shares: Vec<Vec<f64>> = series.iter().map(|s| s.shares(last)).collect();
    let top = shares.iter().flatten().fold(0.0f64, |m, &v| m.max(v));
    let (width, height) = (820u32, 400u32);
    let mut svg = SvgWriter::new(width, height, title);
    let y_max = nice_ceiling(100.0 * top * 1.05, 5).min(100.0);
    let panel = Panel::new(
        80.0,
        50.0,
        520.0,
        280.0,
        (-0.5, last as f64 + 0.5),
        (0.0, y_max),
    );
    draw_axes(
        &mut svg,
        &panel,
        &AxisSpec {
            title,
            x_label: "Advisory changes after the first alert",
            y_label: "Alerted encounters (%)",
            // Integer ticks are drawn below (the last one is `N+`).
            x_step: f64::INFINITY,
            y_step: nice_step(y_max, 5),
            grid: true,
        },
    );
    let step = if last <= 10 { 1 } else { 2 };
    for k in (0..=last).filter(|k| k % step == 0 || *k == last) {
        let px = panel.px(k as f64);
        svg.line(
            px,
            panel.bottom(),
            px,
            panel.bottom() + 4.0,
            r#"stroke="black""#,
        );
        let label = if k == last && last == CHANGES_FIGURE_LAST_BIN {
            format!("{k}+")
        } else {
            k.to_string()
        };
        svg.text(px, panel.bottom() + 16.0, &label, 11.0, Anchor::Middle);
    }
    let mut entries = Vec::new();
    let mut used: Vec<&str> = Vec::new();
    for (s, values) in series.iter().zip(&shares) {
        let color = logic_color(&s.logics);
        let dashed = used.contains(&color);
        used.push(color);
        let points: Vec<(f64, f64)> = values
            .iter()
            .enumerate()
            .map(|(k, &v)| (panel.px(k as f64), panel.py(100.0 * v)))
            .collect();
        svg.polyline(
            &points,
            &format!(
                r#"fill="none" stroke="{color}" stroke-width="2"{}"#,
                if dashed {
                    r#" stroke-dasharray="5 3""#
                } else {
                    ""
                }
            ),
        );
        for &(x, y) in &points {
            svg.circle(
                x,
                y,
                3.0,
                &format!(r#"fill="{color}" stroke="black" stroke-width="0.4""#),
            );
        }
        entries.push((
            LegendMark::Line(color, dashed),
            format!("{} (n {}, median {})", s.label, s.total(), s.median()),
        ));
    }
    legend(&mut svg, 620.0, 70.0, &entries);
    Ok(svg.finish())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(label: &str, logics: &str, counts: &[u64]) -> ChangesSeries {
        ChangesSeries {
            label: label.into(),
            logics: logics.into(),
            counts: counts.to_vec(),
        }
    }

    #[test]
    fn medians_and_last_bin() {
        // 10 encounters: 1 with 0, 4 with 1, 5 with 3: half (5) is reached at 1.
        let s = series("V", "V", &[1, 4, 0, 5]);
        assert_eq!(s.median(), 1);
        assert_eq!(series("V", "V", &[0, 0, 3]).median(), 2);
        // Counts of 25 and 30 fold into the 20+ bin.
        let mut counts = vec![0u64; 31];
        counts[2] = 2;
        counts[25] = 1;
        counts[30] = 1;
        let shares = series("S", "S", &counts).shares(CHANGES_FIGURE_LAST_BIN);
        assert_eq!(shares.len(), 21);
        assert_eq!((shares[2], shares[20]), (0.5, 0.5));
    }
}
