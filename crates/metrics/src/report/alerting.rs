//! The alerting profile: a top view of which logic sets alert at each relative position.

use serde::{Deserialize, Serialize};

use super::svg::{Anchor, AxisSpec, Panel, Svg, SvgWriter, draw_axes, nice_step};
use super::{LegendMark, finite, legend};
use crate::error::{MetricsError, Result};

const FIGURE: &str = "alerting profile";

/// Bit of a profile cell: the horizontal logic alerts there.
pub const ALERT_H: u8 = 1;
/// Bit of a profile cell: the vertical logic alerts there.
pub const ALERT_V: u8 = 2;
/// Bit of a profile cell: the speed logic alerts there.
pub const ALERT_S: u8 = 4;

/// The paper's categories in its colorbar order, with their masks and colors (the paper's colormap).
const CATEGORIES: [(&str, u8, &str); 8] = [
    ("COC", 0, "#ffffff"),
    ("H", ALERT_H, "#4852f4"),
    ("V", ALERT_V, "#2e87f7"),
    ("S", ALERT_S, "#12b1d6"),
    ("V+H", ALERT_V | ALERT_H, "#37c897"),
    ("V+S", ALERT_V | ALERT_S, "#abc739"),
    ("H+S", ALERT_H | ALERT_S, "#fec338"),
    ("V+H+S", ALERT_V | ALERT_H | ALERT_S, "#f9fb14"),
];

/// The paper's category name of a cell mask (`COC`, `H`, `V`, `S`, `V+H`, `V+S`, `H+S`, `V+H+S`), or
/// `None` for a mask with bits other than H, V, S.
pub fn alert_category(mask: u8) -> Option<&'static str> {
    CATEGORIES
        .iter()
        .find(|(_, m, _)| *m == mask)
        .map(|(name, _, _)| *name)
}

/// Which logics alert at each cell of a cross-track / along-track grid (NM, ownship at the origin
/// heading along +along-track).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AlertingProfile {
    /// Cell centers across track (NM, strictly increasing; positive = right of the page).
    pub cross_track_nm: Vec<f64>,
    /// Cell centers along track (NM, strictly increasing; positive = ahead of the ownship).
    pub along_track_nm: Vec<f64>,
    /// One mask per cell ([`ALERT_H`] | [`ALERT_V`] | [`ALERT_S`]), row-major by along-track:
    /// cell (cross `i`, along `j`) is `cells[j * cross_track_nm.len() + i]`.
    pub cells: Vec<u8>,
}

/// Cell edges from strictly increasing centers: midpoints, and half a spacing beyond the ends.
fn edges(centers: &[f64], axis: &str) -> Result<Vec<f64>> {
    if centers.is_empty() {
        return Err(MetricsError::InvalidFigureData {
            figure: FIGURE,
            reason: format!("no {axis} cell centers (expected at least one)"),
        });
    }
    for (i, &v) in centers.iter().enumerate() {
        finite(FIGURE, &format!("{axis} center {i}"), v)?;
        if i > 0 && v <= centers[i - 1] {
            return Err(MetricsError::InvalidFigureData {
                figure: FIGURE,
                reason: format!(
                    "{axis} centers are not strictly increasing at index {i} ({} then {v})",
                    centers[i - 1]
                ),
            });
        }
    }
    if centers.len() == 1 {
        return Ok(vec![centers[0] - 0.5, centers[0] + 0.5]);
    }
    let n = centers.len();
    let mut e = Vec::with_capacity(n + 1);
    e.push(centers[0] - (centers[1] - centers[0]) / 2.0);
    e.extend(centers.windows(2).map(|w| (w[0] + w[1]) / 2.0));
    e.push(centers[n - 1] + (centers[n - 1] - centers[n - 2]) / 2.0);
    Ok(e)
}

