//! One encounter flown with logics in the loop: a top view of both tracks, the altitude profiles
//! and each aircraft's advisory timeline, with the CPA and the NMAC marked.
//!
//! The input is a plain second-by-second trace ([`EncounterTrace`]) so that this crate need not
//! know the simulator: the CLI fills it from `casx_sim::simulate_encounter_traced`.

use serde::{Deserialize, Serialize};

use super::html::{Block, Report, ReportFigure, ReportSection, ReportTable, render_html};
use super::svg::{
    Anchor, AxisSpec, Panel, Svg, SvgWriter, draw_axes, draw_x_ticks, escape, nice_step, tick_label,
};
use super::{LegendMark, finite, legend};
use crate::error::{MetricsError, Result};

const FIGURE: &str = "encounter trace";

/// Feet in a nautical mile (the top view's unit).
const FT_PER_NM: f64 = 6_076.115_485_564_304;

/// Figure width (px).
const WIDTH: u32 = 1100;
/// Top of every panel (px).
const PANEL_TOP: f64 = 80.0;
/// Left edge and side of the (square, equal-scale) top view (px).
const TOP_VIEW_LEFT: f64 = 80.0;
const TOP_VIEW_SIZE: f64 = 460.0;
/// Left edge and width of the time panels (altitude and advisory timeline) (px).
const TIME_LEFT: f64 = 660.0;
const TIME_WIDTH: f64 = 410.0;
/// Height of the altitude panel (px).
const ALTITUDE_HEIGHT: f64 = 200.0;
/// Gap between the altitude panel and the timeline (room for the time axis labels) (px).
const TIMELINE_GAP: f64 = 56.0;
/// Room under the timeline for its time axis (ticks and label) before the advisory legend (px).
const TIMELINE_AXIS: f64 = 62.0;
/// Height of one advisory row of the timeline (px); the band is `ROW_HEIGHT - 6` high.
const ROW_HEIGHT: f64 = 26.0;

/// The ownship's color (flown and nominal).
pub const OWN_COLOR: &str = "#1f5fbf";
/// The intruder's color.
pub const INTRUDER_COLOR: &str = "#e07b00";
/// The NMAC marker's color.
const NMAC_COLOR: &str = "#c00000";
/// Advisory band colors, assigned in order of first appearance in the figure.
const ADVISORY_COLORS: [&str; 10] = [
    "#4e79a7", "#59a14f", "#e15759", "#b07aa1", "#76b7b2", "#edc948", "#ff9da7", "#9c755f",
    "#f28e2b", "#bab0ac",
];

/// A position (ft: east, north, altitude).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TracePosition {
    /// East (ft).
    pub x_ft: f64,
    /// North (ft).
    pub y_ft: f64,
    /// Altitude (ft).
    pub h_ft: f64,
}

/// Both aircraft at the start of one second of the flight, flown and nominal (no CAS).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TraceSecond {
    /// Time (s since the encounter's start).
    pub t_s: f64,
    /// The ownship as flown.
    pub own: TracePosition,
    /// The intruder as flown.
    pub intruder: TracePosition,
    /// The ownship on its nominal flight.
    pub own_nominal: TracePosition,
    /// The intruder on its nominal flight.
    pub intruder_nominal: TracePosition,
}

/// One row of the advisory timeline: the advisory one aircraft's logic of one dimension had in
/// force each second.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AdvisoryTimeline {
    /// `own` or `intruder`.
    pub aircraft: String,
    /// `speed`, `horizontal` or `vertical`.
    pub dimension: String,
    /// The name of the logic's clear-of-conflict advisory (no band is drawn for it).
    pub clear: String,
    /// The advisory in force during each second of [`EncounterTrace::seconds`] (same length).
    pub advisories: Vec<String>,
}

/// Everything the figure and its page show about one flown encounter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EncounterTrace {
    /// Which encounter (e.g. `7 (id 7)`).
    pub encounter: String,
    /// The set it comes from (file or set name).
    pub set: String,
    /// The ownship's logics (`V+H`, `none`).
    pub own_logics: String,
    /// The intruder's logics (`unequipped`, `V`).
    pub intruder_logics: String,
    /// The flight, one entry a second, times strictly increasing.
    pub seconds: Vec<TraceSecond>,
    /// One row per equipped aircraft and dimension.
    pub timelines: Vec<AdvisoryTimeline>,
    /// Time of closest horizontal approach of the flight (s).
    pub cpa_s: f64,
    /// First instant of NMAC (s), if any.
    pub nmac_s: Option<f64>,
    /// The time window drawn (s); `None`: the whole flight.
    pub window_s: Option<(f64, f64)>,
    /// The outcome table of the page: (quantity, value) rows.
    pub outcome: Vec<(String, String)>,
}

impl EncounterTrace {
    /// The figure's and page's title.
    pub fn title(&self) -> String {
        format!(
            "Encounter {} of {}: own {} vs intruder {}",
            self.encounter, self.set, self.own_logics, self.intruder_logics
        )
    }

    /// The whole flight: from the first second's start to the last second's end.
    fn full_window(&self) -> (f64, f64) {
        match (self.seconds.first(), self.seconds.last()) {
            (Some(a), Some(b)) => (a.t_s, b.t_s + 1.0),
            _ => (0.0, 1.0),
        }
    }

    /// A window around what happened: from 20 s before the earliest of the first advisory and
    /// 60 s before the CPA, to 30 s after the latest of the last advisory, the CPA and the NMAC,
    /// within the flight. Every advisory band, the CPA and the NMAC lie inside it.
    pub fn auto_window(&self) -> (f64, f64) {
        let (start, end) = self.full_window();
        let mut first = self.cpa_s - 60.0;
        let mut last = self.cpa_s;
        if let Some(t) = self.nmac_s {
            first = first.min(t);
            last = last.max(t);
        }
        for row in &self.timelines {
            for (second, name) in self.seconds.iter().zip(&row.advisories) {
                if *name != row.clear {
                    first = first.min(second.t_s);
                    last = last.max(second.t_s + 1.0);
                }
            }
        }
        ((first - 20.0).max(start), (last + 30.0).min(end))
    }

    fn window(&self) -> (f64, f64) {
        self.window_s.unwrap_or_else(|| self.full_window())
    }

    fn check(&self) -> Result<()> {
        let bad = |reason: String| MetricsError::InvalidFigureData {
            figure: FIGURE,
            reason,
        };
        if self.seconds.is_empty() {
            return Err(bad("no seconds of flight (expected at least one)".into()));
        }
        for (i, s) in self.seconds.iter().enumerate() {
            finite(FIGURE, &format!("second {i} time"), s.t_s)?;
            for (who, p) in [
                ("own", s.own),
                ("intruder", s.intruder),
                ("own nominal", s.own_nominal),
                ("intruder nominal", s.intruder_nominal),
            ] {
                for (axis, v) in [("x", p.x_ft), ("y", p.y_ft), ("h", p.h_ft)] {
                    finite(FIGURE, &format!("second {i} {who} {axis}"), v)?;
                }
            }
            if i > 0 && s.t_s <= self.seconds[i - 1].t_s {
                return Err(bad(format!(
                    "times are not strictly increasing at second {i} ({} then {})",
                    self.seconds[i - 1].t_s,
                    s.t_s
                )));
            }
        }
        for row in &self.timelines {
            if row.advisories.len() != self.seconds.len() {
                return Err(bad(format!(
                    "{} {} timeline has {} advisories for {} seconds (expected one a second)",
                    row.aircraft,
                    row.dimension,
                    row.advisories.len(),
                    self.seconds.len()
                )));
            }
        }
        finite(FIGURE, "CPA time", self.cpa_s)?;
        if let Some(t) = self.nmac_s {
            finite(FIGURE, "NMAC time", t)?;
        }
        let (t0, t1) = self.window();
        finite(FIGURE, "window start", t0)?;
        finite(FIGURE, "window end", t1)?;
        if t0 >= t1 {
            return Err(bad(format!(
                "window [{t0}, {t1}] is empty (expected start < end)"
            )));
        }
        if !self.seconds.iter().any(|s| s.t_s >= t0 && s.t_s <= t1) {
            return Err(bad(format!(
                "window [{t0}, {t1}] holds no second of the flight"
            )));
        }
        Ok(())
    }
}

/// A run of one advisory in a timeline row: `[from_s, to_s)`.
#[derive(Debug, Clone, PartialEq)]
struct Band<'a> {
    name: &'a str,
    from_s: f64,
    to_s: f64,
}

/// The runs of non-clear advisories of a row (each second `[t, next t)`, the last `[t, t + 1)`).
fn bands<'a>(seconds: &[TraceSecond], row: &'a AdvisoryTimeline) -> Vec<Band<'a>> {
    let end_of = |i: usize| seconds.get(i + 1).map_or(seconds[i].t_s + 1.0, |s| s.t_s);
    let mut out: Vec<Band<'a>> = Vec::new();
    for (i, name) in row.advisories.iter().enumerate() {
        if *name == row.clear {
            continue;
        }
        match out.last_mut() {
            Some(b) if b.name == name && b.to_s == seconds[i].t_s => b.to_s = end_of(i),
            _ => out.push(Band {
                name,
                from_s: seconds[i].t_s,
                to_s: end_of(i),
            }),
        }
    }
    out
}

/// Linear interpolation of `pick` between the seconds around `t_s` (clamped to the flight).
fn position_at(
    seconds: &[TraceSecond],
    t_s: f64,
    pick: impl Fn(&TraceSecond) -> TracePosition,
) -> TracePosition {
    let k = seconds.partition_point(|s| s.t_s <= t_s);
    if k == 0 {
        return pick(&seconds[0]);
    }
    if k == seconds.len() {
        return pick(&seconds[k - 1]);
    }
    let (a, b) = (&seconds[k - 1], &seconds[k]);
    let s = (t_s - a.t_s) / (b.t_s - a.t_s);
    let (pa, pb) = (pick(a), pick(b));
    let l = |u: f64, v: f64| u + s * (v - u);
    TracePosition {
        x_ft: l(pa.x_ft, pb.x_ft),
        y_ft: l(pa.y_ft, pb.y_ft),
        h_ft: l(pa.h_ft, pb.h_ft),
    }
}