/// Renders the profile with equal NM scales on both axes and a category legend.
///
/// # Errors
/// Cell count not matching the centers, non-increasing centers, or masks above 7.
pub fn alerting_profile(title: &str, profile: &AlertingProfile) -> Result<Svg> {
    let x_edges = edges(&profile.cross_track_nm, "cross-track")?;
    let y_edges = edges(&profile.along_track_nm, "along-track")?;
    let (nx, ny) = (profile.cross_track_nm.len(), profile.along_track_nm.len());
    if profile.cells.len() != nx * ny {
        return Err(MetricsError::InvalidFigureData {
            figure: FIGURE,
            reason: format!(
                "{} cells for {nx} cross-track x {ny} along-track centers (expected {})",
                profile.cells.len(),
                nx * ny
            ),
        });
    }
    if let Some((index, &mask)) = profile
        .cells
        .iter()
        .enumerate()
        .find(|&(_, &m)| m > (ALERT_H | ALERT_V | ALERT_S))
    {
        return Err(MetricsError::InvalidFigureData {
            figure: FIGURE,
            reason: format!("cell {index} has mask {mask} (expected H=1 | V=2 | S=4, at most 7)"),
        });
    }
    let (x0, x1) = (x_edges[0], x_edges[nx]);
    let (y0, y1) = (y_edges[0], y_edges[ny]);
    // Equal scales: fit the larger relative extent into the available area.
    let (max_w, max_h) = (520.0, 560.0);
    let px_per_nm = (max_w / (x1 - x0)).min(max_h / (y1 - y0));
    let (plot_w, plot_h) = ((x1 - x0) * px_per_nm, (y1 - y0) * px_per_nm);
    let (left, top) = (80.0, 50.0);
    let width = (left + plot_w + 190.0).ceil() as u32;
    let height = (top + plot_h + 60.0).ceil() as u32;
    let mut svg = SvgWriter::new(width, height, title);
    let panel = Panel::new(left, top, plot_w, plot_h, (x0, x1), (y0, y1));
    // Cells: merge runs of equal masks along each row to keep the document small.
    for j in 0..ny {
        let row = &profile.cells[j * nx..(j + 1) * nx];
        let mut i = 0;
        while i < nx {
            let mask = row[i];
            let start = i;
            while i < nx && row[i] == mask {
                i += 1;
            }
            if mask == 0 {
                continue;
            }
            let color = CATEGORIES
                .iter()
                .find(|(_, m, _)| *m == mask)
                .map(|(_, _, c)| *c)
                .expect("masks 1..=7 all have a category");
            let (px0, px1) = (panel.px(x_edges[start]), panel.px(x_edges[i]));
            let (py_top, py_bottom) = (panel.py(y_edges[j + 1]), panel.py(y_edges[j]));
            svg.rect(
                px0,
                py_top,
                px1 - px0,
                py_bottom - py_top,
                &format!(r#"fill="{color}" shape-rendering="crispEdges""#),
            );
        }
    }
    let step = nice_step((x1 - x0).max(y1 - y0), 8);
    draw_axes(
        &mut svg,
        &panel,
        &AxisSpec {
            title,
            x_label: "Cross-track range (NM)",
            y_label: "Along-track range (NM)",
            x_step: step,
            y_step: step,
            grid: false,
        },
    );
    // The ownship at the origin, pointing along track.
    if (x0..=x1).contains(&0.0) && (y0..=y1).contains(&0.0) {
        let (ox, oy) = (panel.px(0.0), panel.py(0.0));
        svg.polygon(
            &[(ox, oy - 8.0), (ox - 5.0, oy + 6.0), (ox + 5.0, oy + 6.0)],
            r#"fill="black" stroke="white" stroke-width="1""#,
        );
    }
    let entries: Vec<(LegendMark, String)> = CATEGORIES
        .iter()
        .map(|(name, _, color)| (LegendMark::Swatch(color, 1.0), name.to_string()))
        .collect();
    let legend_x = left + plot_w + 30.0;
    svg.text(legend_x, top + 10.0, "Alerting logics", 12.0, Anchor::Start);
    legend(&mut svg, legend_x, top + 32.0, &entries);
    Ok(svg.finish())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn categories_follow_the_paper() {
        let names: Vec<_> = (0u8..8).map(|m| alert_category(m).unwrap()).collect();
        assert_eq!(names, ["COC", "H", "V", "V+H", "S", "H+S", "V+S", "V+H+S"]);
        assert_eq!(alert_category(8), None);
    }

    #[test]
    fn edges_known_answer() {
        // Centers 0, 1, 3: midpoints 0.5, 2; ends 0 - 0.5 and 3 + 1.
        assert_eq!(edges(&[0.0, 1.0, 3.0], "x").unwrap(), [-0.5, 0.5, 2.0, 4.0]);
        assert_eq!(edges(&[2.0], "x").unwrap(), [1.5, 2.5]);
        assert!(edges(&[0.0, 0.0], "x").is_err());
    }
}