/// The (min, max) of values, or `None` for none.
fn extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// The four series of a top view or altitude plot: (name, color, dashed, position of a second).
type Series = (
    &'static str,
    &'static str,
    bool,
    fn(&TraceSecond) -> TracePosition,
);

const SERIES: [Series; 4] = [
    ("own-nominal", OWN_COLOR, true, |s| s.own_nominal),
    ("intruder-nominal", INTRUDER_COLOR, true, |s| {
        s.intruder_nominal
    }),
    ("own-flown", OWN_COLOR, false, |s| s.own),
    ("intruder-flown", INTRUDER_COLOR, false, |s| s.intruder),
];

fn series_style(name: &str, color: &str, dashed: bool) -> String {
    if dashed {
        format!(
            r#"data-series="{name}" stroke="{color}" stroke-width="1.5" stroke-dasharray="6 4" stroke-opacity="0.6""#
        )
    } else {
        format!(r#"data-series="{name}" stroke="{color}" stroke-width="2.2""#)
    }
}

/// The top view: both tracks (NM), flown solid and nominal dashed, on equal scales.
fn draw_top_view(svg: &mut SvgWriter, trace: &EncounterTrace, shown: &[TraceSecond]) {
    let nm = |p: TracePosition| (p.x_ft / FT_PER_NM, p.y_ft / FT_PER_NM);
    let points: Vec<(f64, f64)> = shown
        .iter()
        .flat_map(|s| SERIES.map(|(_, _, _, pick)| nm(pick(s))))
        .collect();
    let (x0, x1) = extent(points.iter().map(|p| p.0)).unwrap_or((0.0, 0.0));
    let (y0, y1) = extent(points.iter().map(|p| p.1)).unwrap_or((0.0, 0.0));
    // One span on both axes (equal scales), 10% larger than the larger extent, at least 0.2 NM.
    let span = ((x1 - x0).max(y1 - y0) * 1.1).max(0.2);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let x_range = (cx - span / 2.0, cx + span / 2.0);
    let y_range = (cy - span / 2.0, cy + span / 2.0);
    let panel = Panel::new(
        TOP_VIEW_LEFT,
        PANEL_TOP,
        TOP_VIEW_SIZE,
        TOP_VIEW_SIZE,
        x_range,
        y_range,
    );
    let step = nice_step(span, 5);
    draw_axes(
        svg,
        &panel,
        &AxisSpec {
            title: "Top view",
            x_label: "East (NM)",
            y_label: "North (NM)",
            x_step: step,
            y_step: step,
            grid: true,
        },
    );
    let px = |p: TracePosition| {
        let (x, y) = nm(p);
        (panel.px(x), panel.py(y))
    };
    for (name, color, dashed, pick) in SERIES {
        let line: Vec<(f64, f64)> = shown.iter().map(|s| px(pick(s))).collect();
        svg.polyline(&line, &series_style(name, color, dashed));
    }
    // Where each flown track starts in the window.
    for (name, color, pick) in [
        ("own-start", OWN_COLOR, SERIES[2].3),
        ("intruder-start", INTRUDER_COLOR, SERIES[3].3),
    ] {
        let (x, y) = px(pick(&shown[0]));
        svg.circle(
            x,
            y,
            4.0,
            &format!(r#"data-marker="{name}" fill="white" stroke="{color}" stroke-width="2""#),
        );
    }
    let (t0, t1) = trace.window();
    if (t0..=t1).contains(&trace.cpa_s) {
        let own = px(position_at(&trace.seconds, trace.cpa_s, |s| s.own));
        let intruder = px(position_at(&trace.seconds, trace.cpa_s, |s| s.intruder));
        svg.line(
            own.0,
            own.1,
            intruder.0,
            intruder.1,
            r#"data-marker="cpa-join" stroke="black" stroke-width="1.2" stroke-dasharray="3 2""#,
        );
        for (name, (x, y)) in [("cpa-own", own), ("cpa-intruder", intruder)] {
            svg.circle(
                x,
                y,
                4.5,
                &format!(r#"data-marker="{name}" fill="black" stroke="white" stroke-width="1""#),
            );
        }
        svg.text(
            own.0 + 8.0,
            own.1 - 8.0,
            &format!("CPA {:.1} s", trace.cpa_s),
            11.0,
            Anchor::Start,
        );
    }
    if let Some(t) = trace.nmac_s.filter(|t| (t0..=t1).contains(t)) {
        let own = position_at(&trace.seconds, t, |s| s.own);
        let intruder = position_at(&trace.seconds, t, |s| s.intruder);
        let (x, y) = px(TracePosition {
            x_ft: (own.x_ft + intruder.x_ft) / 2.0,
            y_ft: (own.y_ft + intruder.y_ft) / 2.0,
            h_ft: 0.0,
        });
        draw_cross(svg, x, y, 7.0, "nmac");
        svg.text_styled(
            x + 9.0,
            y + 16.0,
            &format!("NMAC {t:.1} s"),
            11.0,
            Anchor::Start,
            &format!(r#"fill="{NMAC_COLOR}" font-weight="bold""#),
        );
    }
    legend(
        svg,
        TOP_VIEW_LEFT,
        panel.bottom() + 64.0,
        &[
            (LegendMark::Line(OWN_COLOR, false), "ownship flown".into()),
            (LegendMark::Line(OWN_COLOR, true), "ownship nominal".into()),
            (
                LegendMark::Line(INTRUDER_COLOR, false),
                "intruder flown".into(),
            ),
            (
                LegendMark::Line(INTRUDER_COLOR, true),
                "intruder nominal".into(),
            ),
        ],
    );
    legend(
        svg,
        TOP_VIEW_LEFT + 200.0,
        panel.bottom() + 64.0,
        &[
            (LegendMark::Dot("black"), "closest approach (CPA)".into()),
            (LegendMark::Dot("white"), "track start in the window".into()),
        ],
    );
}

/// An X centred on (x, y), half-size `r`, marked `data-marker="{name}"`.
fn draw_cross(svg: &mut SvgWriter, x: f64, y: f64, r: f64, name: &str) {
    let style = format!(r#"data-marker="{name}" stroke="{NMAC_COLOR}" stroke-width="2.5""#);
    svg.line(x - r, y - r, x + r, y + r, &style);
    svg.line(x - r, y + r, x + r, y - r, &style);
}

/// A vertical marker line at time `t_s` over a panel, named `data-marker`.
fn time_marker(svg: &mut SvgWriter, panel: &Panel, t_s: f64, name: &str, color: &str) {
    let x = panel.px(t_s);
    let dash = if name.starts_with("cpa") {
        r#" stroke-dasharray="4 3""#
    } else {
        ""
    };
    svg.line(
        x,
        panel.top,
        x,
        panel.bottom(),
        &format!(r#"data-marker="{name}" stroke="{color}" stroke-width="1.4"{dash}"#),
    );
}

/// The altitude profiles against time.
fn draw_altitudes(svg: &mut SvgWriter, trace: &EncounterTrace, shown: &[TraceSecond]) -> Panel {
    let (t0, t1) = trace.window();
    let (lo, hi) = extent(
        shown
            .iter()
            .flat_map(|s| SERIES.map(|(_, _, _, pick)| pick(s).h_ft)),
    )
    .unwrap_or((0.0, 0.0));
    let margin = ((hi - lo) * 0.1).max(50.0);
    let y_step = nice_step(hi - lo + 2.0 * margin, 5);
    let y_range = (
        ((lo - margin) / y_step).floor() * y_step,
        ((hi + margin) / y_step).ceil() * y_step,
    );
    let panel = Panel::new(
        TIME_LEFT,
        PANEL_TOP,
        TIME_WIDTH,
        ALTITUDE_HEIGHT,
        (t0, t1),
        y_range,
    );
    draw_axes(
        svg,
        &panel,
        &AxisSpec {
            title: "Altitude",
            x_label: "",
            y_label: "Altitude (ft)",
            x_step: nice_step(t1 - t0, 6),
            y_step,
            grid: true,
        },
    );
    for (name, color, dashed, pick) in SERIES {
        let line: Vec<(f64, f64)> = shown
            .iter()
            .map(|s| (panel.px(s.t_s), panel.py(pick(s).h_ft)))
            .collect();
        svg.polyline(
            &line,
            &series_style(&format!("{name}-altitude"), color, dashed),
        );
    }
    panel
}

/// The advisory timeline: one row per aircraft and dimension, a colored band per advisory run.
/// Returns the bottom of what it drew.
fn draw_timeline(
    svg: &mut SvgWriter,
    trace: &EncounterTrace,
    top: f64,
    colors: &[(&str, &'static str)],
) -> f64 {
    let (t0, t1) = trace.window();
    let rows = trace.timelines.len().max(1);
    let panel = Panel::new(
        TIME_LEFT,
        top,
        TIME_WIDTH,
        rows as f64 * ROW_HEIGHT,
        (t0, t1),
        (0.0, rows as f64),
    );
    svg.text_styled(
        panel.left + panel.width / 2.0,
        panel.top - 10.0,
        "Advisories in force",
        13.0,
        Anchor::Middle,
        r#"font-weight="bold""#,
    );
    let x_step = nice_step(t1 - t0, 6);
    draw_x_ticks(svg, &panel, (t0, t1), x_step, true);
    svg.text(
        panel.left + panel.width / 2.0,
        panel.bottom() + 36.0,
        "Time (s)",
        12.0,
        Anchor::Middle,
    );
    if trace.timelines.is_empty() {
        svg.text(
            panel.left + panel.width / 2.0,
            panel.top + ROW_HEIGHT / 2.0 + 4.0,
            "no equipped aircraft",
            11.0,
            Anchor::Middle,
        );
    }
    for (i, row) in trace.timelines.iter().enumerate() {
        let row_top = panel.top + i as f64 * ROW_HEIGHT;
        let color = if row.aircraft == "own" {
            OWN_COLOR
        } else {
            INTRUDER_COLOR
        };
        svg.text_styled(
            panel.left - 8.0,
            row_top + ROW_HEIGHT / 2.0 + 4.0,
            &format!("{} {}", row.aircraft, row.dimension),
            11.0,
            Anchor::End,
            &format!(r#"fill="{color}""#),
        );
        if i > 0 {
            svg.line(
                panel.left,
                row_top,
                panel.right(),
                row_top,
                r##"stroke="#cccccc" stroke-width="1""##,
            );
        }
        for band in bands(&trace.seconds, row) {
            let (from, to) = (band.from_s.max(t0), band.to_s.min(t1));
            if from >= to {
                continue;
            }
            let fill = colors
                .iter()
                .find(|(n, _)| *n == band.name)
                .map_or("#999999", |(_, c)| *c);
            let (x0, x1) = (panel.px(from), panel.px(to));
            svg.rect(
                x0,
                row_top + 3.0,
                x1 - x0,
                ROW_HEIGHT - 6.0,
                &format!(
                    r#"data-aircraft="{}" data-dimension="{}" data-advisory="{}" data-from="{}" data-to="{}" fill="{fill}" stroke="black" stroke-width="0.5""#,
                    escape(&row.aircraft),
                    escape(&row.dimension),
                    escape(band.name),
                    band.from_s,
                    band.to_s
                ),
            );
            // The name inside the band when it fits (about 6.5 px a character at 10 px).
            if x1 - x0 >= 6.5 * band.name.len() as f64 + 4.0 {
                svg.text_styled(
                    (x0 + x1) / 2.0,
                    row_top + ROW_HEIGHT / 2.0 + 4.0,
                    band.name,
                    10.0,
                    Anchor::Middle,
                    r#"fill="white" font-weight="bold""#,
                );
            }
        }
    }
    svg.rect(
        panel.left,
        panel.top,
        panel.width,
        panel.height,
        r#"fill="none" stroke="black" stroke-width="1""#,
    );
    if (t0..=t1).contains(&trace.cpa_s) {
        time_marker(svg, &panel, trace.cpa_s, "cpa-time-timeline", "black");
    }
    if let Some(t) = trace.nmac_s.filter(|t| (t0..=t1).contains(t)) {
        time_marker(svg, &panel, t, "nmac-time-timeline", NMAC_COLOR);
    }
    panel.bottom() + TIMELINE_AXIS
}

/// The colors of the advisories named in the figure, in order of first appearance.
fn advisory_colors(trace: &EncounterTrace) -> Vec<(&str, &'static str)> {
    let mut colors: Vec<(&str, &'static str)> = Vec::new();
    for row in &trace.timelines {
        for band in bands(&trace.seconds, row) {
            if !colors.iter().any(|(n, _)| *n == band.name) {
                let c = ADVISORY_COLORS[colors.len() % ADVISORY_COLORS.len()];
                colors.push((band.name, c));
            }
        }
    }
    colors
}

/// Renders the encounter: the top view (left), the altitude profiles and the advisory timeline
/// (right, on one time axis), the CPA and NMAC marked in each, and legends.
///
/// Markers carry `data-marker` (`cpa-own`, `cpa-intruder`, `cpa-join`, `nmac`, `cpa-time`,
/// `nmac-time`, ...), tracks `data-series` and advisory bands `data-aircraft`, `data-dimension`,
/// `data-advisory`, `data-from` and `data-to` (s), so tools can read the figure back.
///
/// # Errors
/// No seconds, non-finite values, times not increasing, a timeline of the wrong length, or an
/// empty window.
pub fn encounter_figure(trace: &EncounterTrace) -> Result<Svg> {
    trace.check()?;
    let (t0, t1) = trace.window();
    let shown: Vec<TraceSecond> = trace
        .seconds
        .iter()
        .filter(|s| s.t_s >= t0 && s.t_s <= t1)
        .copied()
        .collect();
    let colors = advisory_colors(trace);
    let timeline_top = PANEL_TOP + ALTITUDE_HEIGHT + TIMELINE_GAP;
    let timeline_bottom =
        timeline_top + trace.timelines.len().max(1) as f64 * ROW_HEIGHT + TIMELINE_AXIS;
    let legend_rows = colors.len().div_ceil(4).max(1) as f64;
    let right_bottom = timeline_bottom + 18.0 * legend_rows;
    let left_bottom = PANEL_TOP + TOP_VIEW_SIZE + 64.0 + 4.0 * 18.0;
    let height = (right_bottom.max(left_bottom) + 16.0).ceil() as u32;
    let title = trace.title();
    let mut svg = SvgWriter::new(WIDTH, height, &title);
    svg.text_styled(
        f64::from(WIDTH) / 2.0,
        26.0,
        &title,
        15.0,
        Anchor::Middle,
        r#"font-weight="bold""#,
    );
    svg.text(
        f64::from(WIDTH) / 2.0,
        46.0,
        &format!("t = {} .. {} s", tick_label(t0, 1.0), tick_label(t1, 1.0)),
        12.0,
        Anchor::Middle,
    );
    draw_top_view(&mut svg, trace, &shown);
    let altitude = draw_altitudes(&mut svg, trace, &shown);
    if (t0..=t1).contains(&trace.cpa_s) {
        time_marker(&mut svg, &altitude, trace.cpa_s, "cpa-time", "black");
    }
    if let Some(t) = trace.nmac_s.filter(|t| (t0..=t1).contains(t)) {
        time_marker(&mut svg, &altitude, t, "nmac-time", NMAC_COLOR);
    }
    let bottom = draw_timeline(&mut svg, trace, timeline_top, &colors);
    // The advisory legend, four to a row.
    for (row, chunk) in colors.chunks(4).enumerate() {
        for (i, (name, color)) in chunk.iter().enumerate() {
            let x = TIME_LEFT + i as f64 * (TIME_WIDTH / 4.0);
            let y = bottom + row as f64 * 18.0;
            svg.rect(
                x,
                y - 10.0,
                12.0,
                12.0,
                &format!(r#"fill="{color}" stroke="black" stroke-width="0.5""#),
            );
            svg.text(x + 18.0, y, name, 12.0, Anchor::Start);
        }
    }
    Ok(svg.finish())
}

/// The HTML page of an encounter: its figure (rendered here) and a table of its outcome.
///
/// # Errors
/// As [`encounter_figure`].
pub fn encounter_page(trace: &EncounterTrace) -> Result<(Svg, String)> {
    let svg = encounter_figure(trace)?;
    let (t0, t1) = trace.window();
    let caption = format!(
        "Left: top view of both aircraft, flown (solid) and nominal without CAS (dashed), the \
         closest approach joined. Right: altitudes against time and the advisories in force, \
         t = {t0} .. {t1} s."
    );
    let report = Report {
        title: trace.title(),
        intro: vec![format!(
            "Encounter {} of {}, ownship {} against intruder {}.",
            trace.encounter, trace.set, trace.own_logics, trace.intruder_logics
        )],
        warnings: Vec::new(),
        sections: vec![ReportSection {
            heading: "Flight".into(),
            blocks: vec![
                Block::Figure(ReportFigure {
                    id: "fig-encounter".into(),
                    svg: svg.clone(),
                    caption,
                }),
                Block::Table(ReportTable {
                    caption: "Outcome".into(),
                    header: vec!["quantity".into(), "value".into()],
                    rows: trace
                        .outcome
                        .iter()
                        .map(|(k, v)| vec![k.clone(), v.clone()])
                        .collect(),
                }),
            ],
        }],
    };
    Ok((svg, render_html(&report)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x_ft: f64, y_ft: f64, h_ft: f64) -> TracePosition {
        TracePosition { x_ft, y_ft, h_ft }
    }

    /// Seconds 0..=20: the ownship flies east along y = 0 at 600 ft/s (x = 600 (t - 10)), the
    /// intruder north along x = 300 ft (y = 600 (t - 10.5)); they meet at (300, 0) at t = 10.5.
    /// The ownship's vertical logic has CL1500 in force in seconds 5..=8 and DES1500 in 9..=12.
    fn crossing() -> EncounterTrace {
        let seconds: Vec<TraceSecond> = (0..=20)
            .map(|k| {
                let t = f64::from(k);
                let own = at(600.0 * (t - 10.0), 0.0, 5000.0 + 10.0 * t);
                let intruder = at(300.0, 600.0 * (t - 10.5), 5200.0 - 10.0 * t);
                TraceSecond {
                    t_s: t,
                    own,
                    intruder,
                    own_nominal: at(own.x_ft, own.y_ft, 5000.0),
                    intruder_nominal: intruder,
                }
            })
            .collect();
        let vertical = (0..=20)
            .map(|k| match k {
                5..=8 => "CL1500",
                9..=12 => "DES1500",
                _ => "COC",
            })
            .map(String::from)
            .collect();
        EncounterTrace {
            encounter: "3 (id 3)".into(),
            set: "headon.casxe".into(),
            own_logics: "V+H".into(),
            intruder_logics: "unequipped".into(),
            seconds,
            timelines: vec![
                AdvisoryTimeline {
                    aircraft: "own".into(),
                    dimension: "horizontal".into(),
                    clear: "COC".into(),
                    advisories: vec!["COC".into(); 21],
                },
                AdvisoryTimeline {
                    aircraft: "own".into(),
                    dimension: "vertical".into(),
                    clear: "COC".into(),
                    advisories: vertical,
                },
            ],
            cpa_s: 10.5,
            nmac_s: Some(10.0),
            window_s: None,
            outcome: vec![
                ("NMAC".into(), "yes".into()),
                ("HMD (ft)".into(), "12.5 <&>".into()),
            ],
        }
    }

    /// The value of attribute `name` in the element starting at `element`.
    fn attr<'a>(element: &'a str, name: &str) -> &'a str {
        let end = element.find('>').expect("element end");
        let head = &element[..end];
        let key = format!(" {name}=\"");
        let start = head
            .find(&key)
            .unwrap_or_else(|| panic!("no {name} in {head}"))
            + key.len();
        let len = head[start..].find('"').expect("closing quote");
        &head[start..start + len]
    }

    /// Every element of the markup carrying `data-{key}="{value}"`, from its `<`.
    fn elements<'a>(markup: &'a str, key: &str, value: &str) -> Vec<&'a str> {
        let needle = format!(r#"data-{key}="{value}""#);
        markup
            .match_indices(&needle)
            .map(|(i, _)| &markup[markup[..i].rfind('<').expect("element start")..])
            .collect()
    }

    fn number(element: &str, name: &str) -> f64 {
        attr(element, name).parse().expect("a number")
    }

    /// Balanced, properly nested tags (the renderer writes no comments or CDATA).
    fn well_formed(markup: &str) {
        let mut stack: Vec<&str> = Vec::new();
        for piece in markup.split('<').skip(1) {
            let tag = &piece[..piece.find('>').expect("tag end")];
            if let Some(name) = tag.strip_prefix('/') {
                assert_eq!(stack.pop(), Some(name), "closing {name}");
            } else if !tag.starts_with('!') && !tag.ends_with('/') {
                let name = tag.split_whitespace().next().expect("tag name");
                if name != "meta" {
                    stack.push(name);
                }
            }
        }
        assert!(stack.is_empty(), "unclosed {stack:?}");
    }

    #[test]
    fn markers_sit_at_the_interpolated_positions() {
        let svg = encounter_figure(&crossing()).unwrap();
        well_formed(&svg.markup);
        // Extents: x -6000..6000 ft, y -6300..5700 ft: one span of 1.1 x 12000 ft over 460 px,
        // centred on (0, -300). (300, 0) maps to x = 80 + 230 + 300 / 13200 * 460 = 320.45 and
        // y = 540 - (0 + 300 + 6600) / 13200 * 460 = 299.55.
        for name in ["cpa-own", "cpa-intruder"] {
            let circle = elements(&svg.markup, "marker", name);
            assert_eq!(circle.len(), 1, "{name}");
            assert_eq!(attr(circle[0], "cx"), "320.45", "{name}");
            assert_eq!(attr(circle[0], "cy"), "299.55", "{name}");
        }
        // The CPA (t = 10.5) is halfway between the 11th and 12th points of the ownship's track.
        let track = elements(&svg.markup, "series", "own-flown")[0];
        let points: Vec<(f64, f64)> = attr(track, "points")
            .split(' ')
            .map(|p| {
                let (x, y) = p.split_once(',').unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect();
        assert_eq!(points.len(), 21);
        let cpa = elements(&svg.markup, "marker", "cpa-own")[0];
        assert!((number(cpa, "cx") - (points[10].0 + points[11].0) / 2.0).abs() < 0.011);
        assert!((number(cpa, "cy") - points[10].1).abs() < 0.011);
        // Time panels span 0..21 s over 410 px from x = 660: CPA 10.5 s at 865, NMAC 10 s at
        // 855.24, in the altitude panel and in the timeline.
        for (name, x) in [
            ("cpa-time", "865"),
            ("cpa-time-timeline", "865"),
            ("nmac-time", "855.24"),
            ("nmac-time-timeline", "855.24"),
        ] {
            let line = elements(&svg.markup, "marker", name);
            assert_eq!(line.len(), 1, "{name}");
            assert_eq!((attr(line[0], "x1"), attr(line[0], "x2")), (x, x), "{name}");
        }
        // The NMAC cross: two lines centred between the aircraft at t = 10 (own (0, 0),
        // intruder (300, -300)): x = 310 + 150 / 13200 * 460 = 315.23.
        let cross = elements(&svg.markup, "marker", "nmac");
        assert_eq!(cross.len(), 2);
        let centre = (number(cross[0], "x1") + number(cross[0], "x2")) / 2.0;
        assert!((centre - 315.227).abs() < 0.01, "{centre}");
        // Four tracks in the top view and four altitude profiles; nominal ones dashed.
        for series in [
            "own-flown",
            "intruder-flown",
            "own-nominal",
            "intruder-nominal",
        ] {
            for name in [series.to_string(), format!("{series}-altitude")] {
                let line = elements(&svg.markup, "series", &name);
                assert_eq!(line.len(), 1, "{name}");
                assert_eq!(
                    line[0][..line[0].find('>').unwrap()].contains("stroke-dasharray"),
                    series.ends_with("nominal"),
                    "{name}"
                );
            }
        }
        assert!(svg.markup.contains(
            "<title>Encounter 3 (id 3) of headon.casxe: own V+H vs intruder unequipped</title>"
        ));
        assert!(!svg.markup.contains("NaN") && !svg.markup.contains("inf"));
    }

    #[test]
    fn advisory_bands_cover_the_seconds_in_force() {
        let svg = encounter_figure(&crossing()).unwrap();
        let bands: Vec<(&str, &str, &str, &str)> = elements(&svg.markup, "aircraft", "own")
            .iter()
            .map(|e| {
                (
                    attr(e, "data-dimension"),
                    attr(e, "data-advisory"),
                    attr(e, "data-from"),
                    attr(e, "data-to"),
                )
            })
            .collect();
        assert_eq!(
            bands,
            [
                ("vertical", "CL1500", "5", "9"),
                ("vertical", "DES1500", "9", "13")
            ]
        );
        // CL1500: x = 660 + 5 / 21 * 410 = 757.62, 4 s wide = 78.1 px, in the second row
        // (top 80 + 200 + 56 + 26 + 3 = 365).
        let cl = elements(&svg.markup, "advisory", "CL1500")[0];
        assert_eq!(
            (attr(cl, "x"), attr(cl, "width"), attr(cl, "y")),
            ("757.62", "78.1", "365")
        );
        // Both names fit in their bands and are in the legend: two texts each.
        assert_eq!(svg.markup.matches(">CL1500</text>").count(), 2);
        assert_eq!(svg.markup.matches(">DES1500</text>").count(), 2);
        assert!(svg.markup.contains(">own vertical</text>"));
        assert!(svg.markup.contains(">own horizontal</text>"));
    }

    #[test]
    fn runs_split_on_gaps_and_names() {
        let trace = crossing();
        let seconds = &trace.seconds[..6];
        let row = AdvisoryTimeline {
            aircraft: "own".into(),
            dimension: "speed".into(),
            clear: "COC".into(),
            advisories: ["SA", "SA", "COC", "SA", "SD", "SD"]
                .map(String::from)
                .to_vec(),
        };
        let spans: Vec<(&str, f64, f64)> = bands(seconds, &row)
            .iter()
            .map(|b| (b.name, b.from_s, b.to_s))
            .collect();
        assert_eq!(
            spans,
            [("SA", 0.0, 2.0), ("SA", 3.0, 4.0), ("SD", 4.0, 6.0)]
        );
    }

    #[test]
    fn the_auto_window_holds_every_event() {
        let mut trace = crossing();
        // Shift the flight to 0..300 s with CPA at 150 and the advisories at 120..=129.
        for (k, s) in trace.seconds.iter_mut().enumerate() {
            s.t_s = k as f64;
        }
        let n = 301;
        trace.seconds = (0..n)
            .map(|k| TraceSecond {
                t_s: k as f64,
                ..trace.seconds[0]
            })
            .collect();
        trace.timelines = vec![AdvisoryTimeline {
            aircraft: "own".into(),
            dimension: "vertical".into(),
            clear: "COC".into(),
            advisories: (0..n)
                .map(|k| {
                    if (120..130).contains(&k) {
                        "CL1500"
                    } else {
                        "COC"
                    }
                })
                .map(String::from)
                .collect(),
        }];
        trace.cpa_s = 150.0;
        trace.nmac_s = None;
        // First: min(CPA - 60, 120) - 20 = 70; last: max(150, 130) + 30 = 180.
        assert_eq!(trace.auto_window(), (70.0, 180.0));
        // A late advisory moves the end; an early NMAC the start; the flight bounds both.
        trace.timelines[0].advisories[290] = "DES1500".into();
        trace.nmac_s = Some(10.0);
        assert_eq!(trace.auto_window(), (0.0, 301.0));
        trace.window_s = Some(trace.auto_window());
        let svg = encounter_figure(&trace).unwrap();
        assert_eq!(elements(&svg.markup, "advisory", "DES1500").len(), 1);
    }

    #[test]
    fn refuses_bad_traces_by_name() {
        let err = |t: &EncounterTrace| encounter_figure(t).unwrap_err().to_string();
        let mut t = crossing();
        t.seconds[4].intruder.h_ft = f64::NAN;
        assert_eq!(
            err(&t),
            "report encounter trace: second 4 intruder h = NaN (expected a finite number)"
        );
        let mut t = crossing();
        t.seconds[7].t_s = 6.0;
        assert!(
            err(&t).contains("not strictly increasing at second 7"),
            "{}",
            err(&t)
        );
        let mut t = crossing();
        t.timelines[1].advisories.pop();
        assert!(
            err(&t).contains("own vertical timeline has 20 advisories for 21 seconds"),
            "{}",
            err(&t)
        );
        let mut t = crossing();
        t.window_s = Some((30.0, 40.0));
        assert!(err(&t).contains("holds no second"), "{}", err(&t));
        t.window_s = Some((5.0, 5.0));
        assert!(err(&t).contains("is empty"), "{}", err(&t));
        t.seconds.clear();
        assert!(err(&t).contains("no seconds"), "{}", err(&t));
    }

    #[test]
    fn a_window_crops_the_tracks_and_drops_markers_outside_it() {
        let mut t = crossing();
        t.window_s = Some((0.0, 8.0));
        let svg = encounter_figure(&t).unwrap();
        let track = elements(&svg.markup, "series", "own-flown")[0];
        assert_eq!(attr(track, "points").split(' ').count(), 9);
        assert!(elements(&svg.markup, "marker", "cpa-own").is_empty());
        assert!(elements(&svg.markup, "marker", "nmac").is_empty());
        // CL1500 is cut at the window's end; its recorded extent stays 5..9 s.
        let cl = elements(&svg.markup, "advisory", "CL1500")[0];
        assert_eq!(attr(cl, "data-to"), "9");
        assert_eq!(attr(cl, "width"), "153.75"); // 3 of 8 s over 410 px
        assert!(elements(&svg.markup, "advisory", "DES1500").is_empty());
    }

    #[test]
    fn the_page_holds_the_figure_and_the_outcome() {
        let (svg, html) = encounter_page(&crossing()).unwrap();
        well_formed(&html);
        assert!(html.contains(&svg.markup));
        assert!(html.contains(r#"<figure class="casx-figure" id="fig-encounter""#));
        assert!(html.contains("<td>HMD (ft)</td><td>12.5 &lt;&amp;&gt;</td>"));
        assert!(html.contains("<title>Encounter 3 (id 3) of headon.casxe"));
        let unequipped = EncounterTrace {
            timelines: Vec::new(),
            ..crossing()
        };
        let svg = encounter_figure(&unequipped).unwrap();
        assert!(svg.markup.contains(">no equipped aircraft</text>"));
    }
}
